"""bag.py: rosbag2 MCAP round trips, Jazzy metadata, damaged bags, the bags/ library."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from anglenav_ros.bagio import bag
from anglenav_ros.common.errors import BagError

REPO = Path(__file__).resolve().parents[2]
BAGS = REPO / "bags"
LIBRARY = sorted(p for p in BAGS.iterdir() if (p / "metadata.yaml").is_file())
#: Every bag shipped under bags/, the generated fixtures and recorded runs (bags/routes/) alike.
SHIPPED = sorted(p.parent for p in BAGS.rglob("metadata.yaml"))


def _small_bag(path: Path, frames: int = 5) -> Path:
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import CompressedImage, JointState

    with bag.BagWriter(path) as writer:
        writer.add_topic("image/compressed", CompressedImage, qos=qos_profile_sensor_data)
        for i in range(frames):
            image = CompressedImage(format="jpeg", data=bytes([i]) * (2000 + i))
            image.header.stamp.sec = 100 + i
            writer.write("image/compressed", image, (100 + i) * 10**9)
            truth = JointState(name=["L1", "L2", "L3"], position=[0.1 * i, -0.2, 3.0])
            writer.write("/bearings_truth", truth, (100 + i) * 10**9 + 1)
    return path


def test_round_trip_keeps_messages_order_and_times(tmp_path: Path) -> None:
    path = _small_bag(tmp_path / "b")
    items = list(bag.read_bag(path))
    assert [t for t, _, _ in items] == ["/image/compressed", "/bearings_truth"] * 5
    assert [ts for _, _, ts in items][:2] == [100 * 10**9, 100 * 10**9 + 1]
    image = items[4][1]
    assert image.format == "jpeg" and bytes(image.data) == bytes([2]) * 2002
    np.testing.assert_allclose(items[5][1].position, [0.2, -0.2, 3.0])
    only = list(bag.read_bag(path, topics=["bearings_truth"]))
    assert len(only) == 5 and {t for t, _, _ in only} == {"/bearings_truth"}
    assert list(bag.read_bag(path, topics=[])) == []


def test_metadata_is_rosbag2_v9_as_jazzy_writes_it(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ROS_DISTRO", raising=False)
    path = _small_bag(tmp_path / "b")
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["ros_distro"] == "jazzy"
    assert meta["relative_file_paths"] == ["b.mcap"] and meta["message_count"] == 10
    assert meta["files"][0]["message_count"] == 10
    assert meta["duration"]["nanoseconds"] == 4 * 10**9 + 1
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    image = topics["/image/compressed"]["topic_metadata"]
    assert image["serialization_format"] == "cdr"
    # v9: a YAML list with policy names (rosbag2_storage qos.cpp), not v8's string of ints
    qos = image["offered_qos_profiles"]
    assert isinstance(qos, list) and qos[0]["reliability"] == "best_effort"
    assert qos[0]["history"] == "keep_last" and qos[0]["durability"] == "volatile"
    assert set(qos[0]) == {"history", "depth", "reliability", "durability", "deadline",
                           "lifespan", "liveliness", "liveliness_lease_duration",
                           "avoid_ros_namespace_conventions"}
    assert image["type_description_hash"].startswith("RIHS01_")


@pytest.mark.parametrize("msgtype", ["sensor_msgs/msg/CompressedImage", "nav_msgs/msg/Odometry",
                                     "sensor_msgs/msg/JointState"])
def test_type_hash_matches_the_installed_interface(msgtype: str) -> None:
    package, kind, name = msgtype.split("/")
    candidates = [Path(sys.prefix) / "share" / package / kind / f"{name}.json"]
    found = [c for c in candidates if c.is_file()]
    if not found:
        pytest.skip(f"no {package}/{kind}/{name}.json installed to compare with")
    data = json.loads(found[0].read_text())
    installed = next(h["hash_string"] for h in data["type_hashes"] if h["type_name"] == msgtype)
    assert bag.type_definition(msgtype)[1] == installed


def test_mcap_channels_carry_qos_and_type_hash_and_chunks_have_crcs(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    path = _small_bag(tmp_path / "b")
    with (path / "b.mcap").open("rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 10
        assert summary.chunk_indexes and all(ci.message_index_offsets
                                             for ci in summary.chunk_indexes)
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
            assert "reliability:" in channel.metadata["offered_qos_profiles"]
        assert sum(1 for _ in reader.iter_messages()) == 10
        assert {m.name for m in reader.iter_metadata()} == {"rosbag2"}
        stored = yaml.safe_load(next(reader.iter_metadata()).metadata["serialized_metadata"])
        assert stored["ros_distro"] == bag.ros_distro()


def test_ros_distro_follows_the_environment(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_DISTRO", "rolling")
    path = _small_bag(tmp_path / "b", frames=1)
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["ros_distro"] == "rolling"
    monkeypatch.setenv("ROS_DISTRO", "not a: name")
    assert bag.ros_distro() == "jazzy"


def test_writer_refuses_to_overwrite_and_bad_input(tmp_path: Path) -> None:
    from std_msgs.msg import String

    path = _small_bag(tmp_path / "b")
    with pytest.raises(BagError, match="exists already"):
        bag.BagWriter(path)
    with bag.BagWriter(tmp_path / "c") as writer:
        writer.add_topic("/s", String)
        with pytest.raises(BagError, match="already has type"):
            writer.add_topic("/s", "std_msgs/msg/Int32")
        with pytest.raises(BagError, match="negative timestamp"):
            writer.write("/s", String(data="x"), -1)
        with pytest.raises(BagError, match="not installed"):
            writer.add_topic("/x", "no_such_pkg/msg/Nothing")
    assert [m.data for _, m, _ in bag.read_bag(tmp_path / "c")] == []


def test_overwrite_replaces_only_a_bag(tmp_path: Path) -> None:
    path = _small_bag(tmp_path / "b")
    _small_bag(path.parent / "b2", frames=2)
    shutil.rmtree(path)
    shutil.copytree(path.parent / "b2", path)
    (path / "notes.txt").write_text("mine")
    with pytest.raises(BagError, match="not part of a bag"):
        bag.BagWriter(path, overwrite=True)
    assert (path / "notes.txt").exists()


def test_exception_inside_writer_keeps_what_was_written(tmp_path: Path) -> None:
    from std_msgs.msg import String

    with pytest.raises(RuntimeError), bag.BagWriter(tmp_path / "b") as writer:
        writer.write("/s", String(data="kept"), 5)
        raise RuntimeError("recorder crashed")
    assert [m.data for _, m, _ in bag.read_bag(tmp_path / "b")] == ["kept"]


def test_bare_mcap_file_and_metadata_path_are_accepted(tmp_path: Path) -> None:
    path = _small_bag(tmp_path / "b")
    assert len(list(bag.read_bag(path / "metadata.yaml"))) == 10
    lone = tmp_path / "lone.mcap"
    shutil.copy(path / "b.mcap", lone)
    assert len(list(bag.read_bag(lone))) == 10


@pytest.mark.parametrize("cut", [0.0, 0.3, 0.97])
def test_truncated_bag_is_refused_naming_the_file(tmp_path: Path, cut: float) -> None:
    path = _small_bag(tmp_path / "b")
    mcap = path / "b.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * cut)])
    expected = "empty MCAP file" if cut == 0 else "truncated MCAP file"
    with pytest.raises(BagError, match=expected) as err:
        list(bag.read_bag(path))
    assert str(mcap) in str(err.value)


def test_corrupt_chunk_is_caught_by_check_bag(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    path = _small_bag(tmp_path / "b")
    mcap = path / "b.mcap"
    with mcap.open("rb") as stream:
        index = make_reader(stream).get_summary().chunk_indexes[0]
    data = bytearray(mcap.read_bytes())
    middle = index.chunk_start_offset + index.chunk_length // 2
    data[middle:middle + 4] = b"\xde\xad\xbe\xef"
    mcap.write_bytes(bytes(data))
    with pytest.raises(BagError, match="crc") as err:
        bag.check_bag(path)
    assert str(mcap) in str(err.value)


def test_missing_messages_are_reported_as_truncation(tmp_path: Path) -> None:
    path = _small_bag(tmp_path / "b")
    meta_path = path / "metadata.yaml"
    meta = yaml.safe_load(meta_path.read_text())
    for topic in meta["rosbag2_bagfile_information"]["topics_with_message_count"]:
        topic["message_count"] += 3
    meta_path.write_text(yaml.safe_dump(meta))
    with pytest.raises(BagError, match="fewer messages than its metadata"):
        list(bag.read_bag(path))


def test_undecodable_message_names_topic_and_index(tmp_path: Path) -> None:
    with bag.BagWriter(tmp_path / "b") as writer:
        writer.add_topic("/odom", "nav_msgs/msg/Odometry")
        writer.write_serialized("/odom", b"\x00\x01\x00\x00\x07", 1)
    with pytest.raises(BagError, match=r"message 0 on '/odom'.*does not decode"):
        list(bag.read_bag(tmp_path / "b"))


def test_not_a_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="no such bag"):
        bag.bag_info(tmp_path / "nope")
    with pytest.raises(BagError, match="metadata.yaml missing"):
        bag.bag_info(tmp_path)
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information: [")
    with pytest.raises(BagError, match="cannot open bag"):
        bag.bag_info(tmp_path)


def test_playback_qos_follows_rosbag2() -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    sensor = bag.qos_to_record(qos_profile_sensor_data)
    chosen = bag.playback_qos([sensor, sensor])
    assert chosen.reliability == ReliabilityPolicy.BEST_EFFORT and chosen.depth == 10
    latched = bag.qos_to_record(QoSProfile(depth=1,
                                           durability=DurabilityPolicy.TRANSIENT_LOCAL))
    mixed = bag.playback_qos([sensor, latched])
    assert mixed.reliability == ReliabilityPolicy.RELIABLE
    assert mixed.durability == DurabilityPolicy.VOLATILE
    # Jazzy records "unknown" history and infinite durations from the graph
    from rosbags.interfaces import QosHistory, QosTime

    graph = sensor._replace(history=QosHistory.UNKNOWN, depth=0,
                            deadline=QosTime(*bag.INFINITE_TIME))
    profile = bag.qos_from_record(graph)
    assert profile.depth == 10 and profile.deadline.nanoseconds == 0


# ----------------------------------------------------------------- the bags/ library


def test_library_is_small_and_complete() -> None:
    names = {p.name for p in LIBRARY}
    assert names == {"still_views", "homing_run", "occluded_landmark", "lighting_change",
                     "catadioptric_ring", "corrupt_frames"}
    total = sum(f.stat().st_size for p in LIBRARY for f in p.iterdir())
    assert total <= 30 * 1024 * 1024
    readme = (BAGS / "README.md").read_text()
    for name in names:
        assert f"`{name}`" in readme


@pytest.mark.parametrize("path", LIBRARY, ids=[p.name for p in LIBRARY])
def test_library_bag_read_by_rosbags_and_rclpy(path: Path) -> None:
    info = bag.check_bag(path)
    assert {"/image/compressed", "/odom", "/bearings_truth"} <= set(info.topics)
    frames = int(info.custom_data["frames"])
    assert all(info.topics[t].message_count == frames
               for t in ("/image/compressed", "/odom", "/bearings_truth"))
    stamps: dict[str, list[int]] = {}
    for topic, msg, t_ns in bag.read_bag(path):
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert stamp == t_ns
        stamps.setdefault(topic, []).append(stamp)
        if topic == "/bearings_truth":
            assert list(msg.name) == json.loads(info.custom_data["landmarks"])
            assert all(-np.pi < b <= np.pi for b in msg.position)
            assert all(0.0 <= e <= 1.0 for e in msg.effort)
    assert stamps["/image/compressed"] == stamps["/odom"] == stamps["/bearings_truth"]


@pytest.mark.parametrize("path", LIBRARY, ids=[p.name for p in LIBRARY])
def test_library_bag_read_by_mcap_ros2_support(path: Path) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts: dict[str, int] = {}
    with (path / f"{path.name}.mcap").open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()], validate_crcs=True)
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema is not None and schema.encoding == "ros2msg"
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/odom":
                assert decoded.header.frame_id == "odom"
                assert decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec \
                    == message.log_time
            elif channel.topic == "/image/compressed":
                assert "jpeg" in decoded.format or "tiff" in decoded.format
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    expected = {t["topic_metadata"]["name"]: t["message_count"]
                for t in meta["topics_with_message_count"]}
    assert counts == expected


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_bag_is_exact_cdr_for_rosbags(path: Path) -> None:
    """Every stored message decodes with rosbags and is its canonical CDR (no stray bytes)."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    count = 0
    for raw in bag.read_serialized(path):
        msg = store.deserialize_cdr(raw.data, raw.msgtype)  # refuses a size mismatch
        assert store.serialize_cdr(msg, raw.msgtype) == raw.data, (raw.topic, count)
        count += 1
    assert count == bag.bag_info(path).message_count


