"""Real frames of three catadioptric cameras: calibrate on each frame, track the others.

Every group of test/data/real (see its README and each group's NOTICE.md) is run
through docs/results/camera/evaluate_real_frames.py, the script that makes
docs/results/camera/real_frames.md: for each frame ``calibrate --camera catadioptric
--center auto --radii auto --region ...`` with that frame's boxes and nothing else,
then ``track --independent`` on the group's other frames, scored against the hand
labels.  The figures asserted are the ones achieved (real_frames.md lists every
report); where the issue's target (every goal within 2 deg, no wrong object) is
missed, the test holds the measured figure so that it cannot get worse unnoticed.
"""

from __future__ import annotations

import importlib.util
import tempfile
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
REAL = REPO / "test" / "data" / "real"
GROUPS = ("omicron", "omicron_more", "omicron_robot_b", "omicron_handheld")


def _evaluator(name: str = "evaluate_real_frames") -> Any:
    path = REPO / "docs" / "results" / "camera" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def results() -> dict[str, tuple[list[dict[str, Any]], dict[str, Any]]]:
    evaluator = _evaluator()
    out = {}
    with tempfile.TemporaryDirectory() as work:
        for name in GROUPS:
            group = evaluator.load_group(REAL / name)
            folds = evaluator.evaluate_group(group, Path(work))
            reports = [r for f in folds for r in f["reports"]]
            out[name] = (folds, evaluator.summarise(reports, folds))
        every = [f for folds, _ in out.values() for f in folds]
        out["all"] = (every, evaluator.summarise([r for f in every for r in f["reports"]],
                                                 every))
    return out


def test_every_group_is_here() -> None:
    for name in GROUPS:
        frames = sorted((REAL / name).glob("*.jpg"))
        assert len(frames) >= 2 and (REAL / name / "truth.json").is_file(), name


# Achieved per group: goals labelled, least within 2 deg, most wrong, largest median
# error (deg) of the goals reported, largest auto-centre error (px).
ACHIEVED = {
    # omicron was 37 right before the seeded colour fit: frame08's yellow goal, tracked
    # with frame09's set-up, now drops below the tracker's min_confidence (its bearing
    # within 0.7 deg), while the fit gains 4 goals elsewhere, 6 balls and loses a ghost
    # Before the bands' far ends: 36, 1 wrong, 3 missed (the far blue goal of frame09
    # with frame07's and frame08's set-ups, the far yellow goals of frames 07 and 08
    # with frame09's).
    "omicron": (40, 40, 0, 0.75, 3.0),
    "omicron_more": (12, 12, 0, 0.25, 3.0),
    "omicron_robot_b": (4, 4, 0, 0.7, 3.0),
    # 16 with 1 wrong (5.2 deg) before the far ends: a goal the tilted rig puts past
    # its band's rim side
    "omicron_handheld": (24, 17, 0, 0.4, 6.0),
}


@pytest.mark.parametrize("name", GROUPS)
def test_goals_within_2_deg_and_the_auto_centre(results, name: str) -> None:
    _, summary = results[name]
    labelled, right, wrong, median, centre = ACHIEVED[name]
    assert summary["calibrations_failed"] == 0
    assert summary["centre_error_px_max"] <= centre
    assert summary["centre_warnings"] == 0  # no false alarm on a good auto centre
    assert summary["goals_labelled"] == labelled
    assert summary["goals_right"] >= right
    assert summary["goals_wrong"] <= wrong
    assert summary["goal_ghosts"] == 0
    assert summary["median_error_deg_goals"] <= median


@pytest.mark.parametrize("name", GROUPS)
def test_no_report_lands_on_a_look_alike(results, name: str) -> None:
    """Skin, cardboard, dark mirror, LEDs, cables: no report where the labels put one."""
    _, summary = results[name]
    assert summary["on_negatives"] == 0
    assert summary["other_objects"] == 0


def test_the_handheld_rig_has_look_alikes_to_reject() -> None:
    import json

    truth = json.loads((REAL / "omicron_handheld" / "truth.json").read_text())
    kinds = {n["kind"] for frame in truth["negatives"].values() for n in frame}
    assert {"skin", "cardboard", "dark mirror"} <= kinds


def test_balls_where_they_are_found(results) -> None:
    # The robot camera's ball: all 6 labelled sightings, no report of another orange
    # object.  The hand-held rig's small pale ball, whose colour the hand and the
    # cardboard share: 7 of 12, never reported on them.  Before the balls' moved bands
    # (band_shifts): 5 of 6 and 3 of 12, a ball nearer or farther than labelled missed.
    _, robot = results["omicron"]
    assert robot["balls_labelled"] == 6 and robot["balls_right"] == 6
    assert robot["ball_ghosts"] == 0
    _, handheld = results["omicron_handheld"]
    assert handheld["balls_labelled"] == 12 and handheld["balls_right"] >= 7
    assert handheld["ball_ghosts"] == 0


