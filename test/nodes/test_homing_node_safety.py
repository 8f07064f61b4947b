"""What a hostile or careless peer on the domain tries against the homing node (issue 12).

A goal read that blocks, files outside the snapshot directory, FIFOs, devices, links and
oversized files as goals, and every gain and limit raised at run time: the commands keep
flowing, the watchdog's stop comes in time, and no command exceeds the hard limits.
"""

from __future__ import annotations

import math
import os
import threading
import time
from pathlib import Path

import pytest
from homing_harness import GOALS, IDS, bearings_from, command_ok, harness, is_zero, twist_of

import anglenav_ros.nodes.homing_node as homing_node
from anglenav_ros.nav.laws import basic_law
from anglenav_ros.nav.snapshot import Snapshot

pytestmark = pytest.mark.ros

MOVING = {"basic_uncertain", "basic_certain", "complementary"}
START = (9.0, 2.0, 0.0)  # goal A is behind-left: the base turns at its limit


def _capture_goal(h, name: str = "goal_a") -> Path:
    h.set_parameters(snapshot_name=name)
    h.stream(bearings_from(*GOALS["A"], 0.0), 0.35)
    response = h.call("capture_snapshot")
    assert response.success, response.message
    return Path(response.message.split(" to ")[1].split(" (")[0])


def _largest_gap(times: list[float]) -> float:
    return max((b - a for a, b in zip(times, times[1:])), default=math.inf)


def test_a_blocked_goal_read_never_delays_commands_or_the_stop(ros_context, tmp_path: Path,
                                                               monkeypatch) -> None:
    """A goal read that blocks while the base moves: commands flow, the stop is on time.

    The read is a FIFO opened the old, blocking way, as a hung network mount would
    block; cancel_homing still answers meanwhile.
    """
    fifo = tmp_path / "hung_fifo"
    os.mkfifo(fifo)
    reading = threading.Event()

    def hung_read(path, expected_ids=None):
        reading.set()
        Path(fifo).read_bytes()  # blocks until a writer opens the FIFO and closes it
        raise homing_node.SnapshotError(f"{path}: released")

    with harness(ros_context, tmp_path) as h:
        _capture_goal(h)
        assert h.call("start_homing").success
        pose = bearings_from(*START)
        h.stream(pose, 0.6)
        assert h.last_state() in MOVING and not is_zero(h.rx.cmd[-1][1])
        monkeypatch.setattr(homing_node, "read_snapshot_file", hung_read)
        blocked = h.clients["start_homing"].call_async(h.Trigger.Request())
        assert reading.wait(5.0), "start_homing never reached the file read"
        try:
            t = time.monotonic()
            h.stream(pose, 1.5)
            with h.rx.lock:
                times = [when for when, _ in h.rx.cmd if when >= t]
            gap = _largest_gap(times)
            print(f"while the goal read hangs: {len(times)} commands in 1.5 s, largest gap "
                  f"{gap:.3f} s")
            assert len(times) >= 10 and gap <= 0.25
            assert not is_zero(h.rx.cmd[-1][1]) and not blocked.done()
            # The bearings stop: the watchdog's zero comes within 0.6 s.
            last = time.monotonic()
            h.publish(pose)
            h.wait_for(lambda: any(is_zero(c) for when, c in h.rx.cmd if when > last), 2.0,
                       "zero command after the bearings stopped")
            first_zero = min(when for when, c in h.rx.cmd if when > last and is_zero(c))
            print(f"bearings stopped -> zero after {first_zero - last:.3f} s")
            assert first_zero - last <= 0.6
            assert h.call("cancel_homing").success  # not queued behind the file read
        finally:
            with open(fifo, "wb"):  # release the reader
                pass
        h.wait_for(blocked.done, 5.0, "start_homing answer after the release")
        response = blocked.result()
        assert not response.success and "released" in response.message


@pytest.mark.parametrize("kind", ["fifo", "device", "link_out", "directory", "oversized"])
def test_goal_files_that_are_not_snapshots_are_refused_at_once(ros_context, tmp_path: Path,
                                                               kind: str) -> None:
    directory = tmp_path / "snapshots"
    directory.mkdir()
    target = directory / f"{kind}.yaml"
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "device":
        target.symlink_to("/dev/zero")
    elif kind == "link_out":
        outside = tmp_path / "outside.yaml"
        outside.write_text("format: anglenav_ros/snapshot\n")
        target.symlink_to(outside)
    elif kind == "directory":
        target.mkdir()
    else:
        target.write_bytes(b"#" * (1 << 20))
    with harness(ros_context, tmp_path) as h:
        assert h.set_parameters(goal=kind)[0].successful
        t = time.monotonic()
        response = h.call("start_homing", timeout=3.0)
        took = time.monotonic() - t
        assert not response.success and str(target) in response.message
        assert any(w in response.message for w in ("not a regular file", "symbolic link",
                                                   "more than a snapshot's")), \
            response.message
        assert took < 1.0
        h.wait_state("idle")  # the latched state may arrive after the services
        assert not h.rx.cmd


