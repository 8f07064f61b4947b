"""Replay the bags of bags/ over DDS into the real nodes and check what they publish.

``play`` (a subprocess, publishing /clock) feeds the recorded images to the ``tracker``
node, whose bearings drive the ``homing`` node; both run on sim time, as on a robot
replaying a bag with ``ros2 bag play --clock``.  A probe node in the test records
bearings, cmd_vel and homing_state and calls the snapshot and homing services.  The
``bearings_truth`` variant feeds the bag's ground-truth bearings to ``homing`` instead
of the tracker's, which pins the homing side of the loop exactly.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from anglenav_ros.bagio import bag

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
BAGS = REPO / "bags"
# the ground-truth variants pin the homing side exactly; they double the run time: slow
SOURCES = ["tracker", pytest.param("bearings_truth", marks=pytest.mark.slow)]


def _details(name: str) -> dict[str, Any]:
    return json.loads(bag.bag_info(BAGS / name).custom_data["details"])


def _truth(name: str) -> dict[int, dict[str, tuple[float, float]]]:
    """Ground truth per stamp (ns): id -> (bearing, visible fraction)."""
    return {t: {n: (p, e) for n, p, e in zip(m.name, m.position, m.effort, strict=True)}
            for _, m, t in bag.read_bag(BAGS / name, ["/bearings_truth"])}


def _odom(name: str) -> list[tuple[int, float, float, float]]:
    out = []
    for _, m, t in bag.read_bag(BAGS / name, ["/odom"]):
        q = m.pose.pose.orientation
        out.append((t, m.pose.pose.position.x, m.pose.pose.position.y,
                    2.0 * math.atan2(q.z, q.w)))
    return out


def _tracker_available() -> bool:
    try:
        import anglenav_ros.nodes.tracker_node  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class Probe:
    """What the probe node received: (stamp ns or sim-time ns, message) lists."""

    bearings: list[tuple[int, dict[str, float]]] = field(default_factory=list)
    cmd: list[tuple[int, float, float]] = field(default_factory=list)  # sim ns, vx, wz
    states: list[tuple[int, str]] = field(default_factory=list)
    clock_ns: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)


@contextmanager
def _probe(context: Any) -> Iterator[tuple[Any, Probe]]:
    from geometry_msgs.msg import Twist
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    node = Node("replay_probe", context=context)
    got = Probe()

    def on_clock(msg: Clock) -> None:
        got.clock_ns = msg.clock.sec * 10**9 + msg.clock.nanosec

    def on_bearings(msg: JointState) -> None:
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        with got.lock:
            got.bearings.append((stamp, dict(zip(msg.name, msg.position, strict=True))))
            # Bearings carry the simulated time too: a /clock sample missed (a late
            # match with a new player) must not leave the probe's clock behind.
            got.clock_ns = max(got.clock_ns, stamp)

    def on_cmd(msg: Twist) -> None:
        with got.lock:
            got.cmd.append((got.clock_ns, msg.linear.x, msg.angular.z))

    def on_state(msg: String) -> None:
        with got.lock:
            got.states.append((got.clock_ns, msg.data))

    node.create_subscription(Clock, "/clock", on_clock, 10)
    node.create_subscription(JointState, "/bearings", on_bearings, qos_profile_sensor_data)
    node.create_subscription(Twist, "/cmd_vel", on_cmd, 50)
    node.create_subscription(String, "/homing_state", on_state,
                             QoSProfile(depth=5, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        yield node, got
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        thread.join(timeout=2.0)


def _wait_for_service(node: Any, service: str, timeout: float = 15.0) -> None:
    from std_srvs.srv import Trigger

    client = node.create_client(Trigger, service)
    try:
        assert client.wait_for_service(timeout_sec=timeout), f"{service} not offered"
    finally:
        node.destroy_client(client)


def _wait_for_subscriber(node: Any, topic: str, timeout: float = 15.0) -> None:
    assert _wait_for(lambda: node.count_subscribers(topic) > 0, timeout), \
        f"nobody subscribes {topic}"


def _call(node: Any, service: str, timeout: float = 5.0) -> Any:
    from std_srvs.srv import Trigger

    client = node.create_client(Trigger, service)
    try:
        assert client.wait_for_service(timeout_sec=timeout), f"{service} not offered"
        future = client.call_async(Trigger.Request())
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert future.done(), f"{service} did not answer"
        return future.result()
    finally:
        node.destroy_client(client)


def _start(args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    # output to a file: a node logging a lot must never block on a full pipe
    with log.open("w") as stream:
        return subprocess.Popen([sys.executable, "-m", "anglenav_ros", *args], env=env,
                                stdout=stream, stderr=subprocess.STDOUT, text=True)


@contextmanager
def _nodes(source: str, env: dict[str, str], homing_params: dict[str, Any], logs: Path,
           tracker_params: dict[str, Any] | None = None,
           homing: bool = True) -> Iterator[dict[str, subprocess.Popen]]:
    """Start the tracker (for the tracker source) and homing nodes on sim time."""
    procs: dict[str, subprocess.Popen] = {}
    try:
        if source == "tracker":
            params = {"use_sim_time": True, "transport": "compressed", **(tracker_params or {})}
            procs["tracker"] = _start(["tracker", "--ros-args", *_params(params)], env,
                                      logs / "tracker.log")
        if homing:
            params = {"use_sim_time": True, **homing_params}
            if source == "bearings_truth":
                params.setdefault("min_confidence", 0.5)  # effort = visible fraction
            procs["homing"] = _start(["homing", "--ros-args", *_params(params)], env,
                                     logs / "homing.log")
        yield procs
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(2)
        for proc in procs.values():
            try:
                # short: on sim time a stopped /clock can hold a node's shutdown back
                proc.wait(timeout=2)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _params(params: dict[str, Any]) -> list[str]:
    out = []
    for key, value in params.items():
        text = json.dumps(value) if not isinstance(value, str) else value
        out += ["-p", f"{key}:={text.lower() if isinstance(value, bool) else text}"]
    return out


def _play(name: str, env: dict[str, str], *args: str, source: str, clock_readers: int,
          timeout: float = 25.0) -> dict[str, Any]:
    topics = ["/image/compressed"] if source == "tracker" else ["/bearings_truth"]
    # truth bearings go to the homing node and the probe; images to the tracker alone
    extra = [] if source == "tracker" else ["--remap", "/bearings_truth:=/bearings",
                                            "--min-subscribers", "2"]
    proc = subprocess.run(
        [sys.executable, "-m", "anglenav_ros", "play", str(BAGS / name), "--quiet",
         "--topics", *topics, *extra, "--wait-for-subscribers", "10",
         "--min-clock-subscribers", str(clock_readers), *args],
        env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


class _Player(threading.Thread):
    """Run ``_play`` in the background; ``join`` re-raises what it raised."""

    def __init__(self, play: Any) -> None:
        super().__init__(daemon=True)
        self._play, self.error = play, None
        self.start()

    def run(self) -> None:
        try:
            self._play()
        except BaseException as exc:  # noqa: BLE001 - handed to the test thread by join
            self.error = exc

    def join(self, timeout: float | None = None) -> None:
        super().join(timeout)
        if self.error is not None:
            raise self.error


def _wait_for(predicate: Any, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return predicate()


def _transitions(states: list[tuple[int, str]], t0: int) -> list[tuple[float, str]]:
    """State changes with their sim time (s from the bag start), for failure messages."""
    out: list[tuple[float, str]] = []
    for t, s in states:
        if not out or out[-1][1] != s:
            out.append((round((t - t0) / 1e9, 2), s))
    return out


def _skip_without_tracker(source: str) -> None:
    if source == "tracker" and not _tracker_available():
        pytest.skip("the tracker node is not in the package yet")


def _bearing_tolerance(source: str) -> float:
    return 1e-9 if source == "bearings_truth" else math.radians(0.3)  # tracker p99 target


# ----------------------------------------------------------------------------- tests


@pytest.mark.parametrize("source", SOURCES)
def test_homing_run_capture_then_cmd_vel_toward_goal(source: str, tmp_path: Path,
                                                     ros_context: Any,
                                                     ros_env: dict[str, str]) -> None:
    from anglenav_ros.nav.snapshot_store import load_snapshot

    _skip_without_tracker(source)
    details = _details("homing_run")
    truth = _truth("homing_run")
    odom = _odom("homing_run")
    t0 = min(truth)
    goal_view_end = details["goal_view"][1]
    gx, gy, _ = details["goal_pose"]
    params = {"snapshot_dir": str(tmp_path), "snapshot_name": "goal_A",
              "capture_window": 0.5}
    with _probe(ros_context) as (node, got), _nodes(source, ros_env, params, tmp_path) as procs:
        _wait_for_service(node, "/capture_snapshot")
        if source == "tracker":
            _wait_for_subscriber(node, "/image/compressed")
        # 1. the goal view: bearings per frame, then capture the snapshot there
        # A player that starts while the new nodes' endpoints are still being matched
        # loses its first best-effort frames; the goal view is played again then (the
        # same stamps: every bearing is still checked against the truth below).
        for _ in range(3):
            _play("homing_run", ros_env, "--playback-duration", str(goal_view_end - 0.1),
                  source=source,
                  clock_readers=1 + len(procs))
            if _wait_for(lambda: len(got.bearings) >= 9, 5.0):
                break
        assert len(got.bearings) >= 9, procs
        for stamp, seen in got.bearings:
            assert stamp in truth
            for k, (b, _) in truth[stamp].items():
                assert abs(math.remainder(seen[k] - b, 2 * math.pi)) <= \
                    _bearing_tolerance(source), (k, stamp)
        answer = _call(node, "/capture_snapshot")
        assert answer.success, answer.message
        snapshot = load_snapshot(tmp_path / "goal_A.yaml")
        assert snapshot.ids == ("L1", "L2", "L3")
        for k, b in zip(snapshot.ids, snapshot.bearings, strict=True):
            assert abs(math.remainder(b - truth[t0][k][0], 2 * math.pi)) <= \
                max(_bearing_tolerance(source), 1e-9), k
        # 2. the run from the start pose: the node's commands at each recorded pose.
        # Homing starts once the run's bearings flow, as an operator starts it with the
        # camera running: started while the bag is paused, the first /clock of the run
        # would age the last goal-view bearings past bearings_timeout (a correct stop).
        # In real time: a faster replay ages bearings past the 0.5 s timeout (simulated)
        # in transit on a loaded machine, and the node stops, correctly, on stale data.
        with got.lock:
            got.cmd.clear()
        run_start = t0 + int(goal_view_end * 1e9)
        player = _Player(lambda: _play("homing_run", ros_env, "--start-offset",
                                       str(goal_view_end), source=source,
                                       clock_readers=1 + len(procs), timeout=45.0))
        assert _wait_for(lambda: any(s >= run_start for s, _ in got.bearings), 15.0), procs
        assert _call(node, "/start_homing").success
        player.join()
        time.sleep(0.3)
    with got.lock:
        cmds = list(got.cmd)
        states = [s for _, s in got.states]
        received = list(got.bearings)
    # bearings per frame over the whole bag, each at its image's stamp
    assert len({stamp for stamp, _ in received}) >= 0.9 * len(truth)
    for stamp, seen in received:
        for k, (b, visible) in truth[stamp].items():
            if visible >= 0.5:
                assert abs(math.remainder(seen[k] - b, 2 * math.pi)) <= \
                    _bearing_tolerance(source), (k, stamp)
    assert "basic_certain" in states or "basic_uncertain" in states, states
    assert "lost" not in states, _transitions(got.states, t0)
    moving = 0
    checked = 0
    for t_ns, vx, wz in cmds:
        pose = [p for p in odom if p[0] <= t_ns]
        if not pose or t_ns < t0 + int(goal_view_end * 1e9):
            continue
        _, x, y, yaw = pose[-1]
        dist = math.hypot(gx - x, gy - y)
        assert math.isfinite(vx) and math.isfinite(wz)
        assert abs(vx) <= 0.30 + 1e-9 and abs(wz) <= 0.1 + 1e-9
        if dist < 0.1:
            continue  # at the goal: any small correction is fine
        checked += 1
        heading_to_goal = math.remainder(math.atan2(gy - y, gx - x) - yaw, 2 * math.pi)
        if vx > 0.02:
            moving += 1
            assert abs(heading_to_goal) < math.pi / 2, (t_ns, vx, heading_to_goal)
        if abs(heading_to_goal) > 0.3 and abs(wz) > 0.02:
            assert math.copysign(1, wz) == math.copysign(1, heading_to_goal), (t_ns, wz)
    assert checked >= 20 and moving >= checked // 2, (checked, moving)


@pytest.mark.parametrize("source", SOURCES)
def test_occluded_landmark_stops_the_base_past_the_timeout(source: str, tmp_path: Path,
                                                          ros_context: Any,
                                                          ros_env: dict[str, str]) -> None:
    from anglenav_ros.nav.snapshot import Snapshot
    from anglenav_ros.nav.snapshot_store import save_snapshot
    from anglenav_ros.sim.world import load_lab_world

    _skip_without_tracker(source)
    details = _details("occluded_landmark")
    truth = _truth("occluded_landmark")
    t0 = min(truth)
    world = load_lab_world()
    gx, gy = world.goals[details["goal"]]
    goal = Snapshot.from_mapping(world.true_bearings(gx, gy, 0.0), world.landmark_ids)
    save_snapshot(tmp_path / "goal_A.yaml", goal, source="test", stamp=0.0)
    hidden_from, hidden_to = (t0 + int(s * 1e9) for s in details["hidden"])
    timeout = 0.5
    params = {"snapshot_dir": str(tmp_path), "goal": "goal_A", "bearings_timeout": timeout}
    with _probe(ros_context) as (node, got), _nodes(source, ros_env, params, tmp_path) as procs:
        _wait_for_service(node, "/start_homing")
        if source == "tracker":
            _wait_for_subscriber(node, "/image/compressed")
        for _ in range(3):  # best-effort bearings: a reader matched late misses a short play
            _play("occluded_landmark", ros_env, "--playback-duration", "1.0", source=source,
                  clock_readers=1 + len(procs))
            if _wait_for(lambda: got.bearings, 5.0):
                break
        assert got.bearings, procs
        answer = _call(node, "/start_homing")
        assert answer.success, answer.message
        # Real time: bearings older than the 0.5 s timeout (simulated) are a correct stop,
        # and on a loaded machine a faster replay would age them past it in transit.
        _play("occluded_landmark", ros_env, "--start-offset", "1.0", source=source,
              clock_readers=1 + len(procs), timeout=45.0)
        time.sleep(0.3)
    with got.lock:
        cmds = list(got.cmd)
        seen = list(got.bearings)
        states = list(got.states)
    landmark = details["landmark"]
    if source == "tracker":
        for stamp, bearings in seen:
            if hidden_from <= stamp <= hidden_to:
                assert landmark not in bearings, stamp  # never guessed while hidden
    before = [(t, vx, wz) for t, vx, wz in cmds if t < hidden_from - 300_000_000]
    after = [(t, vx, wz) for t, vx, wz in cmds if t > hidden_to + 1_000_000_000]
    assert any(abs(vx) > 0 or abs(wz) > 0 for _, vx, wz in before), before
    assert any(abs(vx) > 0 or abs(wz) > 0 for _, vx, wz in after), after
    # The stop comes in time (by the timeout after the landmark is gone, or earlier as
    # the tracker loses it while it disappears) and holds through the occlusion.
    deadline = hidden_from + int(timeout * 1e9) + 500_000_000
    reported = [s for t, s in states if deadline <= t <= hidden_to]  # a state per tick
    assert reported and set(reported) == {"lost"}, reported
    during = [(t, vx, wz) for t, vx, wz in cmds if deadline <= t <= hidden_to]
    assert all(vx == 0.0 and wz == 0.0 for _, vx, wz in during), during
    hold = 2_000_000_000  # stop_hold, the node's default
    zeros = [t for t, vx, wz in cmds if hidden_from - 1_500_000_000 <= t <= deadline + hold
             and vx == 0.0 and wz == 0.0]
    assert zeros, (_transitions(states, t0),  # the stop was sent...
                   [(round((t - t0) / 1e9, 2), vx, wz) for t, vx, wz in cmds])
    # ...for stop_hold, then silence until the landmark is back: a mux behind the node
    # can hand the base over meanwhile.
    quiet_from = deadline + hold + 500_000_000
    assert quiet_from < hidden_to - 1_000_000_000
    assert not [c for c in cmds if quiet_from <= c[0] <= hidden_to], "not silent"


def test_corrupt_frames_are_dropped_and_the_tracker_goes_on(tmp_path: Path,
                                                           ros_context: Any,
                                                           ros_env: dict[str, str]) -> None:
    _skip_without_tracker("tracker")
    details = _details("corrupt_frames")
    truth = _truth("corrupt_frames")
    stamps = sorted(truth)
    bad = {stamps[int(i)] for i in details["corrupt"]}
    recorded = tmp_path / "tracker_out"
    with _probe(ros_context) as (node, got), \
            _nodes("tracker", ros_env, {}, tmp_path, homing=False) as procs:
        # what the tracker publishes is also recorded with `record`, as a user would
        recorder = _start(["record", "/bearings", "-o", str(recorded), "--duration", "25"],
                          ros_env, tmp_path / "record.log")
        _wait_for_subscriber(node, "/image/compressed")
        assert _wait_for(lambda: node.count_subscribers("/bearings") >= 2, 15.0)
        _play("corrupt_frames", ros_env, "--rate", "2", source="tracker",
              clock_readers=1 + len(procs))
        _wait_for(lambda: len(got.bearings) >= len(stamps) - len(bad), 3.0)
        assert procs["tracker"].poll() is None, "the tracker died on a bad frame"
        # ... and still works after them
        _play("corrupt_frames", ros_env, "--rate", "4", "--start-offset", "3.1",
              "--playback-duration", "0.5", source="tracker",
              clock_readers=1 + len(procs))
        time.sleep(0.3)
        recorder.send_signal(2)
        assert recorder.wait(timeout=10) == 0, (tmp_path / "record.log").read_text()
    log = (tmp_path / "tracker.log").read_text()
    in_bag = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
              for _, m, _ in bag.read_bag(recorded, ["/bearings"])}
    assert in_bag == set(stamps) - bad
    got_stamps = [s for s, _ in got.bearings]
    assert set(got_stamps) & bad == set()
    assert set(stamps) - bad <= set(got_stamps)
    for stamp, bearings in got.bearings:
        for k, (b, _) in truth[stamp].items():
            assert abs(math.remainder(bearings[k] - b, 2 * math.pi)) <= math.radians(0.3)
    # errors are throttled: at least one line, at ERROR level, naming topic and fault
    errors = [line for line in log.splitlines() if "[ERROR]" in line]
    assert errors and all("image/compressed" in line for line in errors), log
    assert any("corrupt" in line or "truncated" in line for line in errors), log
