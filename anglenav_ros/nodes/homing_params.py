"""The ``homing`` node's parameters: one table of defaults, descriptors and checks.

The defaults here are the tuned values that ``config/homing.yaml`` lists too (a test
fails when the two drift apart), so ``ros2 run anglenav_ros homing`` with no
parameters file homes as well as the packaged configuration.  Where the node's tuning
differs from the ROS-free core's dataclass defaults (goal tolerance, forward gain), the
node's value is set here, and the core's stay as the reachability study uses them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)

from anglenav_ros.common.errors import AnglenavError, ConfigError
from anglenav_ros.nav.automaton import AutomatonConfig
from anglenav_ros.nav.clearance import ClearanceConfig
from anglenav_ros.nav.command_shaping import BaseLimits, ShaperGains
from anglenav_ros.nav.snapshot_store import default_snapshot_dir, validate_snapshot_name

__all__ = ["ANY_LANDMARKS", "PARAMETERS", "READ_ONLY", "automaton_config", "check",
           "clearance_config", "gains", "goal_directory", "hard_limits", "snapshot_directory",
           "tuned_limits"]

ANY_LANDMARKS = "*"
#: Goal test of the node: every |Delta theta| under 0.03 deg.  The experiment with the
#: real tracker ends < 1 cm off at this, 3-6 cm at the core's 0.3 deg.
GOAL_TOLERANCE = math.radians(0.03)
#: Forward gain of the node: takes a third off the time to the far goals B and E.
K_LINEAR = 3.0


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


_BOOL, _STRING = ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_STRING
_B21R = BaseLimits()
_GAINS = ShaperGains()
_AUTOMATON = AutomatonConfig()
_CLEARANCE = ClearanceConfig()

#: name -> (default, descriptor).  Ranges are enforced by rclpy; :func:`check` tests what
#: a range cannot (names, combinations) and says why a value is refused.  Read-only
#: parameters are fixed at start-up (``--ros-args -p`` or ``--params-file``).
PARAMETERS: dict[str, tuple[Any, ParameterDescriptor]] = {
    "autostart": (True, _plain(
        _BOOL, "configure and activate at start-up (false: wait for the lifecycle "
        "services, as Nav2's lifecycle_manager drives a node)", read_only=True)),
    "rate": (10.0, _double(
        "ceiling of the cmd_vel rate, Hz: a command goes out when fresh bearings arrive, "
        "at most this often; without fresh bearings the last is repeated after 1.5 "
        "periods (the B21 driver loop runs at 10 Hz)", 1.0, 100.0)),
    "bearings_timeout": (0.5, _double(
        "bearings older than this (s) stop the base: zero Twist, state lost", 0.05, 10.0)),
    "use_header_stamp": (True, _plain(
        _BOOL, "age bearings by their header stamp too (off: by arrival time only, for "
        "unsynchronised clocks)")),
    "stop_hold": (2.0, _double(
        "after a stop (reached, cancelled, lost), keep sending zero commands for this "
        "long (s), then go silent so a mux behind the node can hand over", 0.0, 60.0)),
    "stamped": (False, _plain(_BOOL, "publish geometry_msgs/TwistStamped instead of Twist",
                              read_only=True)),
    "base_frame": ("base_link", _plain(
        _STRING, "the robot's base frame (REP 105): header.frame_id of TwistStamped; "
        "scans in any other frame are refused", read_only=True)),
    "holonomic": (False, _plain(
        _BOOL, "omnidirectional base: follow M with linear.x and linear.y",
        read_only=True)),
    "base_max_linear": (_B21R.max_linear, _double(
        "hard limit of the base's linear speed, m/s (B21R: 0.30): no command exceeds it",
        0.001, 5.0, read_only=True)),
    "base_max_angular": (_B21R.max_angular, _double(
        "hard limit of the base's angular speed, rad/s (B21R: 0.1)", 0.001, 10.0,
        read_only=True)),
    "base_max_linear_accel": (_B21R.max_linear_accel, _double(
        "hard limit of the base's linear acceleration, m/s^2", 0.001, 50.0,
        read_only=True)),
    "base_max_angular_accel": (_B21R.max_angular_accel, _double(
        "hard limit of the base's angular acceleration, rad/s^2", 0.001, 100.0,
        read_only=True)),
    "max_linear": (_B21R.max_linear, _double(
        "linear speed limit, m/s, tunable at run time; in force: the lower of this and "
        "base_max_linear", 0.001, 5.0)),
    "max_angular": (_B21R.max_angular, _double(
        "angular speed limit, rad/s; in force: the lower of this and base_max_angular",
        0.001, 10.0)),
    "max_linear_accel": (_B21R.max_linear_accel, _double(
        "linear acceleration limit, m/s^2; in force: the lower of this and "
        "base_max_linear_accel", 0.001, 50.0)),
    "max_angular_accel": (_B21R.max_angular_accel, _double(
        "angular acceleration limit, rad/s^2; in force: the lower of this and "
        "base_max_angular_accel", 0.001, 100.0)),
    "k_linear": (K_LINEAR, _double(
        "forward speed per rad of the largest |Delta theta|, m/s (slows down near the goal)",
        0.001, 100.0)),
    "k_angular": (_GAINS.k_angular, _double(
        "turn rate per rad of heading error toward M, 1/s", 0.001, 100.0)),
    "align_angle": (_GAINS.align_angle, _double(
        "heading error (rad) beyond which the base turns in place", 0.01, math.pi / 2)),
    "goal_tolerance": (GOAL_TOLERANCE, _double(
        "goal reached when every |Delta theta| is under this (rad; 0.03 deg); read at "
        "start_homing", 1e-6, 0.5)),
    "reached_count": (_AUTOMATON.reached_count, _integer(
        "consecutive bearings messages under goal_tolerance to declare the goal reached; "
        "read at start_homing", 1, 1000)),
    "solid_landmarks": (True, _plain(
        _BOOL, "landmarks are solid: bend M around those that look wide (near; widths from "
        "the JointState velocity) and carry a single landmark hidden behind a nearer, "
        "wider one at the occluder's bearing instead of stopping; off: any missing goal "
        "landmark stops the base; read at start_homing (and at capture_snapshot: a "
        "landmark seen going behind a nearer one is recorded bridged)")),
    "landmark_ids": (["L1", "L2", "L3"], _plain(
        ParameterType.PARAMETER_STRING_ARRAY,
        "landmark ids of a snapshot, in order (pairs are cyclic neighbours); ['*'] = the "
        "landmarks seen")),
    "min_confidence": (0.2, _double(
        "bearings with a confidence (JointState effort) under this count as unseen (0.2 "
        "drops the tracker's reports of other objects on real frames, docs/camera_setup.md)",
        0.0, 1.0)),
    "snapshot_dir": ("", _plain(
        _STRING, "directory of goal snapshots ('' = <ROS home>/anglenav_ros/snapshots); "
        "capture_snapshot writes only here", read_only=True)),
    "goal_dir": ("", _plain(
        _STRING, "directory start_homing reads goals from ('' = snapshot_dir)",
        read_only=True)),
    "snapshot_name": ("snapshot", _plain(
        _STRING, "name (not a path) under which capture_snapshot stores a goal in "
        "snapshot_dir")),
    "overwrite_snapshots": (False, _plain(
        _BOOL, "let capture_snapshot replace an existing file", read_only=True)),
    "goal": ("", _plain(
        _STRING, "goal of start_homing: a snapshot name (not a path) in goal_dir; '' = the "
        "last captured (or newest stored)")),
    "capture_window": (0.5, _double(
        "capture_snapshot averages the bearings of the last this many seconds", 0.0, 10.0)),
    "capture_max_spread": (0.2, _double(
        "capture refuses when a bearing's circular std over the window exceeds this (rad)",
        0.0, math.pi)),
    "scan_timeout": (0.5, _double(
        "scans (topic scan, in base_frame) older than this (s) are ignored by the range "
        "guard", 0.01, 10.0)),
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
        _BOOL, "homing without a fresh scan stops the base (state lost, 'no fresh scan'); "
        "off: no scan, no range guard")),
    "diagnostic_updater.period": (1.0, _double(
        "seconds between /diagnostics messages (node clock)", 0.05, 60.0)),
}

READ_ONLY = frozenset(name for name, (_, d) in PARAMETERS.items() if d.read_only)


def hard_limits(p: dict[str, Any]) -> BaseLimits:
    """The base's hard limits (read-only parameters)."""
    return BaseLimits(float(p["base_max_linear"]), float(p["base_max_angular"]),
                      float(p["base_max_linear_accel"]), float(p["base_max_angular_accel"]))


