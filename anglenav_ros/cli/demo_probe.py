"""The demo's own node: watches odom / bearings / homing_state, calls the services, records.

Used by :mod:`anglenav_ros.cli.demo`; it runs with ``use_sim_time`` so its clock is the
simulator's.  Every message it sees on the recorded topics goes into the MCAP bag
(:class:`anglenav_ros.bagio.bag.BagWriter`), with the panorama thinned to one frame per
``image_period`` simulated seconds and stored JPEG-compressed.  Each topic's recorded
QoS is what its publishers offer (read from the graph when its first message arrives,
as ``ros2 bag record`` does), so a replay reaches the subscribers the live run had.
"""

from __future__ import annotations

import math
import time
from typing import Any

import cv2
import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CompressedImage, Image, JointState
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from anglenav_ros.sim.world import World

_LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class DemoProbe(Node):
    """Observer + service client of the demo (no algorithm here)."""

    def __init__(self, world: World, bag_path: str | None, image_period: float,
                 context: Any = None) -> None:
        super().__init__("anglenav_demo", context=context,
                         parameter_overrides=[Parameter("use_sim_time", value=True)])
        self.world = world
        self.ids = world.landmark_ids
        self.pose: tuple[float, float, float] | None = None
        self.pose_time = -1.0
        self.bearings_time = -1.0
        self.full_bearings_time = -1.0
        self.state = ""
        self.states: list[str] = []
        self.path: list[tuple[float, float, str]] = []
        self.recording_path = False
        self._image_period = float(image_period)
        self._next_image = 0.0
        self.bag: Any = None
        if bag_path:
            from anglenav_ros.bagio.bag import BagWriter

            self.bag = BagWriter(bag_path)
            self.bag.open()
        self.create_subscription(Odometry, "odom", self._on_odom, 10)
        self.create_subscription(JointState, "bearings", self._on_bearings,
                                 qos_profile_sensor_data)
        self.create_subscription(JointState, "truth_bearings",
                                 lambda m: self._record("truth_bearings", m), 10)
        self.create_subscription(Twist, "cmd_vel", lambda m: self._record("cmd_vel", m), 10)
        self.create_subscription(String, "homing_state", self._on_state, _LATCHED)
        self.create_subscription(Float64, "homing_error",
                                 lambda m: self._record("homing_error", m), 10)
        if self.bag is not None:
            self.create_subscription(Image, "image", self._on_image, qos_profile_sensor_data,
                                     raw=True)
        self.capture = self.create_client(Trigger, "capture_snapshot")
        self.start = self.create_client(Trigger, "start_homing")
        self.set_sim = self.create_client(SetParameters, "sim/set_parameters")

    def now_s(self) -> float:
        """Simulated time (s) of the probe's clock."""
        return self.get_clock().now().nanoseconds * 1e-9

    #: Recorded topics whose messages the probe makes from another topic's.
    _SOURCES = {"image/compressed": "image"}

    def offered_qos(self, topic: str) -> list[Any]:
        """The QoS profiles the publishers of ``topic`` (or of its source) offer."""
        name = self._SOURCES.get(topic, topic)
        try:
            name = self.resolve_topic_name(name)
        except Exception:  # noqa: BLE001 - an unresolvable name: take it as absolute
            name = "/" + name.lstrip("/")
        return [info.qos_profile for info in self.get_publishers_info_by_topic(name)]

    def _record(self, topic: str, msg: Any, stamp_ns: int | None = None) -> None:
        if self.bag is None:
            return
        if "/" + topic not in self.bag.topics:
            self.bag.add_topic(topic, type(msg), qos=self.offered_qos(topic) or None)
        t_ns = stamp_ns if stamp_ns is not None else self.get_clock().now().nanoseconds
        self.bag.write(topic, msg, int(t_ns))

    @staticmethod
    def _header_ns(msg: Any) -> int:
        return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)

    def _on_odom(self, msg: Odometry) -> None:
        q = msg.pose.pose.orientation
        yaw = 2.0 * math.atan2(q.z, q.w)
        self.pose = (msg.pose.pose.position.x, msg.pose.pose.position.y,
                     math.atan2(math.sin(yaw), math.cos(yaw)))
        self.pose_time = self._header_ns(msg) * 1e-9
        if self.recording_path:
            self.path.append((self.pose[0], self.pose[1], self.state))
        self._record("odom", msg, self._header_ns(msg))

    def _on_bearings(self, msg: JointState) -> None:
        t = self._header_ns(msg) * 1e-9
        self.bearings_time = t
        if all(i in msg.name for i in self.ids):
            self.full_bearings_time = t
        self._record("bearings", msg, self._header_ns(msg))

    def _on_state(self, msg: String) -> None:
        self.state = msg.data
        if self.recording_path and (not self.states or self.states[-1] != msg.data):
            self.states.append(msg.data)
        self._record("homing_state", msg)

    def _on_image(self, data: bytes) -> None:
        now = self.now_s()
        if now < self._next_image:
            return
        self._next_image = now + self._image_period
        msg = deserialize_message(data, Image)
        image = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.width, 3)
        ok, buffer = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 85])
        if ok:
            out = CompressedImage(format="jpeg", data=buffer.tobytes())
            out.header = msg.header
            self._record("image/compressed", out, self._header_ns(msg))

    def close(self) -> None:
        """Close the bag (metadata written)."""
        if self.bag is not None:
            self.bag.close()
            self.bag = None


