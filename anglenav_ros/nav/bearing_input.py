"""Checks of the homing node's inputs, message-free: landmark bearings and range scans.

The node hands over the fields of a ``sensor_msgs/JointState`` (name = landmark id,
position = bearing, effort = confidence, velocity = apparent angular width) and of a
``sensor_msgs/LaserScan`` (any object with the LaserScan field names); nothing here
imports ROS, so the rules are tested and reused without a middleware.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["MAX_SCAN_BEAMS", "Observation", "frame_problem", "parse_joint_state",
           "scan_problem"]

MAX_SCAN_BEAMS = 100_000  # a longer LaserScan is taken as malformed


@dataclass(frozen=True)
class Observation:
    """One bearings message: ``bearings`` {id: rad} when valid, else ``problem`` says why.

    ``widths`` {id: rad}: apparent angular width of each landmark in ``bearings`` (NaN =
    unknown); empty when the publisher sent none.
    """

    bearings: dict[str, float]
    problem: str = ""
    widths: dict[str, float] = field(default_factory=dict)


def parse_joint_state(names: Sequence[str], positions: Sequence[float],
                      efforts: Sequence[float], min_confidence: float = 0.0,
                      widths: Sequence[float] = ()) -> Observation:
    """Turn JointState fields into an Observation (name = landmark id, position = bearing).

    ``efforts`` are the confidences (JointState effort), ``widths`` the apparent angular
    widths (JointState velocity), each as long as ``names`` or empty.  The whole message
    is refused (``problem`` set) when its lengths disagree, a name is empty or repeated,
    or any bearing or confidence is not finite: a message that is wrong in one place is
    not trusted in another.  Landmarks whose confidence is under ``min_confidence`` are
    left out, as an unseen landmark is.  Empty ``widths`` means unknown widths; a
    non-finite or negative width makes that landmark's width unknown (NaN) without
    refusing the message: widths only steer the keep-out.
    """
    names = list(names)
    positions = list(positions)
    efforts = list(efforts)
    widths = list(widths)
    if len(positions) != len(names):
        return Observation({}, f"{len(names)} names but {len(positions)} positions")
    if efforts and len(efforts) != len(names):
        return Observation({}, f"{len(names)} names but {len(efforts)} efforts")
    if widths and len(widths) != len(names):
        return Observation({}, f"{len(names)} names but {len(widths)} widths (velocity)")
    if any(not name for name in names):
        return Observation({}, "empty landmark name")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        return Observation({}, f"duplicate landmark names {dup}")
    bad = [n for n, p in zip(names, positions) if not math.isfinite(p)]
    if bad:
        return Observation({}, f"non-finite bearing for {bad}")
    if efforts and not all(math.isfinite(e) for e in efforts):
        return Observation({}, "non-finite confidence (effort)")
    keep = [k for k in range(len(names)) if not efforts or efforts[k] >= min_confidence]
    bearings = {names[k]: float(positions[k]) for k in keep}
    known = {names[k]: float(widths[k]) for k in keep} if widths else {}
    return Observation(bearings, widths={n: w if math.isfinite(w) and w >= 0.0 else math.nan
                                         for n, w in known.items()})


def scan_problem(msg: Any) -> str:
    """Why a LaserScan cannot be used ('' when it can): geometry and limits checked.

    Beam i points at ``angle_min + i * angle_increment`` in the scan's frame, which the
    node requires to be the base frame (x ahead, CCW; see :func:`frame_problem`).
    Single readings that are NaN, inf or outside [range_min, range_max] are "no return"
    and left to the guard to skip.
    """
    n = len(msg.ranges)
    if n == 0:
        return "no ranges"
    if n > MAX_SCAN_BEAMS:
        return f"{n} ranges (more than {MAX_SCAN_BEAMS})"
    values = {"angle_min": msg.angle_min, "angle_increment": msg.angle_increment,
              "range_min": msg.range_min}
    bad = [k for k, v in values.items() if not math.isfinite(v)]
    if bad:
        return f"non-finite {', '.join(bad)}"
    if n > 1 and msg.angle_increment == 0.0:
        return f"angle_increment 0 with {n} ranges"
    if abs(msg.angle_increment) * (n - 1) > 2.0 * math.pi + 1e-6:
        return (f"{n} beams of {msg.angle_increment:g} rad span more than a full turn")
    if not (msg.range_min >= 0.0 and msg.range_max > msg.range_min):  # NaN fails too
        return f"range limits [{msg.range_min:g}, {msg.range_max:g}] m unusable"
    return ""


def frame_problem(frame_id: str, base_frame: str) -> str:
    """Why data stamped in ``frame_id`` cannot be used as base-frame data ('' when it can).

    The node has no transform tree: a scan is only used when its ``header.frame_id``
    is the base frame itself (REP 105 ``base_link`` by default).  A leading ``/`` (ROS 1
    style) is ignored on both sides.
    """
    have, want = str(frame_id).lstrip("/"), str(base_frame).lstrip("/")
    if have == want:
        return ""
    if not have:
        return f"no frame_id (expected the base frame '{want}')"
    return (f"frame '{have}' is not the base frame '{want}' (no transforms here: publish "
            "the scan in the base frame, or set base_frame)")
