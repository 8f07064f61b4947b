"""``bench reachability``: goals/s of the study vs a plain fixed-step vectorised integrator.

Both runs use the same law code (the vectorised automaton) on the same goals in
the same process; the baseline moves every goal by ``dt * M`` every iteration for
the whole budget (no adaptive step, no dropping of finished goals).  Reached
fractions and map agreement are printed too, so the speed-up is not bought with
accuracy.  With ``--robot-radius`` / ``--landmark-radius`` both runs are in body mode
(contact ends a run, widths, occlusion and keep-out; the baseline stops a robot at
contact), and the figures add the fraction off the band and the clearance.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np

from anglenav_ros.nav.body import BodyConfig
from anglenav_ros.nav.reachability import (
    LAB_EXTENT,
    LAB_LANDMARKS,
    LAB_START,
    SimConfig,
    goal_grid,
    region_summary,
    simulate,
    simulate_fixed_step,
)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print figures; optionally write them as JSON."""
    p = argparse.ArgumentParser(prog="anglenav_ros bench reachability", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--grid", type=int, default=60, help="N x N goals of the lab scene (60)")
    p.add_argument("--law", choices=("basic", "complementary", "hybrid"), default="hybrid")
    p.add_argument("--dt", type=float, default=0.1,
                   help="baseline Euler step (m per unit of M, default 0.1)")
    p.add_argument("--budget", type=int, default=3000,
                   help="iteration budget of both integrators (default 3000; the study's "
                        f"own default is {SimConfig.max_iterations})")
    p.add_argument("--repeat", type=int, default=1, help="timed runs of the study (best kept)")
    p.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    p.add_argument("--robot-radius", type=float, default=0.0,
                   help="body mode: robot radius (m), default 0 (point robot)")
    p.add_argument("--landmark-radius", type=float, default=0.0,
                   help="body mode: landmark radius (m), default 0")
    args = p.parse_args(argv)
    if args.grid < 2 or args.dt <= 0 or args.budget < 1 or args.repeat < 1:
        p.error("--grid >= 2, --dt > 0, --budget >= 1 and --repeat >= 1")
    if not (args.robot_radius >= 0 and args.landmark_radius >= 0):
        p.error("--robot-radius and --landmark-radius must be >= 0")
    goals = goal_grid(LAB_EXTENT, args.grid)
    body = BodyConfig(args.robot_radius, args.landmark_radius) \
        if args.robot_radius + args.landmark_radius > 0 else None
    cfg = SimConfig(max_iterations=args.budget, body=body)
    best = None
    for _ in range(args.repeat):
        run = simulate(LAB_LANDMARKS, LAB_START, goals, args.law, cfg)
        if best is None or run.seconds < best.seconds:
            best = run
    assert best is not None
    base = simulate_fixed_step(LAB_LANDMARKS, LAB_START, goals, args.law, cfg, dt=args.dt,
                               iterations=args.budget)
    ours_s = region_summary(best, LAB_LANDMARKS)
    base_s = region_summary(base, LAB_LANDMARKS)
    valid = ~best.excluded
    figures = {
        "benchmark": "reachability", "law": args.law, "grid": args.grid,
        "goals": int(goals.shape[0]), "machine": platform.machine(),
        "adaptive_seconds": round(best.seconds, 4),
        "adaptive_goals_per_second": round(goals.shape[0] / best.seconds, 1),
        "adaptive_reached_outside_band": ours_s["outside_circle_band_fraction"],
        "baseline_seconds": round(base.seconds, 4),
        "baseline_goals_per_second": round(goals.shape[0] / base.seconds, 1),
        "baseline_reached_outside_band": base_s["outside_circle_band_fraction"],
        "baseline_dt": args.dt, "budget": args.budget,
        "speedup": round(base.seconds / best.seconds, 2),
        "reached_goals_per_second_ratio": round(
            (best.reached.sum() / best.seconds) / max(base.reached.sum() / base.seconds, 1e-9), 2),
        "map_agreement": float(np.mean(best.reached[valid] == base.reached[valid])),
        "robot_radius_m": args.robot_radius, "landmark_radius_m": args.landmark_radius,
    }
    if body is not None:
        for name, summary in (("adaptive", ours_s), ("baseline", base_s)):
            figures[f"{name}_reached_outside_band_and_clearance"] = \
                summary["outside_circle_band_and_clearance_fraction"]
            figures[f"{name}_collision_fraction"] = summary["collision_fraction"]
    model = "point robot" if body is None else \
        f"body R={args.robot_radius:g} m, r={args.landmark_radius:g} m"
    print(f"reachability {args.law}, lab scene, {model}, {goals.shape[0]} goals, budget "
          f"{args.budget} iterations each")
    print(f"  adaptive+drop : {figures['adaptive_seconds']:8.3f} s "
          f"{figures['adaptive_goals_per_second']:10.1f} goals/s  reached off band "
          f"{figures['adaptive_reached_outside_band']:.4f}")
    print(f"  fixed-step    : {figures['baseline_seconds']:8.3f} s "
          f"{figures['baseline_goals_per_second']:10.1f} goals/s  reached off band "
          f"{figures['baseline_reached_outside_band']:.4f}  (dt {args.dt})")
    print(f"  speed-up {figures['speedup']:.2f}x at the same budget, "
          f"{figures['reached_goals_per_second_ratio']:.2f}x in reached goals/s; maps agree "
          f"on {figures['map_agreement']:.2%} of goals")
    if body is not None:
        print(f"  off band and clearance: adaptive "
              f"{figures['adaptive_reached_outside_band_and_clearance']:.4f}, fixed-step "
              f"{figures['baseline_reached_outside_band_and_clearance']:.4f}; collisions "
              f"{figures['adaptive_collision_fraction']:.4f} / "
              f"{figures['baseline_collision_fraction']:.4f}")
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
