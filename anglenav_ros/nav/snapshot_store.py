"""Goal snapshots on disk: durable, human-readable YAML files (one snapshot per file).

A stored snapshot holds what the paper's homing needs from the goal T (Sec. II-A): the
landmark ids in their configured order, their bearings and the angular separations
theta'_ij, plus a format version, the capture time and where it came from, and
optionally each landmark's apparent angular width at the goal (``widths``, used by the
body-mode keep-out so that a goal near a landmark can be approached; files without it
still load), and ``occluders`` (``{hidden id: occluder id}``) for a goal where a
landmark was wholly hidden behind a nearer one and recorded bridged at its occluder's
bearing.  A file with ``occluders`` is written as version 2, so that a build reading
only version 1 refuses it instead of homing to it as to an ordinary goal; files
without the field stay version 1.  Writes are
atomic (temporary file in the same directory, fsync, rename, directory fsync), so a
crash leaves the old file or the new one, never half of one; an existing snapshot is
not replaced unless asked.  Loading checks everything and raises SnapshotFileError
naming the file and the fault.
"""

from __future__ import annotations

import errno
import math
import os
import re
import stat
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from anglenav_ros.common.durable_files import write_atomically
from anglenav_ros.common.errors import ConfigError, SnapshotError, SnapshotFileError
from anglenav_ros.common.share_paths import ros_home
from anglenav_ros.nav.angles import mean_direction, wrap_to_pi
from anglenav_ros.nav.snapshot import Snapshot

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "MAX_FILE_BYTES",
    "PLAIN_VERSION",
    "SUFFIX",
    "CircularMean",
    "StoredSnapshot",
    "circular_mean",
    "default_snapshot_dir",
    "latest_snapshot",
    "load_snapshot",
    "read_bounded_file",
    "read_snapshot_file",
    "save_snapshot",
    "snapshot_path",
    "validate_snapshot_name",
]

FORMAT_NAME = "anglenav_ros/snapshot"
FORMAT_VERSION = 2  # newest version written (with ``occluders``)
PLAIN_VERSION = 1  # version of a file without ``occluders`` (every build reads it)
SUFFIX = ".yaml"
END_KEY = "complete"
SEPARATION_TOLERANCE = 1e-6  # rad: stored separations must match the stored bearings
MAX_FILE_BYTES = 64 * 1024  # a snapshot is < 2 KiB; anything over this is not one

_NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]{0,127}")


def default_snapshot_dir() -> Path:
    """Return ``$ROS_HOME/anglenav_ros/snapshots`` (``~/.ros/...`` when ROS_HOME is unset)."""
    return ros_home() / "anglenav_ros" / "snapshots"


def validate_snapshot_name(name: str) -> str:
    """Return ``name`` if it is a safe snapshot name, else raise ConfigError saying why.

    A name is 1-128 characters of letters, digits, ``_``, ``-`` and ``.``, not starting
    with ``.`` or ``-``, with no path separator and no ``..``: it can never leave the
    snapshot directory.  A trailing ``.yaml`` is accepted and ignored.
    """
    if not isinstance(name, str):
        raise ConfigError(f"snapshot name must be a string, got {name!r}")
    stem = name.removesuffix(SUFFIX)
    if not stem:
        raise ConfigError(f"snapshot name {name!r} is empty")
    if "/" in stem or "\\" in stem or os.sep in stem or (os.altsep and os.altsep in stem):
        raise ConfigError(f"snapshot name {name!r} contains a path separator")
    if ".." in stem:
        raise ConfigError(f"snapshot name {name!r} contains '..'")
    if not _NAME_PATTERN.fullmatch(stem):
        raise ConfigError(
            f"snapshot name {name!r} must be 1-128 of [A-Za-z0-9_.-], not starting with "
            "'.' or '-'")
    return stem


def snapshot_path(directory: str | os.PathLike[str], name: str) -> Path:
    """Return ``directory/<name>.yaml`` after validating ``name`` (ConfigError if unsafe)."""
    return Path(directory) / f"{validate_snapshot_name(name)}{SUFFIX}"


