"""``bench``: speed benchmarks that print figures and ratios against in-run baselines."""

from __future__ import annotations

import argparse
import importlib
import sys

BENCHMARKS: dict[str, tuple[str, str]] = {
    "tracker": ("anglenav_ros.benchmarks.tracker",
                "tracker ms/frame at 1024x256 and 2048x512 vs a cvtColor+inRange+findContours "
                "baseline"),
    "reachability": ("anglenav_ros.benchmarks.reachability",
                     "reachability goals/s vs a plain fixed-step vectorised integrator"),
    "delivery": ("anglenav_ros.benchmarks.delivery",
                 "raw 1024x256 / 2048x512 frames at 30 Hz over DDS to the tracker node: % "
                 "received and image->bearings latency, with and without the Fast DDS "
                 "profile"),
    "latency": ("anglenav_ros.benchmarks.latency",
                "bearings -> cmd_vel through the homing node over DDS (and image -> cmd_vel "
                "with --tracker) vs a bare rclpy relay"),
    "sim": ("anglenav_ros.benchmarks.sim",
            "renderer ms/frame vs a full-resolution ray-cast baseline; in-process loop "
            "real-time factor"),
}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="anglenav_ros bench",
        description="Run a benchmark. Each prints its figures (median, p99, ratio to a "
                    "baseline measured in the same run) and takes --json OUT.",
        epilog="benchmarks:\n" + "\n".join(f"  {name:<13} {text}"
                                           for name, (_, text) in BENCHMARKS.items())
        + "\n\n'bench NAME --help' lists a benchmark's own options.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("benchmark", choices=sorted(BENCHMARKS), help="which benchmark to run")
    parser.add_argument("args", nargs=argparse.REMAINDER,
                        help="options passed to the benchmark")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Dispatch ``bench NAME [options]`` to the benchmark module's ``main``."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    module_name, _ = BENCHMARKS[args.benchmark]
    module = importlib.import_module(module_name)
    return int(module.main(list(args.args)) or 0)


if __name__ == "__main__":
    sys.exit(main())
