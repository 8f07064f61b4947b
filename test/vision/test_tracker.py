"""Tracker core: colour models, band detection, sub-pixel bearing, confidence, tracking."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tracker_scenes import (
    CAMERA,
    Bar,
    Effects,
    angle_error,
    approach_frames,
    lab_config,
    landmark_bars,
    render_bars,
)

from anglenav_ros.common.errors import ConfigError, ImageError
from anglenav_ros.vision.blobs import BandDetector, DetectionSettings, find_runs
from anglenav_ros.vision.camera import CylindricalCamera
from anglenav_ros.vision.colour import (
    ColourClassifier,
    ColourModel,
    chromaticity,
    learn_colour_model,
)
from anglenav_ros.vision.synthetic_panorama import LAB_BGR
from anglenav_ros.vision.tracker import BlobTracker, TrackerConfig, default_config_path

DEG = math.pi / 180


def test_chromaticity_ignores_brightness() -> None:
    pixel = np.array([40.0, 30.0, 200.0])
    assert np.allclose(chromaticity(pixel), chromaticity(0.6 * pixel))
    assert np.allclose(chromaticity([0, 0, 0]), [1 / 3, 1 / 3])


def test_classifier_table_agrees_with_the_models() -> None:
    config = lab_config()
    classifier = ColourClassifier(config.models)
    rng = np.random.default_rng(2)
    pixels = rng.integers(0, 256, (5000, 3)).astype(np.uint8)
    pixels[:300] = np.clip(np.array(LAB_BGR["L1"]) * rng.uniform(0.7, 1.3, (300, 1)), 0, 255)
    labels = classifier.classify(pixels)
    centres = (pixels >> 2).astype(float) * 4 + 1.5  # the table's bin centres
    distances = np.stack([m.distance(centres) for m in config.models])
    bright = centres.max(axis=1) >= 25
    inside = (distances <= 3.0) & bright
    expected = np.where(inside.any(axis=0), np.argmin(np.where(inside, distances, np.inf),
                                                      axis=0) + 1, 0)
    np.testing.assert_array_equal(labels, expected)
    assert np.all(labels[:300] == 1)  # +-30 % brightness stays red


def test_colour_model_validation() -> None:
    with pytest.raises(ConfigError, match="positive definite"):
        ColourModel("L1", (0.7, 0.1), (1e-3, 2e-3, 1e-3))
    with pytest.raises(ConfigError, match="chromaticity"):
        ColourModel("L1", (0.9, 0.5), (1e-3, 0.0, 1e-3))
    with pytest.raises(ConfigError, match="only 0 pixels"):
        learn_colour_model("L1", np.zeros((50, 3)))
    with pytest.raises(ConfigError, match="unknown key"):
        ColourModel.from_dict("L1", {"chromaticity": [0.7, 0.1], "covariance": [1, 0, 1],
                                     "hue": 3})


def test_find_runs_wraps_and_cleans() -> None:
    on = np.zeros(20, bool)
    on[[0, 1, 2, 18, 19]] = True
    on[[8, 10, 11]] = True
    assert sorted(find_runs(on, max_gap=1, min_length=2)) == [(8, 11), (18, 22)]
    assert find_runs(on, max_gap=0, min_length=3) == [(18, 22)]
    assert find_runs(np.ones(8, bool)) == [] and find_runs(np.zeros(8, bool)) == []


@pytest.mark.parametrize("bearing", [0.0, 1.0, -2.0, math.pi, -math.pi + 0.002,
                                     math.pi - 0.002, 179.9 * DEG, -179.95 * DEG])
@pytest.mark.parametrize("direction", [1, -1])
def test_subpixel_bearing_both_seam_sides(bearing: float, direction: int) -> None:
    camera = CylindricalCamera(1024, 256, direction=direction, offset=0.3 * (direction < 0))
    config = lab_config(camera)
    bearings = {"L1": bearing, "L2": bearing + 2.0, "L3": bearing - 2.1}
    image, truth = render_bars(camera, landmark_bars(bearings, {"L1": 3.0, "L2": 6.0,
                                                                "L3": 9.5}, camera))
    found = BlobTracker(config).process(image)
    for ident, t in truth.items():
        # within 1/6 px (0.06 deg), even where a dark door edge touches the landmark
        assert angle_error(found[ident].bearing, t.bearing) < 0.06 * DEG, ident
        assert 0.8 < found[ident].confidence <= 1.0


def test_accuracy_and_robustness_over_random_scenes() -> None:
    """+-30 % brightness, white balance, noise, blur and JPEG: median and p99 errors."""
    config = lab_config()
    rng = np.random.default_rng(11)
    errors = []
    for trial in range(40):
        bearings = {i: rng.uniform(-math.pi, math.pi) for i in LAB_BGR}
        distances = {i: rng.uniform(1.0, 10.0) for i in LAB_BGR}
        effects = Effects(brightness=rng.uniform(0.7, 1.3),
                          white_balance=tuple(rng.uniform(0.9, 1.1, 3)),
                          noise_sigma=rng.uniform(0, 4), motion_blur_px=int(rng.integers(0, 4)),
                          jpeg_quality=int(rng.integers(60, 96)))
        image, truth = render_bars(CAMERA, landmark_bars(bearings, distances), effects, trial)
        found = BlobTracker(config).process(image)
        for ident, t in truth.items():
            if t.visible_fraction >= 0.99:
                assert ident in found, (trial, ident)
                errors.append(angle_error(found[ident].bearing, t.bearing) / DEG)
    assert np.median(errors) <= 0.05
    assert np.percentile(errors, 99) <= 0.3


def test_confidence_falls_with_noise_and_occlusion() -> None:
    config = lab_config()
    bars = landmark_bars({"L1": 0.5, "L2": 2.0, "L3": -1.5}, {"L1": 3, "L2": 4, "L3": 5})
    clean, _ = render_bars(CAMERA, bars)
    noisy, _ = render_bars(CAMERA, bars, Effects(noise_sigma=25.0), seed=3)
    c_clean = BlobTracker(config).process(clean)["L1"].confidence
    c_noisy = BlobTracker(config).process(noisy).get("L1")
    assert c_clean > 0.9
    assert c_noisy is None or c_noisy.confidence < c_clean


def _sequence(config: TrackerConfig, frames: list[list[Bar]]) -> list[dict]:
    tracker = BlobTracker(config)
    return [tracker.process(render_bars(CAMERA, bars, seed=k)[0], stamp=0.1 * k)
            for k, bars in enumerate(frames)]


def test_occlusion_reports_missing_then_recaptures() -> None:
    """A person (grey bar, nearer) walks over L2: missing while hidden, found again after."""
    config = lab_config()
    frames = []
    for k in range(40):
        bars = landmark_bars({"L1": 0.8 + 0.004 * k, "L2": -0.4 + 0.004 * k, "L3": 2.5},
                             {"L1": 4.0, "L2": 5.0, "L3": 3.0})
        person = Bar("person", -0.4 + 0.004 * k + (k - 20) * 0.012, 0.12, 40, 250,
                     (60, 80, 110), depth=2.0, shading=0.2)
        frames.append([*bars, person])
    rendered = [render_bars(CAMERA, bars, seed=k) for k, bars in enumerate(frames)]
    truths = [truth for _, truth in rendered]
    tracker = BlobTracker(config)
    results = [tracker.process(image, stamp=0.1 * k) for k, (image, _) in enumerate(rendered)]
    hidden = [k for k, t in enumerate(truths) if t["L2"].visible_fraction == 0.0]
    assert hidden, "the person must hide L2 completely in some frames"
    for k, (found, truth) in enumerate(zip(results, truths)):
        if truth["L2"].visible_fraction == 0.0:
            assert "L2" not in found, k  # never a bearing for a fully hidden landmark
        elif truth["L2"].visible_fraction >= 0.5:
            assert "L2" in found, k
        assert "L1" in found and "L3" in found
    after = hidden[-1] + 1
    while truths[after]["L2"].visible_fraction < 0.5:
        after += 1
    assert results[after]["L2"].recaptured or results[after - 1].get("L2") is not None
    assert angle_error(results[-1]["L2"].bearing, truths[-1]["L2"].bearing) < 0.05 * DEG


def _track_l2(frames: list[list[Bar]]) -> list[tuple[float, float | None]]:
    """(visible fraction, bearing error in deg or None when missing) of L2 per frame."""
    tracker = BlobTracker(lab_config())
    out = []
    for k, bars in enumerate(frames):
        image, truth = render_bars(CAMERA, bars, seed=k)
        found = tracker.process(image, stamp=0.1 * k)
        t = truth["L2"]
        error = angle_error(found["L2"].bearing, t.bearing) / DEG if "L2" in found else None
        out.append((t.visible_fraction, error))
    return out


@pytest.mark.parametrize("start,end", [(5.0, 2.5), (2.5, 5.0)])
@pytest.mark.parametrize("sweep", [0.015, -0.015])
def test_partly_hidden_landmark_centred_while_its_width_changes(start: float, end: float,
                                                                sweep: float) -> None:
    """A person walks over L2 while the robot drives at it or away (width x2 or x0.5).

    The visible part is centred from the landmark's own edge and a width predicted with
    its rate of change (from either side of the occluder, going in and coming out), not
    from the width it had when last fully seen.
    """
    results = _track_l2(approach_frames(40, start, end, sweep))
    partly = [error for visible, error in results if 0.5 <= visible < 0.99]
    assert len(partly) >= 4
    for visible, error in results:
        if visible == 0.0:
            assert error is None  # never a bearing for a hidden landmark
        elif visible >= 0.5:
            assert error is not None
    assert max(partly) < 0.3, partly  # deg; the blob's own centre is off by up to 1.5


def test_width_that_stops_growing_is_not_taken_for_an_occlusion() -> None:
    """Driving at L2, then stopping: the width's rate of change ends at once.

    The blob, narrower than the width extrapolated at the old rate, shrinks about its
    predicted centre: it is clean, the width filter follows it and every bearing stays
    the blob's own.
    """
    moving = approach_frames(20, 4.0, 1.6, rate=0.0)
    frames = moving + [moving[-1]] * 20
    errors = [error for _, error in _track_l2(frames)]
    assert None not in errors
    assert max(errors) < 0.05, errors  # type: ignore[type-var]


@pytest.mark.parametrize("hidden", [5, 20])
def test_landmark_reappearing_after_a_stop_is_tracked_at_once(hidden: int) -> None:
    """A landmark that reappears at its last width after a stop is tracked at once.

    Driving at L2 (3 m to 1.2 m, width x2.5), then it is hidden for some frames and seen
    again unchanged: a missing landmark stops the robot, so its width stopped growing.
    The blob at its last clean width is clean, not partly hidden against a width
    extrapolated across the gap; the width filter takes it (and no rate) and L2 is
    tracked in every frame after, at its own centre.
    """
    moving = approach_frames(20, 3.0, 1.2)
    last = moving[-1]
    l2 = next(bar for bar in last if bar.ident == "L2")
    wall = Bar("person", l2.bearing, 0.6, 0, CAMERA.height, (60, 80, 110), depth=0.5,
               shading=0.2)
    frames = moving + [[*last, wall]] * hidden + [last] * 50
    results = _track_l2(frames)
    back = 20 + hidden
    assert all(visible == 0.0 and error is None for visible, error in results[20:back])
    after = [error for _, error in results[back:]]
    assert None not in after, [k + back for k, e in enumerate(after) if e is None]
    assert max(after) < 0.05, after  # type: ignore[type-var]


def test_distractor_of_similar_hue_is_rejected() -> None:
    """While L1 is hidden, an orange-red pillar elsewhere must not be reported as L1."""
    config = lab_config()
    frames = []
    for k in range(30):
        bars = landmark_bars({"L1": 1.0, "L2": -0.5, "L3": 2.5}, {"L1": 4.0, "L2": 5, "L3": 3})
        # From frame 5 on, a red pillar as tall and wide as L1 stands elsewhere.
        distractor = Bar("D", -2.2, 0.07, 60, 200, (50, 45, 190), depth=4.5)
        frames.append([*bars, distractor] if k >= 5 else bars)
        if 10 <= k < 20:  # L1 hidden behind a near grey panel
            frames[-1].append(Bar("panel", 1.0, 0.3, 0, 256, (120, 120, 120), depth=1.0))
    results = _sequence(config, frames)
    for k, found in enumerate(results):
        if 10 <= k < 20:
            assert "L1" not in found, k
        else:
            assert angle_error(found["L1"].bearing, 1.0) < 0.05 * DEG, k


def test_cold_start_with_two_equal_candidates_reports_missing() -> None:
    config = lab_config()
    bars = landmark_bars({"L1": 1.0, "L2": -0.5, "L3": 2.5}, {"L1": 4.0, "L2": 5, "L3": 3})
    twin = bars[0]
    bar_like = Bar("L1b", -2.0, twin.width, twin.top, twin.bottom, twin.bgr, depth=4.0)
    image, _ = render_bars(CAMERA, [*bars, bar_like])
    found = BlobTracker(config).process(image)
    assert "L1" not in found and "L2" in found and "L3" in found


def test_short_blob_below_the_horizon_is_not_a_landmark() -> None:
    """A red box on the floor (does not reach the camera height) never becomes L1."""
    config = lab_config()
    box = Bar("box", 0.3, 0.2, 150, 200, LAB_BGR["L1"], depth=2.0)
    image, _ = render_bars(CAMERA, [box, *landmark_bars({"L2": -0.5, "L3": 2.5},
                                                         {"L2": 5, "L3": 3})])
    assert "L1" not in BlobTracker(config).process(image)


def test_bad_image_raises_and_keeps_tracks() -> None:
    tracker = BlobTracker(lab_config())
    with pytest.raises(ImageError, match="expects 1024x256"):
        tracker.process(np.zeros((128, 512, 3), np.uint8))
    with pytest.raises(ImageError, match="uint8"):
        tracker.process(np.zeros((256, 1024), np.float32))


def test_packaged_config_round_trips(tmp_path) -> None:
    config = TrackerConfig.from_yaml(default_config_path())
    assert config.landmark_ids == ("L1", "L2", "L3")
    path = tmp_path / "t.yaml"
    config.to_yaml(path)
    again = TrackerConfig.from_yaml(path)
    assert again.to_dict() == config.to_dict()
    path.write_text("/tracker:\n  ros__parameters:\n    landmark_ids: [L1, L9]\n")
    with pytest.raises(ConfigError, match=r"no colour model for \['L1', 'L9'\]"):
        TrackerConfig.from_yaml(path)
    path.write_text("/other:\n  ros__parameters: {}\n")
    with pytest.raises(ConfigError, match="no parameters for node '/tracker'"):
        TrackerConfig.from_yaml(path)


def test_lab_render_accuracy() -> None:
    """On the simulator's lab panoramas (default camera effects), with the packaged config."""
    from anglenav_ros.sim.render import Renderer
    from anglenav_ros.sim.world import load_lab_world

    world = load_lab_world()
    renderer = Renderer(world, CAMERA, seed=4)
    tracker = BlobTracker(TrackerConfig.from_yaml(default_config_path()))
    rng = np.random.default_rng(8)
    errors, visible, found_count = [], 0, 0
    while visible < 60:
        x, y, yaw = rng.uniform(0.5, 11.5), rng.uniform(0.5, 7.5), rng.uniform(-3, 3)
        if world.collides(x, y):
            continue
        frame = renderer.render(x, y, yaw)
        tracker.reset()
        found = tracker.process(frame.image)
        for ident, t in frame.truth.items():
            if t.visible_fraction == 0.0:
                assert ident not in found
            if t.visible_fraction >= 0.99:
                visible += 1
                found_count += ident in found
                if ident in found:
                    errors.append(angle_error(found[ident].bearing, t.bearing) / DEG)
    assert found_count == visible
    assert np.median(errors) <= 0.05 and np.percentile(errors, 99) <= 0.3