@dataclass(frozen=True)
class CircularMean:
    """Per-landmark circular mean of bearings over a capture window.

    ``bearings`` maps id -> mean bearing (rad, (-pi, pi]); ``spread`` maps id -> circular
    standard deviation (rad); ``samples`` is the number of observations averaged.
    """

    bearings: dict[str, float]
    spread: dict[str, float]
    samples: int


def circular_mean(samples: Sequence[Mapping[str, float]], ids: Sequence[str]) -> CircularMean:
    """Average bearings of ``ids`` over ``samples`` on the circle: atan2(mean sin, mean cos).

    Raises SnapshotError when there is no sample, a landmark is missing from a sample,
    a bearing is not finite, or the mean direction is undefined (opposite bearings).
    """
    if not samples:
        raise SnapshotError("no bearings to average")
    means: dict[str, float] = {}
    spread: dict[str, float] = {}
    for landmark in ids:
        values = []
        for k, sample in enumerate(samples):
            if landmark not in sample:
                raise SnapshotError(f"landmark {landmark!r} missing from sample {k}")
            values.append(float(sample[landmark]))
        v = np.asarray(values, dtype=float)
        if not np.all(np.isfinite(v)):
            raise SnapshotError(f"non-finite bearing of landmark {landmark!r}")
        try:
            means[landmark], resultant = mean_direction(values, min_resultant=1e-9)
        except ValueError:
            raise SnapshotError(
                f"bearings of landmark {landmark!r} have no mean direction") from None
        spread[landmark] = math.sqrt(max(-2.0 * math.log(min(resultant, 1.0)), 0.0))
    return CircularMean(means, spread, len(samples))


@dataclass(frozen=True)
class StoredSnapshot:
    """A snapshot read from disk with its metadata."""

    path: Path
    snapshot: Snapshot
    stamp: float
    source: str
    name: str
    widths: dict[str, float] | None = None  # apparent widths at the goal (rad), if stored
    occluders: dict[str, str] | None = None  # {hidden id: occluder id}, if recorded bridged


def _checked_occluders(snapshot: Snapshot, occluders: Mapping[str, str]) -> dict[str, str]:
    """``occluders`` checked: landmarks of the snapshot, none its own or a hidden one's.

    Raises SnapshotError naming the first fault.
    """
    out: dict[str, str] = {}
    for hidden, occluder in occluders.items():
        if not (isinstance(hidden, str) and isinstance(occluder, str)):
            raise SnapshotError("occluders must map landmark id -> landmark id")
        if hidden not in snapshot.ids or occluder not in snapshot.ids:
            raise SnapshotError(f"occluder {hidden!r} -> {occluder!r}: both must be "
                                "landmarks of the snapshot")
        if hidden == occluder:
            raise SnapshotError(f"landmark {hidden!r} cannot hide behind itself")
        out[hidden] = occluder
    chained = [k for k, o in out.items() if o in out]
    if chained:
        raise SnapshotError(f"occluder of {chained[0]!r} is itself hidden (the bridged "
                            "bearing is an occluder's, which must be in view)")
    return out


def _checked_widths(snapshot: Snapshot, widths: Mapping[str, float]) -> dict[str, float]:
    """The finite, non-negative widths of the snapshot's landmarks (others left out)."""
    unknown = [k for k in widths if k not in snapshot.ids]
    if unknown:
        raise SnapshotError(f"widths of landmark(s) {unknown} not in the snapshot")
    return {k: float(widths[k]) for k in snapshot.ids
            if k in widths and math.isfinite(float(widths[k])) and float(widths[k]) >= 0.0}


def _document(snapshot: Snapshot, name: str, source: str, stamp: float,
              extra: Mapping[str, Any] | None,
              widths: Mapping[str, float] | None = None,
              occluders: Mapping[str, str] | None = None) -> dict[str, Any]:
    ids = list(snapshot.ids)
    separations = snapshot.separations()
    doc: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION if occluders else PLAIN_VERSION,
        "name": name,
        "landmarks": ids,
        "bearings": {k: float(b) for k, b in zip(ids, snapshot.bearings)},
        "bearings_deg": {k: round(math.degrees(float(b)), 4)
                         for k, b in zip(ids, snapshot.bearings)},
        "separations": {f"{ids[i]}-{ids[(i + 1) % len(ids)]}": float(separations[i])
                        for i in range(len(ids))},
        "stamp": float(stamp),
        "time": datetime.fromtimestamp(stamp, UTC).isoformat(timespec="milliseconds"),
        "source": str(source),
    }
    if widths:
        doc["widths"] = dict(widths)
    if occluders:
        doc["occluders"] = dict(occluders)
    if extra:
        doc["capture"] = {str(k): v for k, v in extra.items()}
    doc[END_KEY] = True  # written last: a truncated file lacks it
    return doc


