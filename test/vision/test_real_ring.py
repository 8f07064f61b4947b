"""Real ring frames (test/data/real/omicron, MPL-2.0, see NOTICE.md): centre, colour, config."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from anglenav_ros.common.errors import ConfigError, ImageError
from anglenav_ros.vision.annotate import annotate_frame
from anglenav_ros.vision.camera import CatadioptricCamera
from anglenav_ros.vision.colour import ColourModel, learn_contrasted_model
from anglenav_ros.vision.ring_calibration import (
    auto_radii,
    find_lens_centre,
    find_mirror_rim,
    is_compact,
)
from anglenav_ros.vision.tracker import BlobTracker, TrackerConfig, default_config_path
from anglenav_ros.vision.tracker_config import LandmarkSettings

DATA = Path(__file__).resolve().parents[1] / "data" / "real" / "omicron"
FRAMES = sorted(p.name for p in DATA.glob("frame*.jpg"))
TRUTH = json.loads((DATA / "truth.json").read_text())
BOXES = json.loads((DATA / "boxes.json").read_text())


def _image(name: str) -> np.ndarray:
    image = cv2.imread(str(DATA / name))
    assert image is not None
    return image


def test_data_and_its_notice_are_here() -> None:
    assert len(FRAMES) == 5
    notice = (DATA / "NOTICE.md").read_text()
    assert "Mozilla Public License 2.0" in notice and "813e51dbc8fe" in notice


@pytest.mark.parametrize("name", FRAMES)
def test_lens_reflection_gives_the_optical_centre(name: str) -> None:
    """Within 3 px of the hand-read centre (the label's own accuracy) on every frame."""
    lens = find_lens_centre(_image(name))
    cx, cy = TRUTH["centre"]
    assert math.hypot(lens.cx - cx, lens.cy - cy) <= 3.0
    assert 40 < lens.radius < 140
    assert lens.pupil_radius is None  # the robot camera's opening is its lens barrel


@pytest.mark.parametrize("name", FRAMES)
def test_concentric_edges_give_the_optical_centre_too(name: str) -> None:
    """The second estimate calibrate checks the fit against: within 3 px here as well."""
    lens = find_lens_centre(_image(name), method="concentric")
    cx, cy = TRUTH["centre"]
    assert math.hypot(lens.cx - cx, lens.cy - cy) <= 3.0
    assert 40 < lens.radius < 140 and lens.pupil_radius is None


def test_lens_centre_refuses_an_unknown_method() -> None:
    with pytest.raises(ValueError, match="method"):
        find_lens_centre(_image("frame05.jpg"), method="hough")


ROBOT_B = DATA.parent / "omicron_robot_b"
VGA_CASES = [(DATA, name) for name in FRAMES] + [
    (ROBOT_B, p.name) for p in sorted(ROBOT_B.glob("*.jpg"))]


@pytest.mark.parametrize(("group", "name"), VGA_CASES, ids=[n for _, n in VGA_CASES])
def test_lens_centre_of_a_vga_sized_image(group: Path, name: str) -> None:
    """Both robot cameras' frames resampled to 480 px high: the centre within 3 px.

    The search's filters and thresholds are in pixels; a frame under 640 px a side is
    searched upsampled.  Searched as it is, 4 of these 7 frames came out 40-63 px off.
    """
    image = cv2.imread(str(group / name))
    scale = 480 / image.shape[0]
    small = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    truth = json.loads((group / "truth.json").read_text())
    cx, cy = ((v + 0.5) * scale - 0.5 for v in truth.get("centres", {}).get(
        name, truth.get("centre")))
    lens = find_lens_centre(small)
    assert math.hypot(lens.cx - cx, lens.cy - cy) <= 3.0
    assert 40 * scale < lens.radius < 140 * scale


HANDHELD = DATA.parent / "omicron_handheld"


@pytest.mark.parametrize("name", sorted(p.name for p in HANDHELD.glob("*.jpg")))
def test_lens_pupil_inside_a_wide_mount_gives_the_centre(name: str) -> None:
    """Hand-held rig: the lens pupil, not the mount's opening, gives the centre.

    The pupil is ~52 px across, the opening 6.5-9.6 px off; the centre comes within 5.5 px
    of the label (good to about 4 px) on every frame.
    """
    image = cv2.imread(str(HANDHELD / name))
    cx, cy = json.loads((HANDHELD / "truth.json").read_text())["centre"]
    lens = find_lens_centre(image)
    assert math.hypot(lens.cx - cx, lens.cy - cy) <= 5.5
    assert 60 < lens.radius < 120  # the opening's radius still bounds the ring inside
    assert lens.pupil_radius is not None and 15 < lens.pupil_radius < 45


def test_a_pupil_concentric_with_the_opening_moves_the_centre_to_it() -> None:
    """A mount opening with a small lens pupil inside: the pupil's centre is returned.

    The opening (r 90) is drawn 8 px off the pupil (r 28); without a pupil the opening's
    own centre is returned.
    """
    image = np.full((1000, 1200, 3), 170, np.uint8)
    cv2.circle(image, (600, 508), 90, (40, 40, 40), -1, cv2.LINE_AA)
    bare = find_lens_centre(image)
    assert math.hypot(bare.cx - 600, bare.cy - 508) < 1.0
    cv2.circle(image, (600, 500), 28, (120, 120, 120), -1, cv2.LINE_AA)
    lens = find_lens_centre(image)
    assert math.hypot(lens.cx - 600, lens.cy - 500) < 1.0
    assert abs(lens.radius - 90) < 2.0  # the opening's radius: the ring starts outside it
    assert bare.pupil_radius is None and abs(lens.pupil_radius - 28) < 2.0


def test_mirror_rim_is_off_the_optical_axis_so_only_bounds_the_ring() -> None:
    image = _image("frame06.jpg")
    rim = find_mirror_rim(image)
    cx, cy = TRUTH["centre"]
    assert math.hypot(rim.cx - cx, rim.cy - cy) > 10.0  # the mirror is not centred
    inner, outer = auto_radii((image.shape[1], image.shape[0]), cx, cy,
                              find_lens_centre(image), rim)
    # Every labelled object lies inside the ring; the ring fits in the image.
    for frame in TRUTH["labels"].values():
        for label in frame.values():
            low, _, high = label["radius_px"]
            assert inner < low and high < outer + 2.0
    assert outer <= image.shape[0] - 1 - cy


def test_lens_centre_refuses_an_image_without_one() -> None:
    with pytest.raises(ImageError, match="--center"):
        find_lens_centre(np.full((200, 200, 3), 90, np.uint8))


def _goal_pixels(image: np.ndarray, ident: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    x0, y0, x1, y1 = BOXES[name][ident]
    mask = np.zeros(image.shape[:2], bool)
    mask[y0:y1, x0:x1] = True
    return image[mask], image[~mask]


def test_contrasted_colour_rejects_grey_mirror_and_holds_under_other_light() -> None:
    """Yellow learned on frame08 (dim): the bright goal of frame06 is in, grey mirror out."""
    image = _image("frame08.jpg")
    region, rest = _goal_pixels(image, "Y", "frame08.jpg")
    model, report = learn_contrasted_model("Y", region, rest)
    assert model.open_saturation and 0.5 < report.recall <= 1.0
    assert report.image_share < 0.05
    grey = np.array([[200, 200, 200], [150, 160, 165], [90, 95, 100], [235, 240, 240]])
    assert not model.matches(grey).any()
    other = _image("frame06.jpg")
    goal, _ = _goal_pixels(other, "Y", "frame06.jpg")
    saturated = goal[goal.max(axis=1) > 120]
    # Most pixels of the goal's box in the other session are claimed (the box also
    # holds wall and field, so not all).
    assert model.matches(saturated).mean() > 0.4
    closed = ColourModel(**{**model.__dict__, "open_saturation": False})
    assert closed.matches(saturated).mean() < model.matches(saturated).mean()


def _ring_config(**landmark: object) -> TrackerConfig:
    base = TrackerConfig.from_yaml(default_config_path()).to_dict()
    base["camera"] = {"model": "catadioptric", "cx": 401.0, "cy": 373.0, "r_inner": 100.0,
                      "r_outer": 333.0, "image_width": 791, "image_height": 711,
                      "unwrap_width": 1024, "unwrap_height": 233}
    base["landmark_ids"] = ["L1"]
    base["landmarks"] = {"L1": {**base["landmarks"]["L1"], **landmark}}
    return TrackerConfig.from_dict(base)


def test_per_landmark_settings_round_trip_and_are_checked(tmp_path) -> None:
    config = _ring_config(radii=[250.0, 333.0], band_vote=0.2, max_gap_px=20,
                          min_aspect=0.2, max_aspect=1.0, min_width_deg=8.0,
                          max_width_deg=80.0, open_saturation=True, band_shifts=1)
    assert config.landmark("L1") == LandmarkSettings("L1", (250.0, 333.0), None, 0.2, 20,
                                                     0.2, 1.0, None, 8.0, 80.0, 1)
    assert config.models[0].open_saturation
    config.to_yaml(tmp_path / "t.yaml")
    assert TrackerConfig.from_yaml(tmp_path / "t.yaml") == config
    for bad, message in (({"radii": [300.0, 200.0]}, "radii"),
                         ({"band_vote": 0.0}, "band_vote"),
                         ({"max_gap_px": 2.5}, "max_gap_px"),
                         ({"min_aspect": 2.0, "max_aspect": 1.0}, "exceeds"),
                         ({"rows": [10.0, 20.0]}, "cylindrical"),
                         ({"radii": [250.0, 333.0], "band_shifts": 1.5}, "band_shifts"),
                         ({"radii": [250.0, 333.0], "band_shifts": 5}, "band_shifts"),
                         ({"radii": [250.0, 333.0], "band_shifts": True}, "band_shifts"),
                         ({"radii": [250.0, 333.0], "band_shifts": math.nan}, "band_shifts"),
                         ({"radii": [250.0, 333.0], "band_shifts": math.inf}, "band_shifts"),
                         ({"max_gap_px": math.nan}, "max_gap_px"),
                         ({"band_shifts": 1}, "own band")):
        with pytest.raises(ConfigError, match=message):
            _ring_config(**bad)


def _ball_scene(ball_radius: float, band_shifts: int | None, bar: bool = False,
                **landmark: object) -> dict[str, object]:
    """A ring ball of L1's colour at ``ball_radius`` px, bearing 40 deg, tracked.

    Its band is 150-190 px.  ``bar``: an arc of the colour too, 200-225 px from the
    centre and 25-55 deg, beside the ball.  Returns what the tracker reported for L1
    (None when missing), its candidates and the moved bands built ((label, copy)).
    """
    config = _ring_config(**{"radii": [150.0, 190.0], "band_vote": 0.3, "max_gap_px": 3,
                             "min_aspect": 0.3, "max_aspect": 3.0,
                             "band_shifts": band_shifts, **landmark})
    r, g = config.models[0].chromaticity
    bgr = tuple(int(round(200.0 * c / max(r, g, 1.0 - r - g))) for c in (1.0 - r - g, g, r))
    image = np.full((711, 791, 3), 90, np.uint8)  # grey: no landmark's colour
    bearing = math.radians(40.0)
    centre = (int(round(401.0 + ball_radius * math.cos(bearing))),
              int(round(373.0 - ball_radius * math.sin(bearing))))
    cv2.circle(image, centre, 15, bgr, -1)
    if bar:
        for radius in range(200, 226):
            cv2.ellipse(image, (401, 373), (radius, radius), 0.0, -55.0, -25.0, bgr, 2)
    tracker = BlobTracker(config)
    found = tracker.process(image).get("L1")
    return {"found": found, "candidates": [c for c in tracker.last_candidates if c.label == 1],
            "moved_bands": sorted(tracker.moved_bands)}


def test_a_ball_off_its_band_is_found_on_the_band_moved() -> None:
    """A ball labelled 150-190 px from the centre rolls out to 195-225 px.

    Its band misses it; the band moved one length (40 px) outward finds it, once.  A ball
    across the band's edge (175-205 px) is found once, not as two competing blobs.
    """
    assert _ball_scene(210.0, None)["found"] is None
    moved = _ball_scene(210.0, 1)
    assert moved["moved_bands"] == [(1, 1), (1, 2)]
    assert [c.moved for c in moved["candidates"]] == [1]  # rows toward the rim
    found = moved["found"]
    assert found is not None and abs(math.degrees(found.bearing) - 40.0) < 0.5
    across = _ball_scene(190.0, 1)
    assert len(across["candidates"]) == 1 and across["found"] is not None
    assert abs(math.degrees(across["found"].bearing) - 40.0) < 0.5
    # Only moved bands that fit the ring: twice outward (230-270 px) is copy 3; twice
    # inward (70-110 px) would pass r_inner (100 px), so there is no copy 4.
    assert _ball_scene(210.0, 2)["moved_bands"] == [(1, 1), (1, 2), (1, 3)]


def test_a_moved_band_blob_of_the_wrong_width_does_not_replace_the_ball() -> None:
    """The ball on its band (170-200 px) beside a 30 deg arc on the band moved outward.

    The arc's blob overlaps the ball's and scores better, but is wider than the 14 deg
    the landmark may be: it is not taken, and the ball stays found.
    """
    scene = _ball_scene(185.0, 1, bar=True, max_width_deg=14.0)
    found = scene["found"]
    assert found is not None and abs(math.degrees(found.bearing) - 40.0) < 0.5
    assert [c.moved for c in scene["candidates"]] == [0]
    # Without the width limit the arc's blob replaces the ball's, as the better one.
    wide = _ball_scene(185.0, 1, bar=True)
    assert [c.moved for c in wide["candidates"]] == [1]


@pytest.mark.parametrize(("shape", "compact"), [
    ("disc", True), ("disc across the seam", True), ("arc", False), ("radial streak", False)])
def test_compact_landmarks_are_round_on_the_ring(shape: str, compact: bool) -> None:
    """A ball is compact; a goal (wide arc) and a post seen on a ring (radial) are not."""
    camera = CatadioptricCamera(cx=200, cy=200, r_inner=20, r_outer=190)
    mask = np.zeros((400, 400), np.uint8)
    if shape == "disc":
        cv2.circle(mask, (320, 140), 14, 1, -1)
    elif shape == "disc across the seam":  # bearing 180 deg: angles either side of pi
        cv2.circle(mask, (60, 200), 14, 1, -1)
    elif shape == "arc":
        cv2.ellipse(mask, (200, 200), (150, 150), 0.0, 20.0, 60.0, 1, 24)
    else:
        cv2.line(mask, (200, 60), (200, 180), 1, 10)
    assert is_compact(camera, mask.astype(bool)) is compact


def test_old_config_format_still_loads_with_old_behaviour() -> None:
    """A tracker.yaml without the new keys: no own bands, the common settings."""
    config = TrackerConfig.from_yaml(default_config_path())
    assert all(s.is_default for s in config.search)
    assert not any(m.open_saturation for m in config.models)
    data = config.to_dict()
    assert all(set(m) == {"chromaticity", "covariance", "max_distance", "min_brightness",
                          "display_bgr"} for m in data["landmarks"].values())


def test_frame_of_another_size_is_refused() -> None:
    config = _ring_config()
    tracker = BlobTracker(config)
    big = cv2.resize(_image("frame05.jpg"), (1280, 720))
    with pytest.raises(ImageError, match="expects 791x711"):
        tracker.process(big)


def test_annotated_sheet_shows_ring_panorama_and_class_map() -> None:
    config = _ring_config(radii=[250.0, 333.0])
    tracker = BlobTracker(config)
    image = _image("frame05.jpg")
    found = tracker.process(image)
    sheet = annotate_frame(tracker, image, found)
    assert sheet.shape[1] == image.shape[1] and sheet.shape[0] > image.shape[0]
    camera = config.camera
    assert isinstance(camera, CatadioptricCamera)
    # The inner ring is drawn in white, the landmark's band in its colour.
    u, v = int(round(camera.cx)), int(round(camera.cy - camera.r_inner))
    assert (sheet[v - 1:v + 2, u].min(axis=1) >= 220).any()
    v = int(round(camera.cy - 250.0))
    colour = np.array(config.models[0].display_bgr)
    assert (np.abs(sheet[v - 1:v + 2, u].astype(int) - colour).max(axis=1) <= 40).any()


def test_unset_optional_keys_as_a_node_declares_them_load_as_defaults() -> None:
    """Per-landmark keys declared as ROS parameters without a value come back as None."""
    from anglenav_ros.vision.tracker_config import LANDMARK_PARAMETER_KINDS

    unset = {key: None for key in LANDMARK_PARAMETER_KINDS}
    config = _ring_config(**unset)
    assert config.landmark("L1").is_default and not config.models[0].open_saturation
    assert _ring_config(radii=[]).landmark("L1").radii is None


def test_runs_close_gaps_per_row() -> None:
    from anglenav_ros.vision.blobs import find_runs_2d

    on = np.zeros((2, 40), bool)
    on[:, 5:10] = True
    on[:, 14:20] = True  # a 4-column gap
    assert find_runs_2d(on, [3, 4]) == [[(5, 9), (14, 19)], [(5, 19)]]


def test_ids_a_params_file_would_misread_are_quoted(tmp_path) -> None:
    """Ids a params file reads as booleans / numbers (Y, N, on, 7) are written quoted."""
    base = TrackerConfig.from_yaml(default_config_path()).to_dict()
    model = base["landmarks"]["L1"]
    ids = ["Y", "N", "on", "7", "B"]
    base["landmark_ids"] = ids
    base["landmarks"] = {i: dict(model) for i in ids}
    config = TrackerConfig.from_dict(base)
    config.to_yaml(tmp_path / "t.yaml")
    text = (tmp_path / "t.yaml").read_text()
    for ident in ("Y", "N", "on", "7"):
        assert f"- '{ident}'" in text and f"'{ident}':" in text
    assert "- B\n" in text  # a plain id stays plain
    assert TrackerConfig.from_yaml(tmp_path / "t.yaml") == config


def test_a_rim_that_does_not_enclose_the_centre_is_left_out() -> None:
    """Against a bright wall the largest bright area's edge is not the mirror's."""
    from anglenav_ros.vision.ring_calibration import Circle, plausible_rim

    size = (1280, 720)
    mirror = Circle(650.0, 360.0, 380.0, 2000)
    wall = Circle(1306.0, 565.0, 289.0, 1000)  # fitted to a window beside the mirror
    assert plausible_rim(mirror, 643.0, 343.0, size, inner=67.0) is mirror
    assert plausible_rim(wall, 643.0, 343.0, size, inner=67.0) is None
    assert plausible_rim(None, 643.0, 343.0, size) is None
    # Without the rim the ring is bounded by the image.
    _, outer = auto_radii(size, 643.0, 343.0, None, None)
    assert outer == pytest.approx(343.0 - 2.0)
