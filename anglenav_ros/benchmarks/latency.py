"""``bench latency``: bearings -> cmd_vel (and image -> bearings -> cmd_vel) over DDS.

The real ``homing`` executable runs in a process of its own (TwistStamped output, code
defaults), fed by this process at ``--rate`` Hz; alongside it, interleaved message by
message, a bare relay process (subscribe JointState, publish TwistStamped at once, no
project code on the path) gives the DDS + rclpy floor of the same hop on the same
machine at the same time.  A command belongs to the bearings message i when its stamp
(the node clock as it was computed) lies between the publication of i and of i + 1:
latency = its arrival here - the publication of i.  Bearings with no command of their
own (deferred by the rate ceiling) are counted, not hidden.

With ``--tracker`` the real ``tracker`` executable sits in front: panoramas rendered by
the simulator are published on ``image`` (``--transport raw``, bgr8, with the package's
Fast DDS large-image profile) or ``image/compressed`` (JPEG); the tracker's bearings
(stamped with the image's stamp) feed the homing node, and image -> bearings, bearings
-> cmd_vel and image -> cmd_vel are reported.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

import numpy as np

GOAL = (6.0, 4.3, 0.0)  # lab goal A
START = (9.0, 2.0, 0.0)  # goal A behind-left: the base turns, a command every message
LANDMARKS = {"L1": (4.5, 5.0), "L2": (7.5, 5.0), "L3": (6.0, 3.0)}


def _bearings(x: float, y: float, yaw: float) -> dict[str, float]:
    out = {}
    for k, (lx, ly) in LANDMARKS.items():
        b = math.atan2(ly - y, lx - x) - yaw
        out[k] = math.atan2(math.sin(b), math.cos(b))
    return out


def _relay() -> int:
    """The baseline process: JointState in, TwistStamped out at once."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = Node("latency_relay")
    pub = node.create_publisher(TwistStamped, "relay/cmd_vel",
                                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))

    def on_bearings(msg: JointState) -> None:
        out = TwistStamped()
        out.header.stamp = node.get_clock().now().to_msg()
        out.twist.angular.z = float(msg.position[0]) if msg.position else 0.0
        pub.publish(out)

    node.create_subscription(JointState, "relay/bearings", on_bearings,
                             qos_profile_sensor_data)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, Exception):  # noqa: BLE001 - ends with the benchmark
        pass
    rclpy.try_shutdown()
    return 0


def _stats(values_ms: list[float]) -> dict[str, float]:
    if not values_ms:
        return {"n": 0, "median_ms": math.nan, "p99_ms": math.nan, "max_ms": math.nan}
    v = np.asarray(values_ms)
    return {"n": int(v.size), "median_ms": float(np.median(v)),
            "p99_ms": float(np.percentile(v, 99)), "max_ms": float(v.max())}


def _pair(published: list[int], commands: list[tuple[int, int]]) -> list[int | None]:
    """Arrival (ns) of each message's command, or None when it had none of its own.

    Message i's command is the first one stamped in [published[i], published[i + 1]).
    """
    stamps = sorted(commands)
    out: list[int | None] = []
    j = 0
    for i, sent in enumerate(published):
        following = published[i + 1] if i + 1 < len(published) else math.inf
        while j < len(stamps) and stamps[j][0] < sent:
            j += 1
        out.append(stamps[j][1] if j < len(stamps) and stamps[j][0] < following else None)
    return out


def _match(published: list[int], commands: list[tuple[int, int]]) -> tuple[list[float], int]:
    """Latencies (ms) from each publication to its command, and how many had none."""
    arrivals = _pair(published, commands)
    return ([(a - s) / 1e6 for s, a in zip(published, arrivals) if a is not None],
            sum(a is None for a in arrivals))


