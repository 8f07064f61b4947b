"""``experiment``: the paper's Table I/II protocol in simulation, in-process (no DDS).

python -m anglenav_ros experiment --runs 30 --json table2.json --md table2.md
python -m anglenav_ros experiment --sweep 0,0.1,0.3,1 --sweep-runs 10 --sweep-plot n.png
python -m anglenav_ros experiment --route --runs 20 --json route.json --plot route.png
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from anglenav_ros.common.errors import AnglenavError, ConfigError
from anglenav_ros.common.progress import Progress
from anglenav_ros.nav.automaton import AutomatonConfig
from anglenav_ros.nav.clearance import ClearanceConfig
from anglenav_ros.nav.command_shaping import BaseLimits, ShaperGains
from anglenav_ros.sim.episode import EpisodeConfig, EpisodeResult
from anglenav_ros.sim.experiment import (
    TABLE2_ORDER,
    ExperimentSettings,
    markdown_report,
    run_experiment,
)
from anglenav_ros.sim.render import Effects
from anglenav_ros.sim.world import World, load_lab_world, scene_path

ROUTE_MAX_TIME = 1500.0  # s per route repeat: 30 m at 0.1-0.3 m/s plus turns in place
_SUMMARY_KEYS = ("mean_error_cm", "std_error_cm", "success_rate", "mean_time_s", "path_ratio")


def homing_parameters(path: Path) -> dict[str, Any]:
    """Read the homing node's ``ros__parameters`` (gains, limits, goal test) from YAML."""
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: cannot read homing parameters ({exc})") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of node names")
    for node in data.values():
        if isinstance(node, dict) and isinstance(node.get("ros__parameters"), dict):
            return dict(node["ros__parameters"])
    raise ConfigError(f"{path}: no '<node>: ros__parameters:' section")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="anglenav_ros experiment",
        description="The paper's experiment (Sec. V, Tables I-II) in simulation: for each "
                    "goal A-F, N homing runs from random starts, in-process (renderer -> "
                    "tracker -> hybrid automaton -> shaper -> base).  Gains, limits and "
                    "the goal test come from the homing node's config unless overridden.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--runs", type=int, default=30, help="runs per goal")
    p.add_argument("--goals", default=",".join(TABLE2_ORDER),
                   help="comma-separated goal names of the scene")
    p.add_argument("--seed", type=int, default=0, help="seed of starts, noise and effects")
    p.add_argument("--scene", default=None, help="scene YAML (default: config/lab.yaml)")
    p.add_argument("--homing-config", default=None,
                   help="homing parameters YAML (default: config/homing.yaml)")
    p.add_argument("--tracker-config", default=None,
                   help="tracker YAML (default: config/tracker.yaml)")
    p.add_argument("--sensing", choices=("tracker", "truth"), default="tracker",
                   help="bearings from the real tracker on rendered images, or ideal truth")
    p.add_argument("--bearing-noise", type=float, default=0.0, metavar="DEG",
                   help="extra Gaussian noise on every bearing, degrees")
    p.add_argument("--camera-rate", type=float, default=10.0, help="frames (and steps) per s")
    p.add_argument("--max-time", type=float, default=None,
                   help="simulated s per run (default 600; --route: 1500)")
    p.add_argument("--k-linear", type=float, default=None, help="override shaper k_linear")
    p.add_argument("--k-angular", type=float, default=None, help="override shaper k_angular")
    p.add_argument("--goal-tolerance", type=float, default=None, metavar="DEG",
                   help="override the goal test tolerance, degrees")
    p.add_argument("--point-robot", action="store_true",
                   help="no collision checks (the paper's point robot); default: a B21R "
                        "footprint that touches a wall or landmark ends the run")
    p.add_argument("--ideal-camera", action="store_true",
                   help="no exposure drift, noise or blur in the rendered images")
    p.add_argument("--success-radius", type=float, default=0.10,
                   help="reached within this distance (m) counts as success")
    p.add_argument("--json", default=None, metavar="OUT", help="write the results as JSON")
    p.add_argument("--md", default=None, metavar="OUT", help="write the tables as Markdown")
    p.add_argument("--plot", default=None, metavar="OUT", help="PNG of every run's path")
    p.add_argument("--solid-landmarks", action=argparse.BooleanOptionalAction, default=None,
                   help="keep-out around near landmarks (from their apparent width) and "
                        "occlusion bridging for a landmark hidden behind another, as the "
                        "homing node's solid_landmarks parameter (default: its config); "
                        "off, a missing landmark stops the base")
    p.add_argument("--range-beams", type=int, default=24,
                   help="beams of the simulated range sensor feeding the range guard "
                        "(a B21R's 24 sonars); 0 = none")
    p.add_argument("--jobs", type=int, default=max(1, os.cpu_count() or 1),
                   help="worker processes (results do not depend on it)")
    p.add_argument("--sweep", default=None, metavar="DEGS",
                   help="also sweep bearing noise over these levels, e.g. 0,0.1,0.3,1")
    p.add_argument("--sweep-runs", type=int, default=10, help="runs per goal per noise level")
    p.add_argument("--sweep-plot", default=None, metavar="OUT", help="PNG of the sweep")
    p.add_argument("--route", action="store_true",
                   help="teach a route along the scene's teach_path and repeat it in "
                        "reverse from the far end (default scene: config/building.yaml, "
                        "tracker: config/tracker_<scene name>.yaml beside it)")
    p.add_argument("--slip", type=float, default=0.02,
                   help="--route: relative wheel slip (standard deviation)")
    p.add_argument("--start-offset", type=float, default=0.3,
                   help="--route: repeats start within this distance (m) of the far end")
    p.add_argument("--pass-tolerance", type=float, default=3.0, metavar="DEG",
                   help="--route: goal test of intermediate milestones, degrees")
    p.add_argument("--direction", choices=("reverse", "forward"), default="reverse",
                   help="--route: repeat from the far end back to the start, or forward "
                        "from the start")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def settings_from_args(args: argparse.Namespace) -> ExperimentSettings:
    """Build the experiment settings: homing config first, then command-line overrides."""
    path = Path(args.homing_config) if args.homing_config else scene_path("homing")
    params = homing_parameters(path) if path.exists() else {}
    limits = BaseLimits(**{k: float(params[k]) for k in
                           ("max_linear", "max_angular", "max_linear_accel",
                            "max_angular_accel") if k in params})
    gains = ShaperGains(**{k: float(params[k]) for k in ("k_linear", "k_angular", "align_angle")
                           if k in params})
    if args.k_linear is not None:
        gains = replace(gains, k_linear=args.k_linear)
    if args.k_angular is not None:
        gains = replace(gains, k_angular=args.k_angular)
    automaton = AutomatonConfig(**{k: params[k] for k in ("goal_tolerance", "reached_count")
                                   if k in params})
    if args.goal_tolerance is not None:
        automaton = replace(automaton, goal_tolerance=math.radians(args.goal_tolerance))
    solid = bool(params.get("solid_landmarks", True)) if args.solid_landmarks is None \
        else bool(args.solid_landmarks)  # the node's default when the config has none
    clearance = ClearanceConfig(**{field: float(params[key]) for field, key in (
        ("start_range", "clearance_start_range"), ("full_range", "clearance_full_range"))
        if key in params}, **({"sectors": int(params["clearance_sectors"])}
                              if "clearance_sectors" in params else {}))
    if solid:
        automaton = replace(automaton, bridge_occlusion=True)
    return ExperimentSettings(
        runs=args.runs, seed=args.seed, sensing=args.sensing,
        bearing_noise_deg=args.bearing_noise, success_radius=args.success_radius,
        effects=Effects.none() if args.ideal_camera else Effects(),
        episode=EpisodeConfig(camera_rate=args.camera_rate, max_time=args.max_time or 600.0,
                              check_collisions=not args.point_robot,
                              solid_landmarks=solid, range_beams=args.range_beams,
                              clearance=clearance),
        automaton=automaton, gains=gains, limits=limits, tracker_config=args.tracker_config)


