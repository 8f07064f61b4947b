"""``homing`` node: landmark bearings in, base commands out, plus the goal-snapshot services.

Thin by design, and the same core loop as the in-process experiment
(:func:`anglenav_ros.sim.episode.run_episode`): each JointState on ``bearings`` (name =
landmark id, position = bearing, effort = confidence, velocity = apparent angular width
or empty) goes to the hybrid automaton of Sec. IV
(:class:`anglenav_ros.nav.automaton.HybridAutomaton`), which turns it into a motion vector M.
With ``solid_landmarks`` (default) the automaton gets the widths and the landmarks seen
(``step_partial``): M is bent around near landmarks, and a single landmark hidden behind
a nearer, wider one is bridged instead of stopping the base.  Each command tick the range
guard (:mod:`anglenav_ros.nav.clearance`) bends M away from near returns of the latest
fresh ``scan`` (sensor_msgs/LaserScan, angles taken in the base frame), the command shaper
(:class:`anglenav_ros.nav.command_shaping.CommandShaper`) turns M into a limited (v, w),
and the result goes out on ``cmd_vel``.  A watchdog sends zero commands when the
bearings are stale, non-finite or lack a goal landmark that cannot be bridged (and, with
``require_scan``, when no fresh scan is at hand).
``capture_snapshot`` stores the current bearings (circular mean over a short window) as a
goal with :mod:`anglenav_ros.nav.snapshot_store`; ``start_homing`` / ``cancel_homing`` run it.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
import rclpy.utilities
from geometry_msgs.msg import Twist, TwistStamped
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState, LaserScan
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from anglenav_ros.common.errors import AnglenavError, ConfigError, SnapshotError
from anglenav_ros.nav.automaton import AutomatonConfig, Decision, HybridAutomaton, State
from anglenav_ros.nav.bearing_input import Observation, parse_joint_state, scan_problem
from anglenav_ros.nav.clearance import ClearanceConfig, keep_clear_motion, nearest_per_sector
from anglenav_ros.nav.command_shaping import BaseLimits, CommandShaper, ShaperGains, Velocity
from anglenav_ros.nav.snapshot import Snapshot
from anglenav_ros.nav.snapshot_store import (
    circular_mean,
    default_snapshot_dir,
    latest_snapshot,
    read_snapshot_file,
    save_snapshot,
    snapshot_path,
    validate_snapshot_name,
)

__all__ = ["HomingNode", "Observation", "main", "parse_joint_state", "scan_problem"]

ANY_LANDMARKS = "*"
WATCHDOG_PERIOD = 0.02  # s: how often staleness is checked, independent of the command rate
SHUTDOWN_ZEROS = 3


def _double(description: str, low: float, high: float, read_only: bool = False
            ) -> ParameterDescriptor:
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE, description=description, read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=low, to_value=high, step=0.0)])


def _integer(description: str, low: int, high: int) -> ParameterDescriptor:
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_INTEGER, description=description,
        integer_range=[IntegerRange(from_value=low, to_value=high, step=1)])


def _plain(kind: int, description: str, read_only: bool = False) -> ParameterDescriptor:
    return ParameterDescriptor(type=kind, description=description, read_only=read_only)


_DEFAULTS = AutomatonConfig()
_LIMITS = BaseLimits()
_GAINS = ShaperGains()
_CLEARANCE = ClearanceConfig()

#: name -> (default, descriptor).  Ranges are enforced by rclpy; the set callback checks
#: what a range cannot (names, combinations) and says why a value is refused.
PARAMETERS: dict[str, tuple[Any, ParameterDescriptor]] = {
    "rate": (10.0, _double("cmd_vel publishing rate, Hz (the B21 driver loop runs at 10 Hz)",
                           1.0, 100.0)),
    "bearings_timeout": (0.5, _double(
        "bearings older than this (s) stop the base: zero Twist, state lost", 0.05, 10.0)),
    "use_header_stamp": (True, _plain(
        ParameterType.PARAMETER_BOOL,
        "age bearings by their header stamp too (off: by arrival time only, for "
        "unsynchronised clocks)")),
    "stop_hold": (2.0, _double(
        "after a stop, keep sending zero commands for this long (s); the ROS 1 B21 driver "
        "may miss a single zero", 0.0, 60.0)),
    "stamped": (False, _plain(ParameterType.PARAMETER_BOOL,
                              "publish geometry_msgs/TwistStamped instead of Twist",
                              read_only=True)),
    "frame_id": ("base_link", _plain(ParameterType.PARAMETER_STRING,
                                     "header.frame_id of TwistStamped commands",
                                     read_only=True)),
    "holonomic": (False, _plain(ParameterType.PARAMETER_BOOL,
                                "omnidirectional base: follow M with linear.x and linear.y")),
    "max_linear": (_LIMITS.max_linear, _double(
        "largest linear speed, m/s (B21R: 0.30)", 0.001, 5.0)),
    "max_angular": (_LIMITS.max_angular, _double(
        "largest angular speed, rad/s (B21R: 0.1)", 0.001, 10.0)),
    "max_linear_accel": (_LIMITS.max_linear_accel, _double(
        "largest linear acceleration, m/s^2", 0.001, 50.0)),
    "max_angular_accel": (_LIMITS.max_angular_accel, _double(
        "largest angular acceleration, rad/s^2", 0.001, 100.0)),
    "k_linear": (_GAINS.k_linear, _double(
        "forward speed per rad of the largest |Delta theta|, m/s (slows down near the goal)",
        0.001, 100.0)),
    "k_angular": (_GAINS.k_angular, _double(
        "turn rate per rad of heading error toward M, 1/s", 0.001, 100.0)),
    "align_angle": (_GAINS.align_angle, _double(
        "heading error (rad) beyond which the base turns in place", 0.01, math.pi / 2)),
    "goal_tolerance": (_DEFAULTS.goal_tolerance, _double(
        "goal reached when every |Delta theta| is under this (rad); read at start_homing",
        1e-6, 0.5)),
    "reached_count": (_DEFAULTS.reached_count, _integer(
        "consecutive bearings messages under goal_tolerance to declare the goal reached; "
        "read at start_homing", 1, 1000)),
    "solid_landmarks": (True, _plain(
        ParameterType.PARAMETER_BOOL,
        "landmarks are solid: bend M around those that look wide (near; widths from the "
        "JointState velocity) and carry a single landmark hidden behind a nearer, wider "
        "one at the occluder's bearing instead of stopping; off: any missing goal landmark "
        "stops the base; read at start_homing")),
    "landmark_ids": (["L1", "L2", "L3"], _plain(
        ParameterType.PARAMETER_STRING_ARRAY,
        "landmark ids of a snapshot, in order (pairs are cyclic neighbours); ['*'] = the "
        "landmarks seen")),
    "min_confidence": (0.0, _double(
        "bearings with a confidence (JointState effort) under this count as unseen", 0.0, 1.0)),
    "snapshot_dir": ("", _plain(ParameterType.PARAMETER_STRING,
                                "directory of goal snapshots ('' = <ROS home>/anglenav_ros/"
                                "snapshots)")),
    "snapshot_name": ("snapshot", _plain(ParameterType.PARAMETER_STRING,
                                         "name under which capture_snapshot stores a goal")),
    "overwrite_snapshots": (False, _plain(ParameterType.PARAMETER_BOOL,
                                          "let capture_snapshot replace an existing file")),
    "goal": ("", _plain(ParameterType.PARAMETER_STRING,
                        "goal of start_homing: a snapshot name in snapshot_dir, or an absolute "
                        "path; '' = the last captured (or newest stored)")),
    "capture_window": (0.5, _double(
        "capture_snapshot averages the bearings of the last this many seconds", 0.0, 10.0)),
    "capture_max_spread": (0.2, _double(
        "capture refuses when a bearing's circular std over the window exceeds this (rad)",
        0.0, math.pi)),
    "scan_timeout": (0.5, _double(
        "scans (topic scan, angles in the base frame) older than this (s) are ignored by "
        "the range guard", 0.01, 10.0)),
    "clearance_start_range": (_CLEARANCE.start_range, _double(
        "range guard: returns nearer than this (m from the base centre) start bending M "
        "away", 0.01, 20.0)),
    "clearance_full_range": (_CLEARANCE.full_range, _double(
        "range guard: at this range (m) M keeps no component toward the return; must be "
        "under clearance_start_range", 0.01, 20.0)),
    "clearance_sectors": (_CLEARANCE.sectors, _integer(
        "range guard: the scan is reduced to the nearest return in each of this many "
        "sectors", 1, 3600)),
    "require_scan": (False, _plain(
        ParameterType.PARAMETER_BOOL,
        "homing without a fresh scan stops the base (state lost, 'no fresh scan'); off: "
        "no scan, no range guard")),
}


class HomingNode(Node):
    """The ``homing`` node (see the module docstring and the README tables)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("homing", **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        self._p = {name: self.get_parameter(name).value for name in PARAMETERS}
        problem = self._check(self._p)
        if problem:
            raise ConfigError(f"invalid parameters: {problem}")
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.shaper = CommandShaper(self._limits(self._p), self._gains(self._p),
                                    holonomic=bool(self._p["holonomic"]))
        self._clearance = self._clearance_config(self._p)
        self._stamped = bool(self._p["stamped"])
        msg_type = TwistStamped if self._stamped else Twist
        self._cmd_pub = self.create_publisher(msg_type, "cmd_vel", 10)
        # Transient local: a late subscriber gets the current state at once.  Depth 10
        # so that quick transitions (basic_uncertain -> basic_certain -> ...) all arrive.
        latched = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._state_pub = self.create_publisher(String, "homing_state", latched)
        self._error_pub = self.create_publisher(Float64, "homing_error", 10)
        sensor = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
        self.create_subscription(JointState, "bearings", self._on_bearings, sensor)
        self.create_subscription(LaserScan, "scan", self._on_scan, sensor)
        self.create_service(Trigger, "capture_snapshot", self._on_capture)
        self.create_service(Trigger, "start_homing", self._on_start)
        self.create_service(Trigger, "cancel_homing", self._on_cancel)

        self._samples: deque[tuple[int, dict[str, float]]] = deque()
        self._last_good_ns: int | None = None  # arrival (node clock) of the last valid msg
        self._last_stamp_ns = 0  # header stamp of that message (0 = none)
        self._bad_messages = 0
        self._automaton: HybridAutomaton | None = None
        self._solid = True  # solid_landmarks of the current homing run
        # Last valid scan: arrival (node clock), header stamp, beam angles, ranges, limits.
        self._scan: tuple[int, int, np.ndarray, np.ndarray, float, float] | None = None
        self._bad_scans = 0
        self._goal_path: Path | None = None
        self._decision: Decision | None = None
        self._lost_reason = ""
        self._state = State.IDLE.value
        self._last_captured: Path | None = None
        self._stop_until_ns = 0
        self._homing_started_ns = 0
        self._command_timer = self.create_timer(1.0 / float(self._p["rate"]), self._on_tick)
        self.create_timer(WATCHDOG_PERIOD, self._on_watchdog)
        self._publish_state()
        self.get_logger().info(
            f"homing ready: cmd_vel {'TwistStamped' if self._stamped else 'Twist'} at "
            f"{self._p['rate']:g} Hz, limits {self._p['max_linear']:g} m/s "
            f"{self._p['max_angular']:g} rad/s, snapshots in {self.snapshot_dir}")

    # ------------------------------------------------------------------ parameters

    @staticmethod
    def _limits(p: dict[str, Any]) -> BaseLimits:
        return BaseLimits(float(p["max_linear"]), float(p["max_angular"]),
                          float(p["max_linear_accel"]), float(p["max_angular_accel"]))

    @staticmethod
    def _gains(p: dict[str, Any]) -> ShaperGains:
        return ShaperGains(k_linear=float(p["k_linear"]), k_angular=float(p["k_angular"]),
                           align_angle=float(p["align_angle"]))

    @staticmethod
    def _clearance_config(p: dict[str, Any]) -> ClearanceConfig:
        return ClearanceConfig(start_range=float(p["clearance_start_range"]),
                               full_range=float(p["clearance_full_range"]),
                               sectors=int(p["clearance_sectors"]))

    @staticmethod
    def _automaton_config(p: dict[str, Any]) -> AutomatonConfig:
        return AutomatonConfig(goal_tolerance=float(p["goal_tolerance"]),
                               reached_count=int(p["reached_count"]),
                               bridge_occlusion=bool(p["solid_landmarks"]))

    def _check(self, p: dict[str, Any]) -> str:
        """Return why the parameter set ``p`` is unusable, or '' when it is fine."""
        for name, value in p.items():
            if isinstance(value, float) and not math.isfinite(value):
                return f"parameter {name} must be finite, got {value!r}"
        try:
            self._limits(p)
            self._gains(p)
            self._automaton_config(p)
            self._clearance_config(p)
            validate_snapshot_name(str(p["snapshot_name"]))
        except AnglenavError as exc:
            return str(exc)
        ids = list(p["landmark_ids"])
        if ids != [ANY_LANDMARKS]:
            if len(ids) < 3 or len(set(ids)) != len(ids) or not all(ids):
                return (f"parameter landmark_ids must hold at least 3 distinct non-empty ids "
                        f"(or ['*']), got {ids!r}")
        goal = str(p["goal"])
        if goal and not Path(goal).is_absolute():
            try:
                validate_snapshot_name(goal)
            except ConfigError as exc:
                return f"parameter goal: {exc} (use a name in snapshot_dir or an absolute path)"
        return ""

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        proposed = dict(self._p)
        for param in params:
            if param.name in PARAMETERS:
                proposed[param.name] = param.value
        problem = self._check(proposed)
        if problem:
            self.get_logger().warning(f"parameter change refused: {problem}")
            return SetParametersResult(successful=False, reason=problem)
        old_rate = self._p["rate"]
        self._p = proposed
        self.shaper.limits = self._limits(proposed)
        self.shaper.gains = self._gains(proposed)
        self._clearance = self._clearance_config(proposed)
        if bool(proposed["holonomic"]) != self.shaper.holonomic:
            self.shaper.holonomic = bool(proposed["holonomic"])
            self.shaper.reset()
        if proposed["rate"] != old_rate:
            self._command_timer.cancel()
            self.destroy_timer(self._command_timer)
            self._command_timer = self.create_timer(1.0 / float(proposed["rate"]),
                                                    self._on_tick)
        return SetParametersResult(successful=True)

    @property
    def snapshot_dir(self) -> Path:
        """Directory of goal snapshots (parameter ``snapshot_dir``, else under ROS home)."""
        configured = str(self._p["snapshot_dir"])
        return Path(configured).expanduser() if configured else default_snapshot_dir()

    @property
    def state(self) -> str:
        """The published homing state."""
        return self._state

    # ------------------------------------------------------------------ bearings

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _fresh(self, now_ns: int) -> tuple[bool, str]:
        """Whether the last valid bearings are recent enough to drive on, and why not."""
        if self._last_good_ns is None:
            return False, "no bearings received"
        timeout_ns = int(float(self._p["bearings_timeout"]) * 1e9)
        age = now_ns - self._last_good_ns
        if age < -timeout_ns:  # simulated time restarted, a bag looped
            return False, f"the clock jumped back {-age / 1e9:.2f} s"
        if self._p["use_header_stamp"] and self._last_stamp_ns:
            age = max(age, now_ns - self._last_stamp_ns)
        if age > timeout_ns:
            return False, f"bearings are stale ({age / 1e9:.2f} s old)"
        return True, ""

    def _on_bearings(self, msg: JointState) -> None:
        now = self._now_ns()
        obs = parse_joint_state(msg.name, msg.position, msg.effort,
                                float(self._p["min_confidence"]), msg.velocity)
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        timeout_ns = int(float(self._p["bearings_timeout"]) * 1e9)
        if not obs.problem and self._p["use_header_stamp"] and stamp:
            hint = "; if the clocks differ, set use_header_stamp false"
            if stamp > now + timeout_ns:
                obs = Observation({}, f"header stamp {stamp / 1e9:.3f} s is in the future "
                                      f"(now {now / 1e9:.3f} s){hint}")
            elif now - stamp > timeout_ns:
                obs = Observation({}, f"header stamp is {(now - stamp) / 1e9:.2f} s old"
                                      f"{hint}")
        if obs.problem:
            self._bad_messages += 1
            self.get_logger().warning(f"bearings refused: {obs.problem}",
                                      throttle_duration_sec=1.0)
            if self._automaton is not None:
                self._go_lost(f"bad bearings: {obs.problem}")
            return
        self._last_good_ns = now
        self._last_stamp_ns = stamp
        self._samples.append((now, obs.bearings))
        horizon = now - int(float(self._p["capture_window"]) * 1e9)
        while len(self._samples) > 1 and self._samples[0][0] < horizon:
            self._samples.popleft()
        if self._automaton is None:
            return
        goal = self._automaton.goal
        missing = [k for k in goal.ids if k not in obs.bearings]
        if missing and not self._solid:
            self._go_lost(f"goal landmark(s) {missing} not in the bearings")
            return
        try:
            if self._solid:
                # Keep-out around near landmarks; a single hidden landmark is bridged.
                decision = self._automaton.step_partial(obs.bearings, obs.widths)
            else:
                current = Snapshot.from_mapping({k: obs.bearings[k] for k in goal.ids},
                                                goal.ids)
                decision = self._automaton.step(current)
        except (AnglenavError, ValueError) as exc:  # never expected: validated above
            self._go_lost(f"bearings unusable: {exc}")
            return
        if decision.state == State.LOST:
            self._go_lost(f"goal landmark(s) {missing} not in the bearings" if missing
                          else "the automaton is lost")
            return
        if decision.extras.get("occluded"):
            self.get_logger().info(
                f"goal landmark(s) {missing} hidden behind a nearer landmark: carried at "
                "its bearing", throttle_duration_sec=2.0)
        no_scan = self._scan_problem(now)
        if no_scan and decision.state != State.REACHED:
            self._go_lost(no_scan)
            return
        if not (np.all(np.isfinite(decision.motion)) and decision.motion.shape == (2,)):
            self._go_lost(f"automaton gave a non-finite motion {decision.motion}")
            return
        if self._lost_reason:
            self.get_logger().info(f"bearings usable again (was: {self._lost_reason}); "
                                   "resuming")
            self._lost_reason = ""
        self._decision = decision
        if math.isfinite(decision.error):
            self._error_pub.publish(Float64(data=float(decision.error)))
        if decision.state == State.REACHED:
            self._finish_reached(decision)
        else:
            self._set_state(decision.state.value)

    # ------------------------------------------------------------------ scan

    def _on_scan(self, msg: LaserScan) -> None:
        """Keep the latest valid scan; a malformed one is dropped with a warning."""
        now = self._now_ns()
        problem = scan_problem(msg)
        if problem:
            self._bad_scans += 1
            self.get_logger().warning(f"scan dropped: {problem}", throttle_duration_sec=1.0)
            return
        ranges = np.asarray(msg.ranges, dtype=float)
        angles = float(msg.angle_min) + np.arange(ranges.size) * float(msg.angle_increment)
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        self._scan = (now, stamp, angles, ranges, float(msg.range_min), float(msg.range_max))

    def _scan_age_problem(self, now_ns: int) -> str:
        """Why the last scan cannot guard the base now ('' when it can)."""
        if self._scan is None:
            return "no scan received"
        arrival, stamp = self._scan[0], self._scan[1]
        timeout_ns = int(float(self._p["scan_timeout"]) * 1e9)
        age = now_ns - arrival
        if self._p["use_header_stamp"] and stamp:
            if stamp > now_ns + timeout_ns:
                return f"scan stamp {stamp / 1e9:.3f} s is in the future"
            age = max(age, now_ns - stamp)
        if abs(age) > timeout_ns:
            return f"last scan {age / 1e9:.2f} s old"
        return ""

    def _scan_problem(self, now_ns: int) -> str:
        """With ``require_scan``: why homing must stop for want of a scan ('' = fine)."""
        if not self._p["require_scan"]:
            return ""
        why = self._scan_age_problem(now_ns)
        return f"no fresh scan ({why})" if why else ""

    def _guard(self, motion: np.ndarray, now_ns: int) -> np.ndarray:
        """Range guard: bend M away from near returns of a fresh scan (else M as is)."""
        if self._scan is None or self._scan_age_problem(now_ns):
            return motion
        _, _, angles, ranges, range_min, range_max = self._scan
        cfg = self._clearance
        bearings, nearest = nearest_per_sector(angles, ranges, cfg.sectors, range_min,
                                               range_max)
        guarded = keep_clear_motion(motion, bearings, nearest, cfg)
        if not np.all(np.isfinite(guarded)):  # never expected: keep the base still
            self.get_logger().error(f"range guard gave {guarded}; sending zero",
                                    throttle_duration_sec=1.0)
            return np.zeros(2)
        return guarded

    def _go_lost(self, reason: str) -> None:
        """Stop at once and wait for good bearings (the automaton keeps its state)."""
        if self._automaton is None:
            return
        if not self._lost_reason:
            self.get_logger().warning(f"lost: {reason}; base stopped until bearings return")
        self._lost_reason = reason
        self._automaton.step(None)
        self._decision = None
        self.shaper.reset()
        self._publish_velocity(Velocity())
        self._set_state(State.LOST.value)

    def _finish_reached(self, decision: Decision) -> None:
        elapsed = (self._now_ns() - self._homing_started_ns) / 1e9
        self.get_logger().info(
            f"goal reached: final error {decision.error:.6f} rad "
            f"({math.degrees(decision.error):.4f} deg) after {elapsed:.1f} s, "
            f"states {[s.value for s in self._automaton.history] if self._automaton else []}")
        self._stop(State.REACHED.value)

    def _stop(self, state: str) -> None:
        self._automaton = None
        self._decision = None
        self._lost_reason = ""
        self.shaper.reset()
        self._stop_until_ns = self._now_ns() + int(float(self._p["stop_hold"]) * 1e9)
        self._publish_velocity(Velocity())
        self._set_state(state)

    # ------------------------------------------------------------------ timers

    def _on_watchdog(self) -> None:
        if self._automaton is None or self._lost_reason:
            return
        now = self._now_ns()
        fresh, why = self._fresh(now)
        if not fresh:
            self._go_lost(why)
            return
        why = self._scan_problem(now)
        if why:
            self._go_lost(why)

    def _on_tick(self) -> None:
        now = self._now_ns()
        if self._automaton is not None:
            fresh, why = self._fresh(now)
            if fresh:
                why = self._scan_problem(now)
            if why and not self._lost_reason:
                self._go_lost(why)
            if self._lost_reason or self._decision is None:
                self.shaper.reset()
                self._publish_velocity(Velocity())
            else:
                period = 1.0 / float(self._p["rate"])
                decision = self._decision
                motion = self._guard(decision.motion, now)
                self._publish_velocity(self.shaper.step(motion, period, decision.error))
        elif now < self._stop_until_ns:
            self._publish_velocity(Velocity())
        self._publish_state()

    def _publish_velocity(self, command: Velocity) -> None:
        lim = self.shaper.limits
        values = (command.vx, command.vy, command.wz)
        if not all(math.isfinite(v) for v in values) or math.hypot(command.vx, command.vy) \
                > lim.max_linear or abs(command.wz) > lim.max_angular:
            self.get_logger().error(f"refusing to publish command {command}: sending zero")
            command = Velocity()
        twist = Twist()
        twist.linear.x = float(command.vx)
        twist.linear.y = float(command.vy)
        twist.angular.z = float(command.wz)
        if self._stamped:
            msg = TwistStamped()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = str(self._p["frame_id"])
            msg.twist = twist
            self._cmd_pub.publish(msg)
        else:
            self._cmd_pub.publish(twist)

    def _set_state(self, state: str) -> None:
        if state != self._state:
            self.get_logger().info(f"state {self._state} -> {state}")
            self._state = state
            self._publish_state()

    def _publish_state(self) -> None:
        self._state_pub.publish(String(data=self._state))

    # ------------------------------------------------------------------ services

    def _capture_ids(self, latest: dict[str, float]) -> list[str]:
        ids = list(self._p["landmark_ids"])
        if ids != [ANY_LANDMARKS]:
            return ids
        seen: list[str] = list(latest)
        for _, sample in self._samples:
            seen += [k for k in sample if k not in seen]
        return seen

    def _on_capture(self, request: Trigger.Request, response: Trigger.Response
                    ) -> Trigger.Response:
        response.success = False
        now = self._now_ns()
        fresh, why = self._fresh(now)
        if not fresh:
            response.message = f"capture refused: {why} on {self._topic('bearings')}"
            return self._answer("capture_snapshot", response)
        latest = self._samples[-1][1]
        ids = self._capture_ids(latest)
        missing = [k for k in ids if k not in latest]
        if missing:
            response.message = (f"capture refused: landmark(s) {missing} missing from the "
                                f"current bearings (seen: {sorted(latest)})")
            return self._answer("capture_snapshot", response)
        if len(ids) < 3:
            response.message = (f"capture refused: a snapshot needs at least 3 landmarks, "
                                f"seen only {ids}")
            return self._answer("capture_snapshot", response)
        horizon = now - int(float(self._p["capture_window"]) * 1e9)
        window = [(t, s) for t, s in self._samples
                  if t >= horizon and all(k in s for k in ids)] or [self._samples[-1]]
        try:
            mean = circular_mean([s for _, s in window], ids)
            worst = max(mean.spread, key=lambda k: mean.spread[k])
            if mean.spread[worst] > float(self._p["capture_max_spread"]):
                raise SnapshotError(
                    f"bearing of {worst} varied by {mean.spread[worst]:.3f} rad over the "
                    f"window (capture_max_spread {self._p['capture_max_spread']:g})")
            snap = Snapshot.from_mapping(mean.bearings, ids)
            path = snapshot_path(self.snapshot_dir, str(self._p["snapshot_name"]))
            span = (window[-1][0] - window[0][0]) / 1e9
            save_snapshot(path, snap, source=f"capture_snapshot service of "
                          f"{self.get_fully_qualified_name()} from "
                          f"{self._topic('bearings')}",
                          stamp=time.time(), overwrite=bool(self._p["overwrite_snapshots"]),
                          extra={"samples": mean.samples, "window_s": round(span, 3),
                                 "max_spread_rad": round(mean.spread[worst], 6),
                                 "ros_time_ns": now})
        except AnglenavError as exc:
            response.message = f"capture refused: {exc}"
            return self._answer("capture_snapshot", response)
        self._last_captured = path
        response.success = True
        response.message = (f"saved snapshot '{path.stem}' to {path} ({', '.join(ids)}; "
                            f"{mean.samples} samples over {span:.2f} s)")
        return self._answer("capture_snapshot", response)

    def _resolve_goal(self) -> Path:
        goal = str(self._p["goal"])
        if goal:
            if Path(goal).is_absolute():
                return Path(goal)
            return snapshot_path(self.snapshot_dir, goal)
        if self._last_captured is not None:
            return self._last_captured
        newest = latest_snapshot(self.snapshot_dir)
        if newest is None:
            raise ConfigError(f"no goal: capture a snapshot first or set parameter goal "
                              f"(no snapshot in {self.snapshot_dir})")
        return newest

    def _on_start(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        response.success = False
        ids = list(self._p["landmark_ids"])
        try:
            path = self._resolve_goal()
            stored = read_snapshot_file(path, None if ids == [ANY_LANDMARKS] else ids)
            config = self._automaton_config(self._p)
            automaton = HybridAutomaton(stored.snapshot, config)
        except AnglenavError as exc:
            response.message = f"start refused: {exc}"
            return self._answer("start_homing", response)
        restarted = self._automaton is not None
        self._automaton = automaton
        self._solid = bool(self._p["solid_landmarks"])
        self._goal_path = path
        self._decision = None
        self._lost_reason = ""
        self.shaper.reset()
        self._homing_started_ns = self._now_ns()
        self._set_state(automaton.state.value)
        fresh, why = self._fresh(self._now_ns())
        response.success = True
        response.message = (f"{'restarted' if restarted else 'started'} homing to "
                            f"'{stored.name}' ({path})"
                            + ("" if fresh else f"; waiting for bearings: {why}"))
        return self._answer("start_homing", response)

    def _on_cancel(self, request: Trigger.Request, response: Trigger.Response
                   ) -> Trigger.Response:
        was = self._automaton is not None
        self._stop(State.IDLE.value)
        response.success = True
        response.message = "homing cancelled, base stopped" if was else \
            "not homing; zero command sent"
        return self._answer("cancel_homing", response)

    def _answer(self, service: str, response: Trigger.Response) -> Trigger.Response:
        # rclpy ties one severity to each logging call site: two calls, not one.
        if response.success:
            self.get_logger().info(f"{service}: {response.message}")
        else:
            self.get_logger().warning(f"{service}: {response.message}")
        return response

    def _topic(self, name: str) -> str:
        return self.resolve_topic_name(name)

    # ------------------------------------------------------------------ shutdown

    def send_shutdown_zeros(self) -> None:
        """Publish a few zero commands (called on shutdown, before the node is destroyed)."""
        for _ in range(SHUTDOWN_ZEROS):
            self._publish_velocity(Velocity())
        self._automaton = None


def _raise_keyboard_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _parser() -> argparse.ArgumentParser:
    lines = [f"  {name} (default {default!r}): {descriptor.description}"
             for name, (default, descriptor) in PARAMETERS.items()]
    return argparse.ArgumentParser(
        prog="homing",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Angle-based homing (Bekris, Argyros, Kavraki): bearings "
                    "(sensor_msgs/JointState; velocity = apparent landmark widths) and "
                    "optionally scan (sensor_msgs/LaserScan, base frame) in, cmd_vel "
                    "(Twist/TwistStamped) out.\n"
                    "Services (std_srvs/Trigger): capture_snapshot, start_homing, "
                    "cancel_homing.\nTopics out: homing_state (String), homing_error "
                    "(Float64).",
        epilog="parameters (--ros-args -p name:=value, or --params-file "
               "config/homing.yaml):\n" + "\n".join(lines)
               + "\n\nexample: ros2 run anglenav_ros homing --ros-args -r "
                 "cmd_vel:=/b21/cmd_vel")


def main(args: list[str] | None = None) -> int:
    """Run the homing node until Ctrl-C / SIGTERM; a zero command is the last word."""
    argv = list(sys.argv if args is None else args)
    _parser().parse_args(rclpy.utilities.remove_ros_args(argv)[1:])  # --help, typos
    # Our own signal handling keeps the context alive long enough to stop the base.
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _raise_keyboard_interrupt)
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    node: HomingNode | None = None
    status = 0
    try:
        node = HomingNode()
        # spin_once with a timeout, not spin(): under use_sim_time with /clock stopped
        # the wait would block in C forever and SIGINT/SIGTERM would never be handled.
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f"homing: {exc}", flush=True)
        status = 2
    finally:
        if node is not None:
            try:
                if rclpy.ok():
                    node.send_shutdown_zeros()
                    time.sleep(0.05)  # let DDS deliver them before the writer goes away
            except Exception:  # noqa: BLE001 - best effort while shutting down
                pass
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    raise SystemExit(main())