@pytest.mark.parametrize("direction,offset", [(1, 0.0), (-1, 0.0), (1, 2.0), (-1, -1.0)])
def test_catadioptric_ring_both_seam_sides(direction: int, offset: float) -> None:
    """Ring images from the simulator: a landmark straddling bearing +-pi is right too."""
    from dataclasses import replace

    from anglenav_ros.sim.render import Effects as RenderEffects
    from anglenav_ros.sim.render import Renderer
    from anglenav_ros.sim.world import load_lab_world
    from anglenav_ros.vision.camera import CatadioptricCamera

    ring = CatadioptricCamera(cx=240, cy=240, r_inner=60, r_outer=230, direction=direction,
                              offset=offset, image_width=480, image_height=480)
    renderer = Renderer(load_lab_world(), ring, effects=RenderEffects(noise_sigma=2.0), seed=1)
    tracker = BlobTracker(replace(TrackerConfig.from_yaml(default_config_path()), camera=ring))
    x, y = 6.0, 1.2
    for target in (math.pi - 0.001, -math.pi + 0.004, 0.6):
        # Turn so that L3 (straight ahead of C at yaw pi/2) appears at bearing `target`.
        frame = renderer.render(x, y, math.pi / 2 - target)
        assert angle_error(frame.truth["L3"].bearing, target) < 1e-6
        tracker.reset()
        found = tracker.process(frame.image)
        assert set(found) == {"L1", "L2", "L3"}
        for ident, t in frame.truth.items():
            assert angle_error(found[ident].bearing, t.bearing) < 0.1 * DEG, (target, ident)


