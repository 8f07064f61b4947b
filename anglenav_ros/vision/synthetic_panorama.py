"""Synthetic panoramas with exact ground truth, for the tracker's tests and benchmark.

Upright coloured objects are drawn as vertical bars in a cylindrical panorama
(:class:`anglenav_ros.vision.camera.CylindricalCamera`), each pixel weighted by the exact
fraction of it the bar covers (box-filter anti-aliasing), shaded like a lit cylinder,
over a textured wall/floor background.  Nearer bars hide farther ones, so occlusion
and visible fractions are exact.  Image effects (brightness, white balance, noise,
motion blur, JPEG) are applied afterwards.  The full scene simulator is
:mod:`anglenav_ros.sim.render`; this module only needs numpy and OpenCV and knows
nothing of rooms or robots.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from anglenav_ros.vision.camera import CylindricalCamera

__all__ = ["Bar", "Effects", "LAB_BGR", "Truth", "bar_for_cylinder", "render_bars"]

#: The lab landmarks' colours (BGR), as the scene file names them.
LAB_BGR: dict[str, tuple[int, int, int]] = {
    "L1": (40, 30, 200),   # red
    "L2": (60, 170, 40),   # green
    "L3": (190, 80, 20),   # blue
}


@dataclass(frozen=True)
class Bar:
    """An upright object as the panorama sees it.

    ``bearing`` and angular ``width`` in radians; ``top``/``bottom`` in (continuous)
    image rows; ``depth`` orders occlusion (smaller is nearer); ``shading`` darkens the
    sides as on a lit cylinder (0 = flat colour).
    """

    ident: str
    bearing: float
    width: float
    top: float
    bottom: float
    bgr: tuple[int, int, int]
    depth: float = 1.0
    shading: float = 0.4


@dataclass(frozen=True)
class Effects:
    """Image degradations: gains, noise (sigma, grey levels), blur (px), JPEG quality."""

    brightness: float = 1.0
    white_balance: tuple[float, float, float] = (1.0, 1.0, 1.0)
    noise_sigma: float = 0.0
    motion_blur_px: int = 0
    jpeg_quality: int | None = None


@dataclass(frozen=True)
class Truth:
    """Ground truth of one object: bearing (rad) and visible fraction in [0, 1]."""

    bearing: float
    visible_fraction: float


def bar_for_cylinder(ident: str, bgr: tuple[int, int, int], distance: float, bearing: float,
                     radius: float, height: float, camera_height: float,
                     camera: CylindricalCamera, base: float = 0.0) -> Bar:
    """Bar of an upright cylinder ``distance`` m away (square-pixel cylindrical projection)."""
    focal = camera.width / (2.0 * math.pi)
    width = 2.0 * math.asin(min(radius / max(distance, radius * 1.0001), 1.0))
    near = max(distance - radius, 1e-3)
    top = camera.horizon + 0.5 - focal * (base + height - camera_height) / near
    bottom = camera.horizon + 0.5 - focal * (base - camera_height) / near
    return Bar(ident, bearing, width, top, bottom, bgr, depth=distance)


def _background(camera: CylindricalCamera, rng: np.random.Generator) -> np.ndarray:
    h, w = camera.height, camera.width
    rows = np.arange(h, dtype=float)[:, None]
    cols = np.arange(w, dtype=float)[None, :]
    wall = np.array([185.0, 195.0, 200.0])
    floor = np.array([95.0, 110.0, 125.0])
    horizon = camera.horizon
    floor_start = horizon + 0.25 * (h - horizon)
    # Wall: soft vertical panels and a low-frequency texture; floor below.
    panels = 12.0 * np.sin(cols * 2 * np.pi / w * 7 + 1.3) + 6.0 * np.sin(cols / 9.0)
    texture = cv2.GaussianBlur(rng.normal(0.0, 8.0, (h, w)), (0, 0), 3.0)
    img = np.empty((h, w, 3))
    is_floor = (rows >= floor_start) & np.ones((1, w), bool)
    base = np.where(is_floor[..., None], floor, wall)
    img[:] = base + (panels + texture)[..., None]
    # Door-like dark rectangles and a shelf of neutral boxes: edges that are not landmarks.
    for k in range(4):
        c0 = int((0.11 + 0.23 * k) * w)
        img[int(0.2 * h):int(floor_start), c0:c0 + w // 40] *= 0.55
    return img


def _coverage(lo: float, hi: float, n: int) -> np.ndarray:
    """Fraction of each unit cell [i, i+1) covered by [lo, hi], i in 0..n-1."""
    i = np.arange(n, dtype=float)
    return np.clip(np.minimum(i + 1.0, hi) - np.maximum(i, lo), 0.0, 1.0)


def _bar_alpha(bar: Bar, camera: CylindricalCamera) -> tuple[np.ndarray, np.ndarray]:
    """Column coverage (W,) and per-column shading (W,) of a bar, wrapped at the seam."""
    w = camera.width
    centre = float(camera.column_of_bearing(bar.bearing)) + 0.5  # continuous coordinate
    half = 0.5 * bar.width / camera.radians_per_pixel
    cov = np.zeros(w)
    shade = np.ones(w)
    cols = np.arange(w, dtype=float) + 0.5
    for shift in (-w, 0, w):
        c = _coverage(centre + shift - half, centre + shift + half, w)
        s = np.clip((cols - centre - shift) / max(half, 1e-9), -1.0, 1.0)
        inside = c > 0
        cov[inside] = np.maximum(cov[inside], c[inside])
        shade[inside] = (1 - bar.shading) + bar.shading * np.sqrt(1 - s[inside] ** 2)
    return cov, shade


_BACKGROUNDS: dict[tuple[int, int, float], np.ndarray] = {}


def _cached_background(camera: CylindricalCamera) -> np.ndarray:
    key = (camera.width, camera.height, camera.horizon)
    if key not in _BACKGROUNDS:
        _BACKGROUNDS[key] = _background(camera, np.random.default_rng(12345)).astype(np.float32)
    return _BACKGROUNDS[key]


def render_bars(camera: CylindricalCamera, bars: Sequence[Bar], effects: Effects | None = None,
                seed: int = 0) -> tuple[np.ndarray, dict[str, Truth]]:
    """Render ``bars`` into a BGR uint8 panorama; return it with each bar's :class:`Truth`.

    The background (walls with panels and door frames, floor) is the same for every
    frame of a camera; ``seed`` drives the sensor noise.
    """
    rng = np.random.default_rng(seed)
    effects = effects or Effects()
    img = _cached_background(camera).copy()
    h, w = camera.height, camera.width
    ordered = sorted(bars, key=lambda b: -b.depth)
    footprints: list[tuple[np.ndarray, np.ndarray]] = []  # (columns, alpha (h, n))
    for bar in ordered:
        cov_cols, shade = _bar_alpha(bar, camera)
        cols = np.flatnonzero(cov_cols > 0)
        alpha = _coverage(bar.top, bar.bottom, h)[:, None] * cov_cols[None, cols]
        colour = np.asarray(bar.bgr, dtype=float)[None, None, :] * shade[None, cols, None]
        img[:, cols] = img[:, cols] * (1 - alpha[..., None]) + colour * alpha[..., None]
        footprints.append((cols, alpha))
    truth: dict[str, Truth] = {}
    for k, bar in enumerate(ordered):
        cols, own = footprints[k]
        total = float(own.sum())
        visible = own.copy()
        for near_cols, near_alpha in footprints[k + 1:]:
            common, mine, theirs = np.intersect1d(cols, near_cols, return_indices=True)
            if common.size:
                visible[:, mine] *= 1.0 - near_alpha[:, theirs]
        truth[bar.ident] = Truth(bar.bearing, float(visible.sum()) / total if total > 0 else 0.0)
    gains = effects.brightness * np.asarray(effects.white_balance, dtype=np.float32)
    img = img * gains[None, None, :].astype(np.float32)
    if effects.motion_blur_px > 1:
        # A box of length k centred on the pixel (odd taps; half-weight ends when k is
        # even), so that the blur does not shift the image.
        k = int(effects.motion_blur_px)
        kernel = np.ones(k + 1 - k % 2)
        if k % 2 == 0:
            kernel[[0, -1]] = 0.5
        kernel = (kernel / kernel.sum()).reshape(1, -1)
        pad = np.concatenate([img[:, -k:], img, img[:, :k]], axis=1)
        pad = cv2.filter2D(pad, -1, kernel, borderType=cv2.BORDER_REPLICATE)
        img = pad[:, k:k + w]
    if effects.noise_sigma > 0:
        img = img + np.float32(effects.noise_sigma) * rng.standard_normal(img.shape,
                                                                          dtype=np.float32)
    out = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    if effects.jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(effects.jpeg_quality)])
        if not ok:  # pragma: no cover - OpenCV always encodes a valid uint8 image
            raise RuntimeError("JPEG encoding failed")
        out = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return out, truth
