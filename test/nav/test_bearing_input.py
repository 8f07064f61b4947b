"""The homing node's input checks, without ROS: bearings (JointState fields) and scans."""

from __future__ import annotations

import math
from types import SimpleNamespace

from anglenav_ros.nav.bearing_input import frame_problem, parse_joint_state, scan_problem


def test_parse_joint_state_refuses_whole_malformed_messages() -> None:
    assert parse_joint_state(["L1", "L2"], [0.1, 0.2], []).bearings == {"L1": 0.1, "L2": 0.2}
    assert "positions" in parse_joint_state(["L1", "L2"], [0.1], []).problem
    assert "efforts" in parse_joint_state(["L1"], [0.1], [1.0, 1.0]).problem
    assert "duplicate" in parse_joint_state(["L1", "L1"], [0.1, 0.2], []).problem
    assert "non-finite" in parse_joint_state(["L1", "L2"], [0.1, math.nan], []).problem
    assert "non-finite" in parse_joint_state(["L1"], [0.1], [math.inf]).problem
    assert "empty" in parse_joint_state([""], [0.1], []).problem
    low = parse_joint_state(["L1", "L2"], [0.1, 0.2], [0.9, 0.1], min_confidence=0.5)
    assert low.bearings == {"L1": 0.1} and not low.problem


def test_parse_joint_state_widths_from_velocity() -> None:
    none = parse_joint_state(["L1", "L2"], [0.1, 0.2], [], widths=[])
    assert none.bearings == {"L1": 0.1, "L2": 0.2} and none.widths == {}
    both = parse_joint_state(["L1", "L2"], [0.1, 0.2], [], widths=[0.07, 0.3])
    assert both.widths == {"L1": 0.07, "L2": 0.3} and not both.problem
    short = parse_joint_state(["L1", "L2"], [0.1, 0.2], [1.0, 1.0], widths=[0.07])
    assert "widths" in short.problem and short.bearings == {} and short.widths == {}
    assert "widths" in parse_joint_state(["L1"], [0.1], [], widths=[0.1, 0.2]).problem
    # A bad width only makes that width unknown: bearings are still good.
    odd = parse_joint_state(["L1", "L2", "L3"], [0.1, 0.2, 0.3], [],
                            widths=[math.nan, -0.1, math.inf])
    assert not odd.problem and odd.bearings == {"L1": 0.1, "L2": 0.2, "L3": 0.3}
    assert set(odd.widths) == {"L1", "L2", "L3"}
    assert all(math.isnan(w) for w in odd.widths.values())
    # Widths follow the bearings kept: a low-confidence landmark is left out of both.
    low = parse_joint_state(["L1", "L2"], [0.1, 0.2], [0.9, 0.1], min_confidence=0.5,
                            widths=[0.05, 0.06])
    assert low.bearings == {"L1": 0.1} and low.widths == {"L1": 0.05}


def test_scan_problem_names_malformed_scans() -> None:
    def scan(**kw):
        base = {"ranges": [1.0] * 4, "angle_min": -math.pi, "angle_increment": math.pi / 2,
                "range_min": 0.05, "range_max": 3.0}
        return SimpleNamespace(**{**base, **kw})

    assert scan_problem(scan()) == ""
    assert scan_problem(scan(ranges=[math.nan, math.inf, 0.0, 5.0])) == ""  # no returns
    assert scan_problem(scan(ranges=[1.0], angle_increment=0.0)) == ""
    assert "no ranges" in scan_problem(scan(ranges=[]))
    assert "more than" in scan_problem(scan(ranges=[1.0] * 100_001,
                                            angle_increment=1e-5))
    assert "angle_increment" in scan_problem(scan(angle_increment=math.nan))
    assert "angle_min" in scan_problem(scan(angle_min=math.inf))
    assert "angle_increment 0" in scan_problem(scan(angle_increment=0.0))
    assert "full turn" in scan_problem(scan(angle_increment=3.0))
    assert "range limits" in scan_problem(scan(range_max=0.01))
    assert "range limits" in scan_problem(scan(range_max=math.nan))
    assert "range limits" in scan_problem(scan(range_min=-1.0))


def test_frame_problem_accepts_only_the_base_frame() -> None:
    assert frame_problem("base_link", "base_link") == ""
    assert frame_problem("/base_link", "base_link") == ""  # ROS 1 style leading slash
    laser = frame_problem("laser", "base_link")
    assert "'laser'" in laser and "'base_link'" in laser
    assert "no frame_id" in frame_problem("", "base_link")
    assert frame_problem("b21_base", "b21_base") == ""
