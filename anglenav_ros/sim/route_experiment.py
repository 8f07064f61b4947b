"""Teach and repeat a route across a building in simulation, in-process (no DDS).

Teaching: the simulated B21R drives the scene's scripted ``teach_path`` (the command
shaper steering at each waypoint in turn, within the base's limits), every rendered
panorama goes through the real tracker, and :class:`~anglenav_ros.nav.route.RouteTeacher`
makes the milestones; it stands still at both ends for the first and last one.
Repeating: each run starts near the far end (a random offset and heading) and follows
the route in reverse (or, ``direction="forward"``, starts near where teaching started
and follows it forward) with :class:`~anglenav_ros.nav.route.RouteFollower` (tracker, the
hybrid automaton per milestone, the range guard, the command shaper, wheel slip), the
same loop as :func:`anglenav_ros.sim.episode.run_episode`; the final error is measured
to where teaching started.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from anglenav_ros.common.errors import ConfigError, RouteError
from anglenav_ros.nav.automaton import AutomatonConfig, State
from anglenav_ros.nav.command_shaping import BaseLimits, CommandShaper, ShaperGains
from anglenav_ros.nav.route import (
    DIRECTIONS,
    Route,
    RouteFollower,
    RouteTeacher,
    TeachConfig,
)
from anglenav_ros.sim.episode import (
    EpisodeConfig,
    Sensor,
    TrackerSensor,
    TruthSensor,
    _Loop,
    make_tracker,
)
from anglenav_ros.sim.kinematics import UnicycleBase
from anglenav_ros.sim.render import Effects, Renderer
from anglenav_ros.sim.world import World

__all__ = [
    "RouteRun",
    "RouteSettings",
    "TaughtRoute",
    "repeat_route",
    "run_route_experiment",
    "teach_route",
]


@dataclass(frozen=True)
class RouteSettings:
    """What the route experiment runs (lengths m, angles deg, times s).

    runs : repeats; seed : seeds teaching, starts, slip, noise and camera effects.
    sensing : "tracker" (real tracker on rendered images) or "truth".
    bearing_noise_deg : extra Gaussian noise on every bearing.
    slip : relative standard deviation of the achieved wheel speeds.
    start_offset : a repeat starts at a random place within this distance of the far end,
        with a random heading.
    pass_tolerance_deg : the looser goal test of intermediate milestones.
    success_radius : a repeat succeeds when it reports done within this of its goal.
    direction : "reverse" (from the far end back to where teaching started) or
        "forward" (from the start to the far end).
    waypoint_radius : teaching moves on to the next waypoint within this distance.
    """

    runs: int = 20
    seed: int = 0
    sensing: str = "tracker"
    bearing_noise_deg: float = 0.0
    slip: float = 0.02
    start_offset: float = 0.3
    pass_tolerance_deg: float = 3.0
    success_radius: float = 0.10
    waypoint_radius: float = 0.25
    direction: str = "reverse"
    effects: Effects = field(default_factory=Effects)
    episode: EpisodeConfig = field(default_factory=lambda: EpisodeConfig(max_time=1500.0))
    automaton: AutomatonConfig = field(default_factory=AutomatonConfig)
    gains: ShaperGains = field(default_factory=ShaperGains)
    limits: BaseLimits = field(default_factory=BaseLimits)
    teach: TeachConfig = field(default_factory=TeachConfig)
    tracker_config: str | None = None

    def __post_init__(self) -> None:
        if int(self.runs) != self.runs or self.runs < 1:
            raise ConfigError(f"runs must be an integer >= 1, got {self.runs!r}")
        if self.sensing not in ("tracker", "truth"):
            raise ConfigError(f"sensing must be 'tracker' or 'truth', got {self.sensing!r}")
        if self.direction not in DIRECTIONS:
            raise ConfigError(f"direction must be one of {DIRECTIONS}, got {self.direction!r}")
        for name in ("bearing_noise_deg", "slip", "start_offset"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"{name} must be finite and >= 0, got {value!r}")


def _sensor(settings: RouteSettings) -> Sensor:
    if settings.sensing == "truth":  # behind a wall is fraction 0: not seen
        return TruthSensor(min_visible=0.1)
    return TrackerSensor(make_tracker(settings.tracker_config))


def _noisy(settings: RouteSettings) -> EpisodeConfig:
    return replace(settings.episode, bearing_noise=math.radians(settings.bearing_noise_deg))


@dataclass
class TaughtRoute:
    """The route taught and where it was taught (true poses, for figures and errors)."""

    route: Route
    path: np.ndarray  # (N, 3) x, y, yaw of every frame
    milestone_poses: np.ndarray  # (M, 3)
    reasons: list[str]
    length_m: float
    sim_time_s: float
    wall_time_s: float


def teach_route(world: World, settings: RouteSettings, sensor: Sensor | None = None,
                seed: int | None = None) -> TaughtRoute:
    """Drive ``world.teach_path`` and teach a route on the way (see the module doc).

    Raises ConfigError when the scene has no teach path, RouteError when teaching fails
    (the path leaves no three landmarks in common somewhere, or touches something).
    """
    path = np.asarray(world.teach_path, dtype=float)
    if path.shape[0] < 2:
        raise ConfigError(f"{world.source}: no teach_path to teach a route along")
    rng = np.random.default_rng(settings.seed if seed is None else seed)
    sensor = sensor or _sensor(settings)
    renderer = Renderer(world, effects=settings.effects, seed=int(rng.integers(2**31)))
    x0, y0 = path[0]
    yaw0 = math.atan2(path[1, 1] - y0, path[1, 0] - x0)
    base = UnicycleBase(settings.limits, float(x0), float(y0), yaw0,
                        seed=int(rng.integers(2**31)), slip=settings.slip)
    cfg = _noisy(settings)
    loop = _Loop(world, renderer, sensor, base, cfg, rng)
    teacher = RouteTeacher("taught", settings.teach, landmark_order=world.landmark_ids)
    shaper = CommandShaper(settings.limits, settings.gains)
    dt = 1.0 / cfg.camera_rate
    substeps = max(1, int(round(cfg.physics_rate / cfg.camera_rate)))
    poses: list[tuple[float, float, float]] = []
    started = time.perf_counter()
    sensor.reset()

    def frame() -> None:
        bearings, widths = loop.observe_partial()
        poses.append(tuple(base.pose))  # type: ignore[arg-type]
        teacher.observe(bearings, widths)

    def move(vx: float, wz: float, vy: float = 0.0) -> None:
        for _ in range(substeps):
            base.step(vx, wz, dt / substeps, vy=vy)
            touched = world.collides(base.pose.x, base.pose.y)
            if touched:
                raise RouteError(f"{world.source}: teaching touched {touched} at "
                                 f"({base.pose.x:.2f}, {base.pose.y:.2f})")
        loop.t += dt

    for _ in range(settings.teach.still_frames + 1):
        frame()
        move(0.0, 0.0)
    target = 1
    while target < path.shape[0]:
        if loop.t > cfg.max_time:
            raise RouteError(f"{world.source}: teaching did not finish the path in "
                             f"{cfg.max_time:g} s")
        frame()
        x, y, yaw = base.pose
        dx, dy = path[target, 0] - x, path[target, 1] - y
        dist = math.hypot(dx, dy)
        last = target == path.shape[0] - 1
        if dist < (0.01 if last else settings.waypoint_radius):
            target += 1
            if last:
                break
            continue
        c, s = math.cos(yaw), math.sin(yaw)
        motion = np.array([c * dx + s * dy, -s * dx + c * dy])
        # full speed along the path; on the last leg the speed follows the distance
        size = dist / settings.gains.k_linear if last else 1.0
        command = shaper.step(motion, dt, size)
        move(command.vx, command.wz, command.vy)
    while base.velocity.vx or base.velocity.wz:
        command = shaper.stop(dt)
        frame()
        move(command.vx, command.wz, command.vy)
    for _ in range(settings.teach.still_frames + 1):
        frame()
        move(0.0, 0.0)
    route = teacher.finish()
    trace = np.asarray(poses, dtype=float)
    return TaughtRoute(route, trace, trace[teacher.milestone_observations],
                       list(teacher.reasons), float(base.distance), loop.t,
                       time.perf_counter() - started)


@dataclass
class RouteRun:
    """One repeat (distances m, times s of simulated time)."""

    start: tuple[float, float, float]
    final_pose: tuple[float, float, float]
    done: bool
    final_error_m: float
    sim_time_s: float
    path_length_m: float
    failure: str = ""
    milestones_passed: int = 0
    lost_frames: int = 0
    frames: int = 0
    wall_time_s: float = 0.0
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary (no path)."""
        return {"start": list(self.start), "final_pose": list(self.final_pose),
                "done": self.done, "final_error_m": self.final_error_m,
                "sim_time_s": self.sim_time_s, "path_length_m": self.path_length_m,
                "failure": self.failure, "milestones_passed": self.milestones_passed,
                "lost_frames": self.lost_frames, "frames": self.frames,
                "wall_time_s": self.wall_time_s}


