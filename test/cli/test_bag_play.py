"""record / play over real DDS: timing, /clock, remapping, topic filters, QoS, bad bags."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
import yaml

from anglenav_ros.bagio import bag

pytestmark = pytest.mark.ros

PERIOD_NS = 100_000_000  # 10 Hz in the test bag


def _bag(path: Path, count: int = 20) -> Path:
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    with bag.BagWriter(path) as writer:
        writer.add_topic("/truth", JointState, qos=qos_profile_sensor_data)
        writer.add_topic("/chatter", String)
        for i in range(count):
            t_ns = 1_700_000_000 * 10**9 + i * PERIOD_NS
            msg = JointState(name=["L1"], position=[float(i)])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 10**9)
            writer.write("/truth", msg, t_ns)
            writer.write("/chatter", String(data=f"hello {i}"), t_ns + 1)
    return path


def _read_by_every_reader(path: Path) -> int:
    """Decode every message with rosbags (exact CDR), rclpy and mcap; return the count."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    raws = list(bag.read_serialized(path))
    for raw in raws:
        decoded = store.deserialize_cdr(raw.data, raw.msgtype)  # refuses a size mismatch
        exact = bytes(store.serialize_cdr(decoded, raw.msgtype))
        # DDS pads a sample to a multiple of 4 bytes, with zeros; nothing else may follow
        data = bytes(raw.data)
        assert data[:len(exact)] == exact, raw.topic
        assert len(data) - len(exact) < 4 and not any(data[len(exact):]), raw.topic
    assert len(list(bag.read_bag(path))) == len(raws)
    with (path / f"{path.name}.mcap").open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()], validate_crcs=True)
        assert sum(1 for _ in reader.iter_decoded_messages()) == len(raws)
    return len(raws)


@contextmanager
def _spinning(context: Any, name: str) -> Iterator[Any]:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    node = Node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        yield node
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        thread.join(timeout=2.0)


