"""The homing node over real DDS: snapshot service, homing, watchdog, parameters, fuzz."""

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
    bearings_from,
    command_ok,
    harness,
    is_zero,
    twist_of,
    widths_from,
)

from anglenav_ros.nav.laws import basic_law
from anglenav_ros.nav.snapshot import Snapshot

pytestmark = pytest.mark.ros

MOVING = {"basic_uncertain", "basic_certain", "complementary"}


def _capture_goal(h, name: str = "goal", pose=(6.0, 4.3, 0.3)) -> Path:
    h.set_parameters(snapshot_name=name)
    h.stream(bearings_from(*pose), 0.35)  # longer than the capture window
    response = h.call("capture_snapshot")
    assert response.success, response.message
    return Path(response.message.split(" to ")[1].split(" (")[0])


# ---------------------------------------------------------------- capture


def test_capture_writes_the_averaged_snapshot(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path,
                 parameters={"snapshot_name": "goal_a", "capture_window": 0.5}) as h:
        truth = bearings_from(6.0, 4.3, 0.3)
        noisy = np.random.default_rng(1).normal(0.0, 0.002, (8, 3))
        for row in noisy:
            h.publish({k: truth[k] + e for k, e in zip(IDS, row)})
            time.sleep(0.03)
        response = h.call("capture_snapshot")
        assert response.success, response.message
        path = tmp_path / "snapshots" / "goal_a.yaml"
        assert str(path) in response.message
        doc = yaml.safe_load(path.read_text())
        assert doc["version"] == 1 and doc["landmarks"] == list(IDS)
        assert doc["capture"]["samples"] >= 4
        for k in IDS:  # the mean of the window, closer to the truth than one sample's noise
            assert doc["bearings"][k] == pytest.approx(truth[k], abs=0.003)
        expected = Snapshot.from_mapping(truth, IDS).separations()
        np.testing.assert_allclose(list(doc["separations"].values()), expected, atol=0.006)
        assert doc["source"].startswith("capture_snapshot") and "stamp" in doc
        # The same name again is refused and the file is untouched.
        before = path.read_bytes()
        again = h.call("capture_snapshot")
        assert not again.success and "already exists" in again.message
        assert path.read_bytes() == before
        result = h.set_parameters(overwrite_snapshots=True)[0]  # fixed at start-up
        assert not result.successful and "read-only" in result.reason
        assert not h.call("capture_snapshot").success


def test_capture_stores_the_goal_widths_and_homing_uses_them(ros_context,
                                                             tmp_path: Path) -> None:
    """Widths (velocity) averaged over the window go in the file and to the keep-out."""
    with harness(ros_context, tmp_path, parameters={"snapshot_name": "near"}) as h:
        pose = (6.0, 4.3, 0.3)
        truth = widths_from(*pose[:2])
        rng = np.random.default_rng(2)
        for _ in range(10):
            h.publish(bearings_from(*pose),
                      widths={k: w + rng.normal(0.0, 0.002) for k, w in truth.items()})
            time.sleep(0.03)
        response = h.call("capture_snapshot")
        assert response.success, response.message
        doc = yaml.safe_load((tmp_path / "snapshots" / "near.yaml").read_text())
        assert set(doc["widths"]) == set(IDS)
        for k in IDS:
            assert doc["widths"][k] == pytest.approx(truth[k], abs=0.0015)
        assert h.call("start_homing").success
        automaton = h.node._automaton
        assert automaton is not None
        np.testing.assert_allclose(automaton.goal_widths, [doc["widths"][k] for k in IDS])
        assert h.call("cancel_homing").success
        # bearings without widths: the file has none, and neither has the keep-out
        h.set_parameters(snapshot_name="plain")
        h.stream(bearings_from(*pose), 0.35)
        assert h.call("capture_snapshot").success
        doc = yaml.safe_load((tmp_path / "snapshots" / "plain.yaml").read_text())
        assert "widths" not in doc
        assert h.call("start_homing").success
        assert h.node._automaton is not None and h.node._automaton.goal_widths is None