#: capture_snapshot calls refused for stale or missing bearings before the demo gives up.
CAPTURE_ATTEMPTS = 5


def _spin_until(probe: DemoProbe, children: Any, done: Any, deadline: float, what: str) -> None:
    import rclpy

    while not done():
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out waiting for {what}")
        children.check()
        rclpy.spin_once(probe, timeout_sec=0.05)


def _call(probe: DemoProbe, children: Any, client: Any, request: Any, deadline: float,
          what: str) -> Any:
    _spin_until(probe, children, lambda: client.service_is_ready(), deadline,
                f"the {what} service")
    future = client.call_async(request)
    _spin_until(probe, children, future.done, deadline, f"the {what} response")
    return future.result()


def _wait_sim(probe: DemoProbe, children: Any, seconds: float, deadline: float) -> None:
    until = probe.now_s() + seconds
    _spin_until(probe, children, lambda: probe.now_s() >= until, deadline,
                f"{seconds} s of simulated time")


def drive(probe: DemoProbe, children: Any, goal: tuple[float, float, float],
          start: tuple[float, float, float], deadline: float) -> dict[str, Any]:
    """Capture at the goal, teleport to the start, home; return the run's figures."""
    _spin_until(probe, children, lambda: probe.pose is not None and probe.now_s() > 0,
                deadline, "the simulator (odom, /clock)")
    _spin_until(probe, children, lambda: probe.full_bearings_time > 0.0, deadline,
                "bearings of every landmark from the tracker")
    _wait_sim(probe, children, 1.0, deadline)  # a full capture window at the goal
    for attempt in range(CAPTURE_ATTEMPTS):
        reply = _call(probe, children, probe.capture, Trigger.Request(), deadline,
                      "capture_snapshot")
        # Right after start-up the homing node may not have (fresh) bearings yet while
        # DDS discovery settles; the node is right to refuse, the demo waits and asks
        # again.  Any other refusal is final.
        transient = any(why in reply.message for why in ("stale", "no bearings"))
        if reply.success or not transient or attempt == CAPTURE_ATTEMPTS - 1:
            break
        _wait_sim(probe, children, 1.0, deadline)
    if not reply.success:
        raise RuntimeError(f"capture_snapshot refused: {reply.message}")
    value = ParameterValue(type=ParameterType.PARAMETER_STRING,
                           string_value=f"{start[0]!r},{start[1]!r},{start[2]!r}")
    reply = _call(probe, children, probe.set_sim,
                  SetParameters.Request(parameters=[ParameterMsg(name="teleport",
                                                                 value=value)]),
                  deadline, "sim/set_parameters")
    if not reply.results or not reply.results[0].successful:
        raise RuntimeError(f"teleport refused: {reply.results[0].reason if reply.results else ''}")
    teleported = probe.now_s()
    _spin_until(probe, children,
                lambda: probe.pose is not None and probe.pose_time > teleported
                and math.hypot(probe.pose[0] - start[0], probe.pose[1] - start[1]) < 0.01,
                deadline, "the robot at the start pose")
    _spin_until(probe, children, lambda: probe.full_bearings_time > teleported + 0.3,
                deadline, "bearings of every landmark at the start")
    probe.recording_path = True
    probe.states = [probe.state] if probe.state else []
    reply = _call(probe, children, probe.start, Trigger.Request(), deadline, "start_homing")
    if not reply.success:
        raise RuntimeError(f"start_homing refused: {reply.message}")
    t0 = probe.now_s()
    reached = True
    try:
        _spin_until(probe, children, lambda: probe.state == "reached", deadline,
                    "the homing state 'reached'")
    except RuntimeError:
        reached = False
    t1 = probe.now_s()
    if reached:  # let the base come to rest before measuring
        with_deadline = min(deadline + 5.0, time.monotonic() + 10.0)
        _wait_sim(probe, children, 1.5, with_deadline)
    probe.recording_path = False
    assert probe.pose is not None
    x, y, yaw = probe.pose
    xy = [(px, py) for px, py, _ in probe.path]
    length = float(sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(xy, xy[1:])))
    return {
        "goal": list(goal), "start": list(start), "final_pose": [x, y, yaw],
        "reached": reached, "final_error_m": math.hypot(x - goal[0], y - goal[1]),
        "sim_time_s": t1 - t0, "path_length_m": length,
        "straight_line_m": math.hypot(goal[0] - start[0], goal[1] - start[1]),
        "states": probe.states, "path": probe.path,
    }
