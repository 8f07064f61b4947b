"""The paper's experiments in simulation (Sec. V, Tables I and II), in-process.

For each marked goal (A-F of the lab scene) the hybrid system homes N times from random
starts across the room; each run is :func:`anglenav_ros.sim.episode.run_episode` (renderer
-> tracker -> hybrid automaton -> command shaper -> base, the nodes' core code, no DDS).
The summary per goal is Table II's (mean and standard deviation of the final error, cm)
plus the success rate, time to goal and path length over straight-line distance; the
per-run laws and deciding rules give a Table I-like view by start region.  A sweep of
extra bearing noise answers the paper's open question on sensing uncertainty (Sec. VI).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.automaton import AutomatonConfig
from anglenav_ros.nav.command_shaping import BaseLimits, ShaperGains
from anglenav_ros.nav.reachability import REGIONS, classify_regions
from anglenav_ros.sim.episode import (
    EpisodeConfig,
    EpisodeResult,
    Sensor,
    TrackerSensor,
    TruthSensor,
    make_tracker,
    run_episode,
)
from anglenav_ros.sim.render import Effects, Renderer
from anglenav_ros.sim.world import World

__all__ = [
    "PAPER_TABLE2",
    "TABLE2_ORDER",
    "ExperimentSettings",
    "markdown_report",
    "run_experiment",
    "sample_starts",
    "summarise_goal",
]

#: Table II of the paper (real B21R, 30 runs per goal): mean error and std (cm).
PAPER_TABLE2: dict[str, tuple[float, float]] = {
    "A": (1.45, 1.13), "B": (4.65, 2.10), "E": (3.22, 1.96),
    "D": (2.55, 1.35), "F": (2.28, 1.22), "C": (2.85, 1.41),
}
TABLE2_ORDER = ("A", "B", "E", "D", "F", "C")


@dataclass(frozen=True)
class ExperimentSettings:
    """What one experiment runs.

    runs : runs per goal; seed : seeds starts, goal headings, noise and camera effects.
    sensing : "tracker" (the real colour tracker on the rendered image) or "truth"
        (ideal point-landmark bearings from the renderer's ground truth).
    bearing_noise_deg : extra Gaussian noise on each bearing (degrees).
    success_radius : a run succeeds when the automaton reports *reached* within this
        distance of the goal (m).
    start_clearance : least distance of a start from walls/landmarks beyond the robot's
        radius (m); min_start_distance : least start-goal distance (m).
    """

    runs: int = 30
    seed: int = 0
    sensing: str = "tracker"
    bearing_noise_deg: float = 0.0
    success_radius: float = 0.10
    start_clearance: float = 0.2
    min_start_distance: float = 1.0
    effects: Effects = field(default_factory=Effects)
    episode: EpisodeConfig = field(default_factory=EpisodeConfig)
    automaton: AutomatonConfig = field(default_factory=AutomatonConfig)
    gains: ShaperGains = field(default_factory=ShaperGains)
    limits: BaseLimits = field(default_factory=BaseLimits)
    tracker_config: str | None = None

    def __post_init__(self) -> None:
        if int(self.runs) != self.runs or self.runs < 1:
            raise ConfigError(f"runs must be an integer >= 1, got {self.runs!r}")
        if self.sensing not in ("tracker", "truth"):
            raise ConfigError(f"sensing must be 'tracker' or 'truth', got {self.sensing!r}")
        if not (math.isfinite(self.bearing_noise_deg) and self.bearing_noise_deg >= 0):
            raise ConfigError(f"bearing noise must be >= 0 deg, got {self.bearing_noise_deg!r}")


def sample_starts(world: World, goal_xy: Sequence[float], n: int, rng: np.random.Generator,
                  clearance: float = 0.2, min_distance: float = 1.0
                  ) -> list[tuple[float, float, float]]:
    """Return ``n`` random start poses, uniform over the free room, random headings."""
    room = world.room
    starts: list[tuple[float, float, float]] = []
    tries = 0
    while len(starts) < n:
        tries += 1
        if tries > 10000 * n:
            raise ConfigError(f"{world.source}: cannot place {n} starts with clearance "
                              f"{clearance} m, {min_distance} m from the goal")
        x = float(rng.uniform(room.x_min, room.x_max))
        y = float(rng.uniform(room.y_min, room.y_max))
        if world.collides(x, y, world.robot_radius + clearance):
            continue
        if math.hypot(x - goal_xy[0], y - goal_xy[1]) < min_distance:
            continue
        starts.append((x, y, float(rng.uniform(-math.pi, math.pi))))
    return starts


def _stats(values: Iterable[float]) -> tuple[float, float]:
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return (float("nan"), float("nan"))
    return (float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0)


def summarise_goal(results: Sequence[EpisodeResult], success_radius: float,
                   start_regions: Sequence[str]) -> dict[str, Any]:
    """Table II-like statistics of one goal's runs (errors in cm over successful runs)."""
    ok = [r for r in results if r.reached and r.final_error_m <= success_radius]
    mean_err, std_err = _stats(100.0 * r.final_error_m for r in ok)
    mean_t, std_t = _stats(r.sim_time_s for r in ok)
    mean_ratio, _ = _stats(r.path_ratio for r in ok)
    failures = Counter(("reached too far" if r.reached else r.failure.split(" with ")[0])
                       for r in results if r not in ok)
    laws = Counter(" -> ".join(r.laws) or "none" for r in results)
    rules = Counter(r.rules[0] if r.rules else "none" for r in results)
    by_region: dict[str, dict[str, Any]] = {}
    for region in REGIONS:
        rs = [(r, ok_) for r, reg, ok_ in zip(results, start_regions,
                                              [r in ok for r in results]) if reg == region]
        if not rs:
            continue
        errs = [100.0 * r.final_error_m for r, good in rs if good]
        by_region[region] = {
            "runs": len(rs), "success_rate": sum(g for _, g in rs) / len(rs),
            "mean_error_cm": float(np.mean(errs)) if errs else float("nan"),
            "laws": dict(Counter(" -> ".join(r.laws) or "none" for r, _ in rs)),
        }
    return {
        "runs": len(results), "successes": len(ok),
        "success_rate": len(ok) / len(results) if results else 0.0,
        "mean_error_cm": mean_err, "std_error_cm": std_err,
        "max_error_cm": max((100.0 * r.final_error_m for r in ok), default=float("nan")),
        "mean_time_s": mean_t, "std_time_s": std_t, "path_ratio": mean_ratio,
        "failures": dict(failures), "laws": dict(laws), "first_rule": dict(rules),
        "by_start_region": by_region,
    }


def _sensor(settings: ExperimentSettings) -> Sensor:
    if settings.sensing == "truth":
        return TruthSensor()
    return TrackerSensor(make_tracker(settings.tracker_config))


@dataclass(frozen=True)
class _Job:
    """One planned run: everything random about it is drawn before any run starts."""

    index: int
    name: str
    goal: tuple[float, float, float]
    start: tuple[float, float, float]
    seed: int
    render_seed: int


def _plan(world: World, settings: ExperimentSettings, names: Sequence[str]
          ) -> tuple[list[_Job], dict[str, list[str]]]:
    """Starts, goal headings and seeds of every run, from ``settings.seed`` alone.

    Drawn up front so that the results do not depend on how many processes run them.
    """
    rng = np.random.default_rng(settings.seed)
    landmarks = world.landmark_xy()
    jobs: list[_Job] = []
    regions: dict[str, list[str]] = {}
    for name in names:
        gx, gy = world.goals[name]
        starts = sample_starts(world, (gx, gy), settings.runs, rng, settings.start_clearance,
                               settings.min_start_distance)
        regions[name] = [REGIONS[int(classify_regions(np.array(s[:2]), landmarks))]
                         for s in starts]
        for start in starts:
            goal = (gx, gy, float(rng.uniform(-math.pi, math.pi)))
            jobs.append(_Job(len(jobs), name, goal, start, int(rng.integers(2**31)),
                             int(rng.integers(2**31))))
    return jobs, regions


class _Runner:
    """Runs planned jobs with one sensor (the tracker is built once per process)."""

    def __init__(self, world: World, settings: ExperimentSettings) -> None:
        self.world, self.settings = world, settings
        self.sensor = _sensor(settings)
        self.episode = replace(settings.episode,
                               bearing_noise=math.radians(settings.bearing_noise_deg))

    def __call__(self, job: _Job) -> EpisodeResult:
        s = self.settings
        renderer = Renderer(self.world, effects=s.effects, seed=job.render_seed)
        return run_episode(self.world, job.goal, job.start, renderer=renderer,
                           sensor=self.sensor, automaton_config=s.automaton,
                           limits=s.limits, gains=s.gains, config=self.episode,
                           seed=job.seed)


_WORKER: _Runner | None = None


def _worker_init(world: World, settings: ExperimentSettings) -> None:
    global _WORKER
    import cv2

    cv2.setNumThreads(1)  # one process per core: no thread pools competing for it
    _WORKER = _Runner(world, settings)


def _worker_run(job: _Job) -> tuple[int, EpisodeResult]:
    assert _WORKER is not None
    return job.index, _WORKER(job)


def run_experiment(world: World, settings: ExperimentSettings,
                   goals: Sequence[str] | None = None,
                   on_run: Callable[[str, EpisodeResult], None] | None = None,
                   jobs: int = 1) -> dict[str, Any]:
    """Run ``settings.runs`` episodes per goal; return per-goal summaries and the runs.

    The result holds ``goals`` (Table II/I summaries), ``runs`` (one JSON-friendly
    summary per run), ``paths`` (every run's (x, y, yaw, state code) path, every fifth
    step) and ``speed``.

    ``jobs`` > 1 runs episodes in that many worker processes; every run's starts and
    seeds are drawn before, so the results are the same for any ``jobs``.
    """
    names = list(goals) if goals else [g for g in TABLE2_ORDER if g in world.goals] \
        or sorted(world.goals)
    unknown = [g for g in names if g not in world.goals]
    if unknown:
        raise ConfigError(f"{world.source}: unknown goal(s) {unknown}; have "
                          f"{sorted(world.goals)}")
    if int(jobs) != jobs or jobs < 1:
        raise ConfigError(f"jobs must be an integer >= 1, got {jobs!r}")
    planned, regions = _plan(world, settings, names)
    results: list[EpisodeResult | None] = [None] * len(planned)
    elapsed_start = time.perf_counter()
    if jobs == 1:
        runner = _Runner(world, settings)
        for job in planned:
            results[job.index] = runner(job)
            if on_run is not None:
                on_run(job.name, results[job.index])  # type: ignore[arg-type]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=int(jobs), mp_context=context,
                                 initializer=_worker_init,
                                 initargs=(world, settings)) as pool:
            futures = [pool.submit(_worker_run, job) for job in planned]
            for future in as_completed(futures):
                index, result = future.result()
                results[index] = result
                if on_run is not None:
                    on_run(planned[index].name, result)
    elapsed = time.perf_counter() - elapsed_start
    summary: dict[str, Any] = {}
    runs: dict[str, list[dict[str, Any]]] = {}
    landmarks = world.landmark_xy()
    for name in names:
        gx, gy = world.goals[name]
        mine = [r for job, r in zip(planned, results) if job.name == name and r is not None]
        summary[name] = summarise_goal(mine, settings.success_radius, regions[name])
        summary[name]["goal_region"] = REGIONS[int(classify_regions(np.array([gx, gy]),
                                                                    landmarks))]
        summary[name]["paper_mean_error_cm"], summary[name]["paper_std_error_cm"] = \
            PAPER_TABLE2.get(name, (float("nan"), float("nan")))
        runs[name] = [dict(r.summary(), start_region=reg)
                      for r, reg in zip(mine, regions[name])]
    sim = sum(r["sim_time_s"] for rs in runs.values() for r in rs)
    wall = sum(r["wall_time_s"] for rs in runs.values() for r in rs)
    paths = {name: [r.path[::5] for job, r in zip(planned, results)
                    if job.name == name and r is not None] for name in names}
    return {"goals": summary, "runs": runs, "paths": paths,
            "speed": {"sim_time_s": sim, "wall_time_s": wall,
                      "real_time_factor": sim / wall if wall > 0 else float("nan"),
                      "jobs": int(jobs), "elapsed_s": elapsed,
                      "overall_real_time_factor": sim / elapsed if elapsed > 0
                      else float("nan")}}