def tuned_limits(p: dict[str, Any]) -> BaseLimits:
    """The limits in force: the run-time ones, each capped by its hard limit."""
    return BaseLimits(float(p["max_linear"]), float(p["max_angular"]),
                      float(p["max_linear_accel"]),
                      float(p["max_angular_accel"])).within(hard_limits(p))


def gains(p: dict[str, Any]) -> ShaperGains:
    """The command shaper's gains."""
    return ShaperGains(k_linear=float(p["k_linear"]), k_angular=float(p["k_angular"]),
                       align_angle=float(p["align_angle"]))


def clearance_config(p: dict[str, Any]) -> ClearanceConfig:
    """The range guard's settings."""
    return ClearanceConfig(start_range=float(p["clearance_start_range"]),
                           full_range=float(p["clearance_full_range"]),
                           sectors=int(p["clearance_sectors"]))


def automaton_config(p: dict[str, Any]) -> AutomatonConfig:
    """The automaton's settings for a homing run (core defaults for the rest)."""
    return AutomatonConfig(goal_tolerance=float(p["goal_tolerance"]),
                           reached_count=int(p["reached_count"]),
                           bridge_occlusion=bool(p["solid_landmarks"]))


def snapshot_directory(p: dict[str, Any]) -> Path:
    """Where captures go (``snapshot_dir``, else under ROS home)."""
    configured = str(p["snapshot_dir"])
    return Path(configured).expanduser() if configured else default_snapshot_dir()