class _Probe:
    """The benchmark's node: publishes, records, calls the homing services."""

    def __init__(self, tracker: bool, transport: str) -> None:
        from geometry_msgs.msg import TwistStamped
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
        from sensor_msgs.msg import CompressedImage, Image, JointState
        from std_srvs.srv import Trigger

        self.node = Node("latency_probe")
        self.JointState, self.Trigger = JointState, Trigger
        self.Image, self.CompressedImage = Image, CompressedImage
        reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.lock = threading.Lock()
        self.cmd: list[tuple[int, int]] = []  # (stamp ns, arrival ns)
        self.relay_cmd: list[tuple[int, int]] = []
        self.bearings_seen: dict[int, int] = {}  # tracker bearings: stamp -> arrival
        self.node.create_subscription(TwistStamped, "cmd_vel",
                                      lambda m: self._on_cmd(m, self.cmd), reliable)
        self.node.create_subscription(TwistStamped, "relay/cmd_vel",
                                      lambda m: self._on_cmd(m, self.relay_cmd), reliable)
        self.bearings_pub: Any = None if tracker else self.node.create_publisher(
            JointState, "bearings", qos_profile_sensor_data)
        self.relay_pub = self.node.create_publisher(JointState, "relay/bearings",
                                                    qos_profile_sensor_data)
        if tracker:
            self.node.create_subscription(JointState, "bearings", self._on_bearings,
                                          qos_profile_sensor_data)
            kind, topic = (Image, "image") if transport == "raw" else \
                (CompressedImage, "image/compressed")
            self.image_pub = self.node.create_publisher(kind, topic, qos_profile_sensor_data)
        self.clients = {n: self.node.create_client(Trigger, n)
                        for n in ("capture_snapshot", "start_homing")}

    def _on_cmd(self, msg: Any, into: list[tuple[int, int]]) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self.lock:
            into.append((stamp, time.time_ns()))

    def _on_bearings(self, msg: Any) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self.lock:
            self.bearings_seen.setdefault(stamp, time.time_ns())

    def joint_state(self, bearings: dict[str, float], stamp_ns: int) -> Any:
        msg = self.JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.name = list(bearings)
        msg.position = [float(v) for v in bearings.values()]
        msg.effort = [1.0] * len(bearings)
        return msg

    def call(self, name: str, timeout: float = 10.0) -> Any:
        client = self.clients[name]
        if not client.wait_for_service(timeout_sec=timeout):
            raise RuntimeError(f"service {name} not found")
        future = client.call_async(self.Trigger.Request())
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise RuntimeError(f"service {name} did not answer")
            time.sleep(0.005)
        return future.result()


def _start(args: list[str], env: dict[str, str], log: Any) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", *args], env=env, stdout=log,
                            stderr=subprocess.STDOUT)


def _images(transport: str, width: int, height: int, poses: list[tuple[float, float, float]]
            ) -> list[Any]:
    """Rendered panoramas of the lab from ``poses``, encoded for ``transport``."""
    import cv2

    from anglenav_ros.sim.render import Effects, Renderer
    from anglenav_ros.sim.world import load_lab_world
    from anglenav_ros.vision.camera import CylindricalCamera

    world = load_lab_world()
    renderer = Renderer(world, camera=CylindricalCamera(width, height),
                        effects=Effects.none(), seed=1)
    out: list[Any] = []
    for pose in poses:
        image = renderer.render(*pose).image
        if transport == "compressed":
            ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 95])
            assert ok
            out.append(data.tobytes())
        else:
            out.append(image)
    return out