def test_written_cdr_is_exact_with_zeroed_padding(tmp_path: Path) -> None:
    from rclpy.serialization import deserialize_message, serialize_message
    from rosbags.typesys import Stores, get_typestore
    from sensor_msgs.msg import JointState

    store = get_typestore(Stores.ROS2_JAZZY)
    msg = JointState(name=["L1", "L2", "L3"], position=[0.5, -1.0, 3.0], effort=[1.0, 0.5, 0.0])
    rclpy_bytes = serialize_message(msg)
    exact = bag.exact_cdr(rclpy_bytes, "sensor_msgs/msg/JointState")
    assert len(exact) == bag.cdr_length(rclpy_bytes, "sensor_msgs/msg/JointState")
    assert len(exact) < len(rclpy_bytes)  # the size estimate this rmw returns is cut off
    assert deserialize_message(exact, JointState) == msg
    assert store.serialize_cdr(store.deserialize_cdr(exact, "sensor_msgs/msg/JointState"),
                               "sensor_msgs/msg/JointState") == exact
    with bag.BagWriter(tmp_path / "b") as writer:
        writer.write("/js", msg, 5)
    raw = next(bag.read_serialized(tmp_path / "b"))
    assert raw.data == exact
    with pytest.raises(BagError, match="do not hold a CDR"):
        bag.exact_cdr(exact[:20], "sensor_msgs/msg/JointState")


