"""Bags in the layouts rosbag2 writes, generated from its documented formats, read and played.

rosbag2's metadata.yaml changed with its format version (rosbag2_storage yaml.hpp):
compression fields from v3, ``offered_qos_profiles`` as a YAML *string* of integer
policies from v4, ``files`` from v5, ``custom_data`` from v6, ``type_description_hash``
from v7, ``ros_distro`` from v8, and from v9 the profiles as a YAML list with policy
names.  Bags are MCAP or SQLite 3, possibly split in several files, and topic names are
stored as given (its ``wbag`` test bag has ``AAA``...``HHH``, without a slash).  Its MCAP
writer compresses chunks with zstd unless told otherwise (``McapWriterOptions``), and
``--compression-mode file|message --compression-format zstd`` compresses whole files
(``.mcap.zstd``, ``.db3.zstd``) or each message, naming both in the metadata.  A bag can
hold a topic whose package is not installed (``/events/write_split``, of
``rosbag2_interfaces/msg/WriteSplitEvent``): ``ros2 bag play`` warns and plays the rest.

The storage files are written with ``rosbags`` (MCAP and SQLite 3 as rosbag2 lays them
out), then the metadata is written in the form of the version under test.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any

import pytest
import yaml

from anglenav_ros.bagio import bag
from anglenav_ros.cli import play as play_cli
from anglenav_ros.common.errors import BagError

T0 = 1_586_406_456_763_032_325
PLAIN = "AAA"  # stored without a leading slash, as rosbag2 keeps what it is given
CHATTER = "/chatter"
SPLIT_EVENTS = "/events/write_split"
UNINSTALLED = "rosbag2_interfaces/msg/WriteSplitEvent"
PER_FILE = 6  # messages per topic and file


@dataclass(frozen=True)
class Layout:
    storage: str  # "mcap" or "sqlite3"
    version: int
    files: int  # split into this many storage files
    # "" none; "file" / "message": rosbag2's zstd compression modes; "zstd" / "lz4":
    # MCAP chunk compression (rosbag2's MCAP default is zstd chunks)
    compression: str = ""

    @property
    def name(self) -> str:
        return f"{self.storage}_v{self.version}_{self.files}f" + (
            f"_{self.compression}" if self.compression else "")

    @property
    def mode(self) -> str:
        """``compression_mode`` as metadata.yaml holds it."""
        return self.compression.upper() if self.compression in ("file", "message") else ""


LAYOUTS = [Layout("mcap", 9, 2), Layout("mcap", 8, 1), Layout("mcap", 7, 1),
           Layout("mcap", 6, 2), Layout("mcap", 5, 1), Layout("mcap", 4, 3),
           Layout("sqlite3", 9, 1), Layout("sqlite3", 8, 2), Layout("sqlite3", 7, 1),
           Layout("sqlite3", 6, 1), Layout("sqlite3", 5, 2), Layout("sqlite3", 4, 3),
           Layout("mcap", 9, 2, "zstd"), Layout("mcap", 8, 1, "lz4"),
           Layout("mcap", 9, 1, "file"), Layout("mcap", 8, 2, "message"),
           Layout("sqlite3", 9, 2, "file"), Layout("sqlite3", 7, 1, "message")]

# rmw enum values, as versions before 9 store them: history 3 = unknown (what the graph
# reports), reliability 1 = reliable, durability 2 = volatile, liveliness 1 = automatic
TALKER_QOS_V8 = ("- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n"
                 "  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n"
                 "  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
                 "  avoid_ros_namespace_conventions: false")
TALKER_QOS_V9 = [{"history": "unknown", "depth": 0, "reliability": "reliable",
                  "durability": "volatile", "deadline": {"sec": 0, "nsec": 0},
                  "lifespan": {"sec": 0, "nsec": 0}, "liveliness": "automatic",
                  "liveliness_lease_duration": {"sec": 0, "nsec": 0},
                  "avoid_ros_namespace_conventions": False}]


def _store() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _compress_chunks(file: Path, compression: str) -> None:
    """Rewrite an MCAP file with its chunks compressed, records otherwise as they were."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType
    from mcap.writer import Writer as McapFileWriter

    kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}[compression]
    data = file.read_bytes()
    reader = make_reader(BytesIO(data))
    header = reader.get_header()
    with file.open("wb") as out:
        # a small chunk size, so that a bag holds several compressed chunks
        writer = McapFileWriter(out, chunk_size=256, compression=kind)
        writer.start(header.profile, header.library)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is not None and schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                            schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas.get(channel.schema_id, 0),
                    dict(channel.metadata))
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time, message.sequence)
        for record in make_reader(BytesIO(data)).iter_metadata():
            writer.add_metadata(record.name, dict(record.metadata))
        writer.finish()
    with file.open("rb") as check:
        summary = make_reader(check).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 1
    assert {c.compression for c in summary.chunk_indexes} == {compression}


