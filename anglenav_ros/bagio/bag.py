"""Read and write rosbag2 directories (metadata.yaml + MCAP) with rclpy message classes.

Storage goes through ``rosbags`` (MCAP chunks, message indexes, Statistics record,
summary and ``metadata.yaml`` in the rosbag2 version-9 format that Jazzy writes);
messages are (de)serialized with :mod:`rclpy.serialization`, so the classes that serve
live topics also serve bags.  Stored CDR is exact (:func:`exact_cdr`: real length,
zeroed padding), which ``serialize_message`` on this rmw is not.  Topic names are
matched as stored, with or without the leading slash.  Every failure is a
:class:`~anglenav_ros.common.errors.BagError` that names the bag and what is wrong.
"""

from __future__ import annotations

import importlib
import os
import re
import shutil
import sys
import time
import zlib
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path, PurePath
from tempfile import TemporaryDirectory
from types import TracebackType
from typing import Any, NamedTuple

from anglenav_ros.common.errors import BagError

__all__ = [
    "absolute_topic",
    "BagInfo",
    "BagWriter",
    "SerializedMessage",
    "TopicInfo",
    "bag_info",
    "cdr_length",
    "check_bag",
    "exact_cdr",
    "iter_decoded",
    "match_topics",
    "message_class",
    "msgtype_of",
    "playback_qos",
    "read_bag",
    "read_serialized",
    "ros_distro",
    "same_topic",
]

