"""``bench sim``: renderer ms/frame and the in-process loop's real-time factor.

Renderer: the default 1024x256 panorama with camera effects, its background ray-cast at
half resolution (``background_scale=2``), against the same renderer ray-casting every
pixel (``background_scale=1``) as the in-run baseline, interleaved frame by frame over
the same poses; both on one core (``cv2.setNumThreads(1)``).  Loop: one homing episode
(goal A from E, the real tracker, the nodes' default gains) in-process; its simulated
time over its wall time is the real-time factor the experiment runs at.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any

import cv2
import numpy as np

from anglenav_ros.nav.command_shaping import ShaperGains
from anglenav_ros.sim.episode import EpisodeConfig, TrackerSensor, make_tracker, run_episode
from anglenav_ros.sim.render import Effects, Renderer
from anglenav_ros.sim.world import load_lab_world


def _poses(n: int) -> list[tuple[float, float, float]]:
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return [(6.0 + 4.0 * math.cos(a), 4.0 + 2.8 * math.sin(a), a + 1.0) for a in t]


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print figures; write JSON with ``--json``."""
    p = argparse.ArgumentParser(prog="anglenav_ros bench sim", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--frames", type=int, default=200, help="rendered frames per method")
    p.add_argument("--episode-time", type=float, default=120.0,
                   help="simulated seconds of the loop episode (0 = skip)")
    p.add_argument("--k-linear", type=float, default=None, help="shaper gain of the episode")
    p.add_argument("--camera-rate", type=float, default=10.0,
                   help="frames (= control steps) per simulated second in the episode")
    p.add_argument("--json", default=None, metavar="OUT")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    cv2.setNumThreads(1)
    world = load_lab_world()
    fast = Renderer(world, effects=Effects(), seed=1, background_scale=2)
    full = Renderer(world, effects=Effects(), seed=1, background_scale=1)
    poses = _poses(args.frames)
    times: dict[str, list[float]] = {"render": [], "baseline_full_res": []}
    for i, pose in enumerate(poses):
        for name, renderer in (("render", fast), ("baseline_full_res", full)):
            t0 = time.perf_counter()
            renderer.render(*pose, t=0.1 * i)
            times[name].append(1e3 * (time.perf_counter() - t0))
    out: dict[str, Any] = {}
    for name, values in times.items():
        v = np.asarray(values)
        out[name] = {"median_ms": float(np.median(v)), "p99_ms": float(np.percentile(v, 99))}
    out["render_speedup"] = out["baseline_full_res"]["median_ms"] / out["render"]["median_ms"]
    print(f"render 1024x256 + effects: median {out['render']['median_ms']:.2f} ms, p99 "
          f"{out['render']['p99_ms']:.2f} ms; full-resolution baseline "
          f"{out['baseline_full_res']['median_ms']:.2f} ms ({out['render_speedup']:.2f}x)")
    if args.episode_time > 0:
        gains = ShaperGains(k_linear=args.k_linear) if args.k_linear else None
        result = run_episode(world, (*world.goals["A"], 0.8), (*world.goals["E"], 0.0),
                             renderer=fast, sensor=TrackerSensor(make_tracker()),
                             gains=gains, config=EpisodeConfig(max_time=args.episode_time,
                                                               camera_rate=args.camera_rate))
        factor = result.sim_time_s / result.wall_time_s
        out["loop"] = {"camera_rate_hz": args.camera_rate,
                       "sim_time_s": result.sim_time_s, "wall_time_s": result.wall_time_s,
                       "frames": result.frames, "real_time_factor": factor,
                       "ms_per_frame": 1e3 * result.wall_time_s / max(result.frames, 1),
                       "reached": result.reached}
        print(f"in-process loop (render + track + automaton + shaper + base, "
              f"{args.camera_rate:g} Hz): "
              f"{result.sim_time_s:.1f} s simulated in {result.wall_time_s:.1f} s = "
              f"{factor:.1f}x real time ({out['loop']['ms_per_frame']:.1f} ms/frame)")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
