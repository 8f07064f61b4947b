"""``play``: publish a rosbag2 MCAP bag over DDS with its recorded timing and /clock.

For machines without rosbag2; the flags follow ``ros2 bag play`` (Jazzy) where they
exist there: ``-r/--rate``, ``--topics``, ``--exclude-topics``, ``-e/--regex``,
``-x/--exclude-regex``, ``-m/--remap old:=new``, ``--clock [HZ]``, ``-l/--loop``,
``-d/--delay``, ``--start-offset``, ``--playback-duration``,
``--qos-profile-overrides-path``.  Two differences: /clock is published by default
(40 Hz; ``--clock 0`` turns it off) and ``--wait-for-subscribers SEC`` holds the start
until each played topic has a subscriber (``--min-subscribers N``: N of them) and
then (as long again, at least 5 s) until every /clock reader has acknowledged the
first /clock sample: a subscriber the player sees may not yet see the player
(discovery is not symmetric), and a best-effort message sent before it does is
dropped.  Reliable topics are given 5 s to be acknowledged before the player exits.
The whole bag is checked before the first message goes out, so a corrupt or truncated bag
is refused with the file and the fault named.  Topic names are taken as stored and
match with or without the leading slash; a topic whose message type is not installed
is skipped with one warning and the rest is played, as ``ros2 bag play`` does.
"""

from __future__ import annotations

import argparse
import itertools
import json
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from anglenav_ros.common.errors import AnglenavError

__all__ = ["PlayOptions", "Player", "apply_qos_override", "build_parser", "load_qos_overrides",
           "main", "playable_topics", "select_topics", "split_ros_args"]

DEFAULT_CLOCK_HZ = 40.0
ACK_TIMEOUT_S = 5.0  # s: least wait for the first /clock's acknowledgements; the end's wait


