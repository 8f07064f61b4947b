"""The homing node as a ROS 2 integrator wires it: lifecycle, mux, frames, diagnostics.

Also its QoS and commands that follow the bearings (issue 14).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from homing_harness import GOALS, bearings_from, harness, is_zero

from anglenav_ros.nodes.homing_node import SHUTDOWN_ZEROS

pytestmark = pytest.mark.ros

MOVING = {"basic_uncertain", "basic_certain", "complementary"}
START = (9.0, 2.0, 0.0)


def _capture_goal(h, name: str = "goal_a") -> None:
    h.set_parameters(snapshot_name=name)
    h.stream(bearings_from(*GOALS["A"], 0.0), 0.35)
    response = h.call("capture_snapshot")
    assert response.success, response.message


def test_lifecycle_driven_through_its_services(ros_context, tmp_path: Path) -> None:
    """Autostart false: nothing until configured and activated, as lifecycle_manager does."""
    with harness(ros_context, tmp_path, parameters={"autostart": False},
                 wait_for_services=False) as h:
        assert h.lifecycle_state() == "unconfigured"
        assert not h.clients["start_homing"].wait_for_service(timeout_sec=0.5)
        assert h.change_state("configure")
        assert h.lifecycle_state() == "inactive"
        for client in h.clients.values():
            assert client.wait_for_service(timeout_sec=10.0)
        h.wait_for(lambda: h.bearings_pub.get_subscription_count() > 0, 10.0,
                   "subscribed to bearings")
        h.wait_state("inactive")
        _capture_goal(h)  # capturing drives nothing: allowed while inactive
        refused = h.call("start_homing")
        assert not refused.success and "inactive" in refused.message
        h.stream(bearings_from(*START), 0.5)
        assert h.rx.cmd == []  # inactive: not a single command

        assert h.change_state("activate")
        assert h.lifecycle_state() == "active"
        assert h.call("start_homing").success
        h.stream(bearings_from(*START), 0.6)
        assert h.last_state() in MOVING and not is_zero(h.rx.cmd[-1][1])

        t = time.monotonic()
        assert h.change_state("deactivate")
        h.stream(bearings_from(*START), 0.8)  # bearings keep coming
        after = h.cmds_since(t)
        first_zero = next(k for k, c in enumerate(after) if is_zero(c))
        assert first_zero <= 1  # at most one command already on its way
        assert len(after) - first_zero == SHUTDOWN_ZEROS  # a bounded burst of zeros...
        assert all(is_zero(c) for c in after[first_zero:])  # ...and nothing after it
        assert h.last_state() == "inactive"
        assert not h.call("start_homing").success

        assert h.change_state("cleanup")
        assert h.lifecycle_state() == "unconfigured"
        assert h.change_state("configure") and h.change_state("activate")
        for client in h.clients.values():
            assert client.wait_for_service(timeout_sec=10.0)
        assert h.call("start_homing").success  # the goal file is still there
        h.stream(bearings_from(*START), 0.6)
        assert not is_zero(h.rx.cmd[-1][1])
        t = time.monotonic()
        assert h.change_state("shutdown")
        assert h.lifecycle_state() == "finalized"
        time.sleep(0.3)
        after = h.cmds_since(t)
        assert after and len(after) <= SHUTDOWN_ZEROS and all(is_zero(c) for c in after)
        assert h.node.finalized


def test_lost_sends_zeros_for_stop_hold_then_goes_silent(ros_context, tmp_path: Path) -> None:
    """So that twist_mux behind the node can hand the base to teleop."""
    with harness(ros_context, tmp_path, parameters={"stop_hold": 0.6}) as h:
        _capture_goal(h)
        assert h.call("start_homing").success
        h.stream(bearings_from(*START), 0.6)
        assert not is_zero(h.rx.cmd[-1][1])
        last = time.monotonic()
        h.wait_state("lost", 2.0)
        time.sleep(1.8)
        zeros = [(when, c) for when, c in h.rx.cmd if when > last and is_zero(c)]
        assert zeros and all(is_zero(c) for when, c in h.rx.cmd if when >= zeros[0][0])
        span = zeros[-1][0] - zeros[0][0]
        print(f"lost: {len(zeros)} zeros over {span:.2f} s, then silence")
        assert 0.4 <= span <= 0.9
        assert not h.cmds_since(zeros[0][0] + 1.0)  # silent long before now
        h.stream(bearings_from(*START), 0.6)  # bearings back: homing resumes
        assert h.last_state() in MOVING and not is_zero(h.rx.cmd[-1][1])


def _wall_ahead(distance: float, beams: int = 72) -> list[float]:
    ranges = []
    for k in range(beams):
        angle = -math.pi + 2 * math.pi * k / beams
        ranges.append(distance / math.cos(angle) if math.cos(angle) > 0.3 else math.inf)
    return ranges


def test_scans_in_another_frame_are_refused(ros_context, tmp_path: Path) -> None:
    from homing_harness import twist_of

    from anglenav_ros.nav.laws import basic_law
    from anglenav_ros.nav.snapshot import Snapshot

    with harness(ros_context, tmp_path) as h:
        _capture_goal(h)
        current = Snapshot.from_mapping(bearings_from(*START), ("L1", "L2", "L3"))
        goal = Snapshot.from_mapping(bearings_from(*GOALS["A"], 0.0), ("L1", "L2", "L3"))
        m = basic_law(current, goal)
        pose = bearings_from(START[0], START[1], math.atan2(m[1], m[0]))  # facing M
        assert h.call("start_homing").success
        h.scan_frame = "laser"  # a wall 0.3 m ahead, but in a frame the node cannot use
        t = time.monotonic()
        h.stream(pose, 1.5, scan=_wall_ahead(0.3))
        late = [twist_of(c) for c in h.cmds_since(t + 1.0)]
        assert late and all(c.linear.x > 0.05 for c in late)  # the scan was not used
        assert h.node._bad_scans > 5
        assert "frame 'laser' is not the base frame 'base_link'" in h.node._last_refusal
        h.scan_frame = "base_link"
        t = time.monotonic()
        h.stream(pose, 1.5, scan=_wall_ahead(0.3))
        guarded = [twist_of(c) for c in h.cmds_since(t + 1.0)]
        assert guarded and all(c.linear.x == 0.0 for c in guarded)


def test_diagnostics_in_diagnostic_updater_style(ros_context, tmp_path: Path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    with harness(ros_context, tmp_path,
                 parameters={"diagnostic_updater.period": 0.2}) as h:
        received: list = []
        h.probe.create_subscription(DiagnosticArray, "/diagnostics",
                                    lambda m: received.append(m), 10)
        _capture_goal(h)
        assert not h.set_parameters(max_linear=-1.0)[0].successful
        assert not h.set_parameters(goal="../x")[0].successful
        assert h.call("start_homing").success
        t = time.monotonic()
        h.stream(bearings_from(*START), 1.2, rate=20.0)
        span = time.monotonic() - t
        statuses = [s for m in list(received) for s in m.status]
        assert statuses and {s.name for s in statuses} == {"homing: homing"}
        assert 0.6 * span / 0.2 <= len(statuses) <= 1.5 * span / 0.2 + 2  # every 0.2 s
        values = {kv.key: kv.value for kv in statuses[-1].values}
        assert statuses[-1].level == DiagnosticStatus.OK
        assert values["lifecycle"] == "active" and values["state"] in MOVING
        assert float(values["bearings_age_s"]) < 0.2
        assert 12.0 <= float(values["bearings_rate_hz"]) <= 25.0
        assert 0.0 < float(values["commands_rate_hz"]) <= 10.5  # rate is the ceiling
        assert "never a path" in values["last_refusal"]
        assert values["max_linear_in_force"] == "0.3"
        assert values["max_angular_in_force"] == "0.1"
        assert values["hard_limits"].startswith("0.3 m/s, 0.1 rad/s")
        # Stale bearings: the status says lost, as a warning.
        received.clear()
        h.wait_state("lost", 2.0)
        h.wait_for(lambda: any(s.level == DiagnosticStatus.WARN for m in list(received)
                               for s in m.status), 2.0, "a WARN status while lost")


def test_diagnostics_rates_follow_the_node_clock(ros_context, tmp_path: Path) -> None:
    """Under use_sim_time, a rate is messages per simulated second."""
    from diagnostic_msgs.msg import DiagnosticArray

    with harness(ros_context, tmp_path, clock=True,
                 parameters={"use_sim_time": True}) as h:
        received: list = []
        h.probe.create_subscription(DiagnosticArray, "/diagnostics",
                                    lambda m: received.append(m), 10)
        from rosgraph_msgs.msg import Clock

        t_ns = 10_000_000_000
        for _ in range(60):  # 3 s of simulated time at 4x: bearings at 10 Hz simulated
            t_ns += 50_000_000
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
            h.clock_pub.publish(msg)
            if t_ns % 100_000_000 == 0:
                h.publish(bearings_from(*START), stamp_ns=t_ns)
            time.sleep(0.0125)
        rates = [float(kv.value) for m in list(received) for s in m.status
                 for kv in s.values if kv.key == "bearings_rate_hz"]
        assert len(rates) >= 2
        assert 7.0 <= rates[-1] <= 13.0, rates  # 10 Hz simulated, 40 Hz of wall time


def test_cmd_vel_qos_depth_1_and_overridable(ros_context, tmp_path: Path) -> None:
    from rclpy.qos import ReliabilityPolicy

    with harness(ros_context, tmp_path) as h:
        infos = h.probe.get_publishers_info_by_topic("/cmd_vel")  # depth is not discovered
        assert [i.qos_profile.reliability for i in infos] == [ReliabilityPolicy.RELIABLE]
        assert h.node._cmd_pub.qos_profile.depth == 1
        names = set(h.node.get_parameters_by_prefix("qos_overrides"))
        assert "/cmd_vel.publisher.depth" in names
        assert "/bearings.subscription.reliability" in names
    with harness(ros_context, tmp_path, parameters={
            "qos_overrides./cmd_vel.publisher.depth": 5}) as h:
        assert h.node._cmd_pub.qos_profile.depth == 5


def test_commands_follow_fresh_bearings_with_rate_as_ceiling(ros_context,
                                                             tmp_path: Path) -> None:
    """Bearings alone bring their command; the rate ceiling lets one through per period.

    With simulated time standing still no timer fires, so every command seen comes
    from bearings.
    """
    from rosgraph_msgs.msg import Clock

    with harness(ros_context, tmp_path, clock=True, stamped=True,
                 parameters={"use_sim_time": True}) as h:
        t_ns = 5_000_000_000

        def set_clock(ns: int) -> None:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
            h.clock_pub.publish(msg)
            h.wait_for(lambda: h.node.get_clock().now().nanoseconds >= ns, 5.0, "clock")

        set_clock(t_ns)
        for _ in range(50):
            h.publish(bearings_from(*GOALS["A"], 0.0), stamp_ns=t_ns)
            time.sleep(0.02)
            if h.call("capture_snapshot").success:
                break
        assert h.call("start_homing").success

        def commands_at(ns: int, bearings: int) -> list:
            set_clock(ns)
            with h.rx.lock:
                seen = len(h.rx.cmd)
            for _ in range(bearings):
                h.publish(bearings_from(*START), stamp_ns=ns)
            h.wait_for(lambda: len(h.rx.cmd) > seen, 3.0, "a command from the bearings")
            time.sleep(0.3)  # the clock stands still: no timer fires
            with h.rx.lock:
                return [m for _, m in h.rx.cmd[seen:]]

        for _ in range(4):
            t_ns += 100_000_000  # one period of the default 10 Hz ceiling
            new = commands_at(t_ns, 1)
            assert len(new) == 1
            assert new[0].header.stamp.sec * 1_000_000_000 + new[0].header.stamp.nanosec \
                == t_ns
        t_ns += 100_000_000
        assert len(commands_at(t_ns, 6)) == 1  # six bearings in one instant: one command