def save_snapshot(path: str | os.PathLike[str], snapshot: Snapshot, *, source: str = "",
                  stamp: float | None = None, overwrite: bool = False,
                  extra: Mapping[str, Any] | None = None,
                  widths: Mapping[str, float] | None = None,
                  occluders: Mapping[str, str] | None = None) -> Path:
    """Write ``snapshot`` to ``path`` as YAML, atomically and durably; return the path.

    The directory is created if needed.  The document is written to a temporary file
    in the same directory, flushed and fsynced, then linked (``overwrite=False``: fails
    if ``path`` exists, with no window for a race) or renamed over ``path``
    (``overwrite=True``), and the directory is fsynced.  ``stamp`` is seconds since the
    epoch (default: now); ``extra`` adds a ``capture`` mapping (e.g. sample count);
    ``widths`` (id -> apparent angular width, rad) adds an optional ``widths`` mapping
    of the finite, non-negative ones (an id not in the snapshot raises SnapshotError);
    ``occluders`` (hidden id -> occluder id) marks landmarks recorded bridged (the file
    is then version 2; a hidden landmark's occluder must be a landmark in view, and
    needs its width stored, which the goal test in the shadow matches).

    Raises
    ------
    SnapshotFileError
        If ``path`` exists and ``overwrite`` is False, or the file cannot be written.
        Nothing existing is modified in either case.
    """
    target = Path(path)
    when = time.time() if stamp is None else float(stamp)
    if not math.isfinite(when):
        raise SnapshotFileError(f"{target}: capture time {stamp!r} is not finite")
    kept = _checked_widths(snapshot, widths) if widths else None
    hidden = _checked_occluders(snapshot, occluders) if occluders else None
    unwidth = [o for o in (hidden or {}).values() if o not in (kept or {})]
    if unwidth:
        raise SnapshotError(f"occluder {unwidth[0]!r} of a bridged landmark has no width "
                            "(a goal in a shadow is matched on its occluder's width)")
    text = yaml.safe_dump(_document(snapshot, target.stem, source, when, extra, kept,
                                    hidden),
                          sort_keys=False, default_flow_style=False)
    return write_atomically(target, text, overwrite=overwrite, error=SnapshotFileError,
                            what="a snapshot")


def _require(condition: bool, path: Path, what: str) -> None:
    if not condition:
        raise SnapshotFileError(f"{path}: {what}")


def _kind(value: Any) -> str:
    """A value's type for an error message: the file's content is never quoted."""
    return type(value).__name__


def _is_number(value: Any) -> bool:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int too large for a float
        return False


def read_bounded_file(path: str | os.PathLike[str], max_bytes: int = MAX_FILE_BYTES) -> bytes:
    """Return the bytes of the regular file ``path``, refusing anything else.

    The file is opened without blocking (``O_NONBLOCK``: a FIFO or a device never
    stalls the caller at open) and without following a symbolic link at its last
    component; ``fstat`` on the open descriptor must show a regular file of at most
    ``max_bytes``, and no more than that is ever read (a file that grows meanwhile is
    refused too).  Every failure, ``MemoryError`` included, is a SnapshotFileError
    naming the file and never quoting its content.
    """
    p = Path(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0) \
        | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(p, flags)
    except FileNotFoundError as exc:
        raise SnapshotFileError(f"{p}: no such snapshot file") from exc
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise SnapshotFileError(f"{p}: is a symbolic link (not followed)") from exc
        raise SnapshotFileError(f"{p}: cannot open snapshot file: {exc.strerror}") from exc
    try:
        info = os.fstat(fd)
        _require(stat.S_ISREG(info.st_mode), p,
                 "not a regular file (a FIFO, device, socket or directory is never read)")
        _require(info.st_size <= max_bytes, p,
                 f"{info.st_size} bytes, more than a snapshot's {max_bytes}")
        chunks: list[bytes] = []
        total = 0
        while total <= max_bytes:
            chunk = os.read(fd, max_bytes + 1 - total)
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        _require(total <= max_bytes, p, f"grew past a snapshot's {max_bytes} bytes while read")
        return b"".join(chunks)
    except OSError as exc:
        if isinstance(exc, SnapshotFileError):
            raise
        raise SnapshotFileError(f"{p}: cannot read snapshot file: {exc.strerror}") from exc
    except MemoryError as exc:
        raise SnapshotFileError(f"{p}: out of memory reading the snapshot file") from exc
    finally:
        os.close(fd)


