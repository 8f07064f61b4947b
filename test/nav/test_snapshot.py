"""Snapshot validation, separations, retinotopic order (Sec. II-A, IV-B)."""

from __future__ import annotations

import numpy as np
import pytest

from anglenav_ros.common.errors import SnapshotError
from anglenav_ros.nav.snapshot import Snapshot, check_compatible, snapshot_at

LAB = np.array([[4.5, 5.0], [7.5, 5.0], [6.0, 3.0]])


def test_from_mapping_orders_by_configured_ids() -> None:
    snap = Snapshot.from_mapping({"L2": 0.5, "L1": 0.1, "L3": -2.0}, ["L1", "L2", "L3"])
    assert snap.ids == ("L1", "L2", "L3")
    assert snap.bearings.tolist() == [0.1, 0.5, -2.0]
    with pytest.raises(ValueError):
        snap.bearings[0] = 3.0  # read-only


@pytest.mark.parametrize(("mapping", "ids", "match"), [
    ({"L1": 0.0, "L2": 1.0}, ["L1", "L2"], "at least 3"),
    ({"L1": 0.0, "L2": 1.0}, ["L1", "L2", "L3"], r"missing \['L3'\]"),
    ({"L1": 0.0, "L2": 1.0, "L3": 2.0, "X": 1.0}, ["L1", "L2", "L3"], r"extra \['X'\]"),
    ({"L1": 0.0, "L2": float("nan"), "L3": 2.0}, ["L1", "L2", "L3"], r"non-finite.*L2"),
    ({"L1": 0.0, "L2": float("inf"), "L3": 2.0}, ["L1", "L2", "L3"], r"non-finite.*L2"),
    ({"L1": 0.0, "L2": 1.0, "L3": 2.0}, ["L1", "L2", "L2"], "duplicate"),
    ({"L1": 0.0, "L2": "north", "L3": 2.0}, ["L1", "L2", "L3"], "not a number"),
])
def test_invalid_snapshots_are_rejected(mapping: dict, ids: list, match: str) -> None:
    with pytest.raises(SnapshotError, match=match):
        Snapshot.from_mapping(mapping, ids)


def test_direct_construction_validates() -> None:
    with pytest.raises(SnapshotError, match="duplicate"):
        Snapshot(("a", "a", "b"), np.zeros(3))
    with pytest.raises(SnapshotError, match="2 bearings for 3"):
        Snapshot(("a", "b", "c"), np.zeros(2))
    with pytest.raises(SnapshotError, match="non-empty"):
        Snapshot(("a", "", "c"), np.zeros(3))


def test_bearings_wrapped_and_separations_in_range() -> None:
    snap = Snapshot(("a", "b", "c"), np.array([-np.pi, 3 * np.pi / 2, 0.0]))
    assert snap.bearings[0] == pytest.approx(np.pi)
    assert snap.bearings[1] == pytest.approx(-np.pi / 2)
    seps = snap.separations()
    assert np.all((seps >= 0) & (seps < 2 * np.pi))
    assert seps.sum() == pytest.approx(2 * np.pi) or seps.sum() == pytest.approx(4 * np.pi)


def test_retinotopic_order_flips_in_h_and_rotation_invariant() -> None:
    inside = snapshot_at(LAB, (6.0, 4.3))
    in_h = snapshot_at(LAB, (2.5, 6.5))  # D: beyond vertex L1
    rest = snapshot_at(LAB, (10.0, 2.0))  # B
    assert inside.in_hull() and not in_h.in_hull() and not rest.in_hull()
    assert inside.retinotopic_order() == ("L1", "L3", "L2")  # CCW from inside
    assert in_h.retinotopic_order() == ("L1", "L2", "L3")
    assert rest.retinotopic_order() == inside.retinotopic_order()
    assert inside.rotated(2.3).retinotopic_order() == inside.retinotopic_order()


def test_check_compatible_reorders_or_raises() -> None:
    goal = Snapshot(("a", "b", "c"), np.array([0.0, 1.0, 2.0]))
    cur = Snapshot(("c", "a", "b"), np.array([2.5, 0.5, 1.5]))
    aligned = check_compatible(cur, goal)
    assert aligned.ids == goal.ids and aligned.bearings.tolist() == [0.5, 1.5, 2.5]
    with pytest.raises(SnapshotError, match=r"differ from goal"):
        check_compatible(Snapshot(("a", "b", "d"), np.zeros(3)), goal)


def test_subset_and_equality() -> None:
    snap = snapshot_at(np.vstack((LAB, [[9.0, 6.0]])), (1.0, 1.0))
    sub = snap.subset(["L1", "L2", "L3"])
    assert sub == snapshot_at(LAB, (1.0, 1.0))
    assert hash(sub) == hash(snapshot_at(LAB, (1.0, 1.0)))
    with pytest.raises(SnapshotError, match="L9"):
        snap.subset(["L1", "L9", "L2"])
