"""Route services of the homing node over real DDS: teach, save, repeat, stop, refuse."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest
from homing_harness import bearings_from, harness, is_zero, widths_from

from anglenav_ros.nav.route_store import load_route

pytestmark = pytest.mark.ros

SERVICES = ("start_teaching", "add_milestone", "stop_teaching", "start_route")


def _attach(h) -> list[dict]:
    """Clients for the route services and a recorder of route_progress."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    for name in SERVICES:
        h.clients[name] = h.probe.create_client(h.Trigger, name)
        assert h.clients[name].wait_for_service(timeout_sec=20.0), name
    progress: list[dict] = []
    lock = threading.Lock()

    def on_progress(msg) -> None:
        with lock:
            progress.append(json.loads(msg.data))

    latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    h.probe.create_subscription(String, "route_progress", on_progress, latched)
    return progress


def _pose_stream(h, poses, per_pose: float = 0.06) -> None:
    for x, y, yaw in poses:
        h.stream(bearings_from(x, y, yaw), per_pose, widths=widths_from(x, y))


def _teach(h, name: str = "lab_route") -> Path:
    h.set_parameters(route_name=name)
    response = h.call("start_teaching")
    assert response.success, response.message
    _pose_stream(h, [(6.0, 4.3, 0.0)], 0.5)  # standing still: milestone 0
    line = [(6.0 + 0.05 * k, 4.3 - 0.05 * k, 0.0) for k in range(1, 30)]
    _pose_stream(h, line)
    response = h.call("add_milestone")
    assert response.success, response.message
    end = line[-1]
    _pose_stream(h, [end], 0.5)  # standing still: the last milestone
    response = h.call("stop_teaching")
    assert response.success, response.message
    return Path(response.message.split(" to ")[1].split(":")[0])


def test_teach_saves_a_route_in_the_snapshot_directory(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        progress = _attach(h)
        path = _teach(h)
        assert path == tmp_path / "snapshots" / "routes" / "lab_route.yaml"
        route = load_route(path)
        assert len(route) >= 3  # start, by hand, end (and any automatic ones)
        assert route.milestones[0].snapshot.as_dict() == pytest.approx(
            bearings_from(6.0, 4.3, 0.0), abs=1e-6)
        h.wait_for(lambda: progress and progress[-1]["mode"] == "taught", 2.0, "taught")
        assert progress[-1]["n"] == len(route)
        # a second route of that name is refused (overwrite_snapshots is false)
        response = h.call("start_teaching")
        assert not response.success and "exists" in response.message


def test_repeat_drives_back_then_stale_bearings_and_cancel_stop(ros_context,
                                                               tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        progress = _attach(h)
        _teach(h)
        here = (7.45, 2.85, 0.0)  # the far end of the taught line
        _pose_stream(h, [here], 0.3)
        response = h.call("start_route")
        assert response.success, response.message
        assert "reverse" in response.message
        _pose_stream(h, [here], 1.0)
        assert any(not is_zero(c) for c in h.cmds_since(time.monotonic() - 0.5))
        h.wait_for(lambda: progress and progress[-1]["mode"] == "repeating", 2.0,
                   "repeating progress")
        last = progress[-1]
        assert last["n"] >= 2 and 1 <= last["k"] <= last["n"] and len(last["landmarks"]) == 3
        # stale bearings: zero within 0.6 s, state lost
        stopped = time.monotonic()
        h.wait_for(lambda: h.rx.cmd and is_zero(h.rx.cmd[-1][1])
                   and h.rx.cmd[-1][0] > stopped, 1.0, "zero Twist after bearings stop")
        first_zero = min(t for t, c in h.rx.cmd if t > stopped and is_zero(c))
        assert first_zero - stopped < 0.6
        h.wait_state("lost")
        _pose_stream(h, [here], 0.6)  # back: the repeat resumes
        assert h.last_state() != "lost"
        t = time.monotonic()
        assert h.call("cancel_homing").success
        _pose_stream(h, [here], 0.5)
        after = h.cmds_since(t)
        assert after and all(is_zero(c) for c in after)
        assert h.last_state() == "idle"


def test_a_repeat_reaches_the_start_of_the_route(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        progress = _attach(h)
        _teach(h)
        # the robot is carried back along the taught line: it passes every milestone
        # and the route is done at milestone 0
        route = load_route(tmp_path / "snapshots" / "routes" / "lab_route.yaml")
        _pose_stream(h, [(7.45, 2.85, 0.0)], 0.3)
        assert h.call("start_route").success
        back = [(6.0 + 0.05 * k, 4.3 - 0.05 * k, 0.0) for k in range(29, -1, -1)]
        _pose_stream(h, back, 0.1)
        _pose_stream(h, [(6.0, 4.3, 0.0)], 0.8)
        h.wait_state("reached", 5.0)
        h.wait_for(lambda: progress and progress[-1]["mode"] == "done", 2.0, "done")
        assert progress[-1]["milestone"] == 0 and progress[-1]["k"] == progress[-1]["n"]
        assert len(route) >= 2


def test_route_refusals_name_the_fault(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        _attach(h)
        results = h.set_parameters(route_name="../escape")
        assert not results[0].successful and "path separator" in results[0].reason
        results = h.set_parameters(route_direction="sideways")
        assert not results[0].successful
        _pose_stream(h, [(6.0, 4.3, 0.0)], 0.3)
        response = h.call("start_route")
        assert not response.success and "no such route" in response.message
        bad = tmp_path / "snapshots" / "routes" / "route.yaml"
        bad.parent.mkdir(parents=True)
        bad.write_text("format: anglenav_ros/route\nversion: 1\nmilestones: [")
        response = h.call("start_route")
        assert not response.success and "corrupt" in response.message
        assert h.call("add_milestone").success is False
        assert h.call("stop_teaching").success is False
        assert all(is_zero(c) for c in h.cmds_since(0.0))  # the node never drove


def test_route_services_follow_the_lifecycle(ros_context, tmp_path: Path) -> None:
    """Created on configure, refused to drive while inactive, gone after cleanup."""
    with harness(ros_context, tmp_path, parameters={"autostart": False},
                 wait_for_services=False) as h:
        client = h.probe.create_client(h.Trigger, "start_route")
        assert not client.wait_for_service(timeout_sec=0.5)  # unconfigured: none
        assert h.change_state("configure")
        progress = _attach(h)
        _teach(h)  # teaching drives nothing: allowed while inactive
        _pose_stream(h, [(7.45, 2.85, 0.0)], 0.3)
        refused = h.call("start_route")
        assert not refused.success and "inactive" in refused.message
        assert all(is_zero(c) for c in h.cmds_since(0.0))
        assert h.change_state("activate")
        _pose_stream(h, [(7.45, 2.85, 0.0)], 0.3)
        assert h.call("start_route").success
        _pose_stream(h, [(7.45, 2.85, 0.0)], 0.6)
        assert h.last_state() != "idle" and not is_zero(h.rx.cmd[-1][1])
        h.wait_for(lambda: progress and progress[-1]["mode"] == "repeating", 2.0,
                   "repeating progress")
        route_services = {f"/{s}" for s in SERVICES}

        def offered() -> set[str]:  # the goal node hosts them (file work off the control path)
            names = h.probe.get_service_names_and_types_by_node("homing_goals", "/")
            return {n for n, _ in names} & route_services

        assert offered() == route_services
        assert h.change_state("deactivate") and h.change_state("cleanup")
        h.wait_for(lambda: not offered(), 10.0, "route services destroyed on cleanup")
