"""The homing node's solid-landmark mode and range guard over real DDS.

The same core loop as the in-process experiment (``episode.run_episode`` with
``solid_landmarks`` and a range sensor): widths in the JointState ``velocity`` bend M
around near landmarks and bridge a landmark hidden behind a nearer one; a LaserScan on
``scan`` bends M away from near returns before the command shaper.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from homing_harness import (
    GOALS,
    IDS,
    LANDMARKS,
    bearings_from,
    command_ok,
    harness,
    is_zero,
    twist_of,
    widths_from,
)

from anglenav_ros.nav.laws import basic_law
from anglenav_ros.nav.snapshot import Snapshot, bearings_at
from anglenav_ros.nav.solid_landmarks import BRIDGE_SIDE_OFFSET, silhouettes

pytestmark = pytest.mark.ros

MOVING = {"basic_uncertain", "basic_certain", "complementary"}
BEAMS = 360


def _capture_goal(h, name: str, pose: tuple[float, float, float]) -> None:
    h.set_parameters(snapshot_name=name)
    h.stream(bearings_from(*pose), 0.35)  # longer than the capture window
    response = h.call("capture_snapshot")
    assert response.success, response.message


def _wall_ahead(distance: float, half_width: float = math.radians(20.0)) -> list[float]:
    """Ranges of a flat wall ``distance`` ahead, seen over +-``half_width``; else no return."""
    out = []
    for i in range(BEAMS):
        angle = -math.pi + 2.0 * math.pi * i / BEAMS
        out.append(distance / math.cos(angle) if abs(angle) <= half_width else math.inf)
    return out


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


# ---------------------------------------------------------------- range guard


def test_wall_dead_ahead_turns_the_base_instead(ros_context, tmp_path: Path) -> None:
    """Facing M with a wall 0.3 m ahead: no forward command, a turn; stale scans ignored."""
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        x, y = 9.0, 2.0
        yaw = _heading_of_m((x, y, 0.0), "A")  # face M: free, it would drive straight on
        pose = bearings_from(x, y, yaw)
        assert h.call("start_homing").success
        t = time.monotonic()
        h.stream(pose, 1.5, scan=_wall_ahead(0.3))
        cmds = [twist_of(c) for c in h.cmds_since(t)]
        assert cmds and all(c.linear.x == 0.0 for c in cmds)
        assert abs(cmds[-1].angular.z) == pytest.approx(0.1)  # turning at the limit
        assert h.last_state() in MOVING
        # The scan stops: after scan_timeout (0.5 s) the guard lets go.
        t = time.monotonic()
        h.stream(pose, 1.5)
        late = [twist_of(c) for c in h.cmds_since(t + 1.0)]
        assert late and all(c.linear.x > 0.05 for c in late)
        # A scan whose stamp is 2 s old is no scan either.
        t = time.monotonic()
        h.stream(pose, 0.8, scan=_wall_ahead(0.3),
                 scan_stamp_ns=lambda: h.probe.get_clock().now().nanoseconds - 2_000_000_000)
        stale = [twist_of(c) for c in h.cmds_since(t + 0.2)]
        assert stale and all(c.linear.x > 0.2 for c in stale)
        # A far wall leaves the command alone.
        t = time.monotonic()
        h.stream(pose, 0.5, scan=_wall_ahead(2.0))
        far = [twist_of(c) for c in h.cmds_since(t + 0.1)]
        assert far and all(c.linear.x > 0.2 for c in far)
        assert all(command_ok(c) for _, c in h.rx.cmd)


def test_malformed_scans_are_dropped_and_the_node_keeps_going(ros_context,
                                                               tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        x, y = 9.0, 2.0
        yaw = _heading_of_m((x, y, 0.0), "A")
        pose = bearings_from(x, y, yaw)
        t = time.monotonic()
        end = t + 1.5
        while time.monotonic() < end:
            h.publish(pose)
            h.publish_scan(_wall_ahead(0.3), angle_increment=math.nan)
            h.publish_scan([])
            h.publish_scan(_wall_ahead(0.3), range_min=1.0, range_max=0.5)
            time.sleep(0.05)
        cmds = [twist_of(c) for c in h.cmds_since(t + 1.2)]
        assert cmds and all(c.linear.x > 0.2 for c in cmds)  # nothing guarded on them
        assert h.node.context.ok() and h.node._bad_scans > 30
        assert h.last_state() in MOVING


def test_require_scan_stops_without_a_fresh_scan(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path, parameters={"require_scan": True}) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        pose = bearings_from(9.0, 2.0, 0.0)
        t = time.monotonic()
        h.stream(pose, 0.6)
        h.wait_state("lost")
        assert h.node._lost_reason.startswith("no fresh scan")
        after = h.cmds_since(t)
        assert after and all(is_zero(c) for c in after)
        h.stream(pose, 0.6, scan=[math.inf] * BEAMS)  # a scan with nothing near: go
        assert h.last_state() in MOVING and not is_zero(h.rx.cmd[-1][1])
        t = time.monotonic()
        h.stream(pose, 1.0)  # scans stop: lost again within scan_timeout and a bit
        h.wait_state("lost")
        assert all(is_zero(c) for c in h.cmds_since(t + 0.7))


def test_clearance_parameters_are_validated(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        result = h.set_parameters(clearance_full_range=0.9)[0]  # over start_range 0.76
        assert not result.successful and "full_range < start_range" in result.reason
        result = h.set_parameters(clearance_sectors=0)[0]
        assert not result.successful
        assert h.set_parameters(clearance_start_range=1.0, clearance_full_range=0.9,
                                clearance_sectors=36)[0].successful
        assert h.node._clearance.start_range == 1.0 and h.node._clearance.sectors == 36


# ---------------------------------------------------------------- goals in a shadow

SHADOW_GOAL = (9.2, 5.03)  # L1 wholly hidden behind L2 (north of the line L1-L2)


def _silhouette_view(x: float, y: float) -> tuple[dict[str, float], dict[str, float]]:
    """What a panoramic camera at (x, y), heading 0, sees of the lab's cylinders."""
    xy = np.array([LANDMARKS[k] for k in IDS], dtype=float)
    d = np.linalg.norm(xy - np.array([x, y]), axis=1)
    seen, widths = silhouettes(bearings_at(xy, np.array([x, y]))[None], d[None], 0.15, 0.0123)
    keep = np.isfinite(seen[0])
    return ({k: float(b) for k, b, s in zip(IDS, seen[0], keep) if s},
            {k: float(w) for k, w, s in zip(IDS, widths[0], keep) if s})


