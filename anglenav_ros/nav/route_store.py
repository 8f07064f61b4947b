"""Routes on disk: durable, human-readable YAML files (one route per file).

Like a snapshot file (:mod:`anglenav_ros.nav.snapshot_store`): a format name and version,
the capture time and source, written atomically (temporary file in the same directory,
fsync, rename or link, directory fsync) and never replacing an existing route unless
asked.  A route file holds its milestones (landmark ids, bearings in rad and, for
reading, degrees, apparent widths) and legs, closed by ``complete: true`` and a SHA-256
digest of the milestones and legs, so a truncated, damaged or hand-edited file is refused
by :func:`load_route` with a RouteFileError naming the file and the fault.  Names follow
the snapshot rules (:func:`~anglenav_ros.nav.snapshot_store.validate_snapshot_name`): a
route can never leave its directory.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from anglenav_ros.common.durable_files import write_atomically
from anglenav_ros.common.errors import RouteError, RouteFileError, SnapshotError
from anglenav_ros.nav.route import Milestone, Route
from anglenav_ros.nav.snapshot import Snapshot
from anglenav_ros.nav.snapshot_store import SUFFIX, validate_snapshot_name

__all__ = [
    "ROUTE_FORMAT_NAME",
    "ROUTE_FORMAT_VERSION",
    "load_route",
    "route_digest",
    "route_path",
    "save_route",
]

ROUTE_FORMAT_NAME = "anglenav_ros/route"
ROUTE_FORMAT_VERSION = 1
_END_KEY = "complete"


def route_path(directory: str | os.PathLike[str], name: str) -> Path:
    """Return ``directory/<name>.yaml`` after validating ``name`` (ConfigError if unsafe)."""
    return Path(directory) / f"{validate_snapshot_name(name)}{SUFFIX}"


def _body(route: Route) -> dict[str, Any]:
    milestones = []
    for k, m in enumerate(route.milestones):
        ids = list(m.ids)
        milestones.append({
            "index": k,
            "landmarks": ids,
            "bearings": {i: float(b) for i, b in zip(ids, m.snapshot.bearings)},
            "bearings_deg": {i: round(math.degrees(float(b)), 4)
                             for i, b in zip(ids, m.snapshot.bearings)},
            "widths": {i: float(m.widths[i]) for i in ids if i in m.widths},
        })
    return {"milestones": milestones, "legs": [list(leg) for leg in route.legs]}


def route_digest(milestones: Any, legs: Any) -> str:
    """SHA-256 (hex) of the milestones' ids, bearings and widths and of the legs."""
    canonical = [[m.get("landmarks"), m.get("bearings"), m.get("widths")]
                 if isinstance(m, dict) else m for m in milestones] \
        if isinstance(milestones, list) else milestones
    text = json.dumps([canonical, legs], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def save_route(path: str | os.PathLike[str], route: Route, *, source: str = "",
               stamp: float | None = None, overwrite: bool = False) -> Path:
    """Write ``route`` to ``path`` as YAML, atomically and durably; return the path.

    Raises RouteFileError when ``path`` exists and ``overwrite`` is False or it cannot
    be written; nothing existing is modified then.
    """
    target = Path(path)
    when = time.time() if stamp is None else float(stamp)
    if not math.isfinite(when):
        raise RouteFileError(f"{target}: capture time {stamp!r} is not finite")
    body = _body(route)
    doc: dict[str, Any] = {
        "format": ROUTE_FORMAT_NAME, "version": ROUTE_FORMAT_VERSION,
        "name": route.name, "stamp": when,
        "time": datetime.fromtimestamp(when, UTC).isoformat(timespec="milliseconds"),
        "source": str(source), "view_changes": route.view_changes(), **body,
        "digest": route_digest(body["milestones"], body["legs"]), _END_KEY: True,
    }
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)
    return write_atomically(target, text, overwrite=overwrite, error=RouteFileError,
                            what="a route")


def _require(condition: bool, path: Path, what: str) -> None:
    if not condition:
        raise RouteFileError(f"{path}: {what}")


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) \
        and math.isfinite(value)


def load_route(path: str | os.PathLike[str]) -> Route:
    """Read and check a route file; RouteFileError naming the file and the fault."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise RouteFileError(f"{p}: no such route file") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise RouteFileError(f"{p}: cannot read route file: {exc}") from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise RouteFileError(f"{p}: corrupt route file (not YAML): {exc}") from exc
    _require(isinstance(doc, dict), p, "corrupt or truncated route file (not a mapping)")
    _require(doc.get("format") == ROUTE_FORMAT_NAME, p,
             f"not an anglenav_ros route (format {doc.get('format')!r})")
    _require(doc.get("version") == ROUTE_FORMAT_VERSION, p,
             f"unsupported route format version {doc.get('version')!r} (this build reads "
             f"{ROUTE_FORMAT_VERSION})")
    for key in ("milestones", "legs", "digest"):
        _require(key in doc, p, f"truncated route file: no {key!r}")
    _require(doc.get(_END_KEY) is True, p,
             f"truncated route file: no closing '{_END_KEY}: true'")
    raw, legs = doc["milestones"], doc["legs"]
    _require(isinstance(raw, list) and len(raw) > 0, p, "'milestones' must be a non-empty list")
    _require(isinstance(legs, list) and all(
        isinstance(leg, list) and all(isinstance(i, str) for i in leg) for leg in legs), p,
        "'legs' must be a list of landmark id lists")
    _require(route_digest(raw, legs) == doc["digest"], p,
             "digest does not match the milestones and legs: the file is damaged or was "
             "edited")
    milestones = []
    for k, m in enumerate(raw):
        where = f"milestone {k}"
        _require(isinstance(m, dict), p, f"{where} is not a mapping")
        ids, bearings, widths = m.get("landmarks"), m.get("bearings"), m.get("widths", {})
        _require(isinstance(ids, list) and all(isinstance(i, str) and i for i in ids), p,
                 f"{where}: 'landmarks' must be a list of non-empty strings, got {ids!r}")
        _require(isinstance(bearings, dict) and set(bearings) == set(ids), p,
                 f"{where}: 'bearings' ids do not match 'landmarks' {ids}")
        _require(all(_finite(bearings[i]) for i in ids), p,
                 f"{where}: every bearing must be a finite number")
        _require(isinstance(widths, dict) and all(
            i in ids and _finite(w) for i, w in widths.items()), p,
            f"{where}: 'widths' must map its landmarks to finite numbers")
        try:
            snapshot = Snapshot(tuple(ids), np.array([float(bearings[i]) for i in ids]))
        except SnapshotError as exc:
            raise RouteFileError(f"{p}: {where}: {exc}") from exc
        milestones.append(Milestone(snapshot, {i: float(w) for i, w in widths.items()}))
    try:
        return Route(str(doc.get("name", p.stem)), tuple(milestones),
                     tuple(tuple(leg) for leg in legs))
    except RouteError as exc:
        raise RouteFileError(f"{p}: invalid route: {exc}") from exc
