"""Rebuild a bag's ``metadata.yaml`` and MCAP summaries from its files (``ros2 bag reindex``).

A recording killed without closing (SIGKILL, OOM, power cut) leaves MCAP files without
summary, footer or end magic, and no ``metadata.yaml``.  Every chunk that reached the
file whole is still there: :func:`reindex` reads each ``.mcap`` of the directory as a
stream (chunk CRCs checked), stops at the first record that is cut short or damaged,
rewrites a file that lacked its summary (what it held, in its order, with a fresh
summary, indexes and CRCs; the cut-off tail is dropped) and writes ``metadata.yaml``
(rosbag2 format version 9) listing every file, topic, count and time span.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from anglenav_ros.common.errors import BagError

__all__ = ["FileReport", "ReindexReport", "reindex"]

_MAGIC = b"\x89MCAP0\r\n"


@dataclass
class FileReport:
    """What reindexing found in one MCAP file."""

    name: str
    messages: int = 0
    complete: bool = True  # had its summary and footer: left as it was
    dropped_bytes: int = 0  # the cut-off tail removed from an incomplete file
    fault: str = ""  # why reading stopped early ("" for a complete file)


@dataclass
class ReindexReport:
    """The result of :func:`reindex`: the bag, its files and its message count."""

    path: Path
    files: list[FileReport] = field(default_factory=list)

    @property
    def message_count(self) -> int:
        """Messages in the reindexed bag."""
        return sum(f.messages for f in self.files)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"bag": str(self.path), "messages": self.message_count,
                "files": [vars(f) for f in self.files]}


@dataclass
class _Topic:
    msgtype: str
    serialization_format: str
    qos: str
    type_hash: str
    count: int = 0


@dataclass
class _Span:
    start: int = 2**63 - 1
    end: int = 0
    count: int = 0

    def add(self, t_ns: int) -> None:
        self.start = min(self.start, t_ns)
        self.end = max(self.end, t_ns)
        self.count += 1


def _natural(path: Path) -> list[Any]:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", path.name)]


def _bag_files(path: Path) -> tuple[Path, list[Path]]:
    bag = path.parent if path.is_file() else path
    if not bag.is_dir():
        raise BagError(f"{path}: no such bag directory")
    files = sorted(bag.glob("*.mcap"), key=_natural)
    if not files:
        if any(bag.glob("*.db3")):
            raise BagError(f"{bag}: only MCAP bags can be reindexed here (this one is SQLite 3)")
        raise BagError(f"{bag}: no .mcap file to reindex")
    return bag, files


def _scan(file: Path, report: FileReport) -> list[Any]:
    """Return the records of ``file`` up to the first damaged or cut-off one."""
    from mcap.records import DataEnd, Footer
    from mcap.stream_reader import StreamReader

    records: list[Any] = []
    with file.open("rb") as stream:
        if stream.read(len(_MAGIC)) != _MAGIC:
            raise BagError(f"{file}: not an MCAP file (bad start magic)")
        stream.seek(0)
        ended = False
        good = 0  # end of the last record read whole
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                ended = ended or isinstance(record, Footer)
                if not isinstance(record, (Footer, DataEnd)):
                    records.append(record)
                good = stream.tell()
        except Exception as exc:  # noqa: BLE001 - EndOfFile, CRC and record errors alike
            report.fault = f"{type(exc).__name__}: {exc}".rstrip(": ")
        report.complete = ended and not report.fault
    if not report.complete and not report.fault:
        report.fault = "no footer"
    report.dropped_bytes = 0 if report.complete else max(0, file.stat().st_size - good)
    return records


def _rewrite(file: Path, records: list[Any]) -> None:
    """Write ``records``' schemas, channels, messages and metadata to ``file`` anew."""
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.writer import CompressionType, Writer

    tmp = file.with_name(file.name + ".reindex.tmp")
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    with tmp.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.NONE)
        writer.start(profile="ros2", library="anglenav_ros reindex")
        for record in records:
            if isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = writer.register_schema(record.name, record.encoding,
                                                            record.data)
            elif isinstance(record, Channel) and record.id not in channels:
                channels[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schemas.get(record.schema_id, 0),
                    dict(record.metadata))
            elif isinstance(record, Message) and record.channel_id in channels:
                writer.add_message(channels[record.channel_id], record.log_time, record.data,
                                   record.publish_time, record.sequence)
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(tmp, file)


def _qos_v9(text: str) -> Any:
    from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

    if not text:
        return []
    try:
        return dump_qos_v9(parse_qos(text))
    except Exception:  # noqa: BLE001 - a profile this rosbags cannot read: keep it as text
        return text


def reindex(path: str | os.PathLike[str]) -> ReindexReport:
    """Rebuild ``metadata.yaml`` (and the summary of every footerless MCAP) of a bag.

    Raises :class:`BagError` when the directory holds no MCAP file or a file is not
    MCAP at all.  Complete files are left untouched; the old ``metadata.yaml``, if
    any, is replaced (its ``custom_data`` is kept).
    """
    import yaml
    from mcap.records import Channel, Message, Schema

    from anglenav_ros.bagio.bag import ros_distro

    bag, files = _bag_files(Path(path))
    report = ReindexReport(bag)
    topics: dict[str, _Topic] = {}
    spans: list[_Span] = []
    for file in files:
        part = FileReport(file.name)
        records = _scan(file, part)
        span = _Span()
        by_channel: dict[int, str] = {}
        type_names: dict[int, str] = {}
        for record in records:
            if isinstance(record, Schema):
                type_names[record.id] = record.name
            elif isinstance(record, Channel):
                by_channel[record.id] = record.topic
                if record.topic not in topics:
                    topics[record.topic] = _Topic(
                        type_names.get(record.schema_id, ""), record.message_encoding,
                        record.metadata.get("offered_qos_profiles", ""),
                        record.metadata.get("topic_type_hash", ""))
            elif isinstance(record, Message) and record.channel_id in by_channel:
                topics[by_channel[record.channel_id]].count += 1
                span.add(record.log_time)
        if not part.complete:
            _rewrite(file, records)
        part.messages = span.count
        report.files.append(part)
        spans.append(span)
    start = min((s.start for s in spans if s.count), default=0)
    end = max((s.end for s in spans if s.count), default=0)
    count = sum(s.count for s in spans)
    meta_path = bag / "metadata.yaml"
    custom = None
    if meta_path.is_file():
        try:
            old = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
            custom = old["rosbag2_bagfile_information"].get("custom_data")
        except Exception:  # noqa: BLE001 - a damaged old metadata file is just replaced
            custom = None
    info = {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": name, "type": t.msgtype,
                                "serialization_format": t.serialization_format,
                                "offered_qos_profiles": _qos_v9(t.qos),
                                "type_description_hash": t.type_hash},
             "message_count": t.count}
            for name, t in topics.items()],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.name for f in files],
        "files": [{"path": f.name,
                   "starting_time": {"nanoseconds_since_epoch": s.start if s.count else 0},
                   "duration": {"nanoseconds": max(0, s.end - s.start) if s.count else 0},
                   "message_count": s.count}
                  for f, s in zip(files, spans, strict=True)],
        "custom_data": custom,
        "ros_distro": ros_distro(),
    }
    tmp = meta_path.with_name("metadata.yaml.tmp")
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False),
                   encoding="utf-8")
    os.replace(tmp, meta_path)
    return report