def test_lab_render_brightness_and_white_balance() -> None:
    """+-30 % brightness and per-channel white-balance gains on the simulator's frames."""
    from anglenav_ros.sim.render import Renderer
    from anglenav_ros.sim.world import load_lab_world

    renderer = Renderer(load_lab_world(), CAMERA, seed=6)
    tracker = BlobTracker(TrackerConfig.from_yaml(default_config_path()))
    frame = renderer.render(2.5, 6.5, -0.8)
    for gains in ((0.7, 0.7, 0.7), (1.3, 1.3, 1.3), (1.15, 1.0, 0.85), (0.85, 1.0, 1.15),
                  (1.0, 1.12, 0.9)):
        image = np.clip(frame.image * np.asarray(gains), 0, 255).astype(np.uint8)
        tracker.reset()
        found = tracker.process(image)
        for ident, t in frame.truth.items():
            assert ident in found, (gains, ident)
            assert angle_error(found[ident].bearing, t.bearing) < 0.1 * DEG, (gains, ident)


def _runs_brute_force(on: list[bool], max_gap: int, min_length: int) -> set[tuple[int, int]]:
    """Circular runs by walking the circle from a False entry (the slow, obvious way)."""
    n = len(on)
    if all(on) or not any(on):
        return set()
    start = on.index(False)
    order = [(start + i) % n for i in range(n)]
    runs: list[list[int]] = []  # in unwrapped positions along `order`
    for pos, idx in enumerate(order):
        if on[idx]:
            if runs and pos - runs[-1][1] - 1 <= max_gap:
                runs[-1][1] = pos
            elif not runs or runs[-1][1] != pos - 1:
                runs.append([pos, pos])
            else:
                runs[-1][1] = pos
    out = set()
    for a, b in runs:
        if b - a + 1 >= min_length:
            s = order[a]
            out.add((s, s + b - a))
    return out