def goal_directory(p: dict[str, Any]) -> Path:
    """Where goals are read from (``goal_dir``, else the snapshot directory)."""
    configured = str(p["goal_dir"])
    return Path(configured).expanduser() if configured else snapshot_directory(p)


def check(p: dict[str, Any]) -> str:
    """Return why the parameter set ``p`` is unusable, or '' when it is fine."""
    for name, value in p.items():
        if isinstance(value, float) and not math.isfinite(value):
            return f"parameter {name} must be finite, got {value!r}"
    try:
        hard_limits(p)
        tuned_limits(p)
        gains(p)
        automaton_config(p)
        clearance_config(p)
        validate_snapshot_name(str(p["snapshot_name"]))
    except AnglenavError as exc:
        return str(exc)
    ids = list(p["landmark_ids"])
    if ids != [ANY_LANDMARKS]:
        if len(ids) < 3 or len(set(ids)) != len(ids) or not all(ids):
            return (f"parameter landmark_ids must hold at least 3 distinct non-empty ids "
                    f"(or ['*']), got {ids!r}")
    goal = str(p["goal"])
    if goal:
        try:
            validate_snapshot_name(goal)
        except ConfigError as exc:
            return (f"parameter goal: {exc} (a name in goal_dir, never a path; to read "
                    "goals elsewhere, set goal_dir at start-up)")
    if not str(p["base_frame"]).strip("/"):
        return "parameter base_frame must not be empty"
    return ""
