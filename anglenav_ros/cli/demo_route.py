"""``demo --route``: teach a route and repeat it over DDS with the real nodes, in simulation.

Starts ``sim`` (the building scene), ``tracker`` (its colour models) and ``homing`` as
separate processes, like ``demo``.  The demo itself plays the person teaching: it calls
``start_teaching`` with the robot standing at the start of the scene's ``teach_path``,
drives the path by publishing ``cmd_vel`` (the command shaper steering at each waypoint
from ``odom``, within the B21R's limits), stands still, calls ``stop_teaching``, then
``start_route`` (reverse) and waits for ``reached``.  Prints the final error to where
teaching started, the times and path lengths, and the progress messages seen; writes
an MCAP bag of the run.
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.command_shaping import BaseLimits, CommandShaper, ShaperGains
from anglenav_ros.sim.world import World, scene_path

__all__ = ["run_route_demo"]


def _pose_text(pose: tuple[float, float, float]) -> str:
    return f"{pose[0]:.4f},{pose[1]:.4f},{pose[2]:.4f}"


def run_route_demo(args: Any, world: World, children: Any, scene: str,
                   tracker_config: str) -> dict[str, Any]:
    """Teach and repeat over DDS; return the result mapping (see the module doc)."""
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from anglenav_ros.cli import demo_probe

    path = np.asarray(world.teach_path, dtype=float)
    if path.shape[0] < 2:
        raise ConfigError(f"{world.source}: no teach_path for demo --route")
    start = (float(path[0, 0]), float(path[0, 1]),
             math.atan2(path[1, 1] - path[0, 1], path[1, 0] - path[0, 0]))
    snapshots = Path(tempfile.mkdtemp(prefix="anglenav_route_demo_"))
    wall_start = time.monotonic()
    deadline = wall_start + args.timeout
    try:
        children.start("sim", ["-p", f"scene:={scene}", "-p",
                               f"initial_pose:={_pose_text(start)}",
                               "-p", f"real_time_factor:={args.real_time_factor}",
                               "-p", "physics_rate:=20.0"])
        children.start("tracker", ["--params-file", tracker_config,
                                   "-p", "use_sim_time:=true"])
        children.start("homing", ["--params-file", str(scene_path("homing")),
                                  "-p", "use_sim_time:=true",
                                  "-p", f"snapshot_dir:={snapshots}",
                                  "-p", "landmark_ids:=['*']",
                                  "-p", "route_name:=demo_route",
                                  "-p", "overwrite_snapshots:=true",
                                  *[a for hp in args.homing_param for a in ("-p", hp)]])
        rclpy.init()
        try:
            probe = demo_probe.DemoProbe(world, args.bag or None, args.image_period)
            progress: list[dict[str, Any]] = []
            latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            probe.create_subscription(String, "route_progress",
                                      lambda m: progress.append(json.loads(m.data)), latched)
            cmd = probe.create_publisher(Twist, "cmd_vel", 10)
            clients = {name: probe.create_client(Trigger, name)
                       for name in ("start_teaching", "stop_teaching", "start_route")}
            try:
                result = _teach_and_repeat(probe, children, cmd, clients, path, start,
                                           deadline, progress)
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


def _teach_and_repeat(probe: Any, children: Any, cmd: Any, clients: dict[str, Any],
                      path: np.ndarray, start: tuple[float, float, float], deadline: float,
                      progress: list[dict[str, Any]]) -> dict[str, Any]:
    from geometry_msgs.msg import Twist
    from std_srvs.srv import Trigger

    from anglenav_ros.cli.demo_probe import _call as call
    from anglenav_ros.cli.demo_probe import _spin_until as spin_until
    from anglenav_ros.cli.demo_probe import _wait_sim as wait_sim

    spin_until(probe, children, lambda: probe.pose is not None and probe.now_s() > 0,
               deadline, "the simulator (odom, /clock)")
    spin_until(probe, children, lambda: probe.bearings_time > 0.0, deadline,
               "bearings from the tracker")
    wait_sim(probe, children, 1.0, deadline)
    reply = call(probe, children, clients["start_teaching"], Trigger.Request(), deadline,
                 "start_teaching")
    if not reply.success:
        raise RuntimeError(f"start_teaching refused: {reply.message}")
    wait_sim(probe, children, 1.5, deadline)  # standing still: milestone 0
    shaper = CommandShaper(BaseLimits(), ShaperGains(k_linear=3.0))
    period = 0.1
    target = 1
    teach_t0 = probe.now_s()
    taught: list[tuple[float, float]] = []
    next_t = probe.now_s()
    while target < path.shape[0]:
        spin_until(probe, children, lambda t=next_t: probe.now_s() >= t, deadline,
                   "the next teaching step")
        next_t = probe.now_s() + period
        x, y, yaw = probe.pose
        taught.append((x, y))
        dx, dy = path[target, 0] - x, path[target, 1] - y
        dist = math.hypot(dx, dy)
        last = target == path.shape[0] - 1
        if dist < (0.02 if last else 0.25):
            target += 1
            continue
        c, s = math.cos(yaw), math.sin(yaw)
        motion = np.array([c * dx + s * dy, -s * dx + c * dy])
        command = shaper.step(motion, period, dist / 3.0 if last else 1.0)
        cmd.publish(Twist(linear=_vec(command.vx), angular=_vec(0.0, z=command.wz)))
    for _ in range(20):
        cmd.publish(Twist())
        wait_sim(probe, children, period, deadline)
    wait_sim(probe, children, 1.5, deadline)  # standing still: the last milestone
    teach_time = probe.now_s() - teach_t0
    reply = call(probe, children, clients["stop_teaching"], Trigger.Request(), deadline,
                 "stop_teaching")
    if not reply.success:
        raise RuntimeError(f"stop_teaching refused: {reply.message}")
    taught_message = reply.message
    probe.recording_path = True
    probe.states = [probe.state] if probe.state else []
    reply = call(probe, children, clients["start_route"], Trigger.Request(), deadline,
                 "start_route")
    if not reply.success:
        raise RuntimeError(f"start_route refused: {reply.message}")
    t0 = probe.now_s()
    reached = True
    try:
        spin_until(probe, children, lambda: probe.state == "reached", deadline,
                   "the homing state 'reached'")
    except RuntimeError:
        reached = False
    t1 = probe.now_s()
    if reached:
        wait_sim(probe, children, 1.5, min(deadline + 5.0, time.monotonic() + 10.0))
    probe.recording_path = False
    x, y, yaw = probe.pose
    xy = [(px, py) for px, py, _ in probe.path]
    length = float(sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(xy, xy[1:])))
    taught_length = float(sum(math.hypot(b[0] - a[0], b[1] - a[1])
                              for a, b in zip(taught, taught[1:])))
    return {"start": list(start), "final_pose": [x, y, yaw], "reached": reached,
            "final_error_m": math.hypot(x - start[0], y - start[1]),
            "teach_time_s": teach_time, "repeat_time_s": t1 - t0,
            "taught_length_m": taught_length, "repeat_length_m": length,
            "stop_teaching": taught_message, "states": probe.states,
            "progress": progress[-3:], "path": probe.path}


def _vec(x: float, z: float = 0.0) -> Any:
    from geometry_msgs.msg import Vector3

    return Vector3(x=float(x), y=0.0, z=float(z))


def default_tracker_config(scene: str) -> str:
    """``tracker_<scene name>.yaml`` beside the scene file."""
    p = Path(scene)
    candidate = p.with_name(f"tracker_{p.stem}.yaml")
    if not candidate.exists():
        raise ConfigError(f"no tracker config {candidate} for {scene}")
    return str(candidate)
