"""Renderer: ground truth consistent with geometry, anti-aliasing, effects, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.sim.render import Effects, Renderer
from anglenav_ros.sim.world import Cylinder, World, load_lab_world
from anglenav_ros.vision.camera import CatadioptricCamera, CylindricalCamera

CHANNEL = {"L1": 2, "L2": 1, "L3": 0}  # red, green, blue landmarks: dominant BGR channel


@pytest.fixture(scope="module")
def lab() -> World:
    return load_lab_world()


@pytest.fixture(scope="module")
def ideal(lab: World) -> Renderer:
    return Renderer(lab, effects=Effects.none(), seed=0)


def chroma(image: np.ndarray, channel: int) -> np.ndarray:
    """How much one channel dominates the other two, per pixel."""
    img = image.astype(float)
    others = np.delete(img, channel, axis=2).max(axis=2)
    return img[..., channel] - others


def centre_column(image: np.ndarray, channel: int, around: float) -> float:
    """Sub-pixel centre column of a landmark on the horizon rows (wrap-safe around ``around``)."""
    h, w = image.shape[:2]
    rows = chroma(image[h // 2 - 2:h // 2 + 2], channel).mean(axis=0)
    peak = rows.max()
    mask = rows > 0.5 * peak
    cols = np.nonzero(mask)[0].astype(float)
    cols = around + (cols - around + w / 2) % w - w / 2  # unwrap next to the expected column
    return float(cols.mean())


POSES = [(6.0, 1.2, 0.0), (2.0, 2.0, 1.0), (10.0, 2.0, -2.5), (2.5, 6.5, 3.1),
         (6.0, 4.3, 0.4), (6.0, 5.8, -1.2), (11.0, 7.5, 2.0), (1.0, 0.7, -0.3)]


@pytest.mark.parametrize("pose", POSES)
def test_rendered_centre_column_equals_true_bearing(lab: World, ideal: Renderer,
                                                    pose: tuple[float, float, float]) -> None:
    camera = CylindricalCamera(1024, 256)
    frame = ideal.render(*pose)
    expected = lab.true_bearings(*pose)
    for ident, truth in frame.truth.items():
        assert truth.bearing == pytest.approx(expected[ident], abs=1e-9)
        col = float(camera.column_of_bearing(truth.bearing))
        measured = centre_column(frame.image, CHANNEL[ident], col)
        assert abs(measured - col) <= 1.0, (ident, pose, measured, col)


def test_centre_is_subpixel_with_anti_aliasing(lab: World, ideal: Renderer) -> None:
    """Chroma-weighted centroid tracks the bearing far better than a pixel (anti-aliasing)."""
    camera = CylindricalCamera(1024, 256)
    errors = []
    for yaw in np.linspace(0.0, 0.02, 9):  # sweep the landmark across one column
        frame = ideal.render(6.0, 1.2, float(yaw))
        truth = frame.truth["L3"]
        col = float(camera.column_of_bearing(truth.bearing))
        h = frame.image.shape[0]
        weights = np.clip(chroma(frame.image[h // 2 - 2:h // 2 + 2], 0).mean(axis=0), 0, None)
        cols = np.arange(weights.size, dtype=float)
        near = np.abs(cols - col) < 40
        errors.append(float((weights[near] * cols[near]).sum() / weights[near].sum()) - col)
    assert max(abs(e) for e in errors) < 0.25, errors


def test_apparent_size_shrinks_with_distance(lab: World, ideal: Renderer) -> None:
    near = ideal.render(6.0, 2.0, math.pi / 2)
    far = ideal.render(6.0, 0.6, math.pi / 2)
    assert near.truth["L3"].angular_radius > 2 * far.truth["L3"].angular_radius
    width = [(chroma(f.image[126:130], 0).mean(axis=0) > 40).sum() for f in (near, far)]
    assert width[0] > 2 * width[1] > 0
    assert width[0] == pytest.approx(2 * near.truth["L3"].angular_radius * 1024 / (2 * math.pi),
                                     abs=2)


def test_visible_fraction_occlusion_and_clipping(lab: World, ideal: Renderer) -> None:
    # camera on the line L1 -> L3, beyond L3: the nearer L3 hides most of L1
    x, y = 6.0 + 1.5 * 0.5, 3.0 - 2.0 * 0.5  # on the line L1 -> L3, beyond L3
    frame = ideal.render(x, y, 0.0)
    assert frame.truth["L3"].visible_fraction > 0.6
    assert frame.truth["L1"].visible_fraction < 0.2
    assert frame.truth["L2"].visible_fraction == pytest.approx(1.0)
    # right next to L3: its top and bottom leave the vertical field of view
    close = ideal.render(6.0, 2.6, 0.0)
    assert 0.0 < close.truth["L3"].visible_fraction < 0.8


def test_occluder_person_hides_a_landmark_and_moves() -> None:
    busy = load_lab_world("lab_busy")
    renderer = Renderer(busy, effects=Effects.none())
    fractions = [renderer.render(6.0, 2.0, 1.57, t).truth["L1"].visible_fraction
                 for t in np.arange(0.0, 12.0, 0.5)]
    assert min(fractions) < 0.5 and max(fractions) == pytest.approx(1.0)


def test_seeded_effects_are_deterministic(lab: World) -> None:
    a = Renderer(lab, seed=5).render(3.0, 3.0, 0.3, t=1.0).image
    b = Renderer(lab, seed=5).render(3.0, 3.0, 0.3, t=1.0).image
    c = Renderer(lab, seed=6).render(3.0, 3.0, 0.3, t=1.0).image
    np.testing.assert_array_equal(a, b)
    assert np.abs(a.astype(int) - c.astype(int)).max() > 0


def test_effects_change_the_image_but_keep_the_landmarks(lab: World, ideal: Renderer) -> None:
    clean = ideal.render(6.0, 1.2, 0.0).image
    noisy = Renderer(lab, effects=Effects(noise_sigma=4.0, blur_sigma=1.0, jpeg_quality=80,
                                          exposure_amplitude=0.2, exposure_period=4.0),
                     seed=1).render(6.0, 1.2, 0.0, t=1.0).image
    diff = noisy.astype(float) - clean.astype(float)
    assert 2.0 < diff.std() < 40.0
    assert diff.mean() > 5.0  # exposure gain 1.2 at t = period / 4
    camera = CylindricalCamera(1024, 256)
    col = float(camera.column_of_bearing(lab.true_bearings(6.0, 1.2, 0.0)["L3"]))
    assert abs(centre_column(noisy, 0, col) - col) <= 1.0


def test_image_format_and_camera_offset(lab: World) -> None:
    frame = Renderer(lab, CylindricalCamera(512, 128, offset=0.5, direction=-1),
                     effects=Effects.none()).render(6.0, 1.2, 0.0)
    assert frame.image.shape == (128, 512, 3) and frame.image.dtype == np.uint8
    camera = CylindricalCamera(512, 128, offset=0.5, direction=-1)
    col = float(camera.column_of_bearing(frame.truth["L3"].bearing))
    assert abs(centre_column(frame.image, 0, col) - col) <= 1.0


def test_catadioptric_ring_image(lab: World) -> None:
    camera = CatadioptricCamera(cx=200.0, cy=200.0, r_inner=50.0, r_outer=190.0,
                                image_width=400, image_height=400)
    frame = Renderer(lab, camera, effects=Effects.none()).render(6.0, 1.2, 0.7)
    assert frame.image.shape == (400, 400, 3)
    assert frame.image[200, 200].max() == 0 and frame.image[2, 2].max() == 0  # hole, corner
    # the blue landmark sits at its bearing about the ring centre
    bearing = frame.truth["L3"].bearing
    u, v = camera.pixel_of(bearing, 120.0)
    b, g, r = frame.image[int(round(float(v))), int(round(float(u)))].astype(int)
    assert b > g + 40 and b > r + 40
    # and the tracker's own unwrap puts it at the right panorama column
    pano, pano_camera = camera.to_panorama(frame.image)
    col = float(pano_camera.column_of_bearing(bearing))
    assert abs(centre_column(pano[:100], 0, col) - col) <= 1.5


def test_bad_inputs_are_rejected(lab: World) -> None:
    with pytest.raises(ConfigError, match="noise_sigma"):
        Effects(noise_sigma=-1.0)
    with pytest.raises(ConfigError, match="jpeg_quality"):
        Effects(jpeg_quality=101)
    with pytest.raises(ConfigError, match="unknown keys"):
        Effects.from_dict({"nosie": 1})
    with pytest.raises(ValueError, match="yaw"):
        Renderer(lab).render(1.0, 1.0, float("nan"))
    with pytest.raises(ConfigError, match="background_scale"):
        Renderer(lab, background_scale=3)


def test_any_landmark_layout_and_count() -> None:
    world = World.from_dict({
        "room": {"x_max": 6.0, "y_max": 5.0},
        "landmarks": [{"id": f"P{i}", "colour": c, "x": 1.0 + i, "y": 1.0 + (i % 2) * 3.0}
                      for i, c in enumerate(["red", "green", "blue", "yellow"])],
    })
    frame = Renderer(world, effects=Effects.none()).render(3.0, 2.5, 0.0)
    assert set(frame.truth) == {"P0", "P1", "P2", "P3"}
    for ident, truth in frame.truth.items():
        assert truth.visible_fraction > 0.5, ident
    assert isinstance(world.landmarks[0], Cylinder)


def test_blur_near_cylinders_equals_a_full_blur_there(lab: World) -> None:
    renderer = Renderer(lab, effects=Effects(blur_sigma=0.8, noise_sigma=0.0,
                                             exposure_amplitude=0.0, exposure_jitter=0.0))
    for pose in ((6.0, 1.2, 0.0), (6.0, 4.3, math.pi), (11.5, 4.0, 0.05)):  # seam crossings
        clean, _ = renderer.render_clean(*pose)
        painted = renderer._painted.copy()
        assert painted.any()
        full = renderer._blur_all(clean.copy(), 0.8)
        partial = renderer._blur_painted(clean.copy(), 0.8)
        np.testing.assert_array_equal(partial[:, painted], full[:, painted])
        near = painted.copy()
        for k in range(1, 4):
            near |= np.roll(painted, k) | np.roll(painted, -k)
        np.testing.assert_array_equal(partial[:, ~near], clean[:, ~near])  # background kept
