"""Offline replay: every image of every bag through the tracker core, against ground truth.

The targets are the tracker's (issue 4): median bearing error <= 0.05 deg and 99th
percentile <= 0.3 deg; every landmark with >= 50 % of its silhouette in view detected;
no bearing for a hidden one.  The camera model of each bag comes from its metadata.
Damaged frames (corrupt_frames) raise ImageError from the decoder and do not disturb
the frames after them.  ``track`` refuses a damaged bag, naming the file.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from anglenav_ros.bagio import bag
from anglenav_ros.common.errors import ImageError

tracker = pytest.importorskip("anglenav_ros.vision.tracker")
image_codec = pytest.importorskip("anglenav_ros.vision.image_codec")

REPO = Path(__file__).resolve().parents[2]
BAGS = REPO / "bags"
TRACKED = ["still_views", "homing_run", "occluded_landmark", "lighting_change",
           "catadioptric_ring"]
MEDIAN_DEG, P99_DEG = 0.05, 0.3
SEEN, HIDDEN = 0.5, 0.02  # visible fractions: must be detected / must not be reported


def _tracker_for(path: Path) -> Any:
    info = bag.bag_info(path)
    config = tracker.TrackerConfig.from_yaml(tracker.default_config_path()).to_dict()
    config["camera"] = json.loads(info.custom_data["camera"])
    return tracker.BlobTracker(tracker.TrackerConfig.from_dict(config, str(path)))


def _replay(path: Path) -> dict[str, Any]:
    """Track every frame; return errors (rad), misses, ghosts and decoding failures."""
    blob = _tracker_for(path)
    truth = {t: m for _, m, t in bag.read_bag(path, ["/bearings_truth"])}
    out: dict[str, Any] = {"errors": [], "missed": [], "ghosts": [], "bad": [], "frames": 0}
    for index, (_, msg, t_ns) in enumerate(bag.read_bag(path, ["/image/compressed"])):
        out["frames"] += 1
        try:
            image = image_codec.decode_compressed(msg.format, bytes(msg.data))
            found = blob.process(image, t_ns / 1e9)
        except ImageError as exc:
            out["bad"].append((index, str(exc)))
            continue
        expected = truth[t_ns]
        for ident, bearing, visible in zip(expected.name, expected.position, expected.effort,
                                           strict=True):
            if visible >= SEEN:
                if ident in found:
                    out["errors"].append(abs(math.remainder(found[ident].bearing - bearing,
                                                            2 * math.pi)))
                else:
                    out["missed"].append((index, ident))
            elif visible < HIDDEN and ident in found:
                out["ghosts"].append((index, ident))
    return out


@pytest.mark.parametrize("name", TRACKED)
def test_every_frame_within_the_tracker_targets(name: str) -> None:
    result = _replay(BAGS / name)
    errors = np.degrees(result["errors"])
    assert result["bad"] == []
    assert result["missed"] == [] and result["ghosts"] == []
    assert errors.size >= 2 * result["frames"]
    assert float(np.median(errors)) <= MEDIAN_DEG, np.median(errors)
    assert float(np.percentile(errors, 99)) <= P99_DEG, np.percentile(errors, 99)


def test_occluded_landmark_is_reported_missing_not_guessed() -> None:
    path = BAGS / "occluded_landmark"
    details = json.loads(bag.bag_info(path).custom_data["details"])
    hidden_frames = sum(1 for _, m, _ in bag.read_bag(path, ["/bearings_truth"])
                        if m.effort[list(m.name).index(details["landmark"])] < HIDDEN)
    assert hidden_frames >= 20  # the person stands in front of L2 for seconds
    result = _replay(path)
    assert result["ghosts"] == [] and result["missed"] == []


def test_corrupt_frames_raise_image_errors_and_the_rest_track() -> None:
    path = BAGS / "corrupt_frames"
    corrupt = json.loads(bag.bag_info(path).custom_data["details"])["corrupt"]
    result = _replay(path)
    decoded_bad = {index for index, _ in result["bad"]}
    # the wrong-size frame decodes; the tracker refuses it for the camera model
    assert decoded_bad == {int(i) for i in corrupt}, result["bad"]
    said = dict(result["bad"])
    expected = {"truncated": ("truncated", "corrupt"), "empty": ("no data",),
                "bad_format": ("unsupported",), "random_bytes": ("neither JPEG nor PNG",),
                "wrong_size": ("1024x256",)}
    for index, kind in corrupt.items():
        assert any(p in said[int(index)] for p in expected[kind]), (kind, said[int(index)])
    assert result["missed"] == [] and result["ghosts"] == []
    errors = np.degrees(result["errors"])
    assert errors.size == 3 * (20 - len(corrupt))
    assert float(np.percentile(errors, 99)) <= P99_DEG


def _cut(tmp_path: Path, fraction: float) -> Path:
    import shutil

    copy = tmp_path / "still_views"
    shutil.copytree(BAGS / "still_views", copy)
    mcap = copy / "still_views.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * fraction)])
    return copy


def test_track_refuses_a_truncated_bag_naming_the_file(tmp_path: Path) -> None:
    path = _cut(tmp_path, 0.6)
    out = tmp_path / "bearings.json"
    proc = subprocess.run([sys.executable, "-m", "anglenav_ros", "track", str(path),
                           "--out", str(out), "--quiet"], capture_output=True, text=True,
                          timeout=60, cwd=REPO)
    assert proc.returncode == 1
    assert str(path / "still_views.mcap") in proc.stderr and "truncated" in proc.stderr
    assert not out.exists()  # nothing partial passed off as complete


def test_track_on_a_bag_matches_the_offline_replay(tmp_path: Path) -> None:
    out = tmp_path / "bearings.json"
    proc = subprocess.run([sys.executable, "-m", "anglenav_ros", "track",
                           str(BAGS / "lighting_change"), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=60, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    frames = json.loads(out.read_text())
    truth = [m for _, m, _ in bag.read_bag(BAGS / "lighting_change", ["/bearings_truth"])]
    assert len(frames) == len(truth)
    for entry, expected in zip(frames, truth, strict=True):
        for ident, bearing in zip(expected.name, expected.position, strict=True):
            seen = entry["landmarks"][ident]["bearing"]
            assert abs(math.remainder(seen - bearing, 2 * math.pi)) <= math.radians(P99_DEG)