def _fmt(value: float, digits: int = 2) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def markdown_report(result: dict[str, Any], title: str = "Simulated experiment") -> str:
    """Table II-like and Table I-like Markdown for :func:`run_experiment`'s result."""
    goals = result["goals"]
    lines = [f"## {title}", "",
             "Table II-like: final error over successful runs (cm), beside the paper's "
             "real-robot figures.", "",
             "| goal | region | runs | success | mean err (cm) | std (cm) | paper mean | "
             "paper std | time (s) | path / straight |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, g in goals.items():
        lines.append(
            f"| {name} | {g['goal_region']} | {g['runs']} | {100 * g['success_rate']:.1f} % | "
            f"{_fmt(g['mean_error_cm'])} | {_fmt(g['std_error_cm'])} | "
            f"{_fmt(g['paper_mean_error_cm'])} | {_fmt(g['paper_std_error_cm'])} | "
            f"{_fmt(g['mean_time_s'], 1)} | {_fmt(g['path_ratio'])} |")
    lines += ["", "Table I-like: laws used and mean error (cm) by start region.", "",
              "| goal | start region | runs | success | mean err (cm) | laws used (runs) |",
              "|---|---|---|---|---|---|"]
    for name, g in goals.items():
        for region, r in g["by_start_region"].items():
            laws = ", ".join(f"{k}: {v}" for k, v in sorted(r["laws"].items()))
            lines.append(f"| {name} | {region} | {r['runs']} | {100 * r['success_rate']:.0f} % "
                         f"| {_fmt(r['mean_error_cm'])} | {laws} |")
    fails = {n: g["failures"] for n, g in goals.items() if g["failures"]}
    if fails:
        lines += ["", "Failures: " + "; ".join(
            f"{n}: " + ", ".join(f"{k} x{v}" for k, v in f.items()) for n, f in fails.items())]
    speed = result.get("speed", {})
    if speed:
        lines += ["", f"Simulated {speed['sim_time_s']:.0f} s in {speed['wall_time_s']:.0f} s "
                      f"of wall time per loop: {speed['real_time_factor']:.1f}x real time "
                      "for one loop on one core."]
        if "elapsed_s" in speed:
            lines += ["", f"With {speed['jobs']} process(es): {speed['elapsed_s']:.0f} s "
                          f"elapsed, {speed['overall_real_time_factor']:.1f}x real time "
                          "overall."]
    return "\n".join(lines) + "\n"
