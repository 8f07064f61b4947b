"""The homing node's solid-landmark mode over real DDS.

The same core loop as the in-process experiment (``episode.run_episode`` with
``solid_landmarks``): widths in the JointState ``velocity`` bend M around near landmarks
and bridge a landmark hidden behind a nearer one.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from test_homing_node_harness import (
    GOALS,
    IDS,
    bearings_from,
    command_ok,
    harness,
    is_zero,
    twist_of,
    widths_from,
)

from anglenav_ros.laws import basic_law
from anglenav_ros.snapshot import Snapshot

pytestmark = pytest.mark.ros

MOVING = {"basic_uncertain", "basic_certain", "complementary"}


def _capture_goal(h, name: str, pose: tuple[float, float, float]) -> None:
    h.set_parameters(snapshot_name=name)
    h.stream(bearings_from(*pose), 0.35)  # longer than the capture window
    response = h.call("capture_snapshot")
    assert response.success, response.message


def _heading_of_m(pose: tuple[float, float, float], goal: str) -> float:
    current = Snapshot.from_mapping(bearings_from(*pose), IDS)
    target = Snapshot.from_mapping(bearings_from(*GOALS[goal], 0.0), IDS)
    m = basic_law(current, target)
    return math.atan2(m[1], m[0])


# ---------------------------------------------------------------- solid landmarks


def test_landmark_hidden_behind_a_wider_one_is_bridged(ros_context, tmp_path: Path) -> None:
    """From (6.9, 2.0) L1 lies 0.06 rad from L3, which looks 0.22 rad wide: hidden behind it.

    Without L1 the node keeps homing (L1 carried at L3's bearing); without L2, far from
    any other landmark, nothing can hide it and the node stops as before.
    """
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h, "goal_c", (*GOALS["C"], 0.0))
        assert h.call("start_homing").success
        x, y, yaw = 6.9, 2.0, 0.0
        full = bearings_from(x, y, yaw)
        widths = widths_from(x, y)
        assert abs(math.remainder(full["L1"] - full["L3"], 2 * math.pi)) < widths["L3"]
        h.stream(full, 0.5, widths=widths)
        assert h.last_state() in MOVING and not is_zero(h.rx.cmd[-1][1])
        t = time.monotonic()
        h.stream({k: full[k] for k in ("L2", "L3")}, 0.8, widths=widths)
        after = h.cmds_since(t + 0.1)
        assert after and not any(is_zero(c) for c in after)
        assert "lost" not in [s for when, s in h.rx.state if when >= t]
        assert h.last_state() in MOVING
        t = time.monotonic()
        h.stream({k: full[k] for k in ("L1", "L3")}, 0.6, widths=widths)
        h.wait_state("lost")
        after = h.cmds_since(t + 0.05)
        assert after and all(is_zero(c) for c in after)
        assert "L2" in h.node._lost_reason and "not in the bearings" in h.node._lost_reason
        h.stream(full, 0.4, widths=widths)  # all seen again: homing resumes
        assert h.last_state() in MOVING and not is_zero(h.rx.cmd[-1][1])


def test_without_solid_landmarks_a_hidden_landmark_stops_the_base(ros_context,
                                                                  tmp_path: Path) -> None:
    with harness(ros_context, tmp_path, parameters={"solid_landmarks": False}) as h:
        _capture_goal(h, "goal_c", (*GOALS["C"], 0.0))
        assert h.call("start_homing").success
        x, y, yaw = 6.9, 2.0, 0.0
        full = bearings_from(x, y, yaw)
        h.stream(full, 0.5, widths=widths_from(x, y))
        assert h.last_state() in MOVING
        t = time.monotonic()
        h.stream({k: full[k] for k in ("L2", "L3")}, 0.5, widths=widths_from(x, y))
        h.wait_state("lost")
        assert all(is_zero(c) for c in h.cmds_since(t + 0.05))


def test_a_near_landmark_bends_the_command(ros_context, tmp_path: Path) -> None:
    """Holonomic, so that the command's direction is M's: M points at L3 from the south.

    With L3 looking wide (near: 0.6 rad, over the keep-out's full width), the command
    keeps no component toward L3; with narrow widths, or none, it is the law's M.
    """
    pose = (6.2, 2.1, 0.3)
    heading = _heading_of_m(pose, "A")
    b = bearings_from(*pose)
    assert math.cos(heading - b["L3"]) > 0.9  # the law drives at L3 on the way to A

    def direction(t: float) -> float:
        cmds = [twist_of(c) for c in h.cmds_since(t)]
        assert cmds and math.hypot(cmds[-1].linear.x, cmds[-1].linear.y) > 0.05
        return math.atan2(cmds[-1].linear.y, cmds[-1].linear.x)

    with harness(ros_context, tmp_path, parameters={"holonomic": True}) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        t = time.monotonic()
        h.stream(b, 0.8, widths={"L1": 0.05, "L2": 0.05, "L3": 0.08})
        assert direction(t + 0.5) == pytest.approx(heading, abs=1e-6)
        t = time.monotonic()  # the turn of (vx, vy) is acceleration-limited: 0.3 m/s^2
        h.stream(b, 2.5, widths={"L1": 0.05, "L2": 0.05, "L3": 0.6})
        bent = direction(t + 2.0)
        assert abs(math.cos(bent - b["L3"])) < 0.02  # tangent to L3: no approach left
        assert math.cos(bent - heading) > 0.0  # still on M's side, not backwards
        assert h.last_state() in MOVING
        assert all(command_ok(c) for _, c in h.rx.cmd)
