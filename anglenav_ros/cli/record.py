"""``record``: record topics from DDS into a rosbag2 MCAP bag (metadata.yaml + .mcap).

For machines without rosbag2; the flags follow ``ros2 bag record`` (Jazzy):
positional topics or ``--topics``, ``-a/--all``, ``-e/--regex``, ``--exclude-regex``,
``--exclude-topics``, ``-o/--output``, ``-s/--storage mcap``, ``--use-sim-time``,
``--node-name``, ``-p/--polling-interval``, ``--include-hidden-topics``,
``--qos-profile-overrides-path``, ``--custom-data KEY=VALUE``.  Messages are stored
undecoded with their receive time and the QoS their publishers offer, as rosbag2 does.
Ctrl-C (or ``--duration``, or ``--max-messages``, which rosbag2 lacks) ends the
recording and finalises the bag.  Messages go to disk in MCAP chunks of at most
``--chunk-size`` bytes and ``--chunk-interval`` seconds, each fsync'ed when it closes:
a recording that is killed loses at most its last chunk, and ``reindex`` rebuilds the
metadata and summary of what it wrote.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

from anglenav_ros.cli.play import apply_qos_override, load_qos_overrides, split_ros_args
from anglenav_ros.common.errors import AnglenavError

__all__ = ["Recorder", "build_parser", "main"]

#: Chunk bounds of recordings: what a SIGKILL can cost at most (rosbag2's MCAP
#: plugin uses 768 KiB chunks and no time bound).
DEFAULT_CHUNK_SIZE = 256 * 1024
DEFAULT_CHUNK_INTERVAL = 1.0


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``record``."""
    parser = argparse.ArgumentParser(
        prog="record", description=__doc__.split("\n\n")[0].replace("``", ""),
        epilog="example: record /image/compressed /odom -o my_run --duration 30")
    parser.add_argument("topics_positional", nargs="*", metavar="topics",
                        help="topics to record")
    parser.add_argument("--topics", nargs="+", default=[], metavar="topic",
                        help="topics to record (same as the positional list)")
    parser.add_argument("-a", "--all", action="store_true", help="record every topic")
    parser.add_argument("-e", "--regex", default="",
                        help="record topics matching this regular expression")
    parser.add_argument("--exclude-regex", default="",
                        help="do not record topics matching this regular expression")
    parser.add_argument("--exclude-topics", nargs="+", default=[], metavar="topic",
                        help="do not record these topics")
    parser.add_argument("-o", "--output", type=Path, default=None,
                        help="bag directory to create (default rosbag2_<date>-<time>)")
    parser.add_argument("-s", "--storage", default="mcap", choices=["mcap"],
                        help="storage plugin (only mcap)")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="stamp messages with /clock time instead of the system clock")
    parser.add_argument("--node-name", default="anglenav_recorder", help="recorder node name")
    parser.add_argument("-p", "--polling-interval", type=int, default=100, metavar="MS",
                        help="topic discovery interval, milliseconds")
    parser.add_argument("--include-hidden-topics", action="store_true",
                        help="also record hidden topics (names with a _ component)")
    parser.add_argument("--qos-profile-overrides-path", type=Path, default=None,
                        help="YAML: {topic: {reliability: ..., durability: ..., depth: N}} "
                             "for the recorder's subscriptions")
    parser.add_argument("--custom-data", nargs="*", default=[], metavar="KEY=VALUE",
                        help="store these strings in the metadata's custom_data")
    parser.add_argument("--duration", type=float, default=0.0, metavar="SEC",
                        help="stop after SEC seconds of wall time (0: until Ctrl-C)")
    parser.add_argument("--max-messages", type=int, default=0, metavar="N",
                        help="stop after N messages in all (0: no limit)")
    parser.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, metavar="BYTES",
                        help="close an MCAP chunk at this size (1..1048576; a killed "
                             "recording loses at most its last chunk)")
    parser.add_argument("--chunk-interval", type=float, default=DEFAULT_CHUNK_INTERVAL,
                        metavar="SEC", help="close an MCAP chunk this many seconds after "
                                            "its first message at the latest (> 0)")
    return parser


def _is_hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/") if part)