def run(seconds: float, rate: float, tracker: bool, transport: str, width: int,
        height: int) -> dict[str, Any]:
    """Start the processes, measure, return the figures."""
    import rclpy

    from anglenav_ros.common.dds_profile import apply_large_image_profile

    apply_large_image_profile()  # raw frames exceed the default shared-memory segment
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    snapshots = tempfile.mkdtemp(prefix="anglenav_latency_")
    log = open(os.path.join(snapshots, "nodes.log"), "w")  # noqa: SIM115 - closed below
    children = [
        _start(["anglenav_ros.benchmarks.latency", "--relay"], env, log),
        _start(["anglenav_ros", "homing", "--ros-args", "-p", "stamped:=true",
                "-p", f"snapshot_dir:={snapshots}", "-p", "overwrite_snapshots:=true"],
               env, log),
    ]
    if tracker:
        from anglenav_ros.sim.world import scene_path

        children.append(_start(["anglenav_ros", "tracker", "--ros-args", "--params-file",
                                str(scene_path("tracker")), "-p", f"transport:={transport}"],
                               env, log))
    rclpy.init()
    probe = _Probe(tracker, transport)
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(probe.node)
    spinning = True

    def spin() -> None:
        while spinning:
            executor.spin_once(timeout_sec=0.01)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    try:
        return _measure(probe, seconds, rate, tracker, transport, width, height)
    finally:
        spinning = False
        thread.join(timeout=2.0)
        probe.node.destroy_node()
        rclpy.try_shutdown()
        for child in children:
            child.terminate()
        for child in children:
            try:
                child.wait(timeout=10)
            except subprocess.TimeoutExpired:
                child.kill()
        log.close()


def _publish_image(probe: _Probe, transport: str, frame: Any, stamp_ns: int) -> None:
    from anglenav_ros.vision.image_codec import image_to_msg_fields

    if transport == "compressed":
        msg = probe.CompressedImage(format="jpeg", data=frame)
    else:
        encoding, w, h, step, data = image_to_msg_fields(frame)
        msg = probe.Image(encoding=encoding, width=w, height=h, step=step, data=data)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id = "camera"
    probe.image_pub.publish(msg)


def _measure(probe: _Probe, seconds: float, rate: float, tracker: bool, transport: str,
             width: int, height: int) -> dict[str, Any]:
    frames = _images(transport, width, height, [GOAL, START]) if tracker else []

    def feed(pose_index: int) -> None:
        now = time.time_ns()
        if tracker:
            _publish_image(probe, transport, frames[pose_index], now)
        else:
            probe.bearings_pub.publish(probe.joint_state(_bearings(*(GOAL, START)[pose_index]),
                                                         now))

    deadline = time.monotonic() + 60.0
    while True:  # discovery done and the node has a capture window of bearings
        for _ in range(8):
            feed(0)
            time.sleep(1.0 / rate)
        try:
            captured = probe.call("capture_snapshot")
        except RuntimeError:
            captured = None
        if captured is not None and captured.success:
            break
        if time.monotonic() > deadline:
            raise RuntimeError(f"capture failed: {captured.message if captured else 'none'}")
    started = probe.call("start_homing")
    if not started.success:
        raise RuntimeError(f"start_homing: {started.message}")
    while probe.relay_pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    for _ in range(int(rate)):  # warm-up: one second, not measured
        feed(1)
        time.sleep(1.0 / rate)
    with probe.lock:
        probe.cmd.clear()
        probe.relay_cmd.clear()
        probe.bearings_seen.clear()
    sent: list[int] = []
    relay_sent: list[int] = []
    period = 1.0 / rate
    next_t = time.monotonic()
    end = next_t + seconds
    while next_t < end:
        time.sleep(max(0.0, next_t - time.monotonic()))
        stamp = time.time_ns()
        if tracker:
            _publish_image(probe, transport, frames[1], stamp)
        else:
            probe.bearings_pub.publish(probe.joint_state(_bearings(*START), stamp))
        sent.append(stamp)
        time.sleep(period / 2)  # the relay's message half a period later: no contention
        relay_stamp = time.time_ns()
        probe.relay_pub.publish(probe.joint_state(_bearings(*START), relay_stamp))
        relay_sent.append(relay_stamp)
        next_t += period
    time.sleep(0.5)
    with probe.lock:
        cmd, relay_cmd = list(probe.cmd), list(probe.relay_cmd)
        seen = dict(probe.bearings_seen)
    relay, relay_orphans = _match(relay_sent, relay_cmd)
    result: dict[str, Any] = {"rate_hz": rate, "seconds": seconds, "messages": len(sent),
                              "relay_baseline": {**_stats(relay), "unmatched": relay_orphans}}
    if tracker:
        arrivals = [seen.get(s) for s in sent]
        image_to_bearings = [(a - s) / 1e6 for s, a in zip(sent, arrivals) if a is not None]
        lost = sum(a is None for a in arrivals)
        # Commands belong to images by their stamps; bearings -> cmd_vel is then the
        # command's arrival here minus the bearings' arrival here, frame by frame.
        commands = _pair(sent, cmd)
        image_cmd = [(c - s) / 1e6 for s, c in zip(sent, commands) if c is not None]
        bearings_cmd = [(c - a) / 1e6 for a, c in zip(arrivals, commands)
                        if a is not None and c is not None]
        orphans = sum(c is None for c in commands)
        result.update({
            "transport": transport, "image": f"{width}x{height}",
            "image_to_bearings": {**_stats(image_to_bearings), "frames_lost": lost},
            "bearings_to_cmd_vel": {**_stats(bearings_cmd), "unmatched": orphans},
            "image_to_cmd_vel": _stats(image_cmd)})
    else:
        homing, orphans = _match(sent, cmd)
        result["bearings_to_cmd_vel"] = {**_stats(homing), "unmatched": orphans}
        base = result["relay_baseline"]["median_ms"]
        result["ratio_median_to_relay"] = result["bearings_to_cmd_vel"]["median_ms"] / base \
            if base else math.nan
    return result


