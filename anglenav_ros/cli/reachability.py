"""``reachability``: map of the goals a law reaches from one start (paper, Fig. 1 and 5)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.common.progress import Progress
from anglenav_ros.nav.automaton_config import TRIPLE_ORDERS, AutomatonConfig
from anglenav_ros.nav.body import BodyConfig
from anglenav_ros.nav.reachability import (
    COLLISION,
    LAB_EXTENT,
    LAB_LANDMARKS,
    LAB_START,
    SimConfig,
    goal_grid,
    region_summary,
    simulate,
    simulate_paths,
)


def lab_goals() -> dict[str, tuple[float, float]]:
    """The marked goals A-F of the lab scene, from ``config/lab.yaml`` (one source)."""
    from anglenav_ros.sim.world import load_lab_world

    return dict(load_lab_world().goals)


def _floats(text: str, what: str, count: int | None = None, even: bool = False) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{what} {text!r} is not a comma-separated number list") from None
    if count is not None and len(values) != count:
        raise argparse.ArgumentTypeError(f"{what} {text!r} needs {count} numbers")
    if even and (len(values) < 6 or len(values) % 2):
        raise argparse.ArgumentTypeError(
            f"{what} {text!r} needs x1,y1,x2,y2,x3,y3[,x4,y4...] (at least three points)")
    if not all(np.isfinite(values)):
        raise argparse.ArgumentTypeError(f"{what} {text!r} has non-finite values")
    return values


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of the tool."""
    lab = ",".join(f"{v:g}" for v in LAB_LANDMARKS.ravel())
    p = argparse.ArgumentParser(
        prog="anglenav_ros reachability",
        description="Simulate a robot (a point, or a body with --robot-radius / "
                    "--landmark-radius) following a control law (basic: Eq. 1-2, "
                    "complementary: Algorithm 1, hybrid: the Fig. 6 automaton) from one "
                    "start to every goal of a grid; write map.npy, map.png, summary.json.")
    p.add_argument("--landmarks", default=lab,
                   type=lambda s: _floats(s, "--landmarks", even=True),
                   help=f"x1,y1,x2,y2,x3,y3[,x4,y4...] (default: lab scene {lab})")
    p.add_argument("--start", default=",".join(map(str, LAB_START)),
                   type=lambda s: _floats(s, "--start", 2), help="x,y of the start (default 2,2)")
    p.add_argument("--extent", default=",".join(f"{v:g}" for v in LAB_EXTENT),
                   type=lambda s: _floats(s, "--extent", 4),
                   help="xmin,xmax,ymin,ymax of the goal grid (default: the lab room)")
    p.add_argument("--grid", type=int, default=100, help="N: N x N goals (default 100)")
    p.add_argument("--law", choices=("basic", "complementary", "hybrid"), default="hybrid")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--precision", action="store_true",
                   help="also write precision.npy / precision.png (error per bearing noise)")
    p.add_argument("--paths", default=None,
                   help="also write paths.png for goals 'x,y;x,y;...' or 'lab' (A..F)")
    p.add_argument("--max-iterations", type=int, default=SimConfig.max_iterations,
                   help=f"iteration budget per goal (default {SimConfig.max_iterations})")
    p.add_argument("--position-tolerance", type=float, default=SimConfig.position_tolerance,
                   help="reached if the final position is within this * circumradius "
                        f"(default {SimConfig.position_tolerance})")
    p.add_argument("--goal-tolerance", type=float, default=SimConfig.goal_tolerance,
                   help="angular goal test of the simulation (rad, tight on purpose)")
    p.add_argument("--noise", type=float, default=0.0,
                   help="Gaussian bearing noise (deg) seen by the automaton (default 0)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--robot-radius", type=float, default=0.0,
                   help="robot radius R (m); with --landmark-radius > 0 or R > 0 the robot "
                        "is a body: contact within R + r of a landmark ends the run as a "
                        "collision, no carry-through, the law sees apparent widths, "
                        "occlusion and keep-out (default 0: the paper's point robot)")
    p.add_argument("--landmark-radius", type=float, default=0.0,
                   help="landmark cylinder radius r (m) for the body mode (default 0)")
    p.add_argument("--near-landmarks", default=None,
                   help="also run goals on rings round every landmark at these centre "
                        "distances (m, 'd1,d2,...'; 24 angles each) and write rings.json")
    p.add_argument("--compare-point", action="store_true",
                   help="body mode: also run the point robot on the same grid and write "
                        "compare.png (point map beside the body map) and point_map.npy")
    p.add_argument("--triple-order", choices=TRIPLE_ORDERS, default=AutomatonConfig.triple_order,
                   help="n >= 4: the order each goal goes through the landmark triples in: "
                        "spread (default: the triple the goal sees widest first) or "
                        "configured (L1, L2, L3 first: the paper's Sec. VI)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def run(args: argparse.Namespace) -> dict[str, object]:
    """Run the study described by parsed ``args``; return the summary written."""
    if args.grid < 2 or args.grid > 2000:
        raise ConfigError(f"--grid must be in [2, 2000], got {args.grid}")
    if args.max_iterations < 1:
        raise ConfigError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    landmarks = np.array(args.landmarks, dtype=float).reshape(-1, 2)
    start = np.array(args.start, dtype=float)
    extent = tuple(args.extent)
    if not (np.isfinite(args.noise) and args.noise >= 0):
        raise ConfigError(f"--noise must be >= 0 degrees, got {args.noise}")
    for name in ("robot_radius", "landmark_radius"):
        value = getattr(args, name)
        if not (np.isfinite(value) and value >= 0):
            raise ConfigError(f"--{name.replace('_', '-')} must be >= 0 m, got {value}")
    body = None
    if args.robot_radius + args.landmark_radius > 0:
        body = BodyConfig(args.robot_radius, args.landmark_radius)
    cfg = SimConfig(goal_tolerance=args.goal_tolerance,
                    position_tolerance=args.position_tolerance,
                    max_iterations=args.max_iterations,
                    bearing_noise=float(np.deg2rad(args.noise)), seed=args.seed, body=body,
                    automaton=AutomatonConfig(triple_order=args.triple_order))
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    goals = goal_grid(extent, args.grid)
    with Progress(goals.shape[0], f"reachability {args.law}", enabled=not args.quiet) as bar:
        result = simulate(landmarks, start, goals, args.law, cfg, progress=bar.set)
    reached = result.reached.reshape(args.grid, args.grid)
    np.save(out / "map.npy", reached)
    from anglenav_ros.cli import nav_plots

    summary: dict[str, object] = {
        "law": args.law, "grid": args.grid, "extent": list(extent),
        "landmarks": landmarks.tolist(), "start": start.tolist(),
        "robot_radius_m": args.robot_radius, "landmark_radius_m": args.landmark_radius,
        "model": "point robot, landmarks carried through" if body is None else
                 "body: contact ends the run, widths, occlusion and keep-out",
        **region_summary(result, landmarks),
        "bearing_noise_deg": args.noise,
        **({"triple_order": args.triple_order} if landmarks.shape[0] > 3 else {}),
        "reach_tolerance": {"goal_tolerance_rad": cfg.automaton_config().goal_tolerance,
                            "position_tolerance_circumradius": cfg.position_tolerance},
        "iteration_budget": cfg.max_iterations,
        "iterations_run": result.total_iterations,
        "exits": result.exit_counts(),
        "seconds": round(result.seconds, 3),
        "goals_per_second": round(goals.shape[0] / max(result.seconds, 1e-9), 1),
    }
    if args.law == "hybrid":
        summary["decided_by"] = result.rule_counts()
    frac = summary["outside_circle_band_fraction"]
    title = f"{args.law} law: reached {frac:.1%} of goals off the circle band" \
        if frac is not None else f"{args.law} law"
    if body is not None:
        clear = summary["outside_circle_band_and_clearance_fraction"]
        title = (f"{args.law} law, body R={args.robot_radius:g} m, r={args.landmark_radius:g} m:"
                 f" {clear:.1%} off band and clearance" if clear is not None else title)
    sizes = None if body is None else (args.robot_radius, args.landmark_radius)
    shape = (args.grid, args.grid)
    excluded = result.excluded.reshape(shape) if body is not None else None
    if excluded is not None:  # goals that are none: within contact, or a landmark hidden
        np.save(out / "excluded.npy", excluded)
    collided = (result.exit_code == COLLISION).reshape(shape) if body is not None else None
    nav_plots.plot_map(out / "map.png", reached, extent, landmarks, start, title=title,
                       excluded=excluded, collided=collided, body=sizes)
    if args.compare_point and body is not None and sizes is not None:
        point_cfg = SimConfig(**{**cfg.__dict__, "body": None})
        with Progress(goals.shape[0], "reachability point", enabled=not args.quiet) as bar:
            point = simulate(landmarks, start, goals, args.law, point_cfg, progress=bar.set)
        np.save(out / "point_map.npy", point.reached.reshape(shape))
        point_summary = region_summary(point, landmarks)
        summary["point_robot"] = {
            k: point_summary[k] for k in ("reached_fraction", "outside_circle_band_fraction")}
        pf = point_summary["outside_circle_band_fraction"]
        nav_plots.plot_map_pair(
            out / "compare.png", point.reached.reshape(shape), reached, extent, landmarks,
            start, (f"point robot, carried through landmarks: {pf:.1%} off the band",
                    title), sizes, excluded, collided)
    if args.precision:
        from anglenav_ros.nav.precision import position_error_per_noise

        values = position_error_per_noise(landmarks, goals).reshape(args.grid, args.grid)
        np.save(out / "precision.npy", values)
        nav_plots.plot_precision(out / "precision.png", values, extent, landmarks, start)
        lab = {k: float(position_error_per_noise(landmarks, np.array(v)) * np.deg2rad(1) * 100)
               for k, v in lab_goals().items()}
        summary["precision_cm_per_deg_at_lab_goals"] = {k: round(v, 3) for k, v in lab.items()}
    if args.paths:
        names, pts = _path_goals(args.paths)
        records = simulate_paths(landmarks, start, pts, args.law, cfg)
        path_title = f"{args.law} law: paths from the start"
        if body is not None:
            path_title += f" (body R={args.robot_radius:g} m, r={args.landmark_radius:g} m)"
        nav_plots.plot_paths(out / "paths.png", records, extent, landmarks, start, names,
                             background=reached, title=path_title, body=sizes)
        from anglenav_ros.nav.automaton import RULE_NAMES, State

        states = list(State)
        summary["paths"] = {
            n: {"goal": list(map(float, r.goal)), "reached": r.reached,
                "states": [states[k].value for k in dict.fromkeys(r.states.tolist())],
                "decided_by": RULE_NAMES[r.decided_by],
                **({"collided": r.collided} if body is not None else {})}
            for n, r in zip(names, records)}
    if args.near_landmarks:
        summary["near_landmarks"] = _rings(args, landmarks, start, cfg)
        (out / "rings.json").write_text(json.dumps(summary["near_landmarks"], indent=2) + "\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _rings(args: argparse.Namespace, landmarks: np.ndarray, start: np.ndarray,
           cfg: SimConfig) -> dict[str, object]:
    """Goals on rings round each landmark: reached fraction per centre distance."""
    distances = _floats(args.near_landmarks, "--near-landmarks")
    angles = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
    ring = np.stack((np.cos(angles), np.sin(angles)), axis=-1)
    out: dict[str, object] = {}
    for d in distances:
        if d <= 0:
            raise ConfigError(f"--near-landmarks distances must be > 0 m, got {d}")
        goals = np.concatenate([lm + d * ring for lm in landmarks])
        result = simulate(landmarks, start, goals, args.law, cfg)
        valid = ~result.excluded
        out[f"{d:g}"] = {"goals": int(valid.sum()), "excluded": int(result.excluded.sum()),
                         "reached_fraction": float(result.reached[valid].mean())
                         if valid.any() else None,
                         "collisions": int(np.sum(result.exit_code == COLLISION))}
    return out


def _path_goals(text: str) -> tuple[list[str], np.ndarray]:
    if text.strip().lower() == "lab":
        goals = lab_goals()
        return list(goals), np.array(list(goals.values()))
    pts = [_floats(item, "--paths", 2) for item in text.split(";") if item.strip()]
    return [f"T{k + 1}" for k in range(len(pts))], np.array(pts)


def main(argv: list[str] | None = None) -> int:
    """Entry point: ``python -m anglenav_ros reachability --out DIR [...]``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        summary = run(args)
    except ConfigError as exc:
        print(f"reachability: {exc}", file=sys.stderr)
        return 2
    except argparse.ArgumentTypeError as exc:
        print(f"reachability: {exc}", file=sys.stderr)
        return 2
    keys = ["law", "grid", "reached_fraction", "outside_circle_band_fraction", "seconds"]
    if "collision_fraction" in summary:
        keys[4:4] = ["outside_circle_band_and_clearance_fraction", "collision_fraction"]
    print(json.dumps({k: summary[k] for k in keys}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