def _run(world: World, settings: ExperimentSettings, goals: list[str], label: str,
         quiet: bool, jobs: int = 1) -> dict[str, Any]:
    with Progress(settings.runs * len(goals), label, enabled=not quiet) as bar:
        def on_run(name: str, result: EpisodeResult) -> None:
            bar.advance()

        return run_experiment(world, settings, goals, on_run=on_run, jobs=jobs)


def plot_runs(path: str, world: World, result: dict[str, Any]) -> None:
    """Draw every run's path per goal, coloured by automaton state; failures in red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from anglenav_ros.sim.episode import STATE_CODES

    colours = {"basic_uncertain": "tab:orange", "basic_certain": "tab:green",
               "complementary": "tab:purple", "lost": "tab:red"}
    names = list(result["goals"])
    cols = min(3, len(names))
    rows = int(math.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.3 * rows), squeeze=False)
    cx, cy, r = world.circumcircle()
    room = world.room
    for ax, name in zip(axes.flat, names):
        ax.add_patch(plt.Circle((cx, cy), r, fill=False, ls="--", color="grey"))
        lm = world.landmark_xy()
        ax.fill(lm[:, 0], lm[:, 1], color="0.9")
        for run, trace in zip(result["runs"][name], result.get("paths", {}).get(name, [])):
            good = run["reached"] and run["final_error_m"] <= 0.1
            codes = trace[:, 3].astype(int) if len(trace) else np.zeros(0, dtype=int)
            for state, colour in colours.items():
                mask = codes == STATE_CODES[state]
                if mask.any():
                    ax.plot(trace[mask, 0], trace[mask, 1], ".", ms=0.6 if good else 1.5,
                            color=colour if good else "k")
            ax.plot(*run["start"][:2], "o", ms=3 if good else 6, mfc="none",
                    color="0.3" if good else "k")
        for lmk in world.landmarks:
            b, g, rr = lmk.colour
            ax.add_patch(plt.Circle((lmk.x, lmk.y), lmk.radius,
                                    color=(rr / 255, g / 255, b / 255)))
        gx, gy = world.goals[name]
        ax.plot(gx, gy, "k*", ms=12)
        g = result["goals"][name]
        err = g["mean_error_cm"]
        ax.set_title(f"goal {name}: {100 * g['success_rate']:.0f} % reached"
                     + (f", mean error {err:.2f} cm" if math.isfinite(err) else ""))
        ax.set_xlim(room.x_min, room.x_max)
        ax.set_ylim(room.y_min, room.y_max)
        ax.set_aspect("equal")
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    handles = [plt.Line2D([], [], color=c, lw=2, label=s) for s, c in colours.items()]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False)
    fig.suptitle("every run's path, coloured by automaton state (circles: starts; black, "
                 "large: failed runs)")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


# A robot cannot test its goal more finely than it senses: in the noise sweep the goal
# tolerance is raised to this many standard deviations of the added bearing noise.
SWEEP_TOLERANCE_SIGMAS = 4.0


def sweep_automaton(base: AutomatonConfig, noise_deg: float) -> AutomatonConfig:
    """Automaton settings for one sweep level: goal tolerance >= 4 sigma of the noise."""
    floor = math.radians(SWEEP_TOLERANCE_SIGMAS * noise_deg)
    return replace(base, goal_tolerance=max(base.goal_tolerance, floor))


def plot_sweep(path: str, sweep: dict[str, Any]) -> None:
    """Success rate and mean error per goal against the bearing-noise level."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    levels = sorted(float(k) for k in sweep)
    goals = list(next(iter(sweep.values())))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for goal in goals:
        rate = [100 * sweep[f"{lv:g}"][goal]["success_rate"] for lv in levels]
        err = [sweep[f"{lv:g}"][goal]["mean_error_cm"] for lv in levels]
        a1.plot(levels, rate, "o-", label=goal)
        a2.plot(levels, err, "o-", label=goal)
    a1.set_xlabel("bearing noise (deg, 1 sigma)")
    a1.set_ylabel("success rate (%)")
    a1.set_ylim(-5, 105)
    a2.set_xlabel("bearing noise (deg, 1 sigma)")
    a2.set_ylabel("mean final error (cm)")
    a2.set_yscale("log")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
        ax.legend(title="goal")
    fig.suptitle("Homing under sensing uncertainty (simulated lab scene)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def route_main(args: argparse.Namespace) -> int:
    """``--route``: teach once, repeat ``--runs`` times in reverse; JSON and figure."""
    from anglenav_ros.cli.route_plot import plot_route_experiment
    from anglenav_ros.sim.route_experiment import RouteSettings, run_route_experiment

    try:
        scene = Path(args.scene) if args.scene else scene_path("building")
        world = World.from_yaml(scene)
        tracker = args.tracker_config or str(scene.with_name(f"tracker_{scene.stem}.yaml"))
        if args.sensing == "tracker" and not Path(tracker).exists():
            raise ConfigError(f"no tracker config {tracker} for {scene} (give "
                              "--tracker-config, or learn one with python -m "
                              "anglenav_ros.sim.scene_colours)")
        base = settings_from_args(args)
        settings = RouteSettings(
            runs=args.runs, seed=args.seed, sensing=args.sensing,
            bearing_noise_deg=args.bearing_noise, slip=args.slip,
            start_offset=args.start_offset, pass_tolerance_deg=args.pass_tolerance,
            success_radius=args.success_radius, direction=args.direction,
            effects=base.effects,
            episode=replace(base.episode, max_time=args.max_time or ROUTE_MAX_TIME),
            automaton=base.automaton, gains=base.gains, limits=base.limits,
            tracker_config=tracker)
        started = time.perf_counter()
        with Progress(args.runs, "route repeats", enabled=not args.quiet) as bar:
            result = run_route_experiment(world, settings, jobs=args.jobs,
                                          on_run=lambda run: bar.advance())
    except (AnglenavError, ValueError) as exc:
        print(f"experiment: {exc}", file=sys.stderr)
        return 2
    summary = result["summary"]
    out: dict[str, Any] = {
        "scene": scene.name, "tracker_config": Path(tracker).name, **summary,
        "speed": result["speed"],
        "settings": {"runs": args.runs, "seed": args.seed, "sensing": args.sensing,
                     "bearing_noise_deg": args.bearing_noise, "slip": args.slip,
                     "start_offset_m": args.start_offset,
                     "pass_tolerance_deg": args.pass_tolerance,
                     "direction": args.direction,
                     "goal_tolerance_deg": math.degrees(settings.automaton.goal_tolerance),
                     "k_linear": settings.gains.k_linear,
                     "solid_landmarks": settings.episode.solid_landmarks,
                     "range_beams": settings.episode.range_beams, "jobs": args.jobs,
                     "wall_time_s": time.perf_counter() - started},
        "runs": [r.summary() for r in result["runs"]],
    }
    keys = ("success_rate", "mean_error_cm", "std_error_cm", "max_error_cm", "collisions",
            "mean_time_s", "path_ratio_mean", "path_ratio_max", "route_length_m",
            "milestones", "landmark_sets", "failures")
    print(json.dumps({k: summary[k] for k in keys}, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, allow_nan=True) + "\n")
    if args.plot:
        plot_route_experiment(args.plot, world, result)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the experiment; print the tables; write JSON/Markdown/PNG on request."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    import cv2

    cv2.setNumThreads(1)  # one run at a time: OpenCV's thread pool only adds contention
    if args.route:
        return route_main(args)
    try:
        world = World.from_yaml(args.scene) if args.scene else load_lab_world()
        settings = settings_from_args(args)
        goals = [g.strip() for g in args.goals.split(",") if g.strip()]
        started = time.perf_counter()
        result = _run(world, settings, goals, "experiment", args.quiet, args.jobs)
        report = markdown_report(result, f"Simulated Table II ({settings.runs} runs per goal, "
                                         f"sensing: {settings.sensing}, bearing noise "
                                         f"{settings.bearing_noise_deg:g} deg)")
        sweep: dict[str, Any] = {}
        tolerances: dict[str, float] = {}
        if args.sweep:
            levels = [float(v) for v in args.sweep.split(",") if v.strip()]
            for level in levels:
                s = replace(settings, runs=args.sweep_runs, bearing_noise_deg=level,
                            automaton=sweep_automaton(settings.automaton, level))
                tolerances[f"{level:g}"] = math.degrees(s.automaton.goal_tolerance)
                res = _run(world, s, goals, f"noise {level:g} deg", args.quiet, args.jobs)
                sweep[f"{level:g}"] = {n: {k: g[k] for k in (*_SUMMARY_KEYS, "failures")}
                                       for n, g in res["goals"].items()}
            report += ("\n## Bearing-noise sweep\n\nGoal test per level: every |Delta theta| "
                       "under max(the configured tolerance, "
                       f"{SWEEP_TOLERANCE_SIGMAS:g} sigma).\n\n"
                       "| noise (deg) | goal tolerance (deg) | ") + " | ".join(
                f"{g} success / err (cm)" for g in goals) + " |\n|---|---|" + "---|" * len(goals)
            report += "\n" + "\n".join(
                f"| {lv} | {tolerances[lv]:.3g} | " + " | ".join(
                    f"{100 * v[g]['success_rate']:.0f} % / "
                    f"{v[g]['mean_error_cm']:.2f}" for g in goals) + " |"
                for lv, v in sweep.items()) + "\n"
            if args.sweep_plot:
                plot_sweep(args.sweep_plot, sweep)
    except (AnglenavError, ValueError) as exc:
        print(f"experiment: {exc}", file=sys.stderr)
        return 2
    print(report)
    out: dict[str, Any] = {name: {k: g[k] for k in g if k != "by_start_region"}
                           for name, g in result["goals"].items()}
    out["table1"] = {name: g["by_start_region"] for name, g in result["goals"].items()}
    out["speed"] = result["speed"]
    out["settings"] = {"runs": settings.runs, "seed": settings.seed,
                       "sensing": settings.sensing,
                       "bearing_noise_deg": settings.bearing_noise_deg,
                       "camera_rate_hz": settings.episode.camera_rate,
                       "k_linear": settings.gains.k_linear,
                       "point_robot": not settings.episode.check_collisions,
                       "solid_landmarks": settings.episode.solid_landmarks,
                       "range_beams": settings.episode.range_beams,
                       "jobs": args.jobs,
                       "goal_tolerance_deg": math.degrees(settings.automaton.goal_tolerance),
                       "wall_time_s": time.perf_counter() - started}
    if sweep:
        out["sweep"] = sweep
        out["sweep_goal_tolerance_deg"] = tolerances
    out["runs"] = result["runs"]
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, allow_nan=True) + "\n")
    if args.md:
        Path(args.md).write_text(report)
    if args.plot:
        plot_runs(args.plot, world, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