def test_library_is_deterministic(tmp_path: Path) -> None:
    from anglenav_ros.bagio import fixtures as bag_fixtures

    bag_fixtures.generate(tmp_path, ["corrupt_frames"], progress=False)
    fresh = list(bag.read_bag(tmp_path / "corrupt_frames"))
    stored = list(bag.read_bag(BAGS / "corrupt_frames"))
    assert len(fresh) == len(stored)
    for (t1, m1, s1), (t2, m2, s2) in zip(fresh, stored, strict=True):
        assert (t1, s1) == (t2, s2)
        if t1 == "/image/compressed" and bytes(m1.data) != bytes(m2.data):
            # another libjpeg may encode differently: the pictures must still agree
            import cv2

            a = cv2.imdecode(np.frombuffer(bytes(m1.data), np.uint8), cv2.IMREAD_COLOR)
            b = cv2.imdecode(np.frombuffer(bytes(m2.data), np.uint8), cv2.IMREAD_COLOR)
            assert a is not None and b is not None and a.shape == b.shape
            assert float(np.mean(np.abs(a.astype(float) - b))) < 1.5
        else:
            assert m1 == m2
    assert [r.data for r in bag.read_serialized(tmp_path / "corrupt_frames")] == \
        [r.data for r in bag.read_serialized(BAGS / "corrupt_frames")]
    assert bag.bag_info(tmp_path / "corrupt_frames").custom_data == \
        bag.bag_info(BAGS / "corrupt_frames").custom_data


