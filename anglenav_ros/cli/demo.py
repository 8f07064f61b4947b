"""``demo``: the whole loop as real nodes over DDS, in simulation, in under two minutes.

Starts ``sim``, ``tracker`` and ``homing`` as separate processes (``use_sim_time``;
DDS kept on localhost, in a domain of the demo's own unless ``ROS_DOMAIN_ID`` is set,
with the packaged Fast DDS large-image profile unless a profiles file is set),
puts the robot at the goal, captures the goal snapshot through ``capture_snapshot``,
teleports it to the start, calls ``start_homing`` and waits for ``reached``.  Prints the
final position error, time, path length and the automaton states; writes a PNG of the
run and an MCAP bag of it.

    python -m anglenav_ros demo --goal A --start E --json demo.json
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from anglenav_ros.common.dds_profile import apply_large_image_profile
from anglenav_ros.common.errors import AnglenavError, ConfigError
from anglenav_ros.sim.world import World, load_lab_world, parse_pose, scene_path

#: Topics written to the bag (the image is thinned and JPEG-compressed by the demo).
BAG_TOPICS = ("odom", "bearings", "truth_bearings", "cmd_vel", "homing_state",
              "homing_error")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="anglenav_ros demo",
        description="Closed-loop simulated homing over DDS: sim + tracker + homing nodes. "
                    "Goal and start are goal names of the scene (A-F) or 'x,y[,yaw]'.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--goal", default="A", help="where the snapshot is taken")
    p.add_argument("--start", default="E", help="where homing starts")
    p.add_argument("--goal-yaw", type=float, default=0.8,
                   help="heading at the goal (rad) when --goal is a name")
    p.add_argument("--scene", default=None, help="scene YAML (default: config/lab.yaml)")
    p.add_argument("--real-time-factor", type=float, default=3.0,
                   help="simulated seconds per wall second (the sim slows if it must)")
    p.add_argument("--timeout", type=float, default=110.0,
                   help="wall seconds before giving up")
    p.add_argument("--png", default="anglenav_demo.png", help="figure of the run")
    p.add_argument("--bag", default="anglenav_demo_bag",
                   help="rosbag2 MCAP directory of the run ('' = none)")
    p.add_argument("--image-period", type=float, default=1.0,
                   help="simulated seconds between images stored in the bag")
    p.add_argument("--json", default=None, metavar="OUT", help="write the result as JSON")
    p.add_argument("--homing-param", action="append", default=[], metavar="NAME:=VALUE",
                   help="extra parameter for the homing node (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no node logs")
    return p


@contextlib.contextmanager
def _domain() -> Iterator[str]:
    """The user's ROS_DOMAIN_ID, or one reserved for the demo with domain_coordinator."""
    if os.environ.get("ROS_DOMAIN_ID"):
        yield os.environ["ROS_DOMAIN_ID"]
        return
    try:
        import domain_coordinator
    except ImportError:
        yield str(40 + os.getpid() % 50)
        return
    with domain_coordinator.domain_id() as domain:
        yield str(domain)


class _Children:
    """The node processes; stopped with SIGINT, then SIGTERM, then SIGKILL."""

    def __init__(self, env: dict[str, str], quiet: bool) -> None:
        self.env, self.quiet = env, quiet
        self.procs: list[tuple[str, subprocess.Popen[bytes]]] = []

    def start(self, tool: str, ros_args: list[str]) -> None:
        cmd = [sys.executable, "-m", "anglenav_ros", tool, "--ros-args", *ros_args]
        out = subprocess.DEVNULL if self.quiet else None
        self.procs.append((tool, subprocess.Popen(cmd, env=self.env, stdout=out, stderr=out,
                                                  start_new_session=True)))

    def check(self) -> None:
        for tool, proc in self.procs:
            if proc.poll() is not None:
                raise RuntimeError(f"the {tool} node exited early with status {proc.returncode}")

    def stop(self) -> None:
        for sig, wait in ((signal.SIGINT, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 2.0)):
            alive = [(t, p) for t, p in self.procs if p.poll() is None]
            for _, proc in alive:
                with contextlib.suppress(ProcessLookupError):
                    proc.send_signal(sig)
            deadline = time.monotonic() + wait
            for _, proc in alive:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.wait(max(deadline - time.monotonic(), 0.01))