def test_no_report_is_wrong_and_the_right_ones_pass_the_homing_default(results) -> None:
    """No wrong or ghost report on any group; most right ones at ``min_confidence`` 0.2.

    With no wrong report left there is nothing for the confidence to rank here (its
    ROC AUC was 1.0 with the two wrong reports before the far ends; on the other-camera
    copies it is measured by docs/results/camera/run_other_cameras.sh).
    """
    _, summary = results["all"]
    reports = [r for f in results["all"][0] for r in f["reports"]]
    assert [r for r in reports if r["result"] in ("wrong", "ghost")] == []
    assert summary["wrong"] == summary["ghost"] == 0
    # At the homing node's default min_confidence (0.2) 77 of the 86 right reports stay
    # (74 of 81 before the balls' moved bands).
    right = [r for r in reports if r["result"] == "right" and r["confidence"] >= 0.2]
    assert len(right) >= 77


def test_transform_maps_pixel_centres_and_edges_exactly() -> None:
    """Pixel i covers [i, i + 1) as an edge and is centred at i; mirrored about the width."""
    transform = _evaluator("transform_group").Transform
    mirrored = transform(1.0, (0, 0), True)
    with pytest.raises(RuntimeError, match="width"):
        mirrored.point(0.0, 0.0)
    import numpy as np

    mirrored.image(np.zeros((10, 20, 3), np.uint8))
    assert mirrored.point(0.0, 3.0) == (19.0, 3.0) and mirrored.edge(0.0, 3.0) == (20.0, 3.0)
    assert mirrored.box([0, 0, 1, 1]) == [19, 0, 20, 1] and mirrored.bearing(30.0) == 150.0
    half = transform(0.5, (4, 2), False)
    half.image(np.zeros((10, 20, 3), np.uint8))
    assert half.width == 18
    assert half.point(1.0, 1.0) == (4.25, 2.25)  # (1 + 0.5) * 0.5 - 0.5, then the pad
    assert half.edge(2.0, 2.0) == (5.0, 3.0) and half.box([1, 1, 3, 3]) == [4, 2, 6, 4]


def test_a_group_written_as_another_camera_keeps_its_labels(tmp_path: Path) -> None:
    """transform_group.py: scaled, padded and mirrored, the boxes hold the same objects.

    Each box's mean colour matches the original's, and the bearing of the box centre
    about the moved centre is the label's new bearing (180 - b, mirrored) as much as it
    was the old one.
    """
    import json
    import math

    import cv2
    import numpy as np

    source = REAL / "omicron"
    truth = _evaluator("transform_group").transform_group(
        source, tmp_path, scale=0.6, pad=(30, 10), mirror=True, quality=95)
    old_truth = json.loads((source / "truth.json").read_text())
    old_boxes = json.loads((source / "boxes.json").read_text())
    new_boxes = json.loads((tmp_path / "boxes.json").read_text())
    assert (tmp_path / "NOTICE.md").read_text() == (source / "NOTICE.md").read_text()

    def box_bearing(box: list[int], centre: list[float]) -> float:
        u, v = 0.5 * (box[0] + box[2]), 0.5 * (box[1] + box[3])
        return math.degrees(math.atan2(centre[1] - v, u - centre[0]))

    for frame, boxes in old_boxes.items():
        if not frame.endswith(".jpg"):
            continue
        old = cv2.imread(str(source / frame))
        new = cv2.imread(str(tmp_path / frame))
        assert new.shape[:2] == (round(old.shape[0] * 0.6) + 20, round(old.shape[1] * 0.6) + 60)
        for ident, box in boxes.items():
            nb = new_boxes[frame][ident]
            before = old[box[1]:box[3], box[0]:box[2]].reshape(-1, 3).mean(axis=0)
            after = new[nb[1]:nb[3], nb[0]:nb[2]].reshape(-1, 3).mean(axis=0)
            assert np.abs(before - after).max() < 12.0, (frame, ident)
            label = truth["labels"][frame][ident]["bearing_deg"]
            assert label == pytest.approx(
                math.remainder(180.0 - old_truth["labels"][frame][ident]["bearing_deg"], 360),
                abs=1e-3)
            shift = math.remainder(box_bearing(box, old_truth["centre"])
                                   - old_truth["labels"][frame][ident]["bearing_deg"], 360)
            new_shift = math.remainder(label - box_bearing(nb, truth["centres"][frame]), 360)
            assert abs(new_shift - shift) < 1.5, (frame, ident)