class Recorder:
    """Subscribe (raw) to the selected topics as they appear and store every message."""

    def __init__(self, node: Any, writer: Any, topics: Sequence[str] = (),
                 all_topics: bool = False,
                 regex: str = "", exclude_regex: str = "", exclude_topics: Sequence[str] = (),
                 include_hidden: bool = False,
                 qos_overrides: dict[str, dict[str, Any]] | None = None) -> None:
        from anglenav_ros.bagio.bag import absolute_topic

        self.node = node
        self.writer = writer
        self.wanted = {absolute_topic(t) for t in topics}
        self.all_topics = all_topics
        self.regex = re.compile(regex) if regex else None
        self.exclude_regex = re.compile(exclude_regex) if exclude_regex else None
        self.exclude = {absolute_topic(t) for t in exclude_topics}
        self.include_hidden = include_hidden
        self.qos_overrides = {absolute_topic(k): v for k, v in (qos_overrides or {}).items()}
        self.counts: dict[str, int] = {}
        self.errors: list[str] = []
        self._subscriptions: dict[str, Any] = {}

    def _selected(self, topic: str) -> bool:
        if topic in self.exclude or (self.exclude_regex and self.exclude_regex.search(topic)):
            return False
        if topic in self.wanted:
            return True
        if _is_hidden(topic) and not self.include_hidden:
            return False
        return self.all_topics or bool(self.regex and self.regex.search(topic))

    def discover(self) -> None:
        """Subscribe to every newly advertised selected topic."""
        from anglenav_ros.bagio import bag

        for topic, types in self.node.get_topic_names_and_types():
            if topic in self._subscriptions or not self._selected(topic):
                continue
            if len(types) != 1:
                self._warn(f"{topic}: advertised with types {types}; not recorded")
                continue
            try:
                cls = bag.message_class(types[0])
            except AnglenavError as exc:
                self._warn(str(exc))
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            offered = [i.qos_profile for i in infos]
            if not offered:
                continue
            qos = _subscription_qos(offered)
            if topic in self.qos_overrides:
                qos = apply_qos_override(qos, self.qos_overrides[topic],
                                         f"QoS override for {topic}")
            self.writer.add_topic(topic, types[0], qos=offered)
            self._subscriptions[topic] = self.node.create_subscription(
                cls, topic, self._callback(topic), qos, raw=True)
            self.counts[topic] = 0
            self.node.get_logger().info(f"recording {topic} ({types[0]})")

    def _warn(self, text: str) -> None:
        if text not in self.errors:
            self.errors.append(text)
            self.node.get_logger().warning(text)

    def _callback(self, topic: str) -> Any:
        def store(data: bytes) -> None:
            self.writer.write_serialized(topic, data, self.node.get_clock().now().nanoseconds)
            self.counts[topic] += 1
        return store

    @property
    def message_count(self) -> int:
        """Messages stored so far."""
        return sum(self.counts.values())


def _subscription_qos(offered: Sequence[Any]) -> Any:
    """Match every publisher, as rosbag2 does: best effort / volatile unless all offer more."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(
        depth=100,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _custom_data(items: Sequence[str]) -> dict[str, str]:
    data: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise AnglenavError(f"--custom-data {item!r}: expected KEY=VALUE")
        data[key] = value
    return data


def main(argv: list[str] | None = None) -> int:
    """Run ``record`` until Ctrl-C / --duration / --max-messages; print a JSON summary."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile

    from anglenav_ros.bagio.bag import BagWriter

    own, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    raw = ["record", *ros_args]
    args = build_parser().parse_args(own)
    topics = [*args.topics_positional, *args.topics]
    if not (topics or args.all or args.regex):
        print("record: error: give topics, --all or --regex", file=sys.stderr)
        return 2
    output = args.output or Path(datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
    try:
        custom = _custom_data(args.custom_data)
        overrides = load_qos_overrides(args.qos_profile_overrides_path)
        for topic, override in overrides.items():  # refuse bad values before recording
            apply_qos_override(QoSProfile(depth=1), override, f"QoS override for {topic}")
        if not args.chunk_interval > 0:
            raise AnglenavError(f"--chunk-interval must be > 0, got {args.chunk_interval}")
        writer = BagWriter(output, chunk_bytes=args.chunk_size,
                           chunk_seconds=args.chunk_interval, sync=True)
        writer.open()
    except AnglenavError as exc:
        print(f"record: error: {exc}", file=sys.stderr)
        return 1
    for key, value in custom.items():
        writer.set_custom_data(key, value)
    rclpy.init(args=raw)
    node = Node(args.node_name, parameter_overrides=[
        Parameter("use_sim_time", Parameter.Type.BOOL, args.use_sim_time)])
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    recorder: Recorder | None = None
    begin = time.monotonic()
    try:
        recorder = Recorder(node, writer, topics, all_topics=args.all, regex=args.regex,
                            exclude_regex=args.exclude_regex,
                            exclude_topics=args.exclude_topics,
                            include_hidden=args.include_hidden_topics,
                            qos_overrides=overrides)
        node.create_timer(max(args.polling_interval, 1) / 1000.0, recorder.discover)
        recorder.discover()
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
            writer.flush(max_age=args.chunk_interval)  # quiet topics are not held back
            if args.duration > 0 and time.monotonic() - begin >= args.duration:
                break
            if args.max_messages > 0 and recorder.message_count >= args.max_messages:
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except AnglenavError as exc:
        print(f"record: error: {exc}", file=sys.stderr)
        return 1
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
        writer.close()
    summary = {"bag": str(output), "messages": recorder.message_count if recorder else 0,
               "topics": recorder.counts if recorder else {},
               "wall_time_s": round(time.monotonic() - begin, 3)}
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