def test_time_range_reads_only_that_span(tmp_path: Path) -> None:
    path = _small_bag(tmp_path / "b")
    items = list(bag.read_serialized(path, ["/image/compressed"], start_ns=101 * 10**9,
                                     stop_ns=103 * 10**9))
    assert [m.t_ns for m in items] == [101 * 10**9, 102 * 10**9]


def _foreign_bag(path: Path, count: int = 6) -> Path:
    """Write a bag as another tool would: mcap-ros2-support, version-8 metadata.

    zstd chunks, no QoS in the MCAP channels, QoS in metadata.yaml as a string of ints.
    """
    from mcap_ros2.writer import Writer

    path.mkdir()
    msgdef = "string data\n"
    with (path / "foreign_0.mcap").open("wb") as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef("std_msgs/msg/String", msgdef)
        for i in range(count):
            writer.write_message("/chatter", schema, {"data": f"hi {i}"}, log_time=1000 + i)
        writer.finish()
    qos = ("- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n"
           "    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n"
           "    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n"
           "    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false")
    meta = {"rosbag2_bagfile_information": {
        "version": 8, "storage_identifier": "mcap", "duration": {"nanoseconds": count - 1},
        "starting_time": {"nanoseconds_since_epoch": 1000}, "message_count": count,
        "topics_with_message_count": [{"topic_metadata": {
            "name": "/chatter", "type": "std_msgs/msg/String", "serialization_format": "cdr",
            "offered_qos_profiles": qos, "type_description_hash": ""},
            "message_count": count}],
        "compression_format": "", "compression_mode": "",
        "relative_file_paths": ["foreign_0.mcap"],
        "files": [{"path": "foreign_0.mcap", "starting_time": {"nanoseconds_since_epoch": 1000},
                   "duration": {"nanoseconds": count - 1}, "message_count": count}],
        "custom_data": None, "ros_distro": "humble"}}
    (path / "metadata.yaml").write_text(yaml.safe_dump(meta))
    return path