def _pose_text(pose: tuple[float, float, float]) -> str:
    return f"{pose[0]:.4f},{pose[1]:.4f},{pose[2]:.4f}"


def run_demo(args: argparse.Namespace, world: World) -> dict[str, Any]:
    """Run the demo in the current ROS environment; return the result mapping."""
    import rclpy

    from anglenav_ros.cli import demo_probe

    goal = parse_pose(args.goal, "--goal", world.goals, default_yaw=args.goal_yaw)
    start = parse_pose(args.start, "--start", world.goals, default_yaw=0.0)
    for name, pose in (("goal", goal), ("start", start)):
        hit = world.collides(pose[0], pose[1])
        if hit:
            raise ConfigError(f"--{name} {pose[:2]} is not free: the robot would touch {hit}")
    wall_start = time.monotonic()
    env = dict(os.environ)
    snapshots = Path(tempfile.mkdtemp(prefix="anglenav_demo_"))
    children = _Children(env, args.quiet)
    scene = args.scene or str(scene_path("lab"))
    try:
        children.start("sim", ["-p", f"scene:={scene}", "-p", f"initial_pose:={_pose_text(goal)}",
                               "-p", f"real_time_factor:={args.real_time_factor}",
                               "-p", "physics_rate:=20.0"])
        children.start("tracker", ["--params-file", str(scene_path("tracker")),
                                   "-p", "use_sim_time:=true"])
        children.start("homing", ["--params-file", str(scene_path("homing")),
                                  "-p", "use_sim_time:=true",
                                  "-p", f"snapshot_dir:={snapshots}",
                                  "-p", "snapshot_name:=demo_goal",
                                  "-p", "overwrite_snapshots:=true",
                                  *[a for hp in args.homing_param for a in ("-p", hp)]])
        rclpy.init()
        try:
            probe = demo_probe.DemoProbe(world, args.bag or None, args.image_period)
            try:
                result = demo_probe.drive(probe, children, goal, start,
                                          deadline=wall_start + args.timeout)
            finally:
                probe.close()
                probe.destroy_node()
        finally:
            rclpy.try_shutdown()
    finally:
        children.stop()
        shutil.rmtree(snapshots, ignore_errors=True)
    result["wall_time_s"] = time.monotonic() - wall_start
    result["bag"] = args.bag or None
    return result


def main(argv: list[str] | None = None) -> int:
    """Run the demo; print the result; 0 when the goal was reached, 1 when not, 2 on error."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        world = World.from_yaml(args.scene) if args.scene else load_lab_world()
        if args.bag and Path(args.bag).exists():
            shutil.rmtree(args.bag)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        apply_large_image_profile()  # every raw frame delivered, here and in the nodes
        with _domain() as domain:
            os.environ["ROS_DOMAIN_ID"] = domain
            result = run_demo(args, world)
        result["ros_domain_id"] = int(domain)
    except (AnglenavError, ValueError, RuntimeError, OSError) as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 2
    if args.png:
        from anglenav_ros.cli.demo_plot import plot_demo

        plot_demo(args.png, world, result)
        result["png"] = args.png
    err = result["final_error_m"]
    print(f"goal {args.goal} {result['goal'][:2]}  start {args.start} {result['start'][:2]}")
    print(f"reached: {result['reached']}   final error: "
          f"{100 * err:.2f} cm" if math.isfinite(err) else "final error: n/a")
    print(f"time: {result['sim_time_s']:.1f} s simulated ({result['wall_time_s']:.1f} s wall)"
          f"   path length: {result['path_length_m']:.2f} m "
          f"(straight line {result['straight_line_m']:.2f} m)")
    print("states: " + " -> ".join(result["states"]))
    if result.get("bag"):
        print(f"bag: {result['bag']}")
    if args.png:
        print(f"figure: {args.png}")
    if args.json:
        out = {k: v for k, v in result.items() if k != "path"}
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0 if result["reached"] else 1


if __name__ == "__main__":
    sys.exit(main())
