"""Camera models: column/pixel <-> bearing, both seam sides, both directions, config."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anglenav_ros.common.errors import ConfigError, ImageError
from anglenav_ros.vision.camera import (
    CatadioptricCamera,
    CylindricalCamera,
    camera_from_config,
    circular_mean,
)


def test_cylindrical_follows_design_md() -> None:
    cam = CylindricalCamera(1024, 256)
    # bearing of column u is pi - 2 pi (u + 0.5) / W
    for u in (0, 100, 511.5, 700.25, 1023):
        assert cam.bearing_of_column(u) == pytest.approx(
            math.atan2(math.sin(math.pi - 2 * math.pi * (u + 0.5) / 1024),
                       math.cos(math.pi - 2 * math.pi * (u + 0.5) / 1024)))
    assert cam.bearing_of_column(511.5) == pytest.approx(0.0, abs=1e-12)  # forward = centre
    assert cam.bearing_of_column(255.5) == pytest.approx(math.pi / 2)  # left half: positive
    assert cam.horizon_row == pytest.approx(127.5)


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("offset", [0.0, 0.7, -2.5])
def test_cylindrical_round_trip_both_seam_sides(direction: int, offset: float) -> None:
    cam = CylindricalCamera(1024, 256, offset=offset, direction=direction)
    for bearing in (math.pi, -math.pi + 1e-6, math.pi - 1e-6, 0.0, 1.0, -1.0, 3.1):
        u = cam.column_of_bearing(bearing)
        assert -0.5 <= u < 1023.5
        back = cam.bearing_of_column(u)
        assert math.remainder(back - bearing, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    # Bearings stay in (-pi, pi], -pi maps to pi.
    b = np.asarray(cam.bearing_of_column(np.linspace(-0.5, 1023.5, 4097)))
    assert np.all(b > -math.pi) and np.all(b <= math.pi)


def test_cylindrical_direction_mirrors() -> None:
    plus, minus = CylindricalCamera(800, 200), CylindricalCamera(800, 200, direction=-1)
    assert minus.bearing_of_column(100) == pytest.approx(-plus.bearing_of_column(100))


def test_cylindrical_rejects_bad_values() -> None:
    with pytest.raises(ConfigError, match="direction"):
        CylindricalCamera(1024, 256, direction=2)
    with pytest.raises(ConfigError, match="width"):
        CylindricalCamera(4, 256)
    with pytest.raises(ConfigError, match="horizon_row"):
        CylindricalCamera(1024, 256, horizon_row=300)
    with pytest.raises(ImageError, match="expects 1024x256"):
        CylindricalCamera(1024, 256).check_image(np.zeros((100, 100, 3), np.uint8))


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("offset", [0.0, 1.2])
def test_catadioptric_bearing_is_angle_about_centre(direction: int, offset: float) -> None:
    cam = CatadioptricCamera(cx=240, cy=230, r_inner=60, r_outer=220, offset=offset,
                             direction=direction)
    # Image right of the centre (phi = 0), above it (phi = +90 deg: rows grow downwards).
    assert cam.bearing_at(340, 230) == pytest.approx(math.remainder(offset, 2 * math.pi))
    assert cam.bearing_at(240, 130) == pytest.approx(
        math.remainder(direction * math.pi / 2 + offset, 2 * math.pi))
    for bearing in (math.pi, -math.pi + 1e-6, 0.3, -2.0):
        u, v = cam.pixel_of(bearing, 150.0)
        assert math.hypot(u - 240, v - 230) == pytest.approx(150.0)
        back = cam.bearing_at(u, v)
        assert math.remainder(back - bearing, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_catadioptric_unwrap_matches_bearings() -> None:
    cam = CatadioptricCamera(cx=200, cy=200, r_inner=50, r_outer=190, direction=-1,
                             offset=0.4, unwrap_width=720, unwrap_height=64)
    map_x, map_y = cam.unwrap_maps()
    pano = cam.panorama_camera
    cols = np.arange(720)
    mapped = cam.bearing_at(map_x[10], map_y[10])
    expected = pano.bearing_of_column(cols)
    assert np.allclose(np.remainder(mapped - expected + math.pi, 2 * math.pi) - math.pi, 0,
                       atol=1e-5)
    image = np.zeros((400, 400, 3), np.uint8)
    assert cam.unwrap(image).shape == (64, 720, 3)
    with pytest.raises(ImageError, match="does not fit"):
        cam.unwrap(np.zeros((100, 100, 3), np.uint8))


def test_circular_mean_across_the_seam() -> None:
    assert abs(circular_mean([math.pi - 0.1, -math.pi + 0.1])) == pytest.approx(math.pi)
    assert circular_mean([0.1, -0.1, 0.3], [1, 1, 0]) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="cancel"):
        circular_mean([0.0, math.pi])
    with pytest.raises(ValueError, match="non-empty"):
        circular_mean([])


def test_camera_from_config() -> None:
    cam = camera_from_config({"model": "cylindrical", "width": 2048, "height": 512,
                              "horizon_row": -1.0})
    assert isinstance(cam, CylindricalCamera) and cam.horizon_row == pytest.approx(255.5)
    ring = camera_from_config({"model": "catadioptric", "cx": 240.0, "cy": 240.0,
                               "r_inner": 60.0, "r_outer": 230.0, "image_width": 0})
    assert isinstance(ring, CatadioptricCamera) and ring.image_width is None
    with pytest.raises(ConfigError, match="unknown key"):
        camera_from_config({"model": "cylindrical", "width": 10, "height": 10, "cx": 3})
    with pytest.raises(ConfigError, match="needs"):
        camera_from_config({"model": "catadioptric", "cx": 1.0})
    with pytest.raises(ConfigError, match="model"):
        camera_from_config({"model": "fisheye"})


def test_catadioptric_horizon_radius() -> None:
    ring = CatadioptricCamera(cx=100, cy=100, r_inner=20, r_outer=90, unwrap_height=70)
    assert ring.panorama_camera.horizon == pytest.approx(34.5)  # midway by default
    ring = CatadioptricCamera(cx=100, cy=100, r_inner=20, r_outer=90, unwrap_height=70,
                              horizon_radius=80.0)
    assert ring.panorama_camera.horizon == pytest.approx(9.5)  # 10 px inside the outer rim
    with pytest.raises(ConfigError, match="horizon_radius"):
        CatadioptricCamera(cx=100, cy=100, r_inner=20, r_outer=90, horizon_radius=95.0)