#: rmw's RMW_DURATION_INFINITE as (sec, nsec); Jazzy writes it for "no deadline" etc.
INFINITE_TIME = (9223372036, 854775807)
#: Infinity as older distributions (Foxy) wrote it; rosbag2 reads both as infinite.
_LEGACY_INFINITE = {(9223372036, 854775807), (0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}
_TOPIC_TYPE_HASH = "topic_type_hash"
#: Offset of uncompressed_crc in an MCAP Chunk record: opcode, length, start, end, size.
_CHUNK_CRC_OFFSET = 1 + 8 + 8 + 8 + 8
_MCAP_MAGIC = b"\x89MCAP0\r\n"
#: Chunk size bound of bags written here (rosbags' own bound is 1 MiB as well).
DEFAULT_CHUNK_BYTES = 1 << 20


class SerializedMessage(NamedTuple):
    """One message as stored: topic, type name, CDR bytes, receive time (ns since epoch)."""

    topic: str
    msgtype: str
    data: bytes
    t_ns: int


@dataclass(frozen=True)
class TopicInfo:
    """A topic of a bag: type, message count and the QoS profiles its publishers offered."""

    name: str
    msgtype: str
    message_count: int
    serialization_format: str = "cdr"
    type_description_hash: str = ""
    offered_qos: tuple[Any, ...] = ()  # rosbags.interfaces.Qos records


@dataclass(frozen=True)
class BagInfo:
    """Summary of a bag (from its metadata): topics, counts and time span."""

    path: Path
    storage_identifier: str
    version: int
    start_ns: int
    end_ns: int
    message_count: int
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    custom_data: dict[str, str] = field(default_factory=dict)

    @property
    def duration_ns(self) -> int:
        """Time from the first to the last message, nanoseconds."""
        return max(0, self.end_ns - self.start_ns)


# --------------------------------------------------------------------------- types


def absolute_topic(name: str) -> str:
    """Return ``name`` with a leading slash (bags store fully qualified topic names)."""
    name = str(name).strip()
    if not name or name == "/":
        raise BagError(f"invalid topic name {name!r}")
    return name if name.startswith("/") else "/" + name


def match_topics(requested: Iterable[str], stored: Iterable[str],
                 where: object = "the bag") -> list[str]:
    """Return the stored topics that ``requested`` names, matching the leading slash both ways.

    ``AAA`` selects a stored ``AAA`` or ``/AAA``; ``/AAA`` selects either as well.  An
    exact match wins where a bag holds both spellings.  A name that selects nothing
    raises :class:`BagError` listing the bag's topics.
    """
    present = list(dict.fromkeys(stored))
    chosen: list[str] = []
    missing: list[str] = []
    for name in requested:
        name = str(name).strip()
        if name in present:
            hits = [name]
        else:
            key = name.lstrip("/")
            hits = [t for t in present if key and t.lstrip("/") == key]
        if not hits:
            missing.append(name)
        chosen.extend(h for h in hits if h not in chosen)
    if missing:
        raise BagError(f"{where}: no topic {', '.join(missing)} in the bag "
                       f"(it has {', '.join(sorted(present)) or 'no topics'})")
    return chosen


def same_topic(a: str, b: str) -> bool:
    """True when two topic names differ at most by the leading slash."""
    return a.lstrip("/") == b.lstrip("/")


def ros_distro() -> str:
    """The distribution name written to metadata: ``$ROS_DISTRO``, else ``jazzy``."""
    name = os.environ.get("ROS_DISTRO", "").strip()
    return name if re.fullmatch(r"[a-z][a-z0-9_]*", name) else "jazzy"


def msgtype_of(msg_or_class: Any) -> str:
    """Return the ROS 2 type name (``pkg/msg/Name``) of an rclpy message or class."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    parts = cls.__module__.split(".")
    if len(parts) < 2 or parts[1] not in ("msg", "srv", "action"):
        raise BagError(f"{cls.__module__}.{cls.__name__} is not a ROS 2 message class")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


def message_class(msgtype: str) -> type:
    """Import the rclpy message class of ``msgtype`` (``pkg/msg/Name`` or ``pkg/Name``)."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise BagError(f"malformed message type name {msgtype!r} (expected pkg/msg/Name)")
    package, kind, name = parts
    try:
        module = importlib.import_module(f"{package}.{kind}")
        cls = getattr(module, name)
    except (ImportError, AttributeError):
        raise BagError(f"message type {msgtype!r} is not installed "
                       f"(no Python module {package}.{kind} with {name})") from None
    if not isinstance(cls, type):
        raise BagError(f"{msgtype!r} is not a message class")
    return cls


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


_TYPESTORE: Any = None


def _share_dirs() -> list[Path]:
    dirs = [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
            if p]
    dirs.append(Path(sys.prefix) / "share")
    return dirs


def _register_from_share(store: Any, msgtype: str, seen: set[str]) -> None:
    """Teach the typestore ``msgtype`` (and its dependencies) from installed .msg files."""
    from rosbags.typesys import get_types_from_msg

    if msgtype in store.fielddefs or msgtype in seen:
        return
    seen.add(msgtype)
    package, kind, name = msgtype.split("/")
    for share in _share_dirs():
        path = share / package / kind / f"{name}.msg"
        if path.is_file():
            types = get_types_from_msg(path.read_text(encoding="utf-8"), msgtype)
            store.register(types)
            break
    else:
        raise BagError(f"no message definition found for {msgtype!r} "
                       f"(looked for {package}/{kind}/{name}.msg in the ament share dirs)")
    for _, fieldtype in store.fielddefs[msgtype][1]:
        nested = _nested_names(fieldtype)
        for dep in nested:
            _register_from_share(store, dep, seen)


def _nested_names(fieldtype: Any) -> list[str]:
    from rosbags.interfaces import Nodetype

    kind, detail = fieldtype
    if kind == Nodetype.NAME:
        return [detail]
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _nested_names(detail[0])
    return []


def _known_type(store: Any, msgtype: str) -> None:
    if msgtype not in store.fielddefs:
        _register_from_share(store, msgtype, set())


def _parse_cdr(data: bytes | memoryview, msgtype: str) -> tuple[Any, int, bool]:
    """Parse CDR with ``rosbags``: (message, real length with header, little endian)."""
    store = _typestore()
    try:
        _known_type(store, msgtype)
        msgdef = store.get_msgdef(msgtype)
        little = len(data) > 1 and data[1] == 1  # encapsulation CDR_LE is 00 01
        parse = msgdef.deserialize_cdr_le if little else msgdef.deserialize_cdr_be
        msg, end = parse(memoryview(data)[4:], 0, msgdef.cls, store)
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - struct, unicode and value errors alike
        raise BagError(f"{len(data)} bytes do not hold a CDR {msgtype}: "
                       f"{_describe(exc)}") from None
    if 4 + end > len(data):
        raise BagError(f"{len(data)} bytes do not hold a CDR {msgtype} (it needs {4 + end})")
    return msg, 4 + end, little


def cdr_length(data: bytes | memoryview, msgtype: str) -> int:
    """Return the real length of a CDR message (4-byte encapsulation header included).

    Raises :class:`BagError` when ``data`` does not hold a ``msgtype`` at all.
    """
    return _parse_cdr(data, msgtype)[1]


def exact_cdr(data: bytes | memoryview, msgtype: str) -> bytes:
    """Return the ``msgtype`` in ``data`` as exact CDR: its real length, zeroed padding.

    ``rclpy.serialization.serialize_message`` on this rmw (rmw_fastrtps) returns its
    size *estimate*, and leaves alignment padding unwritten: the bytes past the message
    and between fields are uninitialised heap memory, and ``rosbags`` refuses such
    messages ("CDR message size mismatch").  The message is re-encoded with ``rosbags``.
    """
    msg, length, little = _parse_cdr(data, msgtype)
    exact = bytes(_typestore().serialize_cdr(msg, msgtype, little_endian=little))
    if len(exact) != length:
        raise BagError(f"re-encoding a {msgtype} gave {len(exact)} bytes, not {length}")
    return exact


def type_definition(msgtype: str) -> tuple[str, str]:
    """Return (ros2msg definition text with dependencies, RIHS01 type description hash)."""
    store = _typestore()
    try:
        _known_type(store, msgtype)
        msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
        return msgdef, store.hash_rihs01(msgtype)
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises several unrelated types here
        raise BagError(f"cannot build the definition of {msgtype!r}: {exc}") from None


# --------------------------------------------------------------------------- QoS


def qos_to_record(profile: Any) -> Any:
    """Convert an rclpy ``QoSProfile`` to the ``rosbags`` record stored in metadata."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    def time(duration: Any) -> Any:
        ns = int(duration.nanoseconds)
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    return Qos(
        QosHistory(int(profile.history)),
        int(profile.depth),
        QosReliability(int(profile.reliability)),
        QosDurability(int(profile.durability)),
        time(profile.deadline),
        time(profile.lifespan),
        QosLiveliness(int(profile.liveliness)),
        time(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )


def _known_policy(value: Any, fallback: int) -> int:
    """Map UNKNOWN (3 for history/reliability/durability, 4 for liveliness) to a default."""
    number = int(value.value)
    unknown = {"QosLiveliness": 4}.get(type(value).__name__, 3)
    return fallback if number == unknown else number


def qos_from_record(record: Any, depth: int | None = None) -> Any:
    """Convert a stored QoS record to an rclpy ``QoSProfile`` usable by a publisher.

    Infinite durations (Jazzy's or older distributions' encoding) become rmw defaults;
    "unknown" policies, which Jazzy records for some middlewares, become the defaults.
    """
    from rclpy.duration import Duration
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    def duration(t: Any) -> Any:
        if (t.sec, t.nsec) in _LEGACY_INFINITE:
            return Duration()
        return Duration(seconds=t.sec, nanoseconds=t.nsec)

    history = _known_policy(record.history, int(HistoryPolicy.KEEP_LAST))
    keep = depth if depth is not None else (record.depth if record.depth > 0 else 10)
    return QoSProfile(
        history=HistoryPolicy(history if history != int(HistoryPolicy.SYSTEM_DEFAULT)
                              else int(HistoryPolicy.KEEP_LAST)),
        depth=keep,
        reliability=ReliabilityPolicy(_known_policy(record.reliability,
                                                    int(ReliabilityPolicy.RELIABLE))),
        durability=DurabilityPolicy(_known_policy(record.durability,
                                                  int(DurabilityPolicy.VOLATILE))),
        deadline=duration(record.deadline),
        lifespan=duration(record.lifespan),
        liveliness=LivelinessPolicy(_known_policy(record.liveliness,
                                                  int(LivelinessPolicy.AUTOMATIC))),
        liveliness_lease_duration=duration(record.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(record.avoid_ros_namespace_conventions),
    )


def playback_qos(offered: Sequence[Any], depth: int = 10) -> Any:
    """Choose the publisher QoS for replaying a topic, as ``ros2 bag play`` does.

    When every recorded publisher offered the same profile (history and depth aside)
    that profile is used with KEEP_LAST(depth); a mixed or missing record falls back
    to the rmw default (reliable, volatile), like rosbag2's ``Rosbag2QoS``.
    """
    from rclpy.qos import QoSProfile

    if offered:
        first = offered[0]
        if all(_same_offer(first, other) for other in offered[1:]):
            return qos_from_record(first, depth=depth)
    return QoSProfile(depth=depth)


def _same_offer(a: Any, b: Any) -> bool:
    return (a.reliability, a.durability, a.liveliness, a.deadline, a.lifespan,
            a.liveliness_lease_duration) == (b.reliability, b.durability, b.liveliness,
                                             b.deadline, b.lifespan,
                                             b.liveliness_lease_duration)


def default_qos_record() -> Any:
    """Return the profile a default rclpy publisher offers: reliable, volatile, depth 10."""
    from rclpy.qos import QoSProfile

    return qos_to_record(QoSProfile(depth=10))


# --------------------------------------------------------------------------- writing


_DISTRO_LINE = re.compile(r"^(\s*ros_distro:)\s*rosbags\s*$", re.MULTILINE)


def _with_distro(text: str) -> str:
    """Replace the ``ros_distro: rosbags`` that rosbags writes by the real distribution."""
    return _DISTRO_LINE.sub(lambda m: f"{m.group(1)} {ros_distro()}", text)


def _writer_class() -> type:
    """Build a rosbags Writer for Jazzy-like bags.

    Its MCAP channels also carry ``topic_type_hash``; chunks carry their CRC, close at
    ``chunk_bytes`` (and at ``chunk_seconds`` of age, when set) and go to the file at
    once, so a killed writer leaves every closed chunk readable (see ``reindex``).
    """
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin
    from rosbags.rosbag2.storage_mcap import Channel, McapWriter, write_channel, write_string

    class _McapWriter(McapWriter):
        chunk_bytes = DEFAULT_CHUNK_BYTES
        chunk_seconds = 0.0  # 0: no age bound
        sync = False  # fsync every closed chunk (survives a power cut, not only a kill)
        chunk_opened: float | None = None  # monotonic time of the pending chunk's 1st message

        def add_connection(self, connection: Any, offered_qos_profiles: str) -> None:
            metadata = BytesIO()
            write_string(metadata, "offered_qos_profiles")
            write_string(metadata, offered_qos_profiles)
            write_string(metadata, _TOPIC_TYPE_HASH)
            write_string(metadata, connection.digest)
            self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                         connection.ext.serialization_format,
                                         metadata.getvalue()))
            self.channel_stats[connection.id] = 0
            write_channel(self.chunk.bio, self.channels[-1], self.schemas)

        def write(self, connection: Any, timestamp: int, data: bytes | memoryview) -> None:
            super().write(connection, timestamp, data)  # closes the chunk past 1 MiB itself
            if not self.chunk.msgs:
                self.chunk_opened = None
                return
            now = time.monotonic()
            if self.chunk_opened is None:
                self.chunk_opened = now
            if self.chunk.bio.tell() >= self.chunk_bytes or (
                    self.chunk_seconds > 0 and now - self.chunk_opened >= self.chunk_seconds):
                self.close_chunk()

        def flush_chunk(self, max_age: float | None = None) -> bool:
            """Close the pending chunk if it holds messages (and is ``max_age`` s old)."""
            if not self.chunk.msgs or self.chunk_opened is None:
                return False
            if max_age is not None and time.monotonic() - self.chunk_opened < max_age:
                return False
            self.close_chunk()
            return True

        def close_chunk(self) -> None:
            # rosbags leaves the chunk CRC at 0 (unchecked); store the CRC32 of the
            # uncompressed records so readers that validate CRCs catch damaged chunks.
            crc = zlib.crc32(self.chunk.bio.getvalue())
            start = self.bio.tell()
            super().close_chunk()
            end = self.bio.tell()
            self.bio.seek(start + _CHUNK_CRC_OFFSET)
            self.bio.write(crc.to_bytes(4, "little"))
            self.bio.seek(end)
            self.bio.flush()
            if self.sync:
                os.fsync(self.bio.fileno())
            self.chunk_opened = None

        def close(self, version: int, metadata: str) -> None:
            super().close(version, _with_distro(metadata))

    class _Writer(Writer):
        STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _McapWriter}

    return _Writer


class BagWriter:
    """Write a rosbag2 directory (``metadata.yaml`` + one ``.mcap``) from rclpy messages.

    ``with BagWriter(path) as bag: bag.add_topic("image/compressed", CompressedImage,
    qos=qos_profile_sensor_data); bag.write("image/compressed", msg, t_ns)``.
    The bag is finalised (summary, Statistics, indexes, metadata) when the block ends,
    also when it ends with an exception: what was written is kept and readable.

    Messages are gathered in MCAP chunks of at most ``chunk_bytes`` (and, when
    ``chunk_seconds`` > 0, at most that old); each closed chunk is written to the file
    at once (and fsync'ed with ``sync``), so a writer killed without closing loses only
    its pending chunk: ``reindex`` recovers the rest.  :meth:`flush` closes the pending
    chunk early (a recorder calls it on a timer so quiet topics are not held back).
    """

    def __init__(self, path: str | os.PathLike[str], *, overwrite: bool = False,
                 chunk_bytes: int = DEFAULT_CHUNK_BYTES, chunk_seconds: float = 0.0,
                 sync: bool = False) -> None:
        self.path = Path(path)
        if not 0 < int(chunk_bytes) <= DEFAULT_CHUNK_BYTES:
            raise BagError(f"chunk size must be in (0, {DEFAULT_CHUNK_BYTES}] bytes, "
                           f"got {chunk_bytes}")
        if not float(chunk_seconds) >= 0.0:
            raise BagError(f"chunk age bound must be >= 0 s, got {chunk_seconds}")
        if self.path.exists():
            if not overwrite:
                raise BagError(f"{self.path}: exists already; not overwriting a bag")
            _remove_bag_dir(self.path)
        self.chunk_bytes = int(chunk_bytes)
        self.chunk_seconds = float(chunk_seconds)
        self.sync = bool(sync)
        self._writer: Any = None
        self._connections: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        self._custom: dict[str, str] = {}
        self.message_count = 0

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def open(self) -> None:
        """Create the bag directory and its MCAP file."""
        from rosbags.rosbag2.enums import StoragePlugin

        if self._writer is not None:
            return
        writer = _writer_class()(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        try:
            writer.open()
        except Exception as exc:  # noqa: BLE001 - WriterError and OSError alike
            raise BagError(f"{self.path}: cannot create bag: {exc}") from None
        storage = writer.storage
        storage.chunk_bytes, storage.chunk_seconds = self.chunk_bytes, self.chunk_seconds
        storage.sync = self.sync
        self._writer = writer

    def flush(self, max_age: float | None = None) -> bool:
        """Write the pending chunk now (when it is ``max_age`` s old); True if one was."""
        if self._writer is None:
            return False
        return bool(self._writer.storage.flush_chunk(max_age))

    def set_custom_data(self, key: str, value: str) -> None:
        """Store a string key/value in the metadata's ``custom_data``."""
        self._custom[str(key)] = str(value)

    @property
    def topics(self) -> dict[str, str]:
        """Topics added so far: name -> type name."""
        return dict(self._types)

    def add_topic(self, name: str, msgtype: str | type, qos: Any = None) -> None:
        """Declare a topic: type (name or class) and offered QoS (rclpy profile(s) or None).

        Names are stored absolute, as rosbag2 does (``image`` becomes ``/image``).
        Adding the same topic again with the same type is a no-op; another type is an error.
        """
        name = absolute_topic(name)
        if self._writer is None:
            raise BagError(f"{self.path}: bag is not open")
        typename = msgtype if isinstance(msgtype, str) else msgtype_of(msgtype)
        message_class(typename)  # the rclpy class must exist to (de)serialize the topic
        if name in self._types:
            if self._types[name] != typename:
                raise BagError(f"{self.path}: topic {name!r} already has type "
                               f"{self._types[name]}, not {typename}")
            return
        if qos is None:
            profiles = [default_qos_record()]
        else:
            profiles = [qos_to_record(q) if hasattr(q, "reliability") and
                        not hasattr(q, "_fields") else q
                        for q in (qos if isinstance(qos, (list, tuple)) else [qos])]
        msgdef, rihs01 = type_definition(typename)
        self._connections[name] = self._writer.add_connection(
            name, typename, msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=profiles)
        self._types[name] = typename

    def write(self, topic: str, msg: Any, t_ns: int) -> None:
        """Serialize ``msg`` with rclpy and store it on ``topic`` at ``t_ns`` (ns since epoch).

        The CDR is cut to the message's real length (see :func:`exact_cdr`).
        """
        from rclpy.serialization import serialize_message

        topic = absolute_topic(topic)
        if topic not in self._types:
            self.add_topic(topic, type(msg))
        elif msgtype_of(msg) != self._types[topic]:
            raise BagError(f"{self.path}: topic {topic!r} has type {self._types[topic]}, "
                           f"got a {msgtype_of(msg)}")
        self.write_serialized(topic, exact_cdr(serialize_message(msg), self._types[topic]), t_ns)

    def write_serialized(self, topic: str, data: bytes, t_ns: int) -> None:
        """Store already serialized (CDR) bytes on a declared topic."""
        topic = absolute_topic(topic)
        if self._writer is None:
            raise BagError(f"{self.path}: bag is not open")
        if topic not in self._connections:
            raise BagError(f"{self.path}: topic {topic!r} was not added")
        t_ns = int(t_ns)
        if t_ns < 0:
            raise BagError(f"{self.path}: negative timestamp {t_ns} on {topic!r}")
        self._writer.write(self._connections[topic], t_ns, bytes(data))
        self.message_count += 1

    def close(self) -> None:
        """Write the MCAP summary and ``metadata.yaml``; safe to call twice."""
        writer, self._writer = self._writer, None
        if writer is None:
            return
        for key, value in self._custom.items():
            writer.set_custom_data(key, value)
        try:
            writer.close()
            meta = self.path / "metadata.yaml"
            meta.write_text(_with_distro(meta.read_text(encoding="utf-8")), encoding="utf-8")
        except Exception as exc:  # noqa: BLE001
            raise BagError(f"{self.path}: cannot finalise bag: {exc}") from None


def _remove_bag_dir(path: Path) -> None:
    """Remove an old bag directory, refusing anything that does not look like a bag."""
    if not path.is_dir():
        raise BagError(f"{path}: exists and is not a bag directory")
    entries = list(path.iterdir())
    if any(e.is_dir() or e.suffix not in (".mcap", ".yaml", ".db3", ".zstd", ".tmp")
           for e in entries):
        raise BagError(f"{path}: holds files that are not part of a bag; not removing it")
    for entry in entries:
        entry.unlink()
    path.rmdir()


# --------------------------------------------------------------------------- reading


def _bag_dir(path: str | os.PathLike[str]) -> Path:
    """Resolve a bag argument: a rosbag2 directory, its metadata.yaml, or a bare .mcap."""
    bag = Path(path)
    if bag.is_file() and bag.name == "metadata.yaml":
        bag = bag.parent
    elif bag.is_file() and (bag.parent / "metadata.yaml").is_file():
        bag = bag.parent
    if not bag.exists():
        raise BagError(f"{bag}: no such bag")
    if bag.is_file() and bag.suffix != ".mcap":
        raise BagError(f"{bag}: not a rosbag2 directory or .mcap file")
    if bag.is_dir() and not (bag / "metadata.yaml").is_file():
        hint = (" - a recording that was cut short? `reindex` rebuilds the metadata"
                if any(bag.glob("*.mcap")) else "")
        raise BagError(f"{bag}: not a rosbag2 directory (metadata.yaml missing{hint})")
    return bag


def _open_reader(bag: Path) -> Any:
    from rosbags.rosbag2 import Reader

    try:
        reader = Reader(bag)
        reader.open()
    except Exception as exc:  # noqa: BLE001 - ReaderError, OSError, struct errors...
        raise BagError(_diagnose(bag) or f"{bag}: cannot open bag: {_describe(exc)}") from None
    return reader


def _diagnose(bag: Path) -> str | None:
    """Say precisely which MCAP file of ``bag`` is empty, truncated or not MCAP at all."""
    files = [bag] if bag.is_file() else sorted(bag.glob("*.mcap"))
    for file in files:
        size = file.stat().st_size
        with file.open("rb") as stream:
            head = stream.read(len(_MCAP_MAGIC))
            stream.seek(max(0, size - len(_MCAP_MAGIC)))
            tail = stream.read()
        if size == 0:
            return f"{file}: empty MCAP file (0 bytes)"
        if head != _MCAP_MAGIC:
            return f"{file}: not an MCAP file (bad start magic)"
        if tail != _MCAP_MAGIC or size < 2 * len(_MCAP_MAGIC):
            return (f"{file}: truncated MCAP file: {size} bytes and no footer/end magic "
                    f"(the recording was cut short or the copy is incomplete; `reindex` "
                    f"recovers its complete chunks)")
    return None


def _describe(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return text.rstrip(".")


def _metadata(bag: Path) -> dict[str, Any]:
    import yaml

    if bag.is_file():
        return {"storage_identifier": "mcap", "version": 0}
    try:
        data = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))
        return dict(data["rosbag2_bagfile_information"])
    except Exception as exc:  # noqa: BLE001 - yaml, key and type errors alike
        raise BagError(f"{bag / 'metadata.yaml'}: unreadable rosbag2 metadata: "
                       f"{_describe(exc)}") from None


def bag_info(path: str | os.PathLike[str]) -> BagInfo:
    """Read a bag's metadata: topics, types, counts, offered QoS, time span."""
    bag = _bag_dir(path)
    reader = _open_reader(bag)
    try:
        meta = _metadata(bag)
        topics: dict[str, TopicInfo] = {}
        for conn in reader.connections:
            previous = topics.get(conn.topic)
            qos = tuple(getattr(conn.ext, "offered_qos_profiles", ()) or ())
            count = conn.msgcount + (previous.message_count if previous else 0)
            topics[conn.topic] = TopicInfo(
                name=conn.topic, msgtype=conn.msgtype, message_count=count,
                serialization_format=getattr(conn.ext, "serialization_format", "cdr"),
                type_description_hash=conn.digest or "",
                offered_qos=(previous.offered_qos if previous else ()) + qos)
        count = int(reader.message_count)
        return BagInfo(
            path=bag, storage_identifier=str(meta.get("storage_identifier", "")),
            version=int(meta.get("version", 0) or 0),
            start_ns=int(reader.start_time) if count else 0,
            end_ns=int(reader.end_time) - 1 if count else 0,
            message_count=count, topics=topics,
            custom_data={str(k): str(v) for k, v in (meta.get("custom_data") or {}).items()})
    finally:
        reader.close()


def read_serialized(path: str | os.PathLike[str], topics: Iterable[str] | None = None,
                    start_ns: int | None = None,
                    stop_ns: int | None = None) -> Iterator[SerializedMessage]:
    """Yield the stored messages of ``topics`` (all when None) in time order, undecoded.

    Topic names match as stored, with or without the leading slash (:func:`match_topics`);
    the messages carry the stored name.  ``start_ns`` / ``stop_ns`` limit the time range
    (start included, stop excluded).
    Raises :class:`BagError` naming the file on a corrupt or truncated bag, including
    when the MCAP holds fewer messages than its metadata promises (whole-bag reads).
    """
    bag = _bag_dir(path)
    reader = _open_reader(bag)
    try:
        present = [c.topic for c in reader.connections]
        wanted = None if topics is None else set(match_topics(topics, present, bag))
        connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if not connections:
            return
        expected = {c.topic: 0 for c in connections}
        for c in connections:
            expected[c.topic] += c.msgcount
        types = {c.topic: c.msgtype for c in connections}
        seen = dict.fromkeys(expected, 0)
        for where, iterator in _message_sources(bag, reader, connections, start_ns, stop_ns):
            while True:
                try:
                    item = next(iterator)
                except StopIteration:
                    break
                except Exception as exc:  # noqa: BLE001 - truncated chunks, bad CRCs, zstd
                    raise BagError(f"{where}: corrupt or truncated after "
                                   f"{sum(seen.values())} messages: {_describe(exc)}") from None
                conn, t_ns, data = item
                seen[conn.topic] += 1
                yield SerializedMessage(conn.topic, types[conn.topic], bytes(data), int(t_ns))
        ranged = start_ns is not None or stop_ns is not None
        short = {} if ranged else {t: (seen[t], n) for t, n in expected.items() if seen[t] < n}
        if short:
            detail = ", ".join(f"{t}: {got} of {n}" for t, (got, n) in sorted(short.items()))
            raise BagError(f"{bag}: truncated: fewer messages than its metadata lists ({detail})")
    finally:
        reader.close()


def _zstd() -> Any:
    """The zstd module ``rosbags`` itself decompresses with (stdlib from Python 3.14)."""
    try:
        from compression import zstd
    except ImportError:
        from backports import zstd
    return zstd


def _message_sources(bag: Path, reader: Any, connections: list[Any], start_ns: int | None,
                     stop_ns: int | None) -> Iterator[tuple[Path, Iterator[Any]]]:
    """Yield (file, message iterator) for each storage file of the bag, in order.

    A rosbag2 directory is read file by file, matching channels by topic name: the
    directory reader of ``rosbags`` also demands that the QoS in metadata.yaml equal
    those in each file, which bags written by older rosbag2 versions do not satisfy.
    rosbag2's compression modes are undone here for the same reason: ``file`` (each
    ``.mcap.zstd`` / ``.db3.zstd`` is decompressed to a temporary file while it is read)
    and ``message`` (each message's data is decompressed).  MCAP chunk compression (zstd,
    lz4) is the storage reader's.
    """
    if bag.is_file():
        yield bag, iter(reader.messages(connections=connections, start=start_ns,
                                        stop=stop_ns))
        return
    meta = _metadata(bag)
    mode = str(meta.get("compression_mode") or "").lower()
    mode = "" if mode == "none" else mode
    if mode and (mode not in ("file", "message") or meta.get("compression_format") != "zstd"):
        raise BagError(f"{bag}: compression {meta.get('compression_format')!r} in mode "
                       f"{mode!r} is not supported (rosbag2 writes zstd, file or message)")
    topics = {c.topic for c in connections}
    for name in meta.get("relative_file_paths") or []:
        file = bag / PurePath(str(name)).name
        with TemporaryDirectory(prefix="anglenav_bag_") as scratch:
            storage = file
            if mode == "file":
                storage = Path(scratch) / (file.stem if file.suffix == ".zstd" else file.name)
                try:
                    with file.open("rb") as packed, _zstd().open(packed, "rb") as infile, \
                            storage.open("wb") as outfile:
                        shutil.copyfileobj(infile, outfile, 1 << 20)
                except Exception as exc:  # noqa: BLE001 - ZstdError, OSError, EOFError
                    raise BagError(f"{file}: cannot decompress: {_describe(exc)}") from None
            part = _open_reader(storage)
            try:
                wanted = [c for c in part.connections if c.topic in topics]
                if wanted:
                    messages = part.messages(connections=wanted, start=start_ns, stop=stop_ns)
                    if mode == "message":
                        decompress = _zstd().decompress
                        messages = ((c, t, decompress(data)) for c, t, data in messages)
                    yield file, iter(messages)
            finally:
                part.close()


def iter_decoded(path: str | os.PathLike[str], topics: Iterable[str] | None = None,
                 start_ns: int | None = None, stop_ns: int | None = None,
                 ) -> Iterator[tuple[SerializedMessage, Any, str | None]]:
    """Yield ``(raw, message, error)`` in time order, decoding each message with rclpy.

    ``message`` is None and ``error`` says why when the topic's type is not installed or
    the bytes do not decode as it; storage faults still raise :class:`BagError`.
    """
    from rclpy.serialization import deserialize_message

    classes: dict[str, type | str] = {}
    index: dict[str, int] = {}
    bag = Path(path)
    for raw in read_serialized(path, topics, start_ns, stop_ns):
        cls = classes.get(raw.msgtype)
        if cls is None:
            try:
                cls = classes[raw.msgtype] = message_class(raw.msgtype)
            except BagError as exc:
                cls = classes[raw.msgtype] = str(exc)
        n = index[raw.topic] = index.get(raw.topic, -1) + 1
        if isinstance(cls, str):
            yield raw, None, cls
            continue
        try:
            msg = deserialize_message(raw.data, cls)
        except Exception as exc:  # noqa: BLE001 - rclpy raises RMWError / RuntimeError
            yield raw, None, (f"{bag}: message {n} on {raw.topic!r} (t={raw.t_ns} ns) does not "
                              f"decode as {raw.msgtype}: {_describe(exc)}")
            continue
        yield raw, msg, None


def read_bag(path: str | os.PathLike[str], topics: Iterable[str] | None = None,
             errors: dict[str, str] | None = None) -> Iterator[tuple[str, Any, int]]:
    """Yield ``(topic, message, t_ns)`` in time order, deserialized with rclpy.

    ``topics`` limits the topics read (all when None; names match with or without the
    leading slash); ``t_ns`` is the receive time stored in the bag, nanoseconds since
    the epoch.  A message that cannot be decoded (type not installed, bytes not of
    its type) raises :class:`BagError` naming the file, topic and index - unless an
    ``errors`` dict is given: then such messages are skipped and ``errors`` gets one
    entry per topic (its first error and how many messages were skipped).
    """
    skipped: dict[str, int] = {}
    first: dict[str, str] = {}
    for raw, msg, error in iter_decoded(path, topics):
        if error is not None:
            if errors is None:
                raise BagError(error)
            skipped[raw.topic] = skipped.get(raw.topic, 0) + 1
            first.setdefault(raw.topic, error)
            errors[raw.topic] = f"{first[raw.topic]} ({skipped[raw.topic]} message(s) skipped)"
            continue
        yield raw.topic, msg, raw.t_ns


def check_bag(path: str | os.PathLike[str], decode: bool = True) -> BagInfo:
    """Read every message of a bag (decoding each when ``decode``); return its info.

    Chunk CRCs are verified where the writer stored them (this module and rosbag2 do).
    Raises :class:`BagError` on the first problem.  ``play`` and ``track`` call this
    before doing anything, so a damaged bag is refused as a whole.
    """
    info = bag_info(path)
    for file in ([info.path] if info.path.is_file() else sorted(info.path.glob("*.mcap"))):
        _verify_crcs(file)
    for _ in (read_bag(path) if decode else read_serialized(path)):
        pass
    return info


def _verify_crcs(file: Path) -> None:
    from mcap.reader import make_reader

    try:
        with file.open("rb") as stream:
            for _ in make_reader(stream, validate_crcs=True).iter_messages():
                pass
    except Exception as exc:  # noqa: BLE001 - mcap raises CRC, record and EOF errors
        raise BagError(f"{file}: corrupt MCAP data: {_describe(exc)}") from None