def test_capture_refused_when_a_landmark_is_missing(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        seen = bearings_from(3.0, 2.0, 0.0)
        del seen["L3"]
        h.stream(seen, 0.2)
        response = h.call("capture_snapshot")
        assert not response.success
        assert "L3" in response.message and "missing" in response.message
        assert not (tmp_path / "snapshots").exists() or \
            not list((tmp_path / "snapshots").iterdir())


def test_capture_refused_when_stale_or_never_seen(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        response = h.call("capture_snapshot")
        assert not response.success and "no bearings" in response.message
        h.stream(bearings_from(3.0, 2.0, 0.0), 0.1)
        time.sleep(0.7)
        response = h.call("capture_snapshot")
        assert not response.success and "stale" in response.message


def test_names_escaping_the_directory_are_refused(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        for bad in ("../evil", "a/b", "..", ".hidden"):
            result = h.set_parameters(snapshot_name=bad)[0]
            assert not result.successful and "snapshot name" in result.reason
        assert h.node.get_parameter("snapshot_name").value == "snapshot"
        assert not (tmp_path / "evil.yaml").exists()


# ---------------------------------------------------------------- homing


def test_start_turns_then_drives_toward_the_goal(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        path = _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        x, y, yaw = 9.0, 2.0, 0.0  # goal A is behind-left of the robot
        start = h.call("start_homing")
        assert start.success and path.name in start.message
        h.stream(bearings_from(x, y, yaw), 1.0)
        current = Snapshot.from_mapping(bearings_from(x, y, yaw), IDS)
        goal = Snapshot.from_mapping(bearings_from(*GOALS["A"], 0.0), IDS)
        m = basic_law(current, goal)
        heading = math.atan2(m[1], m[0])
        to_goal = math.atan2(GOALS["A"][1] - y, GOALS["A"][0] - x) - yaw
        assert math.cos(heading - to_goal) > 0.5  # M points toward the goal here
        cmds = [twist_of(c) for c in h.cmds_since(time.monotonic() - 0.5)]
        assert cmds and all(c.linear.x == 0.0 for c in cmds)  # far off heading: turn only
        assert all(math.copysign(1.0, c.angular.z) == math.copysign(1.0, heading)
                   for c in cmds[-3:])
        assert abs(cmds[-1].angular.z) == pytest.approx(0.1)
        assert h.last_state() == "basic_certain"  # rule 1: goal A is in the triangle
        assert h.rx.error and h.rx.error[-1][1] > 0.01
        # Facing M: it drives forward, speed ramping at the acceleration limit.
        h.stream(bearings_from(x, y, yaw + heading), 1.5)
        cmds = [twist_of(c) for c in h.cmds_since(time.monotonic() - 0.3)]
        assert all(c.linear.x > 0.2 for c in cmds)
        assert all(abs(c.angular.z) < 0.02 for c in cmds)
        assert all(command_ok(c) for _, c in h.rx.cmd)


def test_reached_gives_zero_twist_and_state_reached(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path, parameters={"stop_hold": 0.5}) as h:
        _capture_goal(h, "here", (3.0, 6.0, 1.0))
        assert h.call("start_homing").success
        h.stream(bearings_from(3.0, 6.0, 1.0), 0.5)
        h.wait_state("reached")
        # Timed from when "reached" arrived, not from when this thread woke up: on a
        # loaded machine the wait can return after the 0.5 s hold is already over.
        with h.rx.lock:
            reached_at = next(when for when, s in h.rx.state if s == "reached")
        time.sleep(max(0.0, reached_at + 1.3 - time.monotonic()))
        with h.rx.lock:
            after = [(when, c) for when, c in h.rx.cmd if when >= reached_at]
        held = [c for when, c in after if when <= reached_at + 0.3]
        assert held and all(is_zero(c) for _, c in after)  # zero commands keep coming...
        assert not [when for when, _ in after if when > reached_at + 1.0]  # ...then quiet


def test_stale_bearings_zero_within_0_6_s_then_resume(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        pose = bearings_from(9.0, 2.0, 0.0)
        h.stream(pose, 1.0)
        assert not is_zero(h.rx.cmd[-1][1])
        last = time.monotonic()
        h.publish(pose)
        h.wait_for(lambda: is_zero(h.rx.cmd[-1][1]) and h.rx.cmd[-1][0] > last, 1.0,
                   "zero Twist after bearings stop")
        first_zero = min(t for t, c in h.rx.cmd if t > last and is_zero(c))
        print(f"bearings stopped -> first zero Twist after {first_zero - last:.3f} s")
        assert first_zero - last < 0.6
        h.wait_state("lost")
        time.sleep(0.5)
        assert all(is_zero(c) for c in h.cmds_since(first_zero))
        h.stream(pose, 0.6)  # bearings are back: homing resumes
        assert h.last_state() != "lost"
        assert not is_zero(h.rx.cmd[-1][1])


def test_nan_or_missing_goal_landmark_stops_at_once(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        pose = bearings_from(9.0, 2.0, 0.0)
        h.stream(pose, 0.6)
        assert not is_zero(h.rx.cmd[-1][1])
        for broken in ({**pose, "L2": math.nan}, {k: pose[k] for k in ("L1", "L3")},
                       {**pose, "L1": math.inf}):
            t = time.monotonic()
            h.stream(broken, 0.4)
            h.wait_state("lost")
            after = h.cmds_since(t + 0.05)
            assert after and all(is_zero(c) for c in after)
            h.stream(pose, 0.4)
            assert h.last_state() in MOVING


def test_cancel_stops_at_once(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        pose = bearings_from(9.0, 2.0, 0.0)
        h.stream(pose, 0.5)
        assert not is_zero(h.rx.cmd[-1][1])
        t = time.monotonic()
        response = h.call("cancel_homing")
        assert response.success and "cancelled" in response.message
        h.stream(pose, 0.5)  # bearings keep coming: the node must not drive
        after = h.cmds_since(t)
        assert after and all(is_zero(c) for c in after)
        assert h.last_state() == "idle"


def test_start_refused_without_goal_or_with_corrupt_snapshot(ros_context,
                                                              tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        response = h.call("start_homing")
        assert not response.success and "no goal" in response.message
        path = _capture_goal(h, "goal_a")
        good = path.read_bytes()
        cases = {b"": "truncated|not a mapping",
                 good[: len(good) // 2]: "truncated|corrupt",
                 good.replace(b"version: 1", b"version: 7"): "unsupported snapshot format version",
                 good.replace(b"L3", b"L9"): "L9|configured landmarks|do not match",
                 b"\x00\xff garbage": "cannot read|corrupt"}
        for content, match in cases.items():
            path.write_bytes(content)
            response = h.call("start_homing")
            assert not response.success, content
            assert str(path) in response.message
            assert any(m in response.message for m in match.split("|")), response.message
            assert path.read_bytes() == content  # nothing rewritten
            h.stream(bearings_from(9.0, 2.0, 0.0), 0.2)
            assert all(is_zero(c) for _, c in h.rx.cmd)
        assert h.last_state() == "idle"


def test_stamped_commands_carry_the_node_clock(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path, stamped=True,
                 parameters={"base_frame": "b21_base"}) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        h.stream(bearings_from(9.0, 2.0, 0.0), 0.6)
        received = h.cmds_since(time.monotonic() - 0.3)
        assert received
        now = h.node.get_clock().now().nanoseconds
        for msg in received:
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            assert 0 <= now - stamp < 0.5e9
            assert msg.header.frame_id == "b21_base"


# ---------------------------------------------------------------- parameters


def test_bad_parameter_values_are_refused_with_a_reason(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        cases = [({"max_linear": -1.0}, "out of range"), ({"max_angular": 0.0}, "out of range"),
                 ({"rate": 0.0}, "out of range"), ({"bearings_timeout": math.nan}, ""),
                 ({"max_linear": "fast"}, "type"), ({"reached_count": 0}, "out of range"),
                 ({"landmark_ids": ["L1", "L1", "L2"]}, "landmark_ids"),
                 ({"goal": "../../etc/passwd"}, "goal"),
                 ({"goal": "/etc/passwd"}, "never a path"),
                 ({"snapshot_dir": "/tmp"}, "read-only|read_only"),
                 ({"stamped": True}, "read-only|read_only"),
                 ({"align_angle": 3.0}, "out of range")]
        for values, reason in cases:
            result = h.set_parameters(**values)[0]
            assert not result.successful, values
            assert result.reason, values
            if reason:
                assert any(r in result.reason for r in reason.split("|")), result.reason
        assert h.node.get_parameter("max_linear").value == pytest.approx(0.30)


def test_limits_and_gains_change_at_run_time(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        results = h.set_parameters(max_angular=0.05, max_linear=0.2, k_angular=2.0)
        assert all(r.successful for r in results)
        assert h.call("start_homing").success
        h.stream(bearings_from(9.0, 2.0, 0.0), 1.0)
        assert twist_of(h.rx.cmd[-1][1]).angular.z == pytest.approx(0.05)
        assert h.set_parameters(max_angular=0.08)[0].successful
        h.stream(bearings_from(9.0, 2.0, 0.0), 0.5)
        assert twist_of(h.rx.cmd[-1][1]).angular.z == pytest.approx(0.08)
        assert all(command_ok(c, 0.2, 0.08) for _, c in h.rx.cmd)


# ---------------------------------------------------------------- fuzz


def test_hundreds_of_random_and_malformed_messages(ros_context, tmp_path: Path) -> None:
    """No crash, no non-finite or over-limit command, no motion on a bad message."""
    rng = np.random.default_rng(7)
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        specials = [math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, math.pi, -math.pi,
                    5e-324, 1e6]
        names_pool = ["L1", "L2", "L3", "L4", "", "red", "L1 ", "ü"]
        for k in range(400):
            kind = k % 8
            if kind == 0:  # good bearings from a random pose
                x, y = rng.uniform(0, 12), rng.uniform(0, 8)
                h.publish(bearings_from(x, y, rng.uniform(-math.pi, math.pi)))
                continue
            n = int(rng.integers(0, 6))
            names = list(rng.choice(names_pool, n)) if n else []
            if kind == 1:  # wrong lengths
                positions = list(rng.normal(0, 3, n + int(rng.integers(1, 3))))
            elif kind == 2:  # NaN / inf / huge values
                positions = list(rng.choice(specials, n))
            elif kind == 3:  # duplicates of goal landmarks
                names = ["L1", "L2", "L2", "L3"][: max(n, 3)]
                positions = list(rng.uniform(-4, 4, len(names)))
            elif kind == 4:  # unknown names only
                names = ["L7", "L8", "L9"]
                positions = list(rng.uniform(-10, 10, 3))
            elif kind == 5:  # efforts of a wrong length or non-finite
                names = list(IDS)
                positions = list(rng.uniform(-math.pi, math.pi, 3))
                efforts = [math.nan] if rng.random() < 0.5 else [1.0, 1.0]
                h.publish(names=names, positions=positions, efforts=efforts)
                continue
            elif kind == 6:  # stamps far in the past or the future
                stamp = int(rng.choice([1, 10**18, 5 * 10**9]))
                h.publish(bearings_from(5.0, 1.0, 0.0), stamp_ns=stamp)
                continue
            else:  # a good landmark set, bearings outside (-pi, pi]
                names = list(IDS)
                positions = list(rng.uniform(-50, 50, 3))
            h.publish(names=names, positions=positions)
            time.sleep(0.002)  # bearings are best-effort: a flood would only test the queue
        time.sleep(0.5)
        assert h.node.context.ok()
        assert h.rx.cmd, "no command was published during the fuzz"
        assert all(command_ok(c) for _, c in h.rx.cmd)
        # Still alive and sane: capture and cancel answer, good bearings drive it again.
        h.stream(bearings_from(9.0, 2.0, 0.0), 0.6)
        assert h.last_state() in MOVING
        assert h.call("cancel_homing").success
        assert h.node._bad_messages > 150  # of ~240 malformed sent


# ---------------------------------------------------------------- flows


def test_idle_node_never_fights_a_hand_driven_base(ros_context, tmp_path: Path) -> None:
    """Idle, the node publishes no command at all, and capture still works."""
    with harness(ros_context, tmp_path) as h:
        for k in range(20):  # driven by hand at B21R speeds: 0.3 m/s, 0.1 rad/s
            h.publish(bearings_from(3.0 + 0.015 * k, 2.0, 0.005 * k))
            time.sleep(0.05)
        response = h.call("capture_snapshot")
        assert response.success, response.message
        for k in range(10):  # spinning fast: the window's bearings disagree
            h.publish(bearings_from(3.0, 2.0, 0.3 * k))
            time.sleep(0.05)
        response = h.call("capture_snapshot")
        assert not response.success and "varied" in response.message
        assert h.rx.cmd == []
        assert h.last_state() == "idle"


def test_capture_while_homing_keeps_homing(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        pose = bearings_from(9.0, 2.0, 0.0)
        h.stream(pose, 0.5)
        assert h.set_parameters(snapshot_name="on_the_way")[0].successful
        response = h.call("capture_snapshot")
        assert response.success, response.message
        h.stream(pose, 0.3)
        assert h.last_state() in MOVING and not is_zero(h.rx.cmd[-1][1])
        assert (tmp_path / "snapshots" / "on_the_way.yaml").is_file()


def test_goal_by_name_and_last_captured(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        first = _capture_goal(h, "first", (*GOALS["C"], 0.0))
        second = _capture_goal(h, "second", (*GOALS["D"], 0.0))
        response = h.call("start_homing")  # default: the last captured
        assert response.success and str(second) in response.message
        assert h.set_parameters(goal="first")[0].successful
        response = h.call("start_homing")
        assert response.success and "restarted" in response.message
        assert str(first) in response.message
        result = h.set_parameters(goal=str(second))[0]  # a path: refused
        assert not result.successful and "never a path" in result.reason
        assert h.set_parameters(goal="second")[0].successful
        response = h.call("start_homing")
        assert response.success and str(second) in response.message
        assert h.set_parameters(goal="nonexistent")[0].successful
        response = h.call("start_homing")
        assert not response.success and "no such snapshot file" in response.message


def test_holonomic_mode_follows_m_sideways(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path, parameters={"holonomic": True}) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        x, y, yaw = 9.0, 2.0, 0.0
        h.stream(bearings_from(x, y, yaw), 1.0)
        current = Snapshot.from_mapping(bearings_from(x, y, yaw), IDS)
        goal = Snapshot.from_mapping(bearings_from(*GOALS["A"], 0.0), IDS)
        m = basic_law(current, goal)
        t = twist_of(h.rx.cmd[-1][1])
        assert t.angular.z == 0.0
        assert math.hypot(t.linear.x, t.linear.y) == pytest.approx(0.30)
        assert math.atan2(t.linear.y, t.linear.x) == pytest.approx(math.atan2(m[1], m[0]),
                                                                   abs=1e-6)


def test_negative_and_zero_stamps(ros_context, tmp_path: Path) -> None:
    """A negative stamp is refused as old; a zero stamp means 'no stamp': arrival time."""
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h, "goal_a", (*GOALS["A"], 0.0))
        assert h.call("start_homing").success
        pose = bearings_from(9.0, 2.0, 0.0)
        for _ in range(10):
            h.publish(pose, stamp_ns=-5_000_000_000)
            time.sleep(0.05)
        assert h.last_state() == "lost"
        assert all(is_zero(c) for _, c in h.rx.cmd)
        for _ in range(12):
            h.publish(pose, stamp_ns=0)
            time.sleep(0.05)
        assert h.last_state() in MOVING and not is_zero(h.rx.cmd[-1][1])