@settings(max_examples=300, deadline=None)
@given(st.lists(st.booleans(), min_size=3, max_size=40), st.integers(1, 4))
def test_find_runs_matches_brute_force(on: list[bool], min_length: int) -> None:
    """Without gap closing (covered above), runs equal a walk round the circle."""
    got = set(find_runs(np.array(on), 0, min_length))
    assert got == _runs_brute_force(on, 0, min_length)


def test_band_offset_finds_panels_above_the_camera() -> None:
    """Wall panels mounted above the camera miss the horizon band unless it is moved."""
    from dataclasses import replace

    config = lab_config()
    panels = [Bar(i, b, 0.06, 40, 90, LAB_BGR[i], depth=3.0)
              for i, b in (("L1", 0.4), ("L2", -1.3), ("L3", 2.2))]
    image, truth = render_bars(CAMERA, panels)
    assert BlobTracker(config).process(image) == {}
    raised = replace(config, detection=replace(config.detection, band_offset=-0.25))
    found = BlobTracker(raised).process(image)
    for ident, t in truth.items():
        assert angle_error(found[ident].bearing, t.bearing) < 0.05 * DEG


_FAR_COLOUR = (200, 80, 30)  # BGR of the one landmark colour of the far-end scenes


def _far_panorama() -> np.ndarray:
    """A 512 x 64 panorama of field green, for the far-end scenes to paint on."""
    return np.full((64, 512, 3), (40, 160, 60), np.uint8)