def make_layout(root: Path, layout: Layout) -> Path:
    """Write a bag of ``layout``: AAA and /chatter strings, a split event per split."""
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

    store = _store()
    String = store.types["std_msgs/msg/String"]  # noqa: N806 - a message class
    Event = store.types[UNINSTALLED]  # noqa: N806
    plugin = StoragePlugin.MCAP if layout.storage == "mcap" else StoragePlugin.SQLITE3
    suffix = ".mcap" if layout.storage == "mcap" else ".db3"
    out = root / layout.name
    out.mkdir(parents=True)
    counts = {PLAIN: 0, CHATTER: 0, SPLIT_EVENTS: 0}
    files: list[dict[str, Any]] = []
    for part in range(layout.files):
        part_dir = root / f"{layout.name}_{part}"
        times: list[int] = []
        writer = Writer(part_dir, version=9, storage_plugin=plugin)
        if layout.mode:
            writer.set_compression(CompressionMode[layout.mode], CompressionFormat.ZSTD)
        with writer:
            conns = {topic: writer.add_connection(topic, msgtype, typestore=store)
                     for topic, msgtype in ((PLAIN, "std_msgs/msg/String"),
                                            (CHATTER, "std_msgs/msg/String"),
                                            (SPLIT_EVENTS, UNINSTALLED))}
            for i in range(PER_FILE):
                n = part * PER_FILE + i
                t = T0 + n * 50_000_000
                writer.write(conns[PLAIN], t, store.serialize_cdr(String(data=f"a{n}"),
                                                                  "std_msgs/msg/String"))
                writer.write(conns[CHATTER], t + 25_000_000, store.serialize_cdr(
                    String(data=f"c{n}"), "std_msgs/msg/String"))
                times += [t, t + 25_000_000]
                counts[PLAIN] += 1
                counts[CHATTER] += 1
            if part > 0:  # the recorder announces each split it made
                event = Event(closed_file=f"{layout.name}_{part - 1}{suffix}",
                              opened_file=f"{layout.name}_{part}{suffix}", node_name="rec")
                writer.write(conns[SPLIT_EVENTS], times[0] - 1,
                             store.serialize_cdr(event, UNINSTALLED))
                times.insert(0, times[0] - 1)
                counts[SPLIT_EVENTS] += 1
        name = f"{layout.name}_{part}{suffix}" + (".zstd" if layout.mode == "FILE" else "")
        (part_dir / name).rename(out / name)
        shutil.rmtree(part_dir)
        if layout.compression in ("zstd", "lz4"):
            _compress_chunks(out / name, layout.compression)
        files.append({"path": name,
                      "starting_time": {"nanoseconds_since_epoch": min(times)},
                      "duration": {"nanoseconds": max(times) - min(times)},
                      "message_count": len(times)})
    start = min(f["starting_time"]["nanoseconds_since_epoch"] for f in files)
    end = max(f["starting_time"]["nanoseconds_since_epoch"] + f["duration"]["nanoseconds"]
              for f in files)
    (out / "metadata.yaml").write_text(yaml.safe_dump(
        {"rosbag2_bagfile_information": _metadata(layout, files, counts, start, end)},
        sort_keys=False))
    return out


