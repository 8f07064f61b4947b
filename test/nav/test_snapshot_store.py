"""Tests of anglenav_ros.nav.snapshot_store: atomic YAML snapshots, strict loading, safe names."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from anglenav_ros.common.errors import ConfigError, SnapshotError, SnapshotFileError
from anglenav_ros.nav import snapshot_store as store
from anglenav_ros.nav.snapshot import Snapshot

IDS = ("L1", "L2", "L3")


@pytest.fixture
def snap() -> Snapshot:
    return Snapshot(IDS, np.array([2.1, 0.4, -1.7]))


def test_round_trip_keeps_ids_order_bearings_and_metadata(tmp_path: Path, snap) -> None:
    path = store.save_snapshot(tmp_path / "goal_a.yaml", snap, source="test", stamp=1.5e9,
                               extra={"samples": 5})
    stored = store.read_snapshot_file(path)
    assert stored.snapshot == snap
    assert stored.snapshot.ids == IDS
    assert stored.stamp == 1.5e9 and stored.source == "test" and stored.name == "goal_a"
    doc = yaml.safe_load(path.read_text())
    assert doc["version"] == store.PLAIN_VERSION  # no occluders: readable by every build
    assert doc["landmarks"] == list(IDS)
    np.testing.assert_allclose(list(doc["separations"].values()), snap.separations())
    assert doc["bearings_deg"]["L1"] == pytest.approx(math.degrees(2.1), abs=1e-4)
    assert doc["time"].startswith("2017-07-14T02:40:00")
    assert doc["capture"] == {"samples": 5}


def test_no_temporary_file_is_left_behind(tmp_path: Path, snap) -> None:
    store.save_snapshot(tmp_path / "a.yaml", snap)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.yaml"]


def test_existing_snapshot_is_never_overwritten_unless_allowed(tmp_path: Path, snap) -> None:
    path = store.save_snapshot(tmp_path / "a.yaml", snap, stamp=1.0)
    before = path.read_bytes()
    with pytest.raises(SnapshotFileError, match="already exists"):
        store.save_snapshot(path, snap.rotated(1.0), stamp=2.0)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.yaml"]
    store.save_snapshot(path, snap.rotated(1.0), stamp=2.0, overwrite=True)
    assert store.read_snapshot_file(path).stamp == 2.0


def test_failed_write_leaves_nothing(tmp_path: Path, snap, monkeypatch) -> None:
    def broken_fsync(fd: int) -> None:
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "fsync", broken_fsync)
    with pytest.raises(SnapshotFileError, match="cannot write"):
        store.save_snapshot(tmp_path / "a.yaml", snap)
    assert list(tmp_path.iterdir()) == []


def test_creates_the_directory(tmp_path: Path, snap) -> None:
    path = store.save_snapshot(tmp_path / "deep" / "er" / "a.yaml", snap)
    assert store.load_snapshot(path) == snap


def _write(tmp_path: Path, snap, edit) -> Path:
    path = store.save_snapshot(tmp_path / "a.yaml", snap, stamp=10.0)
    doc = yaml.safe_load(path.read_text())
    edit(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.update(version=3), "unsupported snapshot format version"),
    (lambda d: d.update(format="other"), "not an anglenav_ros snapshot"),
    (lambda d: d.pop("bearings"), "no 'bearings'"),
    (lambda d: d["bearings"].update(L1=float("nan")), "landmark 1 of 3.*not a finite"),
    (lambda d: d["bearings"].update(L1="north"), "landmark 1 of 3.*not a finite.*str"),
    (lambda d: d["bearings"].update(L2=10**400), "landmark 2 of 3.*not a finite.*int"),
    (lambda d: d["bearings"].pop("L3"), "do not match"),
    (lambda d: d.update(landmarks=["L1", "L2", "L4"]), "do not match"),
    (lambda d: d.update(landmarks=["L1", "L1", "L2"]), "do not match|duplicate"),
    (lambda d: d["separations"].update({"L1-L2": 1.0}), "does not match the bearings"),
    (lambda d: d.update(stamp="yesterday"), "stamp"),
])
def test_damaged_files_are_refused_by_name(tmp_path: Path, snap, edit, match) -> None:
    path = _write(tmp_path, snap, edit)
    before = path.read_bytes()
    with pytest.raises(SnapshotFileError, match=match) as info:
        store.load_snapshot(path)
    assert str(path) in str(info.value)
    assert path.read_bytes() == before


def test_truncated_and_garbage_files_are_refused(tmp_path: Path, snap) -> None:
    path = store.save_snapshot(tmp_path / "a.yaml", snap)
    text = path.read_bytes()
    for cut in range(0, len(text) - 1, max(1, len(text) // 40)):
        path.write_bytes(text[:cut])
        with pytest.raises(SnapshotFileError, match=str(path)):
            store.load_snapshot(path)
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(SnapshotFileError, match="cannot read|corrupt"):
        store.load_snapshot(path)
    path.write_text("bearings: [1, 2\n")
    with pytest.raises(SnapshotFileError, match="not YAML"):
        store.load_snapshot(path)
    with pytest.raises(SnapshotFileError, match="no such"):
        store.load_snapshot(tmp_path / "missing.yaml")


SECRET = "token-6f1e2d"


@pytest.mark.parametrize("content", [
    f"format: {SECRET}\n",
    f"format: anglenav_ros/snapshot\nversion: {SECRET}\n",
    f"{SECRET}: [1, 2\n",
    f"- {SECRET}\n",
    f"landmarks: [{SECRET}]\n",
    f"\x00{SECRET}",
])
def test_refusals_never_quote_the_file(tmp_path: Path, content: str) -> None:
    path = tmp_path / "a.yaml"
    path.write_text(content)
    with pytest.raises(SnapshotFileError) as info:
        store.load_snapshot(path)
    assert str(path) in str(info.value)
    assert SECRET not in str(info.value)


def test_values_from_the_file_are_described_not_quoted(tmp_path: Path, snap) -> None:
    path = _write(tmp_path, snap, lambda d: d.update(landmarks=["L1", "L2", SECRET],
                                                     stamp=SECRET))
    with pytest.raises(SnapshotFileError, match="do not match") as info:
        store.load_snapshot(path)
    assert SECRET not in str(info.value)


def test_only_small_regular_files_are_read(tmp_path: Path, snap) -> None:
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)  # opened without O_NONBLOCK this would wait for a writer forever
    with pytest.raises(SnapshotFileError, match="not a regular file") as info:
        store.load_snapshot(fifo)
    assert str(fifo) in str(info.value)
    with pytest.raises(SnapshotFileError, match="not a regular file"):
        store.load_snapshot("/dev/zero")  # the MemoryError of an unbounded read
    with pytest.raises(SnapshotFileError, match="not a regular file"):
        store.load_snapshot(tmp_path)
    link = tmp_path / "link.yaml"
    link.symlink_to(store.save_snapshot(tmp_path / "real.yaml", snap))
    with pytest.raises(SnapshotFileError, match="symbolic link"):
        store.load_snapshot(link)
    big = tmp_path / "big.yaml"
    big.write_bytes(b"#" * (store.MAX_FILE_BYTES + 1))
    with pytest.raises(SnapshotFileError, match="more than a snapshot's 65536"):
        store.load_snapshot(big)
    deep = tmp_path / "deep.yaml"
    deep.write_text("[" * 30000 + "]" * 30000)
    with pytest.raises(SnapshotFileError, match=str(deep)):
        store.load_snapshot(deep)


def test_memory_error_while_reading_is_a_refusal(tmp_path: Path, snap, monkeypatch) -> None:
    path = store.save_snapshot(tmp_path / "a.yaml", snap)

    def no_memory(fd: int, n: int) -> bytes:
        raise MemoryError

    monkeypatch.setattr(os, "read", no_memory)
    with pytest.raises(SnapshotFileError, match="out of memory") as info:
        store.load_snapshot(path)
    assert str(path) in str(info.value)


def test_expected_ids_must_match(tmp_path: Path, snap) -> None:
    path = store.save_snapshot(tmp_path / "a.yaml", snap)
    assert store.load_snapshot(path, expected_ids=["L3", "L1", "L2"]) == snap
    with pytest.raises(SnapshotFileError, match="configured landmarks"):
        store.load_snapshot(path, expected_ids=["L1", "L2", "L4"])
    with pytest.raises(SnapshotFileError, match="configured landmarks"):
        store.load_snapshot(path, expected_ids=["L1", "L2", "L3", "L4"])


@pytest.mark.parametrize("name", ["goal", "goal_A-2", "a.b", "x" * 128, "goal.yaml"])
def test_good_names(tmp_path: Path, name: str) -> None:
    path = store.snapshot_path(tmp_path, name)
    assert path.parent == tmp_path and path.suffix == ".yaml"


@pytest.mark.parametrize("name, match", [
    ("", "empty"), ("../x", "separator|'..'"), ("a/b", "separator"), ("a\\b", "separator"),
    ("..", "'..'"), ("a..b", "'..'"), (".hidden", "not starting"), ("-x", "not starting"),
    ("sp ace", "A-Za-z"), ("x" * 129, "1-128"), ("nul\x00", "A-Za-z"), (3, "string"),
])
def test_names_that_could_escape_or_confuse_are_refused(name, match) -> None:
    with pytest.raises(ConfigError, match=match):
        store.validate_snapshot_name(name)


def test_circular_mean_across_the_pi_seam() -> None:
    samples = [{"L1": math.pi - 0.01, "L2": 0.1, "L3": -1.0},
               {"L1": -math.pi + 0.01, "L2": 0.3, "L3": -1.0},
               {"L1": math.pi, "L2": 0.2, "L3": -1.0, "L9": 3.0}]
    mean = store.circular_mean(samples, IDS)
    assert mean.bearings["L1"] == pytest.approx(math.pi)
    assert mean.bearings["L2"] == pytest.approx(0.2, abs=1e-3)
    assert mean.spread["L3"] == pytest.approx(0.0, abs=1e-6)
    assert mean.spread["L2"] > 0 and mean.samples == 3


def test_circular_mean_refuses_missing_or_bad() -> None:
    with pytest.raises(SnapshotError, match="no bearings"):
        store.circular_mean([], IDS)
    with pytest.raises(SnapshotError, match="L3.*missing"):
        store.circular_mean([{"L1": 0.0, "L2": 1.0}], IDS)
    with pytest.raises(SnapshotError, match="non-finite"):
        store.circular_mean([{"L1": math.nan, "L2": 1.0, "L3": 2.0}], IDS)
    with pytest.raises(SnapshotError, match="no mean direction"):
        store.circular_mean([{"L1": 0.0, "L2": 1.0, "L3": 2.0},
                             {"L1": math.pi, "L2": 1.0, "L3": 2.0}], IDS)


def test_latest_snapshot_and_default_dir(tmp_path: Path, snap, monkeypatch) -> None:
    assert store.latest_snapshot(tmp_path) is None
    first = store.save_snapshot(tmp_path / "a.yaml", snap)
    second = store.save_snapshot(tmp_path / "b.yaml", snap)
    os.utime(first, ns=(1, 1))
    assert store.latest_snapshot(tmp_path) == second
    monkeypatch.setenv("ROS_HOME", str(tmp_path / "rh"))
    assert store.default_snapshot_dir() == tmp_path / "rh" / "anglenav_ros" / "snapshots"


def test_widths_are_stored_and_optional(tmp_path: Path, snap) -> None:
    """Apparent widths at the goal round-trip; files without them (older ones) still load."""
    path = store.save_snapshot(tmp_path / "wide.yaml", snap, stamp=1.0,
                               widths={"L1": 0.31, "L2": math.nan, "L3": 0.05})
    stored = store.read_snapshot_file(path)
    assert stored.widths == {"L1": 0.31, "L3": 0.05}  # the unknown (NaN) one is left out
    assert yaml.safe_load(path.read_text())["widths"] == {"L1": 0.31, "L3": 0.05}
    old = store.save_snapshot(tmp_path / "old.yaml", snap, stamp=1.0)
    assert "widths" not in yaml.safe_load(old.read_text())
    assert store.read_snapshot_file(old).widths is None
    with pytest.raises(SnapshotError, match="L9"):
        store.save_snapshot(tmp_path / "bad.yaml", snap, widths={"L9": 0.1})
    assert not (tmp_path / "bad.yaml").exists()


@pytest.mark.parametrize("widths, match", [
    ({"L1": -0.1}, "width of landmark 1 of 3"),
    ({"L2": "wide"}, "a str"),
    ({"L7": 0.1}, "'widths' must map"),
    ([0.1, 0.2, 0.3], "'widths' must map"),
])
def test_damaged_widths_are_refused_by_name(tmp_path: Path, snap, widths, match) -> None:
    path = store.save_snapshot(tmp_path / "goal.yaml", snap, stamp=1.0)
    doc = yaml.safe_load(path.read_text())
    doc.pop(store.END_KEY)
    doc["widths"] = widths
    doc[store.END_KEY] = True
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    with pytest.raises(SnapshotFileError, match=match) as info:
        store.read_snapshot_file(path)
    assert str(path) in str(info.value)


def test_occluders_round_trip_as_version_2(tmp_path: Path) -> None:
    """A goal recorded bridged keeps ``occluders`` and the bridged bearing to the last bit."""
    bridged = Snapshot(IDS, np.array([0.4 + 1e-9, 0.4, -1.7]))  # L1 just CCW of L2
    path = store.save_snapshot(tmp_path / "shadow.yaml", bridged, stamp=1.0,
                               widths={"L2": 0.2, "L3": 0.1}, occluders={"L1": "L2"})
    doc = yaml.safe_load(path.read_text())
    assert doc["version"] == store.FORMAT_VERSION == 2
    assert doc["occluders"] == {"L1": "L2"}
    stored = store.read_snapshot_file(path)
    assert stored.occluders == {"L1": "L2"}
    assert stored.snapshot.bearings[0] - stored.snapshot.bearings[1] == pytest.approx(
        1e-9, abs=1e-15)
    # a file without the field is version 1 and reads as no occluders
    plain = store.save_snapshot(tmp_path / "plain.yaml", bridged, stamp=1.0)
    assert yaml.safe_load(plain.read_text())["version"] == store.PLAIN_VERSION
    assert store.read_snapshot_file(plain).occluders is None


@pytest.mark.parametrize("occluders, match", [
    ({"L1": "L9"}, "both must be landmarks"),
    ({"L1": "L1"}, "behind itself"),
    ({"L1": "L2", "L2": "L3"}, "itself hidden"),
    ({"L1": "L3"}, "no width"),  # L3's width is not stored
])
def test_malformed_occluders_are_not_written(tmp_path: Path, snap, occluders, match) -> None:
    with pytest.raises(SnapshotError, match=match):
        store.save_snapshot(tmp_path / "bad.yaml", snap, widths={"L2": 0.2},
                            occluders=occluders)
    assert not (tmp_path / "bad.yaml").exists()


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.update(occluders={"L1": "L9"}), "both must be landmarks"),
    (lambda d: d.update(occluders={"L1": "L1"}), "behind itself"),
    (lambda d: d.update(occluders={"L1": 3}), "must map landmark id"),
    (lambda d: d.update(occluders=["L1", "L2"]), "'occluders' must map"),
    (lambda d: d.update(occluders={}), "'occluders' must map"),
    (lambda d: d.update(occluders={"L3": "L1"}), "no stored width"),
    (lambda d: d.update(version=1), "'occluders' in a version 1 file"),
    (lambda d: d.update(version=True), "unsupported snapshot format version"),
])
def test_damaged_occluders_are_refused_by_name(tmp_path: Path, edit, match) -> None:
    bridged = Snapshot(IDS, np.array([0.4 + 1e-9, 0.4, -1.7]))
    path = store.save_snapshot(tmp_path / "goal.yaml", bridged, stamp=1.0,
                               widths={"L2": 0.2}, occluders={"L1": "L2"})
    doc = yaml.safe_load(path.read_text())
    doc.pop(store.END_KEY)
    edit(doc)
    doc[store.END_KEY] = True
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    with pytest.raises(SnapshotFileError, match=match) as info:
        store.read_snapshot_file(path)
    assert str(path) in str(info.value)