def _far_detector(band: tuple[float, float], far: tuple[float, float] | None = None,
                  **kw: float) -> BandDetector:
    """A detector of one landmark colour on ``band`` (32 rows, vote 0.4), far end ``far``."""
    camera = CylindricalCamera(512, 64, 0.0, 1)
    classifier = ColourClassifier([learn_colour_model(
        "B", np.tile([list(map(float, _FAR_COLOUR))], (50, 1)))])
    settings = DetectionSettings(band_rows=32, min_aspect=0.0)
    if far is None:
        return BandDetector(camera, classifier, settings, [band], [0.4])
    return BandDetector(camera, classifier, settings, [band], [0.4], far_bands=[far],
                        **{"far_vote": 0.4, **kw})


def _far_scene(thin_rows: int) -> tuple[BandDetector, BandDetector, np.ndarray]:
    """A landmark band over rows 0-60 and a panorama with two blobs of its colour.

    Columns 100-139: a thin strip on the band's far end (rows 0 to ``thin_rows``);
    columns 300-339: a thick blob (rows 0-40).  Detectors without and with a far end
    (rows 0-12).
    """
    panorama = _far_panorama()
    panorama[0:thin_rows + 1, 100:140] = _FAR_COLOUR
    panorama[0:41, 300:340] = _FAR_COLOUR
    return _far_detector((0.0, 60.0)), _far_detector((0.0, 60.0), (0.0, 12.0)), panorama