def _metadata(layout: Layout, files: list[dict[str, Any]], counts: dict[str, int],
              start: int, end: int) -> dict[str, Any]:
    store = _store()
    v = layout.version
    topics = []
    for topic, msgtype in ((PLAIN, "std_msgs/msg/String"), (CHATTER, "std_msgs/msg/String"),
                           (SPLIT_EVENTS, UNINSTALLED)):
        meta: dict[str, Any] = {"name": topic, "type": msgtype, "serialization_format": "cdr"}
        if topic == CHATTER:
            meta["offered_qos_profiles"] = TALKER_QOS_V9 if v >= 9 else TALKER_QOS_V8
        else:  # what rosbag2 wrote for a topic it had no profile of (its wbag bag)
            meta["offered_qos_profiles"] = [] if v >= 9 else ""
        if v >= 7:
            meta["type_description_hash"] = store.hash_rihs01(msgtype)
        topics.append({"topic_metadata": meta, "message_count": counts[topic]})
    info: dict[str, Any] = {
        "version": v, "storage_identifier": layout.storage,
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(counts.values()), "topics_with_message_count": topics,
        "compression_format": "zstd" if layout.mode else "",
        "compression_mode": layout.mode,
        "relative_file_paths": [f["path"] for f in files]}
    if v >= 5:
        info["files"] = files
    if v >= 6:
        info["custom_data"] = {"layout": layout.name}
    if v >= 8:
        info["ros_distro"] = "jazzy"
    return info