def repeat_route(world: World, taught: TaughtRoute, start: Sequence[float],
                 settings: RouteSettings, sensor: Sensor | None = None, seed: int = 0,
                 render_seed: int = 0, direction: str = "reverse") -> RouteRun:
    """Repeat ``taught.route`` from ``start`` (x, y, yaw); never raises for a failed run."""
    cfg = _noisy(settings)
    rng = np.random.default_rng(seed)
    sensor = sensor or _sensor(settings)
    renderer = Renderer(world, effects=settings.effects, seed=render_seed)
    base = UnicycleBase(settings.limits, float(start[0]), float(start[1]), float(start[2]),
                        seed=int(rng.integers(2**31)), slip=settings.slip)
    loop = _Loop(world, renderer, sensor, base, cfg, rng)
    follower = RouteFollower(taught.route, direction, config=settings.automaton,
                             pass_tolerance=math.radians(settings.pass_tolerance_deg))
    shaper = CommandShaper(settings.limits, settings.gains)
    goal = taught.milestone_poses[0 if direction == "reverse" else -1]
    dt = 1.0 / cfg.camera_rate
    substeps = max(1, int(round(cfg.physics_rate / cfg.camera_rate)))
    h = dt / substeps
    sensor.reset()
    wall = time.perf_counter()
    path: list[tuple[float, float, float, float]] = []
    frames = lost = passed = 0
    failure, done = "timeout", False
    while loop.t < cfg.max_time:
        bearings, widths = loop.observe_partial()
        try:
            step = follower.step(bearings, widths)
        except RouteError as exc:  # no milestone in view to start from
            failure = f"not localised: {exc}"
            break
        frames += 1
        passed += step.passed
        x, y, yaw = base.pose
        path.append((x, y, yaw, float(step.target)))
        if step.done:
            done, failure = True, ""
            break
        stopped = step.decision.state == State.LOST
        lost += stopped
        command = shaper.stop(dt) if stopped else shaper.step(
            loop.guard(step.decision.motion), dt, step.decision.error)
        touched = loop.drive(command, substeps, h)
        loop.t += dt
        if touched:
            failure = f"collision with {touched}"
            break
    if done:
        loop.settle(shaper, dt, substeps)
    if failure == "timeout" and follower.automaton is not None \
            and follower.automaton.state == State.LOST:
        failure = "timeout while lost (a leg landmark unseen)"
    x, y, yaw = base.pose
    path.append((x, y, yaw, float(follower.target if follower.target is not None else -1)))
    return RouteRun((float(start[0]), float(start[1]), float(start[2])), (x, y, yaw), done,
                    math.hypot(x - goal[0], y - goal[1]), loop.t, float(base.distance),
                    failure, passed, lost, frames, time.perf_counter() - wall,
                    np.asarray(path, dtype=float))