def test_a_landmark_farther_than_labelled_is_found_on_its_far_end() -> None:
    """A ring landmark seen far is a thin strip at the band's rim end (docs/camera_setup.md).

    It gives 5 of the band's 32 rows, short of its vote (13), but 5 of the far end's 7;
    the thick blob is found once, as a band run, not again on the far end.
    """
    plain, far, panorama = _far_scene(thin_rows=8)
    assert [(c.start, c.far) for c in plain.detect(panorama)] == [(300, False)]
    found = sorted(far.detect(panorama), key=lambda c: c.start)
    assert [(c.start, c.end, c.far) for c in found] == [(100, 139, True), (300, 339, False)]
    strip = found[0]
    assert strip.vote == pytest.approx(5 / 7) and strip.edge_support == pytest.approx(5 / 7)
    # The far end's rows (drawn on the debug sheet): the band's rows inside rows 0-12.
    assert far.far_end_rows(1).tolist() == [0, 2, 4, 6, 8, 10, 12]
    assert plain.far_end_rows(1).size == 0
    assert abs(strip.left - 100.0) < 0.05 and abs(strip.right - 140.0) < 0.05


def test_the_far_end_still_needs_its_vote() -> None:
    """One or two rows of the colour at the rim (a reflection, a cable) are not a landmark.

    Of the far end's 7 rows, 1 (rows 0-1 coloured) is short of its vote (3); a far end
    of 2 rows needs both, never 1; one of a single row is no far end at all.
    """
    _, far, panorama = _far_scene(thin_rows=1)
    assert [c.start for c in far.detect(panorama)] == [300]
    two = _far_detector((0.0, 60.0), (0.0, 2.0))
    assert two.far_end_rows(1).tolist() == [0, 2]
    assert [c.start for c in two.detect(panorama)] == [300]  # row 0 alone: 1 of 2
    panorama[0:3, 100:140] = _FAR_COLOUR
    assert [(c.start, c.far) for c in sorted(two.detect(panorama), key=lambda c: c.start)] \
        == [(100, True), (300, False)]
    one = _far_detector((0.0, 60.0), (0.0, 0.5))
    assert one.far_labels == [] and one.far_end_rows(1).size == 0
    with pytest.raises(ConfigError, match="far_vote"):
        _far_detector((0.0, 60.0), (0.0, 12.0), far_vote=0.0)