@pytest.fixture(scope="module")
def layouts(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("rosbag2_layouts")
    return {layout.name: make_layout(root, layout) for layout in LAYOUTS}


def _expected(layout: Layout) -> dict[str, list[str]]:
    n = layout.files * PER_FILE
    return {PLAIN: [f"a{i}" for i in range(n)], CHATTER: [f"c{i}" for i in range(n)]}


@pytest.mark.parametrize("layout", LAYOUTS, ids=[x.name for x in LAYOUTS])
def test_library_reads_every_layout(layouts: dict[str, Path], layout: Layout) -> None:
    path = layouts[layout.name]
    info = bag.check_bag(path, decode=False)
    assert info.version == layout.version and info.storage_identifier == layout.storage
    assert set(info.topics) == {PLAIN, CHATTER, SPLIT_EVENTS}  # names as stored
    assert info.topics[SPLIT_EVENTS].message_count == layout.files - 1
    if layout.version >= 6:
        assert info.custom_data == {"layout": layout.name}
    # names match with or without the leading slash, both ways
    for asked in ("AAA", "/AAA"):
        got = [m.data for _, m, _ in bag.read_bag(path, [asked])]
        assert got == _expected(layout)[PLAIN]
    assert [m.data for _, m, _ in bag.read_bag(path, ["chatter"])] == _expected(layout)[CHATTER]
    with pytest.raises(BagError, match="no topic /BBB"):
        list(bag.read_serialized(path, ["/BBB"]))
    # the uninstalled type: one error for its topic, every other message decoded
    errors: dict[str, str] = {}
    items = list(bag.read_bag(path, errors=errors))
    assert len(items) == 2 * layout.files * PER_FILE
    times = [t for _, _, t in items]
    assert times == sorted(times)
    if layout.files > 1:
        assert list(errors) == [SPLIT_EVENTS]
        assert UNINSTALLED in errors[SPLIT_EVENTS] and "not installed" in errors[SPLIT_EVENTS]
        assert f"({layout.files - 1} message(s) skipped)" in errors[SPLIT_EVENTS]
        with pytest.raises(BagError, match="not installed"):
            list(bag.read_bag(path))
    else:
        assert errors == {}


def test_a_bag_that_is_not_cdr_is_refused_naming_the_format(tmp_path: Path) -> None:
    """As ``ros2 bag play`` refuses it ("Could not find converter for format ...")."""
    path = make_layout(tmp_path, Layout("mcap", 7, 1))
    meta_path = path / "metadata.yaml"
    meta = yaml.safe_load(meta_path.read_text())
    meta["rosbag2_bagfile_information"]["topics_with_message_count"][1]["topic_metadata"][
        "serialization_format"] = "wrong_format"
    meta_path.write_text(yaml.safe_dump(meta))
    with pytest.raises(BagError, match="wrong_format"):
        play_cli.Player(play_cli.PlayOptions(bag=path))


def test_old_qos_strings_become_playable_profiles(layouts: dict[str, Path]) -> None:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    for name in ("mcap_v4_3f", "mcap_v9_2f", "sqlite3_v8_2f"):
        info = bag.bag_info(layouts[name])
        profile = bag.playback_qos(info.topics[CHATTER].offered_qos)
        assert profile.reliability == ReliabilityPolicy.RELIABLE
        assert profile.durability == DurabilityPolicy.VOLATILE
        assert profile.history == HistoryPolicy.KEEP_LAST and profile.depth == 10
        assert bag.playback_qos(info.topics[PLAIN].offered_qos).reliability == \
            ReliabilityPolicy.RELIABLE  # no profile recorded: the rmw default


def test_play_selects_topics_as_stored_and_skips_uninstalled_types(
        layouts: dict[str, Path]) -> None:
    info = bag.bag_info(layouts["mcap_v9_2f"])
    options = play_cli.PlayOptions(bag=layouts["mcap_v9_2f"])
    everything = play_cli.select_topics(list(info.topics), options)
    playable, skipped = play_cli.playable_topics(info, everything)
    assert playable == [PLAIN, CHATTER]
    assert list(skipped) == [SPLIT_EVENTS] and "Ignoring topic" in skipped[SPLIT_EVENTS]
    for asked in (["AAA"], ["/AAA"]):
        options = play_cli.PlayOptions(bag=layouts["mcap_v9_2f"], topics=asked)
        assert play_cli.select_topics(list(info.topics), options) == [PLAIN]
    options = play_cli.PlayOptions(bag=layouts["mcap_v9_2f"], exclude_topics=["/AAA",
                                                                              "chatter"])
    assert play_cli.select_topics(list(info.topics), options) == [SPLIT_EVENTS]
    options = play_cli.PlayOptions(bag=layouts["mcap_v9_2f"], regex="^/AAA$")
    assert play_cli.select_topics(list(info.topics), options) == [PLAIN]


@pytest.mark.ros
@pytest.mark.parametrize("layout", LAYOUTS, ids=[x.name for x in LAYOUTS])
def test_play_every_layout_to_a_plain_subscriber(layouts: dict[str, Path], layout: Layout,
                                                 ros_context: Any,
                                                 ros_env: dict[str, str]) -> None:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String

    node = Node("plain_listener", context=ros_context)
    received: dict[str, list[str]] = {PLAIN: [], CHATTER: []}
    for topic, stored in (("/AAA", PLAIN), ("/chatter", CHATTER)):
        node.create_subscription(String, topic,
                                 lambda m, s=stored: received[s].append(m.data), 10)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        player = subprocess.Popen(
            [sys.executable, "-m", "anglenav_ros", "play", str(layouts[layout.name]),
             "--wait-for-subscribers", "15", "-r", "2", "--quiet"],
            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        out, err = player.communicate(timeout=60)
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline and received != _expected(layout):
            time.sleep(0.05)
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        thread.join(timeout=2.0)
    assert player.returncode == 0, err
    assert received == _expected(layout)
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["published"] == {"/AAA": layout.files * PER_FILE,
                                    "/chatter": layout.files * PER_FILE}
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and SPLIT_EVENTS in warnings[0] and UNINSTALLED in warnings[0]
    assert list(summary["skipped"]) == [SPLIT_EVENTS]
