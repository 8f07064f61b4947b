"""Panoramic camera models: image position <-> landmark bearing (docs/conventions.md).

Bearings are in (-pi, pi], counter-clockwise positive, 0 = the robot's forward axis
(+x); the paper (Sec. II) only needs them relative to the robot's heading.

* :class:`CylindricalCamera`: an unwrapped panorama ``width`` x ``height``.  With
  ``offset = 0`` and ``direction = +1`` the bearing of (possibly fractional) column
  ``u`` is ``pi - 2*pi*(u + 0.5)/width``: the centre column looks forward and the left
  half holds positive (left) bearings.  ``direction = -1`` mirrors the image (a camera
  that unwraps clockwise) and ``offset`` (rad) is added last, for a camera whose
  panorama seam is not behind the robot.
* :class:`CatadioptricCamera`: the raw ring ("donut") image of a camera looking at a
  convex mirror.  A pixel's bearing is its angle about the ring centre ``(cx, cy)``:
  ``phi = atan2(cy - v, u - cx)`` (counter-clockwise as the image is displayed, 0 =
  image right), bearing ``= direction * phi + offset``.  Between ``r_inner`` and
  ``r_outer`` lies the useful ring.  The tracker works on an unwrapped copy
  (:meth:`CatadioptricCamera.unwrap`) and reports the circular mean of the blob's
  angles about the centre (:func:`circular_mean`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.common.errors import ConfigError, ImageError
from anglenav_ros.nav.angles import TWO_PI, circular_mean, wrap_to_pi

__all__ = [
    "CatadioptricCamera",
    "CylindricalCamera",
    "PanoramicCamera",
    "camera_from_config",
    "circular_mean",
]

FloatArray = NDArray[np.float64]


def _check_direction(direction: object, where: str) -> int:
    if isinstance(direction, bool) or direction not in (1, -1, 1.0, -1.0):
        raise ConfigError(f"{where}: direction must be +1 or -1, got {direction!r}")
    return int(direction)


def _finite(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(float(value)):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class CylindricalCamera:
    """Unwrapped cylindrical panorama: bearing linear in the column.

    ``horizon_row`` is the image row at the camera's height (default: the middle row,
    ``(height - 1) / 2``), where every upright landmark taller than the camera shows.
    """

    width: int
    height: int
    offset: float = 0.0
    direction: int = 1
    horizon_row: float | None = None

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                    or int(value) < 8:
                raise ConfigError(f"camera.{name}: expected an integer >= 8, got {value!r}")
            object.__setattr__(self, name, int(value))
        object.__setattr__(self, "offset", _finite(self.offset, "camera.offset"))
        object.__setattr__(self, "direction",
                           _check_direction(self.direction, "camera.direction"))
        if self.horizon_row is None:
            object.__setattr__(self, "horizon_row", (self.height - 1) / 2.0)
        else:
            row = _finite(self.horizon_row, "camera.horizon_row")
            if not 0.0 <= row <= self.height - 1:
                raise ConfigError(f"camera.horizon_row: must lie in [0, {self.height - 1}], "
                                  f"got {self.horizon_row!r}")
            object.__setattr__(self, "horizon_row", row)

    @property
    def horizon(self) -> float:
        """Image row (continuous) of the horizon: ``horizon_row`` as resolved."""
        return float(self.horizon_row if self.horizon_row is not None
                     else (self.height - 1) / 2.0)

    @property
    def image_shape(self) -> tuple[int, int]:
        """``(height, width)`` of the images this camera produces."""
        return (self.height, self.width)

    def bearing_of_column(self, u: ArrayLike) -> FloatArray | float:
        """Bearing (rad, (-pi, pi]) of column ``u`` (pixel index; fractional = sub-pixel)."""
        raw = np.pi - TWO_PI * (np.asarray(u, dtype=float) + 0.5) / self.width
        return wrap_to_pi(self.direction * raw + self.offset)

    def bearing_at(self, u: ArrayLike, v: ArrayLike | None = None) -> FloatArray | float:
        """Bearing of pixel ``(u, v)``; a cylindrical panorama ignores the row ``v``."""
        return self.bearing_of_column(u)

    def column_of_bearing(self, bearing: ArrayLike) -> FloatArray | float:
        """Column index in [-0.5, width - 0.5) that looks along ``bearing`` (rad)."""
        raw = self.direction * (np.asarray(bearing, dtype=float) - self.offset)
        u = np.mod((np.pi - raw) * self.width / TWO_PI, self.width) - 0.5
        return float(u) if np.ndim(u) == 0 else u

    @property
    def radians_per_pixel(self) -> float:
        """Angle (rad) one column spans."""
        return TWO_PI / self.width

    def check_image(self, image: np.ndarray) -> None:
        """Raise ImageError unless ``image`` is an HxWx3 uint8 image of this camera's size."""
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ImageError(f"expected an HxWx3 uint8 BGR image, got shape {image.shape} "
                             f"dtype {image.dtype}")
        if image.shape[:2] != (self.height, self.width):
            raise ImageError(f"image is {image.shape[1]}x{image.shape[0]}, the cylindrical "
                             f"camera model expects {self.width}x{self.height}")

    def to_panorama(self, image: np.ndarray) -> tuple[np.ndarray, CylindricalCamera]:
        """Return the panorama to track in and its camera: the image itself."""
        self.check_image(image)
        return image, self