def test_a_far_run_replaces_the_sliver_of_it_the_band_found() -> None:
    """A far goal whose middle columns are just thick enough for the band's vote.

    The band finds only those 10 columns; the far end finds the whole 60-column strip,
    which holds them and is more than 3 times as wide, and replaces them.
    """
    panorama = _far_panorama()
    panorama[0:9, 100:160] = _FAR_COLOUR
    panorama[0:41, 125:135] = _FAR_COLOUR
    plain = _far_detector((0.0, 60.0))
    assert [(c.start, c.end) for c in plain.detect(panorama)] == [(125, 134)]
    far = _far_detector((0.0, 60.0), (0.0, 12.0))
    assert [(c.start, c.end, c.far) for c in far.detect(panorama)] == [(100, 159, True)]
    narrow = _far_detector((0.0, 60.0), (0.0, 12.0), far_replace=7.0)
    assert [(c.start, c.far) for c in narrow.detect(panorama)] == [(125, False)]


def test_a_far_end_reaches_past_the_band_towards_the_rim() -> None:
    """A tilted mirror moves a landmark past its band's rim side: the far end looks there."""
    panorama = _far_panorama()
    panorama[8:21, 100:140] = _FAR_COLOUR  # rows 8-20: the band starts at row 20
    inside = _far_detector((20.0, 60.0), (20.0, 26.0))
    assert inside.detect(panorama) == []
    reaching = _far_detector((20.0, 60.0), (14.0, 26.0))
    # The band's rows 20-26 and, past its top, 19, 17, 16, 15 (its spacing continued).
    assert reaching.far_end_rows(1).tolist() == [15, 16, 17, 19, 20, 21, 23, 24, 25, 26]
    found = reaching.detect(panorama)
    assert [(c.start, c.end, c.far) for c in found] == [(100, 139, True)]
    assert found[0].vote == pytest.approx(0.5)  # rows 15-20 of the 10: 5
    # A far end wholly above the band holds no row of the band's top or below.
    above = _far_detector((20.0, 60.0), (8.0, 16.0))
    assert above.far_end_rows(1).tolist() == [8, 10, 11, 12, 14, 15, 16]  # 20 - 1.29 j


def test_a_far_run_across_the_seam_replaces_the_band_sliver_there() -> None:
    """The panorama is circular: a far goal across its seam is one run, one candidate."""
    panorama = _far_panorama()
    panorama[0:9, 480:512] = panorama[0:9, 0:30] = _FAR_COLOUR  # columns 480-541
    panorama[0:41, 505:512] = panorama[0:41, 0:4] = _FAR_COLOUR  # the band's 11
    far = _far_detector((0.0, 60.0), (0.0, 12.0))
    found = far.detect(panorama)
    assert [(c.start, c.end, c.far) for c in found] == [(480, 541, True)]
    assert abs(found[0].left - 480.0) < 0.05 and abs(found[0].right - 542.0) < 0.05