def _starts(world: World, around: Sequence[float], n: int, radius: float,
            rng: np.random.Generator) -> list[tuple[float, float, float]]:
    out: list[tuple[float, float, float]] = []
    tries = 0
    while len(out) < n:
        tries += 1
        if tries > 10000 * n:
            raise ConfigError(f"{world.source}: no free start within {radius} m of "
                              f"({around[0]:.2f}, {around[1]:.2f})")
        r = radius * math.sqrt(float(rng.uniform()))
        a = float(rng.uniform(-math.pi, math.pi))
        x, y = around[0] + r * math.cos(a), around[1] + r * math.sin(a)
        if world.collides(x, y, world.robot_radius + 0.1):
            continue
        out.append((x, y, float(rng.uniform(-math.pi, math.pi))))
    return out


@dataclass(frozen=True)
class _Job:
    index: int
    start: tuple[float, float, float]
    seed: int
    render_seed: int


_WORKER: tuple[World, TaughtRoute, RouteSettings, Sensor] | None = None


def _worker_init(world: World, taught: TaughtRoute, settings: RouteSettings) -> None:
    global _WORKER
    import cv2

    cv2.setNumThreads(1)
    _WORKER = (world, taught, settings, _sensor(settings))


def _worker_run(job: _Job) -> tuple[int, RouteRun]:
    assert _WORKER is not None
    world, taught, settings, sensor = _WORKER
    return job.index, repeat_route(world, taught, job.start, settings, sensor, job.seed,
                                   job.render_seed, settings.direction)