@dataclass
class PlayOptions:
    """What to play and how (mirrors the command-line flags)."""

    bag: Path
    rate: float = 1.0
    topics: list[str] = field(default_factory=list)
    exclude_topics: list[str] = field(default_factory=list)
    regex: str = ""
    exclude_regex: str = ""
    remap: dict[str, str] = field(default_factory=dict)
    clock_hz: float = DEFAULT_CLOCK_HZ
    clock_each_message: bool = False
    loop: bool = False
    delay: float = 0.0
    start_offset: float = 0.0
    playback_duration: float = -1.0
    wait_for_subscribers: float = 0.0
    min_subscribers: int = 1
    min_clock_subscribers: int = 0
    qos_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    depth: int = 10
    linger: float = 0.5


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _non_negative(text: str) -> float:
    value = float(text)
    if not value >= 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``play``."""
    parser = argparse.ArgumentParser(
        prog="play", description=__doc__.split("\n\n")[0].replace("``", ""),
        epilog="example: play bags/homing_run -r 2 --topics /image/compressed "
               "--remap /image/compressed:=/camera/image/compressed")
    parser.add_argument("bag_path", type=Path, help="rosbag2 directory (or its .mcap file)")
    parser.add_argument("-r", "--rate", type=_positive, default=1.0,
                        help="playback rate factor (> 0; 2 = twice as fast)")
    parser.add_argument("--topics", nargs="+", default=[], metavar="topic",
                        help="play only these topics")
    parser.add_argument("--exclude-topics", nargs="+", default=[], metavar="topic",
                        help="do not play these topics")
    parser.add_argument("-e", "--regex", default="",
                        help="play only topics matching this regular expression")
    parser.add_argument("-x", "--exclude-regex", default="",
                        help="do not play topics matching this regular expression")
    parser.add_argument("-m", "--remap", nargs="+", default=[], metavar="old:=new",
                        help="publish topic old under the name new")
    parser.add_argument("--clock", type=_non_negative, nargs="?", const=DEFAULT_CLOCK_HZ,
                        default=DEFAULT_CLOCK_HZ, metavar="HZ",
                        help="publish /clock at this rate in Hz (default 40; 0 = off)")
    parser.add_argument("--clock-topics-all", action="store_true",
                        help="also publish /clock right before each replayed message")
    parser.add_argument("-l", "--loop", action="store_true", help="play the bag in a loop")
    parser.add_argument("-d", "--delay", type=_non_negative, default=0.0,
                        help="seconds to sleep before playing (each loop)")
    parser.add_argument("--start-offset", type=_non_negative, default=0.0,
                        help="start this many seconds into the bag")
    parser.add_argument("--playback-duration", type=float, default=-1.0,
                        help="play this many seconds of the bag (negative: all)")
    parser.add_argument("--qos-profile-overrides-path", type=Path, default=None,
                        help="YAML: {topic: {reliability: best_effort, durability: ..., "
                             "history: keep_last, depth: N}} overriding the recorded QoS")
    parser.add_argument("--wait-for-subscribers", type=_non_negative, default=0.0,
                        metavar="SEC", help="wait up to SEC seconds until every played "
                                            "topic has a subscriber before starting")
    parser.add_argument("--min-subscribers", type=int, default=1, metavar="N",
                        help="with --wait-for-subscribers: wait for N subscribers per topic")
    parser.add_argument("--min-clock-subscribers", type=int, default=0, metavar="N",
                        help="with --wait-for-subscribers: also wait for N /clock "
                             "subscribers (nodes on use_sim_time)")
    parser.add_argument("--linger", type=_non_negative, default=0.5, metavar="SECONDS",
                        help="keep the publishers this long after the last message, so "
                             "DDS delivers it before they go (best-effort samples still "
                             "in flight are lost when a participant is deleted)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Return (own arguments, ``--ros-args ...`` arguments for rclpy.init).

    Unlike ``rclpy.utilities.remove_ros_args`` this leaves ``old:=new`` words outside
    ``--ros-args`` to the tool, so ``--remap old:=new`` reaches the bag player intact.
    """
    own: list[str] = []
    ros: list[str] = []
    inside = False
    for word in argv:
        if word == "--ros-args":
            inside = True
            ros.append(word)
        elif inside and word == "--":
            inside = False
        elif inside:
            ros.append(word)
        else:
            own.append(word)
    return own, ros


def _parse_remaps(items: Sequence[str]) -> dict[str, str]:
    from anglenav_ros.bagio.bag import absolute_topic

    remap: dict[str, str] = {}
    for item in items:
        old, sep, new = item.partition(":=")
        if not sep or not old or not new:
            raise AnglenavError(f"--remap {item!r}: expected old:=new")
        remap[absolute_topic(old)] = absolute_topic(new)
    return remap


def load_qos_overrides(path: Path | None) -> dict[str, dict[str, Any]]:
    """Read a QoS overrides YAML file: {topic: {reliability, durability, history, depth}}."""
    import yaml

    if path is None:
        return {}
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise AnglenavError(f"{path}: cannot read QoS overrides: {exc}") from None
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise AnglenavError(f"{path}: QoS overrides must map topic names to mappings")
    return {str(k): dict(v) for k, v in data.items()}