def _print(result: dict[str, Any]) -> None:
    def line(name: str, s: dict[str, Any]) -> None:
        extra = "".join(f", {k} {s[k]}" for k in ("unmatched", "frames_lost") if k in s)
        print(f"  {name:<22} median {s['median_ms']:7.2f} ms   p99 {s['p99_ms']:7.2f} ms   "
              f"max {s['max_ms']:7.2f} ms   (n {s['n']}{extra})")

    print(f"latency over DDS, {result['messages']} messages at {result['rate_hz']:g} Hz"
          + (f", {result['transport']} {result['image']} images" if "transport" in result
             else ""))
    for key in ("image_to_bearings", "bearings_to_cmd_vel", "image_to_cmd_vel",
                "relay_baseline"):
        if key in result:
            line(key.replace("_", " "), result[key])
    if "ratio_median_to_relay" in result:
        print(f"  homing / bare relay (median): {result['ratio_median_to_relay']:.2f}x")


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print figures; write JSON with ``--json``."""
    p = argparse.ArgumentParser(prog="anglenav_ros bench latency", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seconds", type=float, default=20.0, help="measured seconds")
    p.add_argument("--rate", type=float, default=10.0, help="bearings (or images) per second")
    p.add_argument("--tracker", action="store_true",
                   help="images through the real tracker node in front of homing")
    p.add_argument("--transport", choices=("raw", "compressed"), default="raw",
                   help="with --tracker: image transport of the rendered frames (raw: "
                        "bgr8 through the package's Fast DDS large-image profile)")
    p.add_argument("--width", type=int, default=1024,
                   help="with --tracker: image width (the tracker config's camera)")
    p.add_argument("--height", type=int, default=256, help="with --tracker: image height")
    p.add_argument("--json", default=None, metavar="OUT")
    p.add_argument("--relay", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    if args.relay:
        return _relay()
    from anglenav_ros.cli.demo import _domain

    with _domain() as domain:
        os.environ["ROS_DOMAIN_ID"] = domain
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        result = run(args.seconds, args.rate, args.tracker, args.transport, args.width,
                     args.height)
    _print(result)
    if args.json:
        with open(args.json, "w") as stream:
            json.dump(result, stream, indent=1)
            stream.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