def test_bag_from_another_writer_and_older_metadata(tmp_path: Path) -> None:
    path = _foreign_bag(tmp_path / "foreign")
    info = bag.check_bag(path)
    assert info.version == 8 and info.topics["/chatter"].message_count == 6
    profile = bag.playback_qos(info.topics["/chatter"].offered_qos)
    assert profile.deadline.nanoseconds == 0  # infinite, as rosbag2 reads it
    assert [(m.data, t) for _, m, t in bag.read_bag(path)] == \
        [(f"hi {i}", 1000 + i) for i in range(6)]
    (path / "foreign_0.mcap").write_bytes((path / "foreign_0.mcap").read_bytes()[:-30])
    with pytest.raises(BagError, match="foreign_0.mcap: truncated MCAP file"):
        bag.check_bag(path)


def test_play_topic_selection_and_qos_overrides(tmp_path: Path) -> None:
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from anglenav_ros.cli import play
    from anglenav_ros.common.errors import AnglenavError

    topics = ["/image/compressed", "/odom", "/bearings_truth", "/rosout"]
    options = play.PlayOptions(bag=tmp_path, regex="^/(odom|bearings)",
                               exclude_topics=["bearings_truth"])
    assert play.select_topics(topics, options) == ["/odom"]
    options = play.PlayOptions(bag=tmp_path, topics=["odom", "rosout"], exclude_regex="ros")
    assert play.select_topics(topics, options) == ["/odom"]
    with pytest.raises(BagError, match="no topic /nope"):
        play.select_topics(topics, play.PlayOptions(bag=tmp_path, topics=["/nope"]))
    overrides = tmp_path / "qos.yaml"
    overrides.write_text("/odom: {reliability: best_effort, depth: 3}\n")
    loaded = play.load_qos_overrides(overrides)
    profile = play.apply_qos_override(QoSProfile(depth=10), loaded["/odom"], "x")
    assert profile.reliability == ReliabilityPolicy.BEST_EFFORT and profile.depth == 3
    with pytest.raises(AnglenavError, match="bad reliability 'sometimes'"):
        play.apply_qos_override(QoSProfile(depth=1), {"reliability": "sometimes"}, "x")
    overrides.write_text("- not a mapping\n")
    with pytest.raises(AnglenavError, match="must map topic names"):
        play.load_qos_overrides(overrides)
    assert play.split_ros_args(["b", "--remap", "a:=b", "--ros-args", "-p", "x:=1"]) == \
        (["b", "--remap", "a:=b"], ["--ros-args", "-p", "x:=1"])


@pytest.mark.parametrize("msgtype", ["nav_msgs/msg/Odometry", "sensor_msgs/msg/CompressedImage"])
def test_definitions_of_types_unknown_to_rosbags_come_from_installed_msg_files(
        msgtype: str, monkeypatch: pytest.MonkeyPatch) -> None:
    from rosbags.typesys import Stores, get_typestore

    package, kind, name = msgtype.split("/")
    if not any((d / package / kind / f"{name}.msg").is_file() for d in bag._share_dirs()):
        pytest.skip(f"{msgtype}.msg is not installed")
    expected = bag.type_definition(msgtype)
    monkeypatch.setattr(bag, "_TYPESTORE", get_typestore(Stores.EMPTY))
    assert bag.type_definition(msgtype) == expected  # same text, same RIHS01 hash
    with pytest.raises(BagError, match="no message definition found"):
        bag.type_definition("no_such_pkg/msg/Nothing")


def test_track_takes_topics_as_stored_and_reports_undecodable_messages(tmp_path: Path) -> None:
    """``track --topic`` without the slash; an undecodable message is one frame error."""
    import subprocess

    raws = [r for r in bag.read_serialized(BAGS / "still_views", ["/image/compressed"])][:3]
    with bag.BagWriter(tmp_path / "b") as writer:
        writer.add_topic("/image/compressed", "sensor_msgs/msg/CompressedImage")
        for i, raw in enumerate(raws):
            data = b"\x00\x01\x00\x00\xff\xff\xff\x7f" if i == 1 else raw.data  # 2 GB string
            writer.write_serialized("/image/compressed", data, raw.t_ns)
    errors: dict[str, str] = {}
    assert len(list(bag.read_bag(tmp_path / "b", errors=errors))) == 2
    assert list(errors) == ["/image/compressed"]
    assert "message 1 on '/image/compressed'" in errors["/image/compressed"]
    assert "(1 message(s) skipped)" in errors["/image/compressed"]

    out = tmp_path / "bearings.json"
    proc = subprocess.run([sys.executable, "-m", "anglenav_ros", "track", str(tmp_path / "b"),
                           "--topic", "image/compressed", "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=60, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    frames = json.loads(out.read_text())
    assert len(frames) == 3 and "landmarks" in frames[0] and "landmarks" in frames[2]
    assert "does not decode as sensor_msgs/msg/CompressedImage" in frames[1]["error"]
    assert "1 of 3 frames could not be used" in proc.stderr