def _parse(p: Path, data: bytes) -> Any:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SnapshotFileError(f"{p}: corrupt snapshot file (not UTF-8 text at byte "
                                f"{exc.start})") from exc
    try:
        return yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise SnapshotFileError(f"{p}: corrupt snapshot file (not YAML{where})") from exc
    except yaml.YAMLError as exc:
        raise SnapshotFileError(f"{p}: corrupt snapshot file (not YAML)") from exc
    except (RecursionError, MemoryError) as exc:  # deep nesting, huge documents
        raise SnapshotFileError(f"{p}: corrupt snapshot file (too deeply nested or too "
                                "large to parse)") from exc


def read_snapshot_file(path: str | os.PathLike[str],
                       expected_ids: Sequence[str] | None = None) -> StoredSnapshot:
    """Read and check a snapshot file; return it with its metadata.

    The file is read with :func:`read_bounded_file` (regular, at most 64 KiB, opened
    without blocking).  Checks: UTF-8 YAML mapping, ``format`` and ``version`` as
    written by :func:`save_snapshot`, the closing ``complete: true`` (truncation),
    unique string landmark ids (at least three), one finite bearing per id, stored
    separations agreeing with the bearings (a hand-edited or damaged file is caught),
    finite time.  With ``expected_ids`` the file must hold exactly those landmarks (in
    any order; the snapshot keeps the file's order).

    Raises
    ------
    SnapshotFileError
        Naming the file and what is wrong with it; the file's values are described by
        their type, never quoted.
    """
    p = Path(path)
    doc = _parse(p, read_bounded_file(p))
    try:
        return _check_document(p, doc, expected_ids)
    except SnapshotFileError:
        raise
    except (MemoryError, RecursionError, TypeError, ValueError, OverflowError) as exc:
        raise SnapshotFileError(f"{p}: invalid snapshot file ({_kind(exc)})") from exc


