"""calibrate then track: learn colours from one rendered frame, track others (CLI tools)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from anglenav_ros.cli import calibrate, track
from anglenav_ros.vision.camera import CatadioptricCamera, CylindricalCamera
from anglenav_ros.vision.tracker import TrackerConfig

REPO = Path(__file__).resolve().parents[2]
DEG = math.pi / 180


@pytest.fixture(scope="module")
def renderer():
    from anglenav_ros.sim.render import Renderer
    from anglenav_ros.sim.world import load_lab_world

    return Renderer(load_lab_world(), CylindricalCamera(1024, 256), seed=9)


def _regions(frame, camera: CylindricalCamera) -> list[str]:
    """A thin rectangle on the middle of each landmark, as a user would draw it."""
    out = []
    for ident, truth in frame.truth.items():
        u = float(camera.column_of_bearing(truth.bearing))
        half = max(1, int(0.4 * truth.angular_radius / camera.radians_per_pixel))
        out.append(f"{ident}:{int(u) - half + 1},120,{int(u) + half},140")
    return out


def test_calibrate_then_track_other_frames(renderer, tmp_path, capsys) -> None:
    camera = CylindricalCamera(1024, 256)
    view = renderer.render(6.0, 1.2, 1.5)
    cv2.imwrite(str(tmp_path / "view.png"), view.image)
    out = tmp_path / "tracker.yaml"
    args = [str(tmp_path / "view.png"), "--out", str(out)]
    for region in _regions(view, camera):
        args += ["--region", region]
    assert calibrate.main(args) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert "ring image" not in captured.err
    assert all(report["landmarks"][i] is not None for i in ("L1", "L2", "L3"))
    config = TrackerConfig.from_yaml(out)
    assert config.landmark_ids == ("L1", "L2", "L3")
    # Other views, a brighter and a dimmer one (JPEG) among them.
    names, truths = [], []
    for k, (x, y, yaw, gain) in enumerate([(3.0, 2.0, 0.5, 1.0), (9.0, 6.5, -2.0, 1.3),
                                           (2.5, 6.5, 2.8, 0.7), (10.0, 2.0, 2.5, 1.0)]):
        frame = renderer.render(x, y, yaw)
        image = np.clip(frame.image.astype(float) * gain, 0, 255).astype(np.uint8)
        name = tmp_path / f"f{k}.jpg"
        cv2.imwrite(str(name), image, [cv2.IMWRITE_JPEG_QUALITY, 85])
        names.append(str(name))
        truths.append(frame.truth)
    result_path = tmp_path / "bearings.json"
    assert track.main([*names, "--config", str(out), "--out", str(result_path),
                       "--independent", "--quiet"]) == 0
    results = json.loads(result_path.read_text())
    assert [r["input"] for r in results] == names
    for entry, truth in zip(results, truths):
        for ident, t in truth.items():
            if t.visible_fraction >= 0.99:
                got = entry["landmarks"][ident]
                assert abs(math.remainder(got["bearing"] - t.bearing, 2 * math.pi)) < 0.1 * DEG
                assert 0 < got["confidence"] <= 1


def test_calibrate_errors(tmp_path, capsys) -> None:
    image = np.full((256, 1024, 3), 128, np.uint8)
    cv2.imwrite(str(tmp_path / "grey.png"), image)
    out = str(tmp_path / "t.yaml")
    assert calibrate.main([str(tmp_path / "grey.png"), "--region", "L1:0,0,2000,10",
                           "--out", out]) == 1
    assert "leaves the 1024x256 image" in capsys.readouterr().err
    assert calibrate.main([str(tmp_path / "missing.png"), "--region", "L1:0,0,10,10",
                           "--out", out]) == 1
    assert "no such image file" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        calibrate.main([str(tmp_path / "grey.png"), "--region", "L1:5,5,1,1", "--out", out])
    assert not Path(out).exists()


def test_track_reports_bad_frames_and_reads_bags(tmp_path) -> None:
    bag = REPO / "bags" / "corrupt_frames"
    if not bag.exists():
        pytest.skip("bags/corrupt_frames not generated")
    (tmp_path / "junk.png").write_bytes(b"not a png")
    out = tmp_path / "b.json"
    assert track.main([str(bag), str(tmp_path / "junk.png"), "--out", str(out),
                       "--quiet"]) == 0
    results = json.loads(out.read_text())
    assert len(results) == 21
    errors = [k for k, r in enumerate(results) if "error" in r]
    assert errors == [3, 6, 9, 12, 15, 16, 20]  # the bag's bad frames and the junk file
    assert "expects 1024x256" in results[15]["error"]
    assert "not a readable PNG/JPEG" in results[20]["error"]
    good = [r for r in results if "error" not in r]
    assert all(set(r["landmarks"]) == {"L1", "L2", "L3"} for r in good)
    assert all(r["stamp"] is not None for r in results[:20])


def test_calibrate_from_a_bag_frame(tmp_path, capsys) -> None:
    """Learn the colours from frame 3 of a recorded bag, regions from its ground truth."""
    bag = REPO / "bags" / "still_views"
    if not bag.exists():
        pytest.skip("bags/still_views not generated")
    from anglenav_ros.bagio.bag import read_bag

    truth = [msg for _, msg, _ in read_bag(bag, topics=["/bearings_truth"])][3]
    camera = CylindricalCamera(1024, 256)
    args = [str(bag), "--frame", "3", "--topic", "/image/compressed",
            "--out", str(tmp_path / "t.yaml")]
    for ident, bearing in zip(truth.name, truth.position):
        u = int(round(float(camera.column_of_bearing(bearing))))
        args += ["--region", f"{ident}:{u - 1},122,{u + 2},134"]
    assert calibrate.main(args) == 0
    report = json.loads(capsys.readouterr().out)["landmarks"]
    for ident, bearing in zip(truth.name, truth.position):
        assert abs(math.remainder(math.radians(report[ident]["bearing_deg"]) - bearing,
                                  2 * math.pi)) < 0.1 * DEG
    assert calibrate.main([str(bag), "--frame", "99", "--region", "L1:0,0,5,5",
                           "--out", str(tmp_path / "u.yaml")]) == 1
    assert "has no frame 99" in capsys.readouterr().err


# -- real ring frames (test/data/real/omicron, MPL-2.0; see its NOTICE.md) -----------------

REAL = REPO / "test" / "data" / "real" / "omicron"
REAL_BOXES = json.loads((REAL / "boxes.json").read_text())
REAL_TRUTH = json.loads((REAL / "truth.json").read_text())["labels"]
REAL_FRAMES = sorted(k for k in REAL_BOXES if k.endswith(".jpg"))


@pytest.fixture
def ring_calibration(tmp_path, capsys):
    made: list[Path] = []

    def run(frame: str, *extra: str) -> tuple[Path, dict]:
        out = tmp_path / f"tracker_{len(made)}_{frame}.yaml"
        made.append(out)
        args = [str(REAL / frame), "--camera", "catadioptric", "--center", "auto",
                "--radii", "auto", "--out", str(out), *extra]
        for ident, box in REAL_BOXES[frame].items():
            args += ["--region", f"{ident}:" + ",".join(map(str, box))]
        assert calibrate.main(args) == 0
        return out, json.loads(capsys.readouterr().out)
    return run


def _track(tmp_path: Path, config: Path, frames: list[str], *extra: str) -> list[dict]:
    out = tmp_path / "bearings.json"
    assert track.main([*(str(REAL / f) for f in frames), "--config", str(config),
                       "--out", str(out), "--independent", "--quiet", *extra]) == 0
    return json.loads(out.read_text())


def _error_deg(bearing_rad: float, truth_deg: float) -> float:
    return abs(math.remainder(math.degrees(bearing_rad) - truth_deg, 360.0))


def test_real_ring_calibrate_on_each_frame_track_the_others(ring_calibration,
                                                             tmp_path) -> None:
    """Calibrated on one frame with the documented command, tracked on the other four.

    Every frame takes its turn as the calibration frame (no frame is the tuned one).
    Figures on these frames (docs/results/camera/real_frames.md): 40 of 40 labelled
    goals within 2 deg, median 0.71 deg, no wrong report (frame07's yellow goal was
    taken at -75 deg with frame09's set-up before the bands' far ends).
    """
    goals_labelled = goals_right = wrong = 0
    goal_errors = []
    for cal in REAL_FRAMES:
        config, report = ring_calibration(cal)
        # The calibration frame itself: every labelled object, within 2 deg.
        for ident, label in REAL_TRUTH[cal].items():
            seen = report["landmarks"][ident]
            assert seen is not None, (cal, ident)
            assert abs(math.remainder(seen["bearing_deg"] - label["bearing_deg"], 360)) < 2.0
        assert all(0 < share < 0.06 for share in report["image_share"].values())
        others = [f for f in REAL_FRAMES if f != cal]
        for frame, entry in zip(others, _track(tmp_path, config, others)):
            for ident in REAL_BOXES[cal]:
                got = entry["landmarks"].get(ident)
                label = REAL_TRUTH[frame].get(ident)
                if got is not None and (label is None or
                                        _error_deg(got["bearing"], label["bearing_deg"]) > 2):
                    wrong += 1
                if ident != "O" and label is not None:
                    goals_labelled += 1
                    if got is not None:
                        error = _error_deg(got["bearing"], label["bearing_deg"])
                        goal_errors.append(error)
                        goals_right += error <= 2.0
    assert goals_labelled == 40
    # 36 before the far ends found the far goals (test_real_groups.py holds all four
    # camera groups)
    assert goals_right == 40
    assert float(np.median(goal_errors)) < 0.8
    assert wrong == 0


def test_real_ring_goal_labelled_near_is_found_far(ring_calibration, tmp_path,
                                                   monkeypatch) -> None:
    """Frame07's blue goal is near (73 px thick on the ring), frame09's far (18 px, at the rim).

    With frame07's set-up the far goal gives 5 of the band's 32 rows, short of the 7 its
    vote needs: only the band's far end finds it.
    """
    from anglenav_ros.vision import tracker as tracker_module

    config, _ = ring_calibration("frame07.jpg")
    label = REAL_TRUTH["frame09.jpg"]["B"]["bearing_deg"]
    seen = _track(tmp_path, config, ["frame09.jpg"])[0]["landmarks"]
    assert _error_deg(seen["B"]["bearing"], label) < 2.0
    monkeypatch.setattr(tracker_module, "FAR_END_SHARE", 0.0)
    assert "B" not in _track(tmp_path, config, ["frame09.jpg"])[0]["landmarks"]


def test_real_ring_ball_rolled_nearer_is_found_on_its_band_moved(ring_calibration,
                                                                 tmp_path) -> None:
    """Frame07's ball lies 235-266 px from the centre, frame09's nearer, 181-229 px.

    The ball is compact, so calibrate also searches its band (frame07's: 201-296 px)
    moved one length nearer and farther (``band_shifts``); the goals are wide and get
    none.  Frame09's ball is found there, and without the moved bands it is missed.
    """
    config_path, _ = ring_calibration("frame07.jpg")
    config = TrackerConfig.from_yaml(config_path)
    assert [config.landmark(i).band_shifts for i in ("Y", "B", "O")] == [None, None, 1]
    label = REAL_TRUTH["frame09.jpg"]["O"]["bearing_deg"]
    seen = _track(tmp_path, config_path, ["frame09.jpg"])[0]["landmarks"]
    assert _error_deg(seen["O"]["bearing"], label) < 2.0
    fixed = tmp_path / "no_shifts.yaml"
    replace(config, search=tuple(replace(s, band_shifts=None) for s in config.search)
            ).to_yaml(fixed)
    assert "O" not in _track(tmp_path, fixed, ["frame09.jpg"])[0]["landmarks"]
    # Frame08's ball band (116-280 px on a ring of 101-334 px) has no moved copy that
    # fits the ring: no band_shifts is written for it.
    config08 = TrackerConfig.from_yaml(ring_calibration("frame08.jpg")[0])
    assert config08.landmark("O").band_shifts is None


def test_real_ring_handedness_and_forward_axis(ring_calibration, tmp_path) -> None:
    """--mirrored --forward Y: Y straight ahead, bearings counter-clockwise in the robot frame.

    Looking up into the mirror, the image shows the world mirrored: a landmark that is
    counter-clockwise of another in the robot frame is clockwise of it in the image.
    """
    plain, _ = ring_calibration("frame08.jpg")
    robot, report = ring_calibration("frame08.jpg", "--mirrored", "--forward", "Y")
    assert report["camera"]["direction"] == -1
    assert abs(report["landmarks"]["Y"]["bearing_deg"]) < 0.3  # resampled at the offset
    frames = ["frame06.jpg", "frame07.jpg", "frame09.jpg"]
    image_frame = _track(tmp_path, plain, frames)
    robot_frame = _track(tmp_path, robot, frames)
    offset = math.radians(report["camera"]["offset_deg"])
    for frame, a, b in zip(frames, image_frame, robot_frame):
        # The goals' edges pin their bearings in both samplings of the ring.  A ball is
        # a blob of a few dozen pixels whose centroid moves with the sampling (frame07's
        # far ball: 2.2 deg between the two), so the mapping is checked on the goals.
        common = set(a["landmarks"]) & set(b["landmarks"])
        assert {"Y"} <= common and len(common) >= 2
        for ident in common & set(REAL_TRUTH[frame]) - {"O"}:
            expected = -a["landmarks"][ident]["bearing"] + offset
            got = b["landmarks"][ident]["bearing"]
            assert abs(math.remainder(got - expected, 2 * math.pi)) < 0.3 * DEG


def test_real_ring_preview_annotations_and_size_check(ring_calibration, tmp_path,
                                                      capsys) -> None:
    preview = tmp_path / "preview.png"
    config, _ = ring_calibration("frame07.jpg", "--preview", str(preview))
    sheet = cv2.imread(str(preview))
    assert sheet is not None and sheet.shape[1] == 791 and sheet.shape[0] > 711
    text = config.read_text()
    assert "image_width: 791" in text and "image_height: 711" in text
    assert text.startswith("# Landmark tracker configuration") and "calibrate" in text
    big = tmp_path / "big.jpg"
    cv2.imwrite(str(big), cv2.resize(cv2.imread(str(REAL / "frame05.jpg")), (1280, 720)))
    annotate = tmp_path / "sheets"
    out = tmp_path / "b.json"
    assert track.main([str(big), str(REAL / "frame05.jpg"), "--config", str(config),
                       "--out", str(out), "--quiet", "--annotate", str(annotate)]) == 0
    results = json.loads(out.read_text())
    assert "expects 791x711" in results[0]["error"]
    assert "refused" in capsys.readouterr().err
    assert sorted(p.name for p in annotate.iterdir()) == ["00001_frame05.png"]


def test_real_ring_auto_centre_is_checked_and_a_disagreement_warned(tmp_path,
                                                                      capsys) -> None:
    """Frame 5 as a sensor wider than the mirror's image (black borders) and JPEG 60 gives.

    The lens fit then takes a circle of the robot's body, 52 px off; the concentric-edge
    estimate stays on the lens, calibrate says they disagree and takes it.  On the frame
    as it is they agree, the fit is kept and nothing is said.
    """
    out = str(tmp_path / "t.yaml")
    box = REAL_BOXES["frame05.jpg"]["Y"]
    args = ["--camera", "catadioptric", "--center", "auto", "--radii", "auto", "--out", out]
    assert calibrate.main([str(REAL / "frame05.jpg"), *args,
                           "--region", "Y:" + ",".join(map(str, box))]) == 0
    captured = capsys.readouterr()
    check = json.loads(captured.out)["camera"]["centre"]["check"]
    assert check["agrees"] and check["apart_px"] < 3.0
    assert "apart" not in captured.err
    image = cv2.imread(str(REAL / "frame05.jpg"))
    padded = cv2.copyMakeBorder(image, 40, 40, 120, 120, cv2.BORDER_CONSTANT, value=0)
    wide = tmp_path / "frame05_wide.jpg"
    assert cv2.imwrite(str(wide), padded, [cv2.IMWRITE_JPEG_QUALITY, 60])
    moved = [box[0] + 120, box[1] + 40, box[2] + 120, box[3] + 40]
    assert calibrate.main([str(wide), *args, "--region", "Y:" + ",".join(map(str, moved))]) == 0
    captured = capsys.readouterr()
    centre = json.loads(captured.out)["camera"]["centre"]
    truth = (401 + 120, 373 + 40)
    assert centre["method"].startswith("concentric edges")
    assert math.hypot(centre["cx"] - truth[0], centre["cy"] - truth[1]) < 4.0
    check = centre["check"]  # the estimate not used: the fit, on the robot's body
    assert check["method"] == "lens circle fit" and not check["agrees"]
    off = calibrate.CENTRE_CHECK_SHARE * min(padded.shape[:2])
    assert math.hypot(check["cx"] - truth[0], check["cy"] - truth[1]) > off
    assert "px apart" in captured.err and "--center CX,CY" in captured.err
    assert TrackerConfig.from_yaml(out).camera.cx == pytest.approx(centre["cx"], abs=0.06)


def test_real_ring_calibrate_errors(tmp_path, capsys) -> None:
    out = str(tmp_path / "t.yaml")
    frame = str(REAL / "frame05.jpg")
    # Without --camera a ring frame is taken as the base's panorama, with a warning.
    panorama = str(tmp_path / "panorama.yaml")
    assert calibrate.main([frame, "--region", "Y:645,370,735,555", "--out", panorama]) == 0
    assert "looks like a ring image" in capsys.readouterr().err
    assert calibrate.main([frame, "--camera", "catadioptric", "--region", "Y:645,370,735,555",
                           "--forward", "Q", "--out", out]) == 1
    assert "--forward" in capsys.readouterr().err
    assert calibrate.main([frame, "--camera", "catadioptric", "--center", "401,373",
                           "--radii", "100,120", "--region", "Y:645,370,735,555",
                           "--out", out]) == 1
    assert "outside the camera's useful ring" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        calibrate.main([frame, "--camera", "catadioptric", "--center", "1,2,3",
                        "--region", "Y:645,370,735,555", "--out", out])
    assert not Path(out).exists()


def test_real_panorama_calibrated_as_a_cylindrical_camera(tmp_path, capsys) -> None:
    """Panoramas unwrapped from the ring frames, set up as a cylindrical camera.

    The unwrapping (centre (401, 373), radii 100-333 px, 1024 columns) stands in for a
    camera that delivers panoramas; regions are drawn round each goal of frame06's
    panorama, and the goals of the four others come out within 2 deg.
    """
    ring = CatadioptricCamera(401.0, 373.0, 100.0, 333.0, unwrap_width=1024,
                              unwrap_height=233)
    names = {}
    for frame in REAL_FRAMES:
        names[frame] = tmp_path / frame.replace(".jpg", ".png")
        cv2.imwrite(str(names[frame]), ring.unwrap(cv2.imread(str(REAL / frame))))
    config = tmp_path / "cylinder.yaml"
    assert calibrate.main([str(names["frame06.jpg"]), "--camera", "cylindrical",
                           "--bands", "own", "--colour", "contrast",
                           "--region", "Y:462,0,568,46", "--region", "B:955,0,1024,50",
                           "--out", str(config)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["camera"]["model"] == "CylindricalCamera"
    others = [f for f in REAL_FRAMES if f != "frame06.jpg"]
    out = tmp_path / "b.json"
    assert track.main([*(str(names[f]) for f in others), "--config", str(config),
                       "--out", str(out), "--independent", "--quiet"]) == 0
    for frame, entry in zip(others, json.loads(out.read_text())):
        assert set(entry["landmarks"]) == {"Y", "B"}
        for ident, got in entry["landmarks"].items():
            assert _error_deg(got["bearing"], REAL_TRUTH[frame][ident]["bearing_deg"]) < 2.0