@dataclass(frozen=True)
class CatadioptricCamera:
    """Raw ring image of a camera over a convex mirror; bearing = angle about the centre.

    ``image_width``/``image_height`` (optional) pin the expected image size.
    ``unwrap_width`` columns and ``unwrap_height`` rows (outer radius at the top row)
    make the panorama the tracker searches; ``horizon_radius`` (px, default midway
    between the radii) is where the mirror images the camera's height.
    """

    cx: float
    cy: float
    r_inner: float
    r_outer: float
    offset: float = 0.0
    direction: int = 1
    image_width: int | None = None
    image_height: int | None = None
    unwrap_width: int = 1024
    unwrap_height: int = 128
    horizon_radius: float | None = None
    # Unwrap maps cache; not an init field, so dataclasses.replace() starts a fresh one.
    _maps: dict[str, Any] = field(default_factory=dict, compare=False, repr=False,
                                  init=False)

    def __post_init__(self) -> None:
        for name in ("cx", "cy", "r_inner", "r_outer", "offset"):
            object.__setattr__(self, name, _finite(getattr(self, name), f"camera.{name}"))
        if not 0.0 <= self.r_inner < self.r_outer:
            raise ConfigError(f"camera: need 0 <= r_inner < r_outer, got r_inner="
                              f"{self.r_inner} r_outer={self.r_outer}")
        object.__setattr__(self, "direction",
                           _check_direction(self.direction, "camera.direction"))
        if self.horizon_radius is not None:
            radius = _finite(self.horizon_radius, "camera.horizon_radius")
            if not self.r_inner <= radius <= self.r_outer:
                raise ConfigError(f"camera.horizon_radius: must lie in [r_inner, r_outer] = "
                                  f"[{self.r_inner}, {self.r_outer}], got {radius}")
            object.__setattr__(self, "horizon_radius", radius)
        for name in ("unwrap_width", "unwrap_height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                    or int(value) < 8:
                raise ConfigError(f"camera.{name}: expected an integer >= 8, got {value!r}")
            object.__setattr__(self, name, int(value))

    def bearing_at(self, u: ArrayLike, v: ArrayLike) -> FloatArray | float:
        """Bearing (rad, (-pi, pi]) of image pixel ``(u, v)`` about the ring centre."""
        phi = np.arctan2(self.cy - np.asarray(v, dtype=float),
                         np.asarray(u, dtype=float) - self.cx)
        return wrap_to_pi(self.direction * phi + self.offset)

    def pixel_of(self, bearing: ArrayLike, radius: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Image ``(u, v)`` at ``radius`` pixels from the centre along ``bearing`` (rad)."""
        phi = self.direction * (np.asarray(bearing, dtype=float) - self.offset)
        r = np.asarray(radius, dtype=float)
        return self.cx + r * np.cos(phi), self.cy - r * np.sin(phi)

    @property
    def panorama_camera(self) -> CylindricalCamera:
        """The standard forward panorama (offset 0, direction +1) :meth:`unwrap` produces."""
        horizon = None
        if self.horizon_radius is not None:
            span = (self.r_outer - self.r_inner) / self.unwrap_height
            horizon = min(max((self.r_outer - self.horizon_radius) / span - 0.5, 0.0),
                          self.unwrap_height - 1.0)
        return CylindricalCamera(self.unwrap_width, self.unwrap_height, horizon_row=horizon)

    def check_image(self, image: np.ndarray) -> None:
        """Raise ImageError if ``image`` is not BGR uint8, too small or not the pinned size."""
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ImageError(f"expected an HxWx3 uint8 BGR image, got shape {image.shape} "
                             f"dtype {image.dtype}")
        h, w = image.shape[:2]
        if (self.image_width is not None and w != self.image_width) or \
                (self.image_height is not None and h != self.image_height):
            raise ImageError(f"image is {w}x{h}, the catadioptric camera model expects "
                             f"{self.image_width}x{self.image_height}")
        if self.cx + self.r_outer > w + 1 or self.cx - self.r_outer < -1 or \
                self.cy + self.r_outer > h + 1 or self.cy - self.r_outer < -1:
            raise ImageError(f"image is {w}x{h}: the mirror ring (centre {self.cx:.1f},"
                             f"{self.cy:.1f}, r_outer {self.r_outer:.1f}) does not fit in it")

    def unwrap_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """``cv2.remap`` maps from panorama (row, column) to ring-image coordinates.

        Panorama column ``j`` looks along bearing ``pi - 2*pi*(j + 0.5)/unwrap_width``
        (the standard forward panorama); row 0 is the outer radius.
        """
        if "xy" not in self._maps:
            pano = self.panorama_camera
            bearings = np.asarray(pano.bearing_of_column(np.arange(self.unwrap_width)))
            rows = np.arange(self.unwrap_height, dtype=float)
            radii = self.r_outer - (rows + 0.5) * (self.r_outer - self.r_inner) \
                / self.unwrap_height
            u, v = self.pixel_of(bearings[None, :], radii[:, None])
            self._maps["xy"] = (u.astype(np.float32), v.astype(np.float32))
        maps: tuple[np.ndarray, np.ndarray] = self._maps["xy"]
        return maps

    def unwrap(self, image: np.ndarray) -> np.ndarray:
        """Resample the ring into the standard forward panorama (bilinear)."""
        self.check_image(image)
        map_x, map_y = self.unwrap_maps()
        return cv2.remap(image, map_x, map_y, interpolation=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)

    def to_panorama(self, image: np.ndarray) -> tuple[np.ndarray, CylindricalCamera]:
        """Return the unwrapped panorama and its (standard) cylindrical camera."""
        return self.unwrap(image), self.panorama_camera


PanoramicCamera = CylindricalCamera | CatadioptricCamera


def camera_from_config(config: Mapping[str, Any]) -> PanoramicCamera:
    """Build a camera model from a config mapping.

    ``{model: cylindrical, width, height[, offset, direction, horizon_row]}`` or
    ``{model: catadioptric, cx, cy, r_inner, r_outer[, offset, direction, image_width,
    image_height, unwrap_width, unwrap_height]}``.  Angles in radians.
    """
    if not isinstance(config, Mapping):
        raise ConfigError(f"camera: expected a mapping, got {type(config).__name__}")
    data = dict(config)
    model = str(data.pop("model", "cylindrical")).strip().lower()
    if model == "cylindrical":
        allowed = {"width", "height", "offset", "direction", "horizon_row"}
        cls: type = CylindricalCamera
        required: tuple[str, ...] = ("width", "height")
    elif model == "catadioptric":
        allowed = {"cx", "cy", "r_inner", "r_outer", "offset", "direction", "image_width",
                   "image_height", "unwrap_width", "unwrap_height", "horizon_radius"}
        cls = CatadioptricCamera
        required = ("cx", "cy", "r_inner", "r_outer")
    else:
        raise ConfigError(f"camera.model: expected 'cylindrical' or 'catadioptric', "
                          f"got {model!r}")
    # ROS parameters cannot be null: a negative horizon row / zero image size means "unset".
    for key in ("horizon_row", "image_width", "image_height", "horizon_radius"):
        if key in data and isinstance(data[key], (int, float)) and data[key] <= 0 \
                and not (key == "horizon_row" and data[key] == 0):
            data.pop(key)
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(f"camera: unknown key(s) {unknown} for model {model!r} "
                          f"(allowed: {sorted(allowed)})")
    missing = [key for key in required if key not in data]
    if missing:
        raise ConfigError(f"camera: model {model!r} needs {missing}")
    try:
        camera: PanoramicCamera = cls(**data)
    except TypeError as exc:
        raise ConfigError(f"camera: {exc}") from exc
    return camera