def apply_qos_override(profile: Any, override: dict[str, Any], where: str) -> Any:
    """Set the policies named in ``override`` on an rclpy QoSProfile; errors name ``where``."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    enums = {"reliability": ReliabilityPolicy, "durability": DurabilityPolicy,
             "history": HistoryPolicy}
    for key, value in override.items():
        if key in enums:
            try:
                setattr(profile, key, enums[key][str(value).upper()])
            except KeyError:
                raise AnglenavError(f"{where}: bad {key} {value!r}") from None
        elif key == "depth":
            profile.depth = int(value)
        else:
            raise AnglenavError(f"{where}: unsupported QoS key {key!r}")
    return profile


def _lookup(mapping: dict[str, Any], topic: str) -> Any:
    """``mapping[topic]``, matching the leading slash both ways; None when absent."""
    from anglenav_ros.bagio.bag import same_topic

    if topic in mapping:
        return mapping[topic]
    return next((v for k, v in mapping.items() if same_topic(k, topic)), None)


def select_topics(available: Sequence[str], options: PlayOptions) -> list[str]:
    """Return the bag topics to play after --topics, --exclude-*, --regex filters.

    Names match the stored ones with or without the leading slash; regular expressions
    are tried on the stored name and on its absolute form.
    """
    from anglenav_ros.bagio.bag import match_topics, same_topic

    def search(pattern: str, topic: str) -> bool:
        return bool(re.search(pattern, topic) or re.search(pattern, "/" + topic.lstrip("/")))

    chosen = list(available)
    if options.topics:
        wanted = set(match_topics(options.topics, available, options.bag))
        chosen = [t for t in chosen if t in wanted]
    if options.regex:
        chosen = [t for t in chosen if search(options.regex, t)]
    chosen = [t for t in chosen if not any(same_topic(t, x) for x in options.exclude_topics)]
    if options.exclude_regex:
        chosen = [t for t in chosen if not search(options.exclude_regex, t)]
    return chosen


def playable_topics(info: Any, topics: Sequence[str]) -> tuple[list[str], dict[str, str]]:
    """Split ``topics`` into those that can be published and {topic: why not} for the rest.

    A topic cannot be played when its message type is not installed (no Python module).
    (A bag with messages that are not CDR is refused as a whole when it is opened, as
    ``ros2 bag play`` refuses it for want of a converter.)
    """
    from anglenav_ros.bagio import bag

    playable: list[str] = []
    skipped: dict[str, str] = {}
    for topic in topics:
        topic_info = info.topics[topic]
        try:
            bag.message_class(topic_info.msgtype)
        except AnglenavError as exc:
            skipped[topic] = (f"Ignoring topic {topic!r} ({topic_info.message_count} "
                              f"messages): {exc}")
            continue
        playable.append(topic)
    return playable, skipped


class Player:
    """Publish a checked bag's messages on DDS at the recorded pace (docs/bags.md)."""

    def __init__(self, options: PlayOptions, context: Any = None, progress: bool = True) -> None:
        from anglenav_ros.bagio import bag

        self.options = options
        self.info = bag.check_bag(options.bag, decode=False)
        self.topics, self.skipped = playable_topics(
            self.info, select_topics(list(self.info.topics), options))
        self.context = context
        self.progress = progress
        self.published: dict[str, int] = dict.fromkeys(self.topics, 0)
        self.node: Any = None
        self._publishers: dict[str, Any] = {}
        self._clock_pub: Any = None
        self._lateness: list[float] = []  # s each message went out after its schedule
        self._wall_begin = 0.0
        self._loops = 0

    def _make_node(self) -> None:
        from rclpy.node import Node

        from anglenav_ros.bagio import bag

        self.node = Node("anglenav_player", context=self.context)
        for topic in self.topics:
            topic_info = self.info.topics[topic]
            cls = bag.message_class(topic_info.msgtype)
            qos = bag.playback_qos(topic_info.offered_qos, depth=self.options.depth)
            override = _lookup(self.options.qos_overrides, topic)
            if override is not None:
                qos = apply_qos_override(qos, override, f"QoS override for {topic}")
            self._publishers[topic] = self.node.create_publisher(cls, self.output_name(topic),
                                                                 qos)
        played = {self.output_name(t) for t in self.topics}
        if (self.options.clock_hz > 0 or self.options.clock_each_message) and \
                "/clock" not in played:
            from rosgraph_msgs.msg import Clock

            self._clock_pub = self.node.create_publisher(Clock, "/clock", 10)

    def output_name(self, topic: str) -> str:
        """The name ``topic`` is published under: remapped, else absolute as stored."""
        from anglenav_ros.bagio.bag import absolute_topic

        return _lookup(self.options.remap, topic) or absolute_topic(topic)

    def _publish_clock(self, t_ns: int) -> None:
        from rosgraph_msgs.msg import Clock

        if self._clock_pub is None:
            return
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
        self._clock_pub.publish(msg)

    def _waiting_for(self) -> list[str]:
        """Topics that have fewer subscribers than asked for."""
        lonely = [t for t, p in self._publishers.items()
                  if p.get_subscription_count() < self.options.min_subscribers]
        if self._clock_pub is not None and \
                self._clock_pub.get_subscription_count() < self.options.min_clock_subscribers:
            lonely.append("/clock")
        return lonely

    def _wait_for_subscribers(self) -> None:
        deadline = time.monotonic() + self.options.wait_for_subscribers
        while time.monotonic() < deadline:
            if not self._waiting_for():
                time.sleep(0.1)  # matched: give the readers' side a moment to settle
                return
            time.sleep(0.02)
        lonely = self._waiting_for()
        if lonely and self.node is not None:
            self.node.get_logger().warning(f"no subscriber on {', '.join(lonely)} after "
                                           f"{self.options.wait_for_subscribers:.1f} s")

    def _await_acks(self, publishers: list[Any], what: str,
                    timeout: float = ACK_TIMEOUT_S) -> None:
        """Wait (at most ``timeout`` s) until the reliable ``publishers`` are acknowledged.

        Only a reader that has matched the player acknowledges, so the first /clock's
        acknowledgement says the readers now see the player's writers too.
        """
        from rclpy.duration import Duration
        from rclpy.qos import ReliabilityPolicy

        deadline = time.monotonic() + timeout
        for pub in publishers:
            if pub is None or pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            left = max(deadline - time.monotonic(), 0.0)
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and \
                    self.node is not None:
                self.node.get_logger().warning(
                    f"{what} on {pub.topic_name} not acknowledged by every reader after "
                    f"{timeout:.1f} s")

    def _sleep_until(self, wall_target: float, bag_t0: int, wall_t0: float) -> None:
        """Sleep to ``wall_target`` (monotonic), publishing /clock at the configured rate."""
        period = 1.0 / self.options.clock_hz if self.options.clock_hz > 0 else None
        while True:
            now = time.monotonic()
            if now >= wall_target:
                return
            step = wall_target - now
            if period is not None:
                step = min(step, period)
                self._publish_clock(bag_t0 + int((now - wall_t0) * self.options.rate * 1e9))
            time.sleep(step)

    def play(self) -> dict[str, Any]:
        """Play the bag (once, or until interrupted with --loop); return a summary."""
        from anglenav_ros.bagio import bag
        from anglenav_ros.common.progress import Progress

        self._make_node()
        options = self.options
        if options.wait_for_subscribers > 0:
            self._wait_for_subscribers()
        offset = options.start_offset > 0
        start = self.info.start_ns + int(options.start_offset * 1e9)
        stop = (start + int(options.playback_duration * 1e9)
                if options.playback_duration >= 0 else None)
        total = sum(self.info.topics[t].message_count for t in self.topics)
        self._wall_begin = time.monotonic()
        lateness = self._lateness
        loops = 0
        last = start
        while True:
            if options.delay > 0:
                time.sleep(options.delay)
            # open the bag before the clock starts: the first message must not be late
            stream = bag.read_serialized(options.bag, self.topics,
                                         start_ns=start if offset else None,
                                         stop_ns=None if stop is None else stop + 1)
            first = next(stream, None)
            # without an offset every message is played, also those stamped before the
            # metadata's starting time (rosbag2's own test bags have such)
            base = start if offset or first is None else min(start, first.t_ns)
            self._publish_clock(base)
            if options.wait_for_subscribers > 0 and loops == 0:
                self._await_acks([self._clock_pub], "the first /clock",
                                 max(ACK_TIMEOUT_S, options.wait_for_subscribers))
            wall_t0 = time.monotonic()
            with Progress(total, "play", enabled=self.progress) as bar:
                for raw in itertools.chain([first] if first else [], stream):
                    if raw.t_ns < base:
                        continue
                    if stop is not None and raw.t_ns > stop:
                        break
                    target = wall_t0 + (raw.t_ns - base) / 1e9 / options.rate
                    self._sleep_until(target, base, wall_t0)
                    lateness.append(time.monotonic() - target)
                    if options.clock_each_message:
                        self._publish_clock(raw.t_ns)
                    self._publishers[raw.topic].publish(raw.data)
                    self.published[raw.topic] += 1
                    last = raw.t_ns
                    bar.advance()
            loops += 1
            self._loops = loops
            if not options.loop:
                break
        self._publish_clock(last)
        summary = self.summary()  # the playback's wall time, without the linger
        self._await_acks([*self._publishers.values(), self._clock_pub], "the last messages")
        if options.linger > 0:
            time.sleep(options.linger)
        return summary

    def summary(self, interrupted: bool = False) -> dict[str, Any]:
        """What was played so far: messages per (output) topic, wall time, lateness."""
        wall = time.monotonic() - self._wall_begin if self._wall_begin else 0.0
        lateness = self._lateness
        result = {"bag": str(self.info.path), "rate": self.options.rate, "loops": self._loops,
                  "published": {self.output_name(t): n for t, n in self.published.items()},
                  "messages": sum(self.published.values()),
                  "bag_duration_s": self.info.duration_ns / 1e9,
                  "wall_time_s": round(wall, 3),
                  "late_ms_median": _ms(lateness, 50), "late_ms_p99": _ms(lateness, 99),
                  "late_ms_max": _ms(lateness, 100)}
        if self.skipped:
            result["skipped"] = dict(self.skipped)
        if interrupted:
            result["interrupted"] = True
        return result

    def close(self) -> None:
        """Destroy the node (its publishers go with it)."""
        if self.node is not None:
            self.node.destroy_node()
            self.node = None