def _walk_into_the_shadow(h, start: tuple[float, float]) -> None:
    """Drive the bearings from ``start`` into the shadow goal, as a person driving there."""
    steps = 30
    for k in range(steps + 1):
        t = k / steps
        view = _silhouette_view(start[0] + t * (SHADOW_GOAL[0] - start[0]),
                                start[1] + t * (SHADOW_GOAL[1] - start[1]))
        h.publish(view[0], widths=view[1])
        time.sleep(0.03)


@pytest.mark.parametrize("landmark_ids", [list(IDS), ["*"]])
def test_a_capture_with_a_landmark_hidden_records_it_bridged(ros_context, tmp_path: Path,
                                                             landmark_ids) -> None:
    """Walked into L2's shadow: L1 is recorded at L2's bearing, to the side it went behind.

    The file names its occluder; start_homing homes to it (the goal's own bridged view
    is *reached*, a view from elsewhere drives the base).  With ``*`` the hidden
    landmark is one of the snapshot's because the bridge tracked it.
    """
    bearings, widths = _silhouette_view(*SHADOW_GOAL)
    assert sorted(bearings) == ["L2", "L3"]
    with harness(ros_context, tmp_path, parameters={"landmark_ids": landmark_ids}) as h:
        h.set_parameters(snapshot_name="shadow")
        _walk_into_the_shadow(h, (9.2, 5.6))
        h.stream(bearings, 0.35, widths=widths)
        response = h.call("capture_snapshot")
        assert response.success, response.message
        assert "L1 hidden behind L2" in response.message
        path = tmp_path / "snapshots" / "shadow.yaml"
        doc = yaml.safe_load(path.read_text())
        assert doc["version"] == 2 and doc["occluders"] == {"L1": "L2"}
        assert sorted(doc["landmarks"]) == list(IDS)
        # L1 went behind L2 on its CW side, walking in from the north
        gap = math.remainder(doc["bearings"]["L1"] - doc["bearings"]["L2"], 2 * math.pi)
        assert gap == pytest.approx(-BRIDGE_SIDE_OFFSET, abs=1e-12)
        assert "L1" not in doc["widths"] and doc["widths"]["L2"] == pytest.approx(
            widths["L2"])
        assert h.call("start_homing").success
        automaton = h.node._automaton
        order = list(automaton.goal.ids)
        assert [order[k] if k >= 0 else None for k in automaton.goal_occluders] == [
            "L2" if k == "L1" else None for k in order]
        away, away_widths = _silhouette_view(10.0, 2.0)
        h.stream(away, 0.4, widths=away_widths)
        assert h.last_state() in MOVING and not is_zero(h.rx.cmd[-1][1])
        h.stream(bearings, 0.6, widths=widths)  # the goal's own view, bridged alike
        h.wait_state("reached")


