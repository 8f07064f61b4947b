"""Snapshots: landmark ids with their bearings, as seen from one pose (paper, Sec. II-A)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.common.errors import SnapshotError
from anglenav_ros.nav.angles import cyclic_separations, largest_gap, wrap_to_pi

__all__ = [
    "MIN_LANDMARKS",
    "Snapshot",
    "bearings_at",
    "check_compatible",
    "retinotopic_key",
    "snapshot_at",
]

MIN_LANDMARKS = 3


@dataclass(frozen=True, eq=False)
class Snapshot:
    """Landmark ids and bearings (rad, in (-pi, pi], CCW, 0 = robot +x).

    ``ids`` fixes the configured landmark order; pairs are (i, i+1 mod n).
    Construction validates: at least three landmarks, unique non-empty ids,
    one finite bearing per id.  Bearings are stored wrapped and read-only.
    """

    ids: tuple[str, ...]
    bearings: NDArray[np.float64]

    def __post_init__(self) -> None:
        ids = tuple(self.ids)
        for landmark in ids:
            if not isinstance(landmark, str) or not landmark:
                raise SnapshotError(f"landmark id {landmark!r} is not a non-empty string")
        if len(set(ids)) != len(ids):
            dup = sorted({x for x in ids if ids.count(x) > 1})
            raise SnapshotError(f"duplicate landmark ids {dup} in snapshot {list(ids)}")
        if len(ids) < MIN_LANDMARKS:
            raise SnapshotError(
                f"a snapshot needs at least {MIN_LANDMARKS} landmarks, got {len(ids)}: "
                f"{list(ids)}")
        try:
            b = np.array(self.bearings, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise SnapshotError(f"bearings {self.bearings!r} are not numbers") from exc
        if b.shape != (len(ids),):
            raise SnapshotError(
                f"{b.size} bearings for {len(ids)} landmark ids {list(ids)}")
        bad = [ids[k] for k in np.flatnonzero(~np.isfinite(b))]
        if bad:
            raise SnapshotError(f"non-finite bearing for landmark(s) {bad}")
        b = np.asarray(wrap_to_pi(b), dtype=float).reshape(len(ids))
        b.flags.writeable = False
        object.__setattr__(self, "ids", ids)
        object.__setattr__(self, "bearings", b)

    @classmethod
    def from_mapping(cls, bearings: Mapping[str, float], ids: Sequence[str]) -> Snapshot:
        """Build from ``{id: bearing}`` in the configured order ``ids``.

        Raises SnapshotError when an id is missing, extra or duplicated in ``ids``,
        a bearing is not finite, or there are fewer than three landmarks.
        """
        order = tuple(ids)
        if len(set(order)) != len(order):
            dup = sorted({x for x in order if order.count(x) > 1})
            raise SnapshotError(f"duplicate landmark ids {dup} in configured order {list(order)}")
        missing = [x for x in order if x not in bearings]
        extra = sorted(str(x) for x in bearings if x not in set(order))
        if missing or extra:
            raise SnapshotError(
                f"snapshot ids {sorted(map(str, bearings))} do not match the configured "
                f"landmarks {list(order)}: missing {missing}, extra {extra}")
        values = []
        for landmark in order:
            try:
                values.append(float(bearings[landmark]))
            except (TypeError, ValueError) as exc:
                raise SnapshotError(
                    f"bearing of landmark {landmark!r} is not a number: "
                    f"{bearings[landmark]!r}") from exc
        return cls(order, np.array(values))

    @property
    def n(self) -> int:
        """Number of landmarks."""
        return len(self.ids)

    def as_dict(self) -> dict[str, float]:
        """Return ``{id: bearing}``."""
        return {k: float(v) for k, v in zip(self.ids, self.bearings)}

    def separations(self) -> NDArray[np.float64]:
        """Angular separations theta_{i,i+1 mod n} in [0, 2*pi), shape (n,) (Sec. II-A)."""
        return cyclic_separations(self.bearings)

    def retinotopic_order(self) -> tuple[str, ...]:
        """Landmark ids in counter-clockwise bearing order, starting at ``ids[0]`` (Sec. IV-B).

        The retinotopic order is a cyclic string; starting it at the first
        configured id makes two orders comparable with ``==``.
        """
        return tuple(self.ids[k] for k in retinotopic_key(self.bearings))

    def in_hull(self) -> bool:
        """True when the observer is strictly inside the landmarks' convex hull (rule 1)."""
        return bool(largest_gap(self.bearings) < np.pi)

    def subset(self, ids: Sequence[str]) -> Snapshot:
        """Snapshot of the landmarks ``ids`` only, in that order."""
        index = {k: i for i, k in enumerate(self.ids)}
        unknown = [x for x in ids if x not in index]
        if unknown:
            raise SnapshotError(f"landmark(s) {unknown} not in snapshot {list(self.ids)}")
        return Snapshot(tuple(ids), self.bearings[[index[x] for x in ids]])

    def rotated(self, angle: float) -> Snapshot:
        """The same place seen with the robot turned by ``angle`` rad (bearings - angle)."""
        return Snapshot(self.ids, self.bearings - float(angle))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Snapshot):
            return NotImplemented
        return self.ids == other.ids and bool(np.array_equal(self.bearings, other.bearings))

    def __hash__(self) -> int:
        return hash((self.ids, self.bearings.tobytes()))

    def __repr__(self) -> str:
        pairs = ", ".join(f"{k}={v:.4f}" for k, v in zip(self.ids, self.bearings))
        return f"Snapshot({pairs})"


def retinotopic_key(bearings: ArrayLike) -> NDArray[np.intp]:
    """Indices of landmarks in CCW bearing order, rotated to start at index 0; shape (..., n)."""
    b = np.asarray(bearings, dtype=float)
    rel = np.mod(b - b[..., :1], 2.0 * np.pi)
    return np.argsort(rel, axis=-1, kind="stable")


def check_compatible(current: Snapshot, goal: Snapshot) -> Snapshot:
    """Return ``current`` with its landmarks in the goal's order.

    Raises SnapshotError (naming both id lists) when the two snapshots do not
    hold the same landmarks.
    """
    if current.ids == goal.ids:
        return current
    if set(current.ids) != set(goal.ids):
        raise SnapshotError(
            f"current snapshot landmarks {list(current.ids)} differ from goal snapshot "
            f"landmarks {list(goal.ids)}")
    return current.subset(goal.ids)


def bearings_at(landmarks: ArrayLike, position: ArrayLike, heading: ArrayLike = 0.0
                ) -> NDArray[np.float64]:
    """Bearings (rad, (-pi, pi]) of landmarks (n, 2) from positions (..., 2) facing ``heading``.

    Geometry helper for simulation and tests; the control code never sees positions.
    """
    lm = np.asarray(landmarks, dtype=float)
    p = np.asarray(position, dtype=float)
    d = lm - p[..., None, :]
    world = np.arctan2(d[..., 1], d[..., 0])
    return np.asarray(wrap_to_pi(world - np.asarray(heading, dtype=float)[..., None]))


def snapshot_at(landmarks: ArrayLike, position: ArrayLike, heading: float = 0.0,
                ids: Sequence[str] | None = None) -> Snapshot:
    """Snapshot seen from ``position`` (2,) facing ``heading``; ids default to L1..Ln."""
    lm = np.asarray(landmarks, dtype=float)
    names = tuple(ids) if ids is not None else tuple(f"L{k + 1}" for k in range(lm.shape[0]))
    return Snapshot(names, bearings_at(lm, position, heading))