def _ms(values: Sequence[float], percentile: float) -> float | None:
    """Percentile (nearest rank) of seconds, in milliseconds; None for no values."""
    if not values:
        return None
    ordered = sorted(values)
    rank = min(len(ordered) - 1, max(0, int(round(percentile / 100 * (len(ordered) - 1)))))
    return round(ordered[rank] * 1000.0, 3)


def options_from_args(args: argparse.Namespace) -> PlayOptions:
    """Turn parsed arguments into :class:`PlayOptions` (validating remaps and overrides)."""
    return PlayOptions(
        bag=args.bag_path, rate=args.rate, topics=list(args.topics),
        exclude_topics=list(args.exclude_topics), regex=args.regex,
        exclude_regex=args.exclude_regex, remap=_parse_remaps(args.remap),
        clock_hz=args.clock, clock_each_message=args.clock_topics_all, loop=args.loop,
        delay=args.delay, start_offset=args.start_offset,
        playback_duration=args.playback_duration,
        wait_for_subscribers=args.wait_for_subscribers, min_subscribers=args.min_subscribers,
        min_clock_subscribers=args.min_clock_subscribers,
        qos_overrides=load_qos_overrides(args.qos_profile_overrides_path),
        linger=args.linger)


def main(argv: list[str] | None = None) -> int:
    """Run ``play``; print a JSON summary (messages per topic, wall time) on stdout."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    own, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    raw = ["play", *ros_args]
    args = build_parser().parse_args(own)
    try:
        options = options_from_args(args)
        player = Player(options, progress=not args.quiet)
    except (AnglenavError, OSError) as exc:
        print(f"play: error: {exc}", file=sys.stderr)
        return 1
    for why in player.skipped.values():
        print(f"play: warning: {why}", file=sys.stderr)
    rclpy.init(args=raw)
    summary: dict[str, Any] | None = None
    try:
        summary = player.play()
    except (KeyboardInterrupt, ExternalShutdownException):
        summary = player.summary(interrupted=True)
    except (AnglenavError, OSError) as exc:
        print(f"play: error: {exc}", file=sys.stderr)
        return 1
    finally:
        player.close()
        rclpy.try_shutdown()
    if summary is not None:
        print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