def _check_document(p: Path, doc: Any, expected_ids: Sequence[str] | None
                    ) -> StoredSnapshot:
    _require(isinstance(doc, dict), p, "corrupt or truncated snapshot file (not a mapping)")
    _require(doc.get("format") == FORMAT_NAME, p,
             f"not an anglenav_ros snapshot (no 'format: {FORMAT_NAME}')")
    version = doc.get("version")
    _require(version in (PLAIN_VERSION, FORMAT_VERSION) and not isinstance(version, bool), p,
             f"unsupported snapshot format version (this build reads {PLAIN_VERSION} and "
             f"{FORMAT_VERSION})")
    for key in ("landmarks", "bearings", "separations", "stamp"):
        _require(key in doc, p, f"truncated snapshot file: no {key!r}")
    _require(doc.get(END_KEY) is True, p,
             f"truncated snapshot file: no closing '{END_KEY}: true'")
    ids = doc["landmarks"]
    _require(isinstance(ids, list) and all(isinstance(k, str) and k for k in ids), p,
             f"'landmarks' must be a list of non-empty strings, got a {_kind(ids)}")
    _require(len(set(ids)) == len(ids), p, "'landmarks' holds duplicate ids")
    bearings = doc["bearings"]
    _require(isinstance(bearings, dict), p, "'bearings' must map landmark id -> radians")
    _require(set(bearings) == set(ids) and len(bearings) == len(ids), p,
             "'bearings' ids do not match 'landmarks'")
    values = []
    for k in ids:
        value = bearings[k]
        _require(_is_number(value), p, f"bearing of landmark {ids.index(k) + 1} of "
                 f"{len(ids)} is not a finite number (a {_kind(value)})")
        values.append(float(value))
    try:
        snapshot = Snapshot(tuple(ids), np.array(values))
    except SnapshotError as exc:
        raise SnapshotFileError(f"{p}: invalid snapshot: {exc}") from exc
    separations = doc["separations"]
    _require(isinstance(separations, dict) and len(separations) == len(ids), p,
             "'separations' must hold one value per landmark pair")
    computed = snapshot.separations()
    for i, k in enumerate(ids):
        key = f"{k}-{ids[(i + 1) % len(ids)]}"
        stored = separations.get(key)
        _require(_is_number(stored), p, f"separation of pair {i + 1} missing or not a "
                 "finite number")
        diff = abs(wrap_to_pi(float(stored) - float(computed[i])))
        _require(diff <= SEPARATION_TOLERANCE, p,
                 f"separation of pair {i + 1} does not match the bearings: the file is "
                 "damaged or was edited")
    stamp = doc["stamp"]
    _require(_is_number(stamp), p, f"'stamp' must be a finite number, got a {_kind(stamp)}")
    if expected_ids is not None:
        expected = list(expected_ids)
        _require(set(expected) == set(ids) and len(expected) == len(ids), p,
                 f"its landmarks do not match the configured landmarks {expected}")
    widths = doc.get("widths")
    if widths is not None:
        _require(isinstance(widths, dict) and all(k in ids for k in widths), p,
                 "'widths' must map landmarks of 'landmarks' -> radians")
        for k, value in widths.items():
            _require(_is_number(value) and value >= 0.0, p,
                     f"width of landmark {ids.index(k) + 1} of {len(ids)} is not a finite "
                     f"non-negative number (a {_kind(value)})")
        widths = {k: float(widths[k]) for k in ids if k in widths}
    occluders = _read_occluders(p, doc, snapshot, version, widths)
    name = doc.get("name", p.stem)
    return StoredSnapshot(p, snapshot, float(stamp), str(doc.get("source", ""))[:512],
                          name if isinstance(name, str) and _NAME_PATTERN.fullmatch(name)
                          else p.stem, widths, occluders)


def _read_occluders(p: Path, doc: dict[str, Any], snapshot: Snapshot, version: Any,
                    widths: dict[str, float] | None) -> dict[str, str] | None:
    """The file's ``occluders`` checked (version 2 only), or None without the field."""
    raw = doc.get("occluders")
    if raw is None:
        return None
    _require(version == FORMAT_VERSION, p,
             f"'occluders' in a version {PLAIN_VERSION} file (a bridged goal is written as "
             f"version {FORMAT_VERSION}): the file is damaged or was edited")
    _require(isinstance(raw, dict) and bool(raw), p,
             "'occluders' must map hidden landmark id -> occluder id")
    try:
        occluders = _checked_occluders(snapshot, raw)
    except SnapshotError as exc:
        raise SnapshotFileError(f"{p}: invalid 'occluders': {exc}") from exc
    _require(all(o in (widths or {}) for o in occluders.values()), p,
             "an occluder of a bridged landmark has no stored width")
    return occluders


def load_snapshot(path: str | os.PathLike[str],
                  expected_ids: Sequence[str] | None = None) -> Snapshot:
    """Return the Snapshot stored at ``path`` (see :func:`read_snapshot_file` for checks)."""
    return read_snapshot_file(path, expected_ids).snapshot


def latest_snapshot(directory: str | os.PathLike[str]) -> Path | None:
    """Return the most recently modified ``*.yaml`` snapshot in ``directory``, or None."""
    d = Path(directory)
    if not d.is_dir():
        return None
    candidates = [p for p in d.glob(f"*{SUFFIX}") if p.is_file() and not p.name.startswith(".")]
    if not candidates:
        return None
    return max(candidates, key=lambda p: (p.stat().st_mtime_ns, p.name))