def _run(args: list[str], env: dict[str, str], timeout: float = 20.0) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "anglenav_ros", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_play_keeps_timing_publishes_clock_and_remaps(tmp_path: Path, ros_context: Any,
                                                      ros_env: dict[str, str]) -> None:
    from rclpy.qos import ReliabilityPolicy, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    path = _bag(tmp_path / "b")
    truth: list[tuple[float, float]] = []
    clock: list[int] = []
    chatter: list[str] = []
    with _spinning(ros_context, "play_probe") as node:
        node.create_subscription(JointState, "/moved",
                                 lambda m: truth.append((time.monotonic(), m.position[0])),
                                 qos_profile_sensor_data)
        node.create_subscription(Clock, "/clock",
                                 lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                 10)
        node.create_subscription(String, "/chatter", lambda m: chatter.append(m.data), 10)
        player = _run(["play", str(path), "--rate", "2", "--topics", "/truth",
                       "--remap", "/truth:=/moved", "--wait-for-subscribers", "8",
                       "--quiet"], ros_env)
        offered = []
        deadline = time.monotonic() + 10
        while not offered and time.monotonic() < deadline and player.poll() is None:
            offered = node.get_publishers_info_by_topic("/moved")
            time.sleep(0.02)
        out, err = player.communicate(timeout=25)
        time.sleep(0.3)
    assert player.returncode == 0, err
    # the recorded (sensor-data) QoS is what the player offers
    assert offered and offered[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["published"] == {"/moved": 20}
    assert [v for _, v in truth] == [float(i) for i in range(20)]
    assert chatter == []  # filtered out by --topics
    span = truth[-1][0] - truth[0][0]
    assert 0.8 * 0.95 < span < 0.95 * 1.5  # 19 periods of 0.1 s at rate 2 = 0.95 s
    start, end = 1_700_000_000 * 10**9, 1_700_000_000 * 10**9 + 19 * PERIOD_NS
    assert clock and clock == sorted(clock)
    assert start <= clock[0] and clock[-1] == end
    assert len(clock) >= 20  # 40 Hz over ~1 s of playback


def test_play_delivers_every_message_to_a_reader_that_joined_just_before(
        tmp_path: Path, ros_context: Any, ros_env: dict[str, str]) -> None:
    """A reader the player sees may not see the player yet: nothing is lost to that."""
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    path = _bag(tmp_path / "b", count=3)
    chatter: list[str] = []
    clock: list[int] = []
    with _spinning(ros_context, "late_reader") as node:
        node.create_subscription(String, "/chatter", lambda m: chatter.append(m.data), 10)
        node.create_subscription(Clock, "/clock",
                                 lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                 10)
        player = _run(["play", str(path), "--topics", "/chatter", "--rate", "10",
                       "--wait-for-subscribers", "8", "--min-clock-subscribers", "1",
                       "--quiet"], ros_env)
        out, err = player.communicate(timeout=25)
        time.sleep(0.3)
    assert player.returncode == 0, err
    assert json.loads(out.strip().splitlines()[-1])["published"] == {"/chatter": 3}
    assert chatter == ["hello 0", "hello 1", "hello 2"]
    assert clock and clock[0] == 1_700_000_000 * 10**9  # the bag's start, before any message


def test_play_refuses_a_truncated_bag_naming_the_file(tmp_path: Path,
                                                      ros_env: dict[str, str]) -> None:
    path = _bag(tmp_path / "b")
    mcap = path / "b.mcap"
    mcap.write_bytes(mcap.read_bytes()[:-200])
    player = _run(["play", str(path), "--quiet"], ros_env)
    out, err = player.communicate(timeout=20)
    assert player.returncode == 1
    assert str(mcap) in err and "truncated" in err
    assert out == ""


def test_play_refuses_a_corrupt_chunk_before_publishing(tmp_path: Path,
                                                        ros_env: dict[str, str]) -> None:
    from mcap.reader import make_reader

    path = _bag(tmp_path / "b")
    mcap = path / "b.mcap"
    with mcap.open("rb") as stream:
        index = make_reader(stream).get_summary().chunk_indexes[0]
    data = bytearray(mcap.read_bytes())
    data[index.chunk_start_offset + index.chunk_length - 40] ^= 0xFF
    mcap.write_bytes(bytes(data))
    player = _run(["play", str(path), "--quiet"], ros_env)
    _, err = player.communicate(timeout=20)
    assert player.returncode == 1 and str(mcap) in err and "corrupt" in err


def test_play_rejects_bad_flags(tmp_path: Path, ros_env: dict[str, str]) -> None:
    path = _bag(tmp_path / "b", count=2)
    for args, expected in ((["--rate", "0"], "must be > 0"),
                           (["--topics", "/nope"], "no topic /nope"),
                           (["--remap", "/truth"], "expected old:=new")):
        player = _run(["play", str(path), *args], ros_env)
        _, err = player.communicate(timeout=20)
        assert player.returncode != 0 and expected in err, err


def test_record_stores_messages_with_offered_qos(tmp_path: Path, ros_context: Any,
                                                 ros_env: dict[str, str]) -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    out_path = tmp_path / "rec"
    recorder = _run(["record", "/talk", "-o", str(out_path), "--max-messages", "5",
                     "--duration", "15", "--custom-data", "who=test"], ros_env)
    with _spinning(ros_context, "talker") as node:
        qos = QoSProfile(depth=5, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pub = node.create_publisher(String, "/talk", qos)
        deadline = time.monotonic() + 15
        i = 0
        while recorder.poll() is None and time.monotonic() < deadline:
            pub.publish(String(data=f"m{i}"))
            i += 1
            time.sleep(0.1)
    out, err = recorder.communicate(timeout=10)
    assert recorder.returncode == 0, err
    assert json.loads(out.strip().splitlines()[-1])["messages"] == 5
    info = bag.check_bag(out_path)
    assert info.custom_data == {"who": "test"}
    data = [m.data for _, m, _ in bag.read_bag(out_path)]
    assert len(data) == 5 and data == sorted(data, key=lambda s: int(s[1:]))
    assert _read_by_every_reader(out_path) == 5
    meta = yaml.safe_load((out_path / "metadata.yaml").read_text())
    offered = meta["rosbag2_bagfile_information"]["topics_with_message_count"][0][
        "topic_metadata"]["offered_qos_profiles"]
    assert offered[0]["durability"] == "transient_local"
    assert offered[0]["reliability"] == "reliable"


def test_record_refuses_existing_output(tmp_path: Path, ros_env: dict[str, str]) -> None:
    path = _bag(tmp_path / "b", count=1)
    recorder = _run(["record", "/x", "-o", str(path), "--duration", "1"], ros_env)
    _, err = recorder.communicate(timeout=20)
    assert recorder.returncode == 1 and "exists already" in err
    assert len(list(bag.read_bag(path))) == 2  # untouched


def test_record_refuses_a_bad_qos_override_file(tmp_path: Path,
                                                ros_env: dict[str, str]) -> None:
    overrides = tmp_path / "qos.yaml"
    overrides.write_text("/x: {reliability: sometimes}\n")
    recorder = _run(["record", "/x", "-o", str(tmp_path / "rec"), "--duration", "3",
                     "--qos-profile-overrides-path", str(overrides)], ros_env)
    _, err = recorder.communicate(timeout=20)
    assert recorder.returncode == 1 and "bad reliability 'sometimes'" in err
    overrides.unlink()
    recorder = _run(["record", "/x", "-o", str(tmp_path / "rec2"), "--duration", "1",
                     "--qos-profile-overrides-path", str(overrides)], ros_env)
    _, err = recorder.communicate(timeout=20)
    assert recorder.returncode == 1 and str(overrides) in err
    assert not (tmp_path / "rec").exists() and not (tmp_path / "rec2").exists()


def test_killed_recording_is_recovered_by_reindex(tmp_path: Path, ros_context: Any,
                                                  ros_env: dict[str, str]) -> None:
    """SIGKILL record mid-run: reindex keeps every message up to the last chunk, in order."""
    import signal

    from rclpy.qos import QoSProfile
    from std_msgs.msg import String

    interval = 0.3
    out_path = tmp_path / "killed"
    recorder = _run(["record", "/count", "-o", str(out_path), "--chunk-interval",
                     str(interval), "--duration", "60"], ros_env)
    sent: list[int] = []  # wall time (ns) each message was published
    try:
        with _spinning(ros_context, "counter") as node:
            pub = node.create_publisher(String, "/count", QoSProfile(depth=100))
            deadline = time.monotonic() + 20
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                assert recorder.poll() is None, recorder.communicate()[1]
                time.sleep(0.05)
            assert pub.get_subscription_count() >= 1, "record never subscribed"
            time.sleep(0.5)  # the recorder's reader is matched as well
            for i in range(150):  # 3 s at 50 Hz
                sent.append(time.time_ns())
                pub.publish(String(data=str(i)))
                time.sleep(0.02)
            recorder.send_signal(signal.SIGKILL)
            killed = time.time_ns()
            recorder.wait(timeout=10)
    finally:
        if recorder.poll() is None:
            recorder.kill()
        recorder.communicate(timeout=10)
    assert recorder.returncode == -signal.SIGKILL
    assert not (out_path / "metadata.yaml").exists()
    with pytest.raises(bag.BagError, match="reindex"):
        bag.bag_info(out_path)

    tool = subprocess.run([sys.executable, "-m", "anglenav_ros", "reindex", str(out_path)],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert tool.returncode == 0, tool.stderr
    report = json.loads(tool.stdout)
    assert report["files"][0]["complete"] is False

    info = bag.check_bag(out_path)
    items = [(int(m.data), t) for _, m, t in bag.read_bag(out_path)]
    assert info.message_count == len(items)
    numbers = [n for n, _ in items]
    assert numbers == list(range(len(numbers)))  # nothing lost before the end, in order
    times = [t for _, t in items]
    assert times == sorted(times)
    for n, t in items:  # stamped on receipt: after publishing, before the kill
        assert sent[n] <= t <= killed
    # lost at most the last chunk: what arrived more than one chunk interval (plus
    # delivery slack) before the kill is on disk
    margin_ns = int((interval + 0.5) * 1e9)
    must_have = sum(1 for s in sent if s < killed - margin_ns)
    assert len(items) >= must_have > 50, (len(items), must_have)
    meta = yaml.safe_load((out_path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["ros_distro"] == bag.ros_distro() and meta["message_count"] == len(items)
    assert meta["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"][0][
        "depth"] in (0, 100)


def test_demo_bag_records_the_offered_qos_and_exact_cdr(tmp_path: Path,
                                                        ros_context: Any) -> None:
    """The demo's bag: QoS as the publishers offer it, every message readable by rosbags."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from anglenav_ros.cli.demo_probe import DemoProbe
    from anglenav_ros.sim.world import load_lab_world

    out_path = tmp_path / "demo_bag"
    probe = DemoProbe(load_lab_world("lab"), str(out_path), 1.0, context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(probe)
    with _spinning(ros_context, "tracker_like") as node:
        bearings = node.create_publisher(JointState, "/bearings", QoSProfile(depth=10))
        errors = node.create_publisher(Float64, "/homing_error", QoSProfile(
            depth=3, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        deadline = time.monotonic() + 15
        while (bearings.get_subscription_count() < 1 or errors.get_subscription_count() < 1) \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        sent = 0
        while time.monotonic() < deadline and sent < 20:
            msg = JointState(name=["L1", "L2", "L3"], position=[0.1 * sent, 1.0, -2.0])
            msg.header.stamp.sec = 100 + sent
            bearings.publish(msg)
            errors.publish(Float64(data=0.5 * sent))
            sent += 1
            end = time.monotonic() + 0.05
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    probe.close()
    executor.shutdown()
    probe.destroy_node()

    meta = yaml.safe_load((out_path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topics["/bearings"]["message_count"] >= 15
    offered = topics["/bearings"]["topic_metadata"]["offered_qos_profiles"]
    assert [q["reliability"] for q in offered] == ["reliable"]  # as the publisher offers it
    offered = topics["/homing_error"]["topic_metadata"]["offered_qos_profiles"]
    assert [q["durability"] for q in offered] == ["transient_local"]
    assert _read_by_every_reader(out_path) == meta["message_count"]


def test_record_refuses_bad_chunk_bounds(tmp_path: Path, ros_env: dict[str, str]) -> None:
    for flags, expected in ((["--chunk-size", "0"], "chunk size must be in"),
                            (["--chunk-size", str(2**21)], "chunk size must be in"),
                            (["--chunk-interval", "0"], "--chunk-interval must be > 0")):
        out_path = tmp_path / f"rec{len(flags[1])}"
        recorder = _run(["record", "/x", "-o", str(out_path), "--duration", "1", *flags],
                        ros_env)
        _, err = recorder.communicate(timeout=20)
        assert recorder.returncode == 1 and expected in err, err
        assert not out_path.exists()