def _stats(values: Sequence[float]) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return float("nan"), float("nan")
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


def run_route_experiment(world: World, settings: RouteSettings, jobs: int = 1,
                         on_run: Callable[[RouteRun], None] | None = None) -> dict[str, Any]:
    """Teach once, repeat ``settings.runs`` times; return the summary and runs.

    Every start and seed is drawn before any repeat runs, so the results do not depend
    on ``jobs`` (worker processes).
    """
    if int(jobs) != jobs or jobs < 1:
        raise ConfigError(f"jobs must be an integer >= 1, got {jobs!r}")
    rng = np.random.default_rng(settings.seed)
    sensor = _sensor(settings)
    taught = teach_route(world, settings, sensor, seed=int(rng.integers(2**31)))
    far = taught.milestone_poses[-1 if settings.direction == "reverse" else 0]
    starts = _starts(world, far, settings.runs, settings.start_offset, rng)
    planned = [_Job(k, s, int(rng.integers(2**31)), int(rng.integers(2**31)))
               for k, s in enumerate(starts)]
    results: list[RouteRun | None] = [None] * len(planned)
    began = time.perf_counter()
    if jobs == 1:
        for job in planned:
            results[job.index] = repeat_route(world, taught, job.start, settings, sensor,
                                              job.seed, job.render_seed, settings.direction)
            if on_run is not None:
                on_run(results[job.index])  # type: ignore[arg-type]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=int(jobs), mp_context=context,
                                 initializer=_worker_init,
                                 initargs=(world, taught, settings)) as pool:
            futures = [pool.submit(_worker_run, job) for job in planned]
            for future in as_completed(futures):
                index, run = future.result()
                results[index] = run
                if on_run is not None:
                    on_run(run)
    elapsed = time.perf_counter() - began
    runs = [r for r in results if r is not None]
    ok = [r for r in runs if r.done and r.final_error_m <= settings.success_radius]
    err_mean, err_std = _stats([100.0 * r.final_error_m for r in ok])
    t_mean, t_std = _stats([r.sim_time_s for r in ok])
    ratio = [r.path_length_m / taught.length_m for r in ok]
    route = taught.route
    failures: dict[str, int] = {}
    for r in runs:
        if r not in ok:
            key = "reached too far" if r.done else r.failure.split(" (")[0]
            failures[key] = failures.get(key, 0) + 1
    summary = {
        "direction": settings.direction, "runs": len(runs), "successes": len(ok),
        "success_rate": len(ok) / len(runs) if runs else 0.0,
        "mean_error_cm": err_mean, "std_error_cm": err_std,
        "max_error_cm": max((100.0 * r.final_error_m for r in ok), default=float("nan")),
        "collisions": sum(r.failure.startswith("collision") for r in runs),
        "mean_time_s": t_mean, "std_time_s": t_std,
        "mean_path_length_m": _stats([r.path_length_m for r in ok])[0],
        "path_ratio_mean": _stats(ratio)[0],
        "path_ratio_max": max(ratio, default=float("nan")),
        "route_length_m": taught.length_m,
        "milestones": len(route), "legs": len(route.legs),
        "landmark_sets": [list(s) for s in route.landmark_sets],
        "view_changes": route.view_changes(),
        "milestone_reasons": taught.reasons,
        "failures": failures,
        "teach_time_s": taught.sim_time_s,
    }
    sim = sum(r.sim_time_s for r in runs)
    wall = sum(r.wall_time_s for r in runs)
    return {"summary": summary, "taught": taught, "runs": runs,
            "speed": {"sim_time_s": sim, "wall_time_s": wall,
                      "real_time_factor": sim / wall if wall > 0 else float("nan"),
                      "jobs": int(jobs), "elapsed_s": elapsed}}