def test_goal_refusals_never_quote_the_file(ros_context, tmp_path: Path) -> None:
    secret = "password=hunter2"
    directory = tmp_path / "snapshots"
    directory.mkdir()
    (directory / "leak.yaml").write_text(f"{secret}: [unclosed\n")
    (directory / "leak2.yaml").write_text(f"format: {secret}\n")
    with harness(ros_context, tmp_path) as h:
        for name in ("leak", "leak2"):
            assert h.set_parameters(goal=name)[0].successful
            response = h.call("start_homing")
            assert not response.success and name in response.message
            assert "hunter2" not in response.message


def test_paths_and_directories_cannot_be_changed_by_a_peer(ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        for values, reason in (({"goal": "/etc/passwd"}, "never a path"),
                               ({"goal": "../outside"}, "never a path"),
                               ({"snapshot_name": "/tmp/evil"}, "path separator"),
                               ({"snapshot_dir": str(tmp_path / "elsewhere")}, "read-only"),
                               ({"goal_dir": "/etc"}, "read-only"),
                               ({"overwrite_snapshots": True}, "read-only"),
                               ({"use_sim_time": True}, "fixed at start-up")):
            result = h.set_parameters(**values)[0]
            assert not result.successful, values
            assert reason in result.reason, (values, result.reason)
        assert not (tmp_path / "elsewhere").exists()


def test_goals_from_a_directory_set_at_start_up(ros_context, tmp_path: Path) -> None:
    """An operator who keeps goals elsewhere says so with the read-only goal_dir."""
    with harness(ros_context, tmp_path) as h:
        stored = _capture_goal(h, "kept")
    goals = tmp_path / "goals"
    goals.mkdir()
    (goals / "kept.yaml").write_bytes(stored.read_bytes())
    with harness(ros_context, tmp_path, parameters={"goal_dir": str(goals),
                                                    "goal": "kept"}) as h:
        response = h.call("start_homing")
        assert response.success and str(goals / "kept.yaml") in response.message


def test_every_gain_and_limit_raised_at_run_time_stays_within_the_hard_limits(
        ros_context, tmp_path: Path) -> None:
    with harness(ros_context, tmp_path) as h:
        _capture_goal(h)
        raised = {"max_linear": 5.0, "max_angular": 10.0, "max_linear_accel": 50.0,
                  "max_angular_accel": 100.0, "k_linear": 100.0, "k_angular": 100.0,
                  "align_angle": math.pi / 2, "rate": 100.0}
        results = h.set_parameters(**raised)
        assert all(r.successful for r in results), [r.reason for r in results]
        for name in ("base_max_linear", "base_max_angular", "base_max_linear_accel",
                     "base_max_angular_accel", "holonomic"):
            value = True if name == "holonomic" else 9.0
            result = h.set_parameters(**{name: value})[0]
            assert not result.successful and "read-only" in result.reason, name
        assert h.call("start_homing").success
        t = time.monotonic()
        h.stream(bearings_from(*START), 1.5)  # turning toward M
        turning = [twist_of(c) for c in h.cmds_since(t)]
        x, y, _ = START
        current = Snapshot.from_mapping(bearings_from(*START), IDS)
        goal = Snapshot.from_mapping(bearings_from(*GOALS["A"], 0.0), IDS)
        m = basic_law(current, goal)
        t = time.monotonic()
        h.stream(bearings_from(x, y, math.atan2(m[1], m[0])), 2.5)  # facing M: full speed
        driving = [twist_of(c) for c in h.cmds_since(t)]
        assert turning and driving
        assert max(abs(c.angular.z) for c in turning) == pytest.approx(0.1)
        assert max(c.linear.x for c in driving) == pytest.approx(0.30, abs=1e-6)
        assert all(command_ok(c, 0.30, 0.1) for _, c in h.rx.cmd)
        tuned, hard = h.node.limits_in_force
        assert (tuned.max_linear, tuned.max_angular) == (0.30, 0.1)
        assert (tuned.max_linear_accel, tuned.max_angular_accel) == (0.3, 0.3)


def test_a_blocked_log_never_delays_commands_or_the_stop(ros_context, tmp_path: Path) -> None:
    """The log's output stuck (a full pipe nobody reads): commands and the stop go on."""
    release = threading.Event()

    class StuckLogger:
        def info(self, text: str) -> None:
            release.wait()

        warning = error = info

    with harness(ros_context, tmp_path) as h:
        _capture_goal(h)
        h.node._log._logger = StuckLogger()
        try:
            assert h.call("start_homing").success  # logs: the log thread now hangs
            pose = bearings_from(*START)
            t = time.monotonic()
            h.stream(pose, 1.5)
            with h.rx.lock:
                times = [when for when, _ in h.rx.cmd if when >= t]
            assert len(times) >= 10 and _largest_gap(times) <= 0.25
            assert not is_zero(h.rx.cmd[-1][1])
            last = time.monotonic()
            h.publish(pose)
            h.wait_for(lambda: any(is_zero(c) for when, c in h.rx.cmd if when > last), 2.0,
                       "zero command after the bearings stopped")
            first_zero = min(when for when, c in h.rx.cmd if when > last and is_zero(c))
            assert first_zero - last <= 0.6
            assert h.call("cancel_homing").success
        finally:
            release.set()
