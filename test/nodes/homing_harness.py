"""Helpers for the homing node tests: the node and a probe node spinning over real DDS.

The probe plays the robot: it publishes ``bearings`` (sensor_msgs/JointState) computed
from a pose in the lab scene (optionally with apparent widths in ``velocity``) and
``scan`` (sensor_msgs/LaserScan), records ``cmd_vel``, ``homing_state`` and
``homing_error``, and calls the node's services and parameter services like any other
ROS client.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

LANDMARKS = {"L1": (4.5, 5.0), "L2": (7.5, 5.0), "L3": (6.0, 3.0)}
IDS = ("L1", "L2", "L3")
GOALS = {"A": (6.0, 4.3), "F": (6.0, 5.8), "C": (6.0, 1.2), "D": (2.5, 6.5),
         "B": (10.0, 2.0), "E": (2.0, 2.0)}
LANDMARK_RADIUS = 0.15  # m, the lab's cylinders


def widths_from(x: float, y: float, ids: Sequence[str] = IDS) -> dict[str, float]:
    """Apparent angular widths (rad) of the lab landmarks from a position."""
    return {k: 2.0 * math.asin(LANDMARK_RADIUS / math.hypot(LANDMARKS[k][0] - x,
                                                             LANDMARKS[k][1] - y))
            for k in ids}


def bearings_from(x: float, y: float, yaw: float,
                  ids: Sequence[str] = IDS) -> dict[str, float]:
    """Exact bearings (rad, (-pi, pi], CCW, 0 = robot +x) of the lab landmarks from a pose."""
    out = {}
    for k in ids:
        lx, ly = LANDMARKS[k]
        b = math.atan2(ly - y, lx - x) - yaw
        out[k] = math.atan2(math.sin(b), math.cos(b))
    return out


@dataclass
class Received:
    """Messages recorded by the probe, with their arrival (monotonic) time."""

    cmd: list[tuple[float, Any]] = field(default_factory=list)
    state: list[tuple[float, str]] = field(default_factory=list)
    error: list[tuple[float, float]] = field(default_factory=list)
    lock: threading.RLock = field(default_factory=threading.RLock)
    changed: threading.Condition = field(init=False)

    def __post_init__(self) -> None:
        self.changed = threading.Condition(self.lock)


def twist_of(msg: Any) -> Any:
    """Return the Twist of a Twist or TwistStamped message."""
    return msg.twist if hasattr(msg, "twist") else msg


def is_zero(msg: Any) -> bool:
    t = twist_of(msg)
    return all(v == 0.0 for v in (t.linear.x, t.linear.y, t.linear.z,
                                  t.angular.x, t.angular.y, t.angular.z))


class Harness:
    """A HomingNode and a probe node in one executor thread, talking over DDS."""

    def __init__(self, context: Any, parameters: dict[str, Any], stamped: bool = False,
                 clock: bool = False, external: bool = False,
                 wait_for_services: bool = True) -> None:
        from geometry_msgs.msg import Twist, TwistStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState, LaserScan
        from std_msgs.msg import Float64, String
        from std_srvs.srv import Trigger

        from anglenav_ros.nodes.homing_node import HomingNode, NodeRunner

        self.context = context
        params = dict(parameters)
        params.setdefault("stamped", stamped)
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        # external: the node under test runs in another process (started by the test).
        self.node = None if external else HomingNode(context=context,
                                                     parameter_overrides=overrides)
        self.probe = Node("homing_probe", context=context)
        self.rx = Received()
        self.JointState = JointState
        self.bearings_pub = self.probe.create_publisher(JointState, "bearings", 10)
        self.LaserScan = LaserScan
        self.scan_pub = self.probe.create_publisher(LaserScan, "scan", 10)
        self.clock_pub = self.probe.create_publisher(Clock, "/clock", 10) if clock else None
        cmd_type = TwistStamped if params["stamped"] else Twist
        self.probe.create_subscription(cmd_type, "cmd_vel", self._on_cmd, 100)
        latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.probe.create_subscription(String, "homing_state", self._on_state, latched)
        self.probe.create_subscription(Float64, "homing_error", self._on_error, 100)
        self.clients = {name: self.probe.create_client(Trigger, name)
                        for name in ("capture_snapshot", "start_homing", "cancel_homing")}
        self.Trigger = Trigger
        # The probe spins on a thread of its own; the node on its own executors, as
        # main() runs it.
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.probe)
        self._running = True
        self._threads = [threading.Thread(target=self._spin, args=(self.executor,),
                                          daemon=True)]
        for thread in self._threads:
            thread.start()
        self.runner = None if self.node is None else \
            NodeRunner(self.node, context).start(background=True)
        self.scan_frame = "base_link"  # header.frame_id of the scans published
        if wait_for_services:
            for client in self.clients.values():
                assert client.wait_for_service(timeout_sec=20.0), "homing services not found"
            self.wait_for(lambda: self.bearings_pub.get_subscription_count() > 0, 10.0,
                          "homing node never subscribed to bearings")

    def _spin(self, executor: Any) -> None:
        while self._running and self.context.ok():
            executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        self._running = False
        for thread in self._threads:
            thread.join(timeout=5.0)
        self.executor.shutdown(timeout_sec=1.0)
        if self.runner is not None:
            self.runner.stop()
        if self.node is not None:
            self.node.destroy_node()
        self.probe.destroy_node()

    # -------------------------------------------------------------- recording

    def _on_cmd(self, msg: Any) -> None:
        with self.rx.changed:
            self.rx.cmd.append((time.monotonic(), msg))
            self.rx.changed.notify_all()

    def _on_state(self, msg: Any) -> None:
        with self.rx.changed:
            self.rx.state.append((time.monotonic(), msg.data))
            self.rx.changed.notify_all()

    def _on_error(self, msg: Any) -> None:
        with self.rx.changed:
            self.rx.error.append((time.monotonic(), msg.data))
            self.rx.changed.notify_all()

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        with self.rx.changed:
            while not predicate():
                left = deadline - time.monotonic()
                if left <= 0:
                    raise AssertionError(f"timed out after {timeout} s: {what}")
                self.rx.changed.wait(min(left, 0.02))

    def cmds_since(self, t: float) -> list[Any]:
        with self.rx.lock:
            return [m for when, m in self.rx.cmd if when >= t]

    def last_state(self) -> str | None:
        with self.rx.lock:
            return self.rx.state[-1][1] if self.rx.state else None

    def wait_state(self, state: str, timeout: float = 5.0) -> None:
        self.wait_for(lambda: bool(self.rx.state) and self.rx.state[-1][1] == state,
                      timeout, f"homing_state {state!r} (last: {self.last_state()!r})")

    # -------------------------------------------------------------- acting

    def publish(self, bearings: dict[str, float] | None = None, *,
                names: Sequence[str] | None = None, positions: Sequence[float] | None = None,
                efforts: Sequence[float] = (), stamp_ns: int | None = None,
                widths: dict[str, float] | Sequence[float] | None = None) -> None:
        """Publish bearings (``widths``, by id or in order, go in ``velocity``)."""
        msg = self.JointState()
        if bearings is not None:
            msg.name = list(bearings)
            msg.position = [float(v) for v in bearings.values()]
            msg.effort = [1.0] * len(bearings)
        else:
            msg.name = list(names or [])
            msg.position = [float(v) for v in (positions or [])]
            msg.effort = [float(v) for v in efforts]
        if isinstance(widths, dict):
            msg.velocity = [float(widths.get(k, math.nan)) for k in msg.name]
        elif widths is not None:
            msg.velocity = [float(v) for v in widths]
        if stamp_ns is None:
            stamp_ns = self.probe.get_clock().now().nanoseconds
        msg.header.stamp.sec = stamp_ns // 1_000_000_000
        msg.header.stamp.nanosec = stamp_ns % 1_000_000_000
        self.bearings_pub.publish(msg)

    def publish_scan(self, ranges: Sequence[float], *, angle_min: float = -math.pi,
                     angle_increment: float | None = None, range_min: float = 0.05,
                     range_max: float = 3.0, stamp_ns: int | None = None) -> None:
        """Publish a LaserScan; by default the beams are spread evenly round from -pi."""
        msg = self.LaserScan()
        msg.header.frame_id = self.scan_frame
        if stamp_ns is None:
            stamp_ns = self.probe.get_clock().now().nanoseconds
        msg.header.stamp.sec = stamp_ns // 1_000_000_000
        msg.header.stamp.nanosec = stamp_ns % 1_000_000_000
        msg.angle_min = float(angle_min)
        msg.angle_increment = float(2.0 * math.pi / max(len(ranges), 1)
                                    if angle_increment is None else angle_increment)
        msg.angle_max = msg.angle_min + msg.angle_increment * max(len(ranges) - 1, 0)
        msg.range_min, msg.range_max = float(range_min), float(range_max)
        msg.ranges = [float(r) for r in ranges]
        self.scan_pub.publish(msg)

    def stream(self, bearings: dict[str, float], seconds: float, rate: float = 20.0, *,
               widths: dict[str, float] | None = None,
               scan: Sequence[float] | None = None,
               scan_stamp_ns: Callable[[], int] | None = None) -> None:
        """Publish the same bearings (and widths, and scan) at ``rate`` for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            # The scan first: the command computed on the bearings' arrival uses it.
            if scan is not None:
                self.publish_scan(scan, stamp_ns=scan_stamp_ns() if scan_stamp_ns else None)
            self.publish(bearings, widths=widths)
            time.sleep(1.0 / rate)

    def call(self, service: str, timeout: float = 5.0) -> Any:
        future = self.clients[service].call_async(self.Trigger.Request())
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise AssertionError(f"service {service} did not answer in {timeout} s")
            time.sleep(0.005)
        return future.result()

    def set_parameters(self, **values: Any) -> list[Any]:
        """Set parameters through the node's /homing/set_parameters service."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        request = SetParameters.Request()
        request.parameters = [Parameter(k, value=v).to_parameter_msg()
                              for k, v in values.items()]
        return list(self.request(SetParameters, "/homing/set_parameters", request).results)

    def change_state(self, label: str) -> bool:
        """Drive the node's lifecycle (configure, activate, ...) as lifecycle_manager does."""
        from lifecycle_msgs.srv import ChangeState

        request = ChangeState.Request()
        request.transition.label = label
        return bool(self.request(ChangeState, "/homing/change_state", request).success)

    def lifecycle_state(self) -> str:
        """The node's lifecycle state label, asked through /homing/get_state."""
        from lifecycle_msgs.srv import GetState

        return str(self.request(GetState, "/homing/get_state",
                                GetState.Request()).current_state.label)

    def request(self, kind: Any, name: str, request: Any, timeout: float = 5.0) -> Any:
        """Call service ``name`` of type ``kind`` once and return its response."""
        client = self.probe.create_client(kind, name)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f"{name} not found"
            future = client.call_async(request)
            deadline = time.monotonic() + timeout
            while not future.done():
                assert time.monotonic() < deadline, f"{name} did not answer"
                time.sleep(0.005)
            return future.result()
        finally:
            self.probe.destroy_client(client)


@contextmanager
def harness(context: Any, tmp_path: Path, **kwargs: Any) -> Iterator[Harness]:
    # A short capture window keeps the tests quick (the node's default is 0.5 s).
    params = {"snapshot_dir": str(tmp_path / "snapshots"), "capture_window": 0.25}
    params.update(kwargs.pop("parameters", {}))
    h = Harness(context, params, **kwargs)
    try:
        yield h
    finally:
        h.close()


def command_ok(msg: Any, max_linear: float = 0.30, max_angular: float = 0.1) -> bool:
    """Finite and within the limits."""
    t = twist_of(msg)
    values = np.array([t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y,
                       t.angular.z])
    return bool(np.all(np.isfinite(values)) and math.hypot(t.linear.x, t.linear.y)
                <= max_linear + 1e-12 and abs(t.angular.z) <= max_angular + 1e-12
                and t.linear.z == 0.0 and t.angular.x == 0.0 and t.angular.y == 0.0)