def test_a_capture_missing_a_landmark_with_no_known_occluder_is_refused(
        ros_context, tmp_path: Path) -> None:
    """Put straight at the goal, the node never saw L1 go behind anything: refused."""
    bearings, widths = _silhouette_view(*SHADOW_GOAL)
    with harness(ros_context, tmp_path) as h:
        h.set_parameters(snapshot_name="shadow")
        h.stream(bearings, 0.35, widths=widths)
        response = h.call("capture_snapshot")
        assert not response.success
        assert "['L1'] missing" in response.message
        assert "not known to be hidden behind a landmark in view" in response.message
        assert not (tmp_path / "snapshots" / "shadow.yaml").exists()
    with harness(ros_context, tmp_path, parameters={"solid_landmarks": False}) as h:
        h.set_parameters(snapshot_name="shadow")
        _walk_into_the_shadow(h, (9.2, 5.6))
        h.stream(bearings, 0.35, widths=widths)
        response = h.call("capture_snapshot")
        assert not response.success and "['L1'] missing" in response.message
        assert "hidden behind" not in response.message


def test_a_bridged_goal_needs_solid_landmarks_to_home(ros_context, tmp_path: Path) -> None:
    bearings, widths = _silhouette_view(*SHADOW_GOAL)
    with harness(ros_context, tmp_path) as h:
        h.set_parameters(snapshot_name="shadow")
        _walk_into_the_shadow(h, (9.2, 5.6))
        h.stream(bearings, 0.35, widths=widths)
        assert h.call("capture_snapshot").success
        h.set_parameters(solid_landmarks=False)
        response = h.call("start_homing")
        assert not response.success and "needs solid_landmarks true" in response.message


def test_ever_new_landmark_names_do_not_grow_the_capture_tracking(ros_context,
                                                                  tmp_path: Path) -> None:
    """With ``*``, a stream of new names is tracked for one message's ids at most."""
    from anglenav_ros.nodes.homing_node import CAPTURE_BRIDGE_MAX_IDS

    with harness(ros_context, tmp_path, parameters={"landmark_ids": ["*"]}) as h:
        for k in range(12):
            names = {f"X{k}_{i}": 0.1 * i for i in range(8)}
            h.publish(names, widths={n: 0.05 for n in names})
            time.sleep(0.02)
        h.stream(bearings_from(*GOALS["A"], 0.0), 0.2, widths=widths_from(*GOALS["A"]))
        bridge = h.node._capture_bridge
        assert bridge is not None and len(bridge.ids) <= CAPTURE_BRIDGE_MAX_IDS
        assert set(IDS) <= set(bridge.ids)
