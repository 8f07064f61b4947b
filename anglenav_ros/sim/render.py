"""Panoramic renderer: cylindrical panorama or catadioptric ring image of a :class:`World`.

A ray is cast per panorama column (bearing of column u: ``pi - 2 pi (u + 0.5) / W`` plus
the camera's offset/direction, docs/conventions.md); rows are linear in the tangent of the
elevation (a true cylindrical projection, square pixels by default, horizon on the middle
row).  Walls, floor and ceiling come from one texture atlas through ``cv2.remap``;
cylinders are painted far to near with analytic, anti-aliased coverage, so a landmark's
apparent size follows its distance and its image centre is its bearing to sub-pixel
accuracy.  Camera effects (exposure drift, sensor noise, blur, JPEG) are applied last.

Every frame carries ground truth: the geometric bearing of each landmark (the quantity
the paper's snapshots hold, Sec. II-A) and the fraction of its silhouette that is
visible (occlusion by nearer objects, clipping by the vertical field of view).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import cv2
import numpy as np

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import wrap_to_pi
from anglenav_ros.sim.world import Cylinder, Room, World, walls_hit

__all__ = [
    "Effects",
    "LandmarkTruth",
    "PanoramaGeometry",
    "RenderedFrame",
    "Renderer",
    "wrap_to_pi",
]

_TWO_PI = 2.0 * math.pi
_ATLAS_PPM = 50.0  # texture atlas resolution, pixels per metre
_PAD = 4  # atlas padding between regions (pixels)
_NOISE_ZERO = 128  # grey level that stands for zero in the uint8 noise bank


class LandmarkTruth(NamedTuple):
    """Ground truth of one landmark in one frame.

    bearing : rad in (-pi, pi], CCW, 0 = robot forward (Sec. II-A's bearing).
    visible_fraction : share of the landmark's silhouette in view and not occluded, [0, 1].
    distance : m from the camera axis to the landmark's axis.
    angular_radius : half the landmark's angular width, rad.
    """

    bearing: float
    visible_fraction: float
    distance: float = float("nan")
    angular_radius: float = float("nan")


@dataclass(frozen=True)
class RenderedFrame:
    """A rendered image (H x W x 3 uint8 BGR) with its pose, time and ground truth."""

    image: np.ndarray
    truth: dict[str, LandmarkTruth]
    t: float = 0.0
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Effects:
    """What a real camera adds (all off with :meth:`none`).

    exposure_amplitude : relative gain swing of the auto-exposure (0.1 = +-10 %).
    exposure_period : s, period of the slow exposure drift.
    exposure_jitter : relative gain noise per frame (standard deviation).
    noise_sigma : sensor noise, standard deviation in grey levels.
    blur_sigma : optical blur, Gaussian standard deviation in pixels (0 = none).
    jpeg_quality : 1-100 to pass the image through JPEG, 0 = no compression.
    """

    exposure_amplitude: float = 0.08
    exposure_period: float = 40.0
    exposure_jitter: float = 0.01
    noise_sigma: float = 2.0
    blur_sigma: float = 0.6
    jpeg_quality: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0:
                raise ConfigError(f"Effects.{f.name}: must be a finite number >= 0, "
                                  f"got {value!r}")
        if self.exposure_period <= 0:
            raise ConfigError(f"Effects.exposure_period: must be > 0, got "
                              f"{self.exposure_period!r}")
        if self.jpeg_quality > 100 or int(self.jpeg_quality) != self.jpeg_quality:
            raise ConfigError(f"Effects.jpeg_quality: must be an integer 0..100, got "
                              f"{self.jpeg_quality!r}")
        if self.exposure_amplitude >= 1.0:
            raise ConfigError(f"Effects.exposure_amplitude: must be < 1, got "
                              f"{self.exposure_amplitude!r}")

    @classmethod
    def none(cls) -> Effects:
        """Return an ideal camera: no exposure change, noise, blur or compression."""
        return cls(0.0, 40.0, 0.0, 0.0, 0.0, 0)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, where: str = "effects") -> Effects:
        """Build from a mapping of field names (unknown keys are an error naming them)."""
        if not data:
            return cls()
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"{where}: unknown keys {unknown} (known: {sorted(known)})")
        return cls(**dict(data))


class PanoramaGeometry(NamedTuple):
    """Per-column bearings and per-row elevation tangents of a cylindrical panorama."""

    bearings: np.ndarray  # (W,) rad, bearing of each column centre
    pixel_angle: float  # rad, angular width of one column
    tan_elevation: np.ndarray  # (H,) tan(elevation) of each row centre (top row first)
    tan_pixel: float  # tan-elevation height of one row


def _camera_attr(camera: object, *names: str, default: Any = None) -> Any:
    for name in names:
        if hasattr(camera, name):
            return getattr(camera, name)
    return default


def column_bearings(camera: object | None, width: int) -> np.ndarray:
    """Return the bearing (rad) of each column centre of a cylindrical camera.

    Uses ``camera.bearing_of_column`` when the camera provides it, else docs/conventions.md's
    ``offset + direction * (pi - 2 pi (u + 0.5) / W)``.
    """
    u = np.arange(width, dtype=float)
    method = _camera_attr(camera, "bearing_of_column")
    if callable(method):
        try:
            values = np.asarray(method(u), dtype=float)
        except (TypeError, ValueError):
            values = np.array([float(method(float(c))) for c in u])
        if values.shape == (width,) and np.all(np.isfinite(values)):
            return np.asarray(wrap_to_pi(values))
    offset = float(_camera_attr(camera, "offset", default=0.0))
    direction = float(_camera_attr(camera, "direction", default=1.0))
    return np.asarray(wrap_to_pi(offset + direction * (math.pi - _TWO_PI * (u + 0.5) / width)))


def panorama_geometry(camera: object | None, width: int, height: int,
                      vertical_scale: float = 1.0) -> PanoramaGeometry:
    """Return the ray geometry of a ``width`` x ``height`` cylindrical panorama.

    Square pixels (``vertical_scale`` 1): one row spans the tangent height ``2 pi / W``
    of a cylinder of focal length ``W / 2 pi``; the horizon lies between the two middle
    rows.
    """
    focal = width / _TWO_PI / vertical_scale
    v = np.arange(height, dtype=float)
    tan_elev = (height / 2.0 - (v + 0.5)) / focal
    return PanoramaGeometry(column_bearings(camera, width), _TWO_PI / width, tan_elev,
                            1.0 / focal)


def _wall_texture(room: Room, rng: np.random.Generator) -> np.ndarray:
    """Unrolled wall strip (perimeter x height), CCW from (x_min, y_min)."""
    w = room.x_max - room.x_min
    h = room.y_max - room.y_min
    perimeter = 2.0 * (w + h)
    cols = int(math.ceil(perimeter * _ATLAS_PPM))
    rows = int(math.ceil(room.height * _ATLAS_PPM))
    base = np.array(room.wall_colour, dtype=np.float32)
    img = np.empty((rows, cols, 3), np.float32)
    img[:] = base
    z = (room.height - (np.arange(rows) + 0.5) / _ATLAS_PPM)[:, None]
    s = ((np.arange(cols) + 0.5) / _ATLAS_PPM)[None, :]
    # Lighting from ceiling lamps: brighter near the ceiling, dimmer near the floor.
    light = (0.82 + 0.18 * z / room.height) * (0.95 + 0.05 * np.cos(s * _TWO_PI / 2.4))
    img *= light[..., None]
    # Vertical panel seams every 1.2 m and a dark skirting board.
    seam = (np.mod(s, 1.2) < 0.03) & (z > 0.12)
    img[np.broadcast_to(seam, (rows, cols))] *= 0.8
    img[np.broadcast_to(z < 0.12, (rows, cols))] = np.array([60, 65, 70], np.float32)
    # Doors, a whiteboard and muted posters at pseudo-random places along the walls.
    def paint(s0: float, s1: float, z0: float, z1: float, colour: tuple[float, ...]) -> None:
        c0, c1 = int(s0 * _ATLAS_PPM), int(s1 * _ATLAS_PPM)
        r0, r1 = int((room.height - z1) * _ATLAS_PPM), int((room.height - z0) * _ATLAS_PPM)
        img[max(r0, 0):max(r1, 0), max(c0, 0):max(c1, 0)] = colour

    edges = np.cumsum([0.0, w, h, w, h])
    for wall in range(4):
        start, length = edges[wall], edges[wall + 1] - edges[wall]
        for _ in range(int(length // 3.0)):
            kind = rng.integers(0, 3)
            centre = start + rng.uniform(0.8, length - 0.8)
            if kind == 0:  # door
                paint(centre - 0.45, centre + 0.45, 0.0, 2.05, (70, 90, 110))
                paint(centre + 0.3, centre + 0.36, 0.95, 1.05, (160, 160, 160))
            elif kind == 1:  # whiteboard with frame
                paint(centre - 0.9, centre + 0.9, 0.9, 2.0, (120, 120, 120))
                paint(centre - 0.86, centre + 0.86, 0.94, 1.96, (225, 228, 228))
            else:  # poster, low saturation
                tint = rng.uniform(110, 200, size=3)
                tint = 0.6 * tint.mean() + 0.4 * tint
                paint(centre - 0.3, centre + 0.3, 1.2, 2.0, tuple(float(c) for c in tint))
    img += rng.normal(0.0, 3.0, size=img.shape).astype(np.float32)
    return np.clip(img, 0, 255).astype(np.uint8)


def _floor_texture(room: Room, rng: np.random.Generator, ceiling: bool) -> np.ndarray:
    """Floor (0.5 m tiles) or ceiling (0.6 m tiles with light panels) seen from above."""
    w = room.x_max - room.x_min
    h = room.y_max - room.y_min
    cols, rows = int(math.ceil(w * _ATLAS_PPM)), int(math.ceil(h * _ATLAS_PPM))
    x = ((np.arange(cols) + 0.5) / _ATLAS_PPM)[None, :]
    y = (h - (np.arange(rows) + 0.5) / _ATLAS_PPM)[:, None]
    colour = np.array(room.ceiling_colour if ceiling else room.floor_colour, np.float32)
    img = np.empty((rows, cols, 3), np.float32)
    img[:] = colour
    tile = 0.6 if ceiling else 0.5
    grout = (np.mod(x, tile) < 0.02) | (np.mod(y, tile) < 0.02)
    img[grout] *= 0.85 if ceiling else 0.7
    if ceiling:
        lamp = (np.mod(x, 2.4) > 0.6) & (np.mod(x, 2.4) < 1.2) \
            & (np.mod(y, 2.4) > 0.6) & (np.mod(y, 2.4) < 1.8)
        img[lamp] = 250.0
    else:
        shade = rng.uniform(0.9, 1.1, size=(int(h / tile) + 1, int(w / tile) + 1))
        img *= shade[(y / tile).astype(int) % shade.shape[0],
                     (x / tile).astype(int) % shade.shape[1]][..., None].astype(np.float32)
    img += rng.normal(0.0, 4.0, size=img.shape).astype(np.float32)
    return np.clip(img, 0, 255).astype(np.uint8)


class _Atlas(NamedTuple):
    image: np.ndarray
    wall_row0: float  # atlas row of z = room.height on the wall strip
    floor_origin: tuple[float, float]  # atlas (col, row) of (x_min, y_max) on the floor
    ceiling_origin: tuple[float, float]


def _build_atlas(room: Room) -> _Atlas:
    rng = np.random.default_rng(room.texture_seed)
    wall = _wall_texture(room, rng)
    floor = _floor_texture(room, rng, ceiling=False)
    ceiling = _floor_texture(room, rng, ceiling=True)
    width = max(wall.shape[1], floor.shape[1] + ceiling.shape[1] + 3 * _PAD) + 2 * _PAD
    height = wall.shape[0] + floor.shape[0] + 4 * _PAD
    atlas = np.zeros((height, width, 3), np.uint8)
    atlas[_PAD:_PAD + wall.shape[0], _PAD:_PAD + wall.shape[1]] = wall
    # wrap-around copy so bilinear sampling across the seam at s = 0 stays on the wall
    atlas[_PAD:_PAD + wall.shape[0], :_PAD] = wall[:, -_PAD:]
    atlas[_PAD:_PAD + wall.shape[0], _PAD + wall.shape[1]:2 * _PAD + wall.shape[1]] = \
        wall[:, :_PAD]
    r0 = 2 * _PAD + wall.shape[0]
    atlas[r0:r0 + floor.shape[0], _PAD:_PAD + floor.shape[1]] = floor
    c1 = 2 * _PAD + floor.shape[1]
    atlas[r0:r0 + ceiling.shape[0], c1:c1 + ceiling.shape[1]] = ceiling
    return _Atlas(atlas, float(_PAD), (float(_PAD), float(r0)), (float(c1), float(r0)))


class Renderer:
    """Render a :class:`World` through a panoramic camera.

    Parameters
    ----------
    world : the scene.
    camera : a ``camera.CylindricalCamera`` / ``camera.CatadioptricCamera`` (or any
        object with ``width``/``height`` and ``bearing_of_column``); None = the default
        1024 x 256 cylindrical panorama.
    effects : camera effects (default: mild realistic ones; ``Effects.none()`` for ideal).
    seed : seeds exposure jitter and sensor noise; equal seeds give equal images.
    vertical_scale : >1 squeezes more elevation into the rows (1 = square pixels).
    background_scale : walls, floor and ceiling are ray-cast at 1/``background_scale`` of
        the resolution and upsampled (2: four times fewer rays, no visible loss after the
        camera blur); cylinders are always drawn at full resolution.
    """

    def __init__(self, world: World, camera: object | None = None,
                 effects: Effects | None = None, seed: int | None = 0,
                 vertical_scale: float = 1.0, background_scale: int = 2) -> None:
        self.world = world
        self.camera = camera
        self.effects = Effects() if effects is None else effects
        self._rng = np.random.default_rng(seed)
        self._ring = camera is not None and hasattr(camera, "r_outer")
        if self._ring:
            self._setup_ring(camera)
        else:
            width = int(_camera_attr(camera, "width", default=1024))
            height = int(_camera_attr(camera, "height", default=256))
            if width < 16 or height < 8:
                raise ConfigError(f"camera: image must be at least 16 x 8, got {width} x "
                                  f"{height}")
            self.geometry = panorama_geometry(camera, width, height, vertical_scale)
        self.width = self.geometry.bearings.size
        self.height = self.geometry.tan_elevation.size
        self._atlas = _build_atlas(world.room)
        perimeter = 2.0 * (world.room.x_max - world.room.x_min + world.room.y_max
                           - world.room.y_min)
        self._wall_offsets = np.mod(np.arange(len(world.walls)) * 7.3 + 1.1, perimeter)
        self._cos_b = np.cos(self.geometry.bearings)
        self._sin_b = np.sin(self.geometry.bearings)
        scale = int(background_scale)
        if scale < 1 or self.width % scale or self.height % scale:
            raise ConfigError(f"background_scale {background_scale!r} must be a positive "
                              f"integer dividing the image size {self.width} x {self.height}")
        self._bg_scale = scale
        # background rays: circular mean of each group of `scale` columns, rows likewise
        self._bg_cos = self._cos_b.reshape(-1, scale).sum(axis=1)
        self._bg_sin = self._sin_b.reshape(-1, scale).sum(axis=1)
        norm = np.hypot(self._bg_cos, self._bg_sin)
        self._bg_cos, self._bg_sin = self._bg_cos / norm, self._bg_sin / norm
        self._bg_tan = self.geometry.tan_elevation.reshape(-1, scale).mean(axis=1)
        self._noise: Any = None
        self._painted = np.zeros(self.width, dtype=bool)

    # -- catadioptric ring -------------------------------------------------------------
    def _setup_ring(self, camera: Any) -> None:
        """Precompute the remap from a hidden panorama to the ring image."""
        r_in, r_out = float(camera.r_inner), float(camera.r_outer)
        cx, cy = float(camera.cx), float(camera.cy)
        width = int(_camera_attr(camera, "width", "image_width",
                                 default=int(math.ceil(2 * cx + 1))))
        height = int(_camera_attr(camera, "height", "image_height",
                                  default=int(math.ceil(2 * cy + 1))))
        if not 0 <= r_in < r_out:
            raise ConfigError(f"camera: need 0 <= r_inner < r_outer, got {r_in}, {r_out}")
        pano_w = max(256, int(round(_TWO_PI * r_out / 64.0)) * 64)
        pano_h = max(16, 4 * int(math.ceil((r_out - r_in) / 4.0)))  # divisible by 2 and 4
        # Panorama columns follow docs/conventions.md's default convention (no offset).
        self.geometry = panorama_geometry(None, pano_w, pano_h)
        ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
        bearing_at = _camera_attr(camera, "bearing_at")
        if callable(bearing_at):
            try:
                bearing = np.asarray(bearing_at(xs, ys), dtype=float)
            except (TypeError, ValueError):
                bearing = np.vectorize(lambda u, v: float(bearing_at(u, v)))(xs, ys)
        else:
            offset = float(_camera_attr(camera, "offset", default=0.0))
            direction = float(_camera_attr(camera, "direction", default=1.0))
            bearing = offset + direction * np.arctan2(-(ys - cy), xs - cx)
        radius = np.hypot(xs - cx, ys - cy)
        u = np.mod(math.pi - bearing, _TWO_PI) * pano_w / _TWO_PI - 0.5
        # outer rim = top row of the panorama (highest elevation), inner rim = bottom row
        v = (r_out - radius) / (r_out - r_in) * pano_h - 0.5
        outside = (radius < r_in) | (radius > r_out)
        u[outside] = -10.0
        self._ring_map = (u.astype(np.float32), v.astype(np.float32))
        self._ring_size = (height, width)

    # -- public ------------------------------------------------------------------------
    def render(self, x: float, y: float, yaw: float, t: float = 0.0) -> RenderedFrame:
        """Render the view from pose (x, y, yaw) at time ``t`` with ground truth."""
        for name, value in (("x", x), ("y", y), ("yaw", yaw), ("t", t)):
            if not math.isfinite(value):
                raise ValueError(f"render: {name} must be finite, got {value!r}")
        image, truth = self.render_clean(x, y, yaw, t)
        image = self._apply_effects(image, t)
        if self._ring:
            wrapped = np.concatenate([image, image[:, :2]], axis=1)
            image = cv2.remap(wrapped, self._ring_map[0], self._ring_map[1],
                              cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                              borderValue=(0, 0, 0))
        return RenderedFrame(image=image, truth=truth, t=float(t),
                             pose=(float(x), float(y), float(yaw)))

    def render_clean(self, x: float, y: float, yaw: float,
                     t: float = 0.0) -> tuple[np.ndarray, dict[str, LandmarkTruth]]:
        """Return the effect-free panorama and the ground truth at (x, y, yaw, t)."""
        cy, sy = math.cos(yaw), math.sin(yaw)
        cos_p = (self._cos_b * cy - self._sin_b * sy).astype(np.float32)
        sin_p = (self._sin_b * cy + self._cos_b * sy).astype(np.float32)
        if self._bg_scale == 1:
            image = self._background(x, y, cos_p, sin_p, self.geometry.tan_elevation)
        else:
            small = self._background(x, y, (self._bg_cos * cy - self._bg_sin * sy),
                                     (self._bg_sin * cy + self._bg_cos * sy), self._bg_tan)
            image = cv2.resize(small, (self.width, self.height), interpolation=cv2.INTER_LINEAR)
        self._painted = np.zeros(self.width, dtype=bool)
        truth = self._cylinders(image, x, y, yaw, t, cos_p, sin_p)
        return image, truth

    # -- background: walls, floor, ceiling -----------------------------------------------
    def _background(self, x: float, y: float, cos_p: np.ndarray, sin_p: np.ndarray,
                    tan_elevation: np.ndarray) -> np.ndarray:
        room = self.world.room
        hc = self.world.camera_height
        tiny = np.float32(1e-9)
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(cos_p > tiny, (room.x_max - x) / cos_p,
                          np.where(cos_p < -tiny, (room.x_min - x) / cos_p, np.inf))
            ty = np.where(sin_p > tiny, (room.y_max - y) / sin_p,
                          np.where(sin_p < -tiny, (room.y_min - y) / sin_p, np.inf))
        dist = np.maximum(np.minimum(tx, ty), 1e-3).astype(np.float32)
        hx = x + dist * cos_p
        hy = y + dist * sin_p
        w = room.x_max - room.x_min
        h = room.y_max - room.y_min
        # perimeter coordinate, CCW from (x_min, y_min): south, east, north, west walls
        s = np.where(tx < ty,
                     np.where(cos_p > 0, w + (hy - room.y_min), 2 * w + 2 * h - (hy - room.y_min)),
                     np.where(sin_p > 0, 2 * w + h - (hx - room.x_min), hx - room.x_min))
        if self.world.walls:
            # interior walls wear the outer walls' texture, each from its own place on it
            inner, index, along = walls_hit(self.world.walls, x, y, cos_p.astype(float),
                                            sin_p.astype(float))
            nearer = inner < dist
            perimeter = 2.0 * (w + h)
            offset = self._wall_offsets[np.maximum(index, 0)]
            s = np.where(nearer, np.mod(offset + along, perimeter - 1.0), s)
            dist = np.where(nearer, np.maximum(inner, 1e-3), dist).astype(np.float32)
        atlas = self._atlas
        cos_p = cos_p.astype(np.float32)
        sin_p = sin_p.astype(np.float32)
        tan_e = tan_elevation.astype(np.float32)[:, None]
        # walls
        map_x = np.broadcast_to((_PAD + s * _ATLAS_PPM - 0.5).astype(np.float32),
                                (tan_e.size, s.size)).copy()
        z = hc + tan_e * dist[None, :]
        map_y = np.clip(atlas.wall_row0 + (room.height - z) * _ATLAS_PPM - 0.5,
                        atlas.wall_row0, atlas.wall_row0 + room.height * _ATLAS_PPM - 1.0
                        ).astype(np.float32)
        # floor and ceiling: horizontal distance to where each row's ray meets them
        below = z < 0.0
        above = z > room.height
        with np.errstate(divide="ignore", invalid="ignore"):
            ground = np.where(tan_e < 0, -hc / tan_e, (room.height - hc) / tan_e)
        px = x + ground * cos_p[None, :]
        py = y + ground * sin_p[None, :]
        fx = (px - room.x_min) * _ATLAS_PPM - 0.5
        fy = (room.y_max - py) * _ATLAS_PPM - 0.5
        fx = np.clip(fx, 0.0, w * _ATLAS_PPM - 1.0)
        fy = np.clip(fy, 0.0, h * _ATLAS_PPM - 1.0)
        fo, co = atlas.floor_origin, atlas.ceiling_origin
        map_x[below] = (fo[0] + fx)[below]
        map_y[below] = (fo[1] + fy)[below]
        map_x[above] = (co[0] + fx)[above]
        map_y[above] = (co[1] + fy)[above]
        return cv2.remap(atlas.image, map_x, map_y, cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)

    # -- cylinders: landmarks, distractors, people -------------------------------------
    def _cylinders(self, image: np.ndarray, x: float, y: float, yaw: float, t: float,
                   cos_p: np.ndarray, sin_p: np.ndarray) -> dict[str, LandmarkTruth]:
        world = self.world
        hc = world.camera_height
        geo = self.geometry
        half_px = 0.5 * geo.pixel_angle
        tan_e = geo.tan_elevation
        t_top_rows = tan_e + 0.5 * geo.tan_pixel
        t_bot_rows = tan_e - 0.5 * geo.tan_pixel
        t_view_max, t_view_min = float(t_top_rows[0]), float(t_bot_rows[-1])
        landmark_ids = {lm.ident for lm in world.landmarks}
        cylinders: list[Cylinder] = world.cylinders_at(t)
        items = []
        for c in cylinders:
            dx, dy = c.x - x, c.y - y
            d = math.hypot(dx, dy)
            if d <= c.radius + 1e-3:
                continue  # camera inside the object: nothing sensible to draw
            items.append((d, c, math.atan2(dy, dx)))
        items.sort(key=lambda item: -item[0])  # painter's order: far to near
        phi = np.arctan2(sin_p, cos_p).astype(float)
        if world.walls:
            wall_dist = walls_hit(world.walls, x, y, cos_p.astype(float), sin_p.astype(float))[0]
        else:
            wall_dist = np.full(phi.shape, np.inf)
        # Per column, the product over nearer objects of (1 - their coverage): built near
        # to far for the visibility of landmarks.
        geometry = []
        for d, c, centre in items:
            half = math.asin(min(c.radius / d, 1.0))
            delta = np.asarray(wrap_to_pi(phi - centre))
            cover = np.clip(np.minimum(delta + half_px, half) - np.maximum(delta - half_px, -half),
                            0.0, geo.pixel_angle) / geo.pixel_angle
            cols = np.nonzero(cover > 0.0)[0]
            perp = np.clip(d * np.sin(delta[cols]), -c.radius, c.radius)
            along = d * np.cos(delta[cols])
            chord = np.sqrt(np.maximum(c.radius**2 - perp**2, 0.0))
            near, far = along - chord, along + chord
            near = np.maximum(near, 1e-3)
            top = c.base + c.height - hc
            bottom = c.base - hc
            hi = top / np.where(top >= 0, near, far)
            lo = bottom / np.where(bottom <= 0, near, far)
            cov = cover[cols]
            full_total = float((cov * (np.arctan(hi) - np.arctan(lo))).sum())
            keep = near < wall_dist[cols]  # an interior wall hides the other columns wholly
            if not keep.all():
                cols, cov, lo, hi, perp = cols[keep], cov[keep], lo[keep], hi[keep], perp[keep]
            geometry.append((d, c, centre, half, cols, cov, lo, hi, perp, full_total))
        # visibility of each landmark: occlusion by nearer objects and vertical clipping
        truth: dict[str, LandmarkTruth] = {}
        for i, (d, c, centre, half, cols, cov, lo, hi, _, total) in enumerate(geometry):
            if c.ident not in landmark_ids:
                continue
            seen_lo = np.maximum(lo, t_view_min)
            seen_hi = np.minimum(hi, t_view_max)
            seen = cov * np.maximum(np.arctan(seen_hi) - np.arctan(seen_lo), 0.0)
            for _, _, _, _, cols2, cov2, lo2, hi2, _, _ in geometry[i + 1:]:
                common, ia, ib = np.intersect1d(cols, cols2, assume_unique=True,
                                                return_indices=True)
                if common.size == 0:
                    continue
                a_lo = np.maximum(seen_lo[ia], lo2[ib])
                a_hi = np.minimum(seen_hi[ia], hi2[ib])
                span = np.maximum(np.arctan(seen_hi[ia]) - np.arctan(seen_lo[ia]), 1e-12)
                blocked = np.maximum(np.arctan(a_hi) - np.arctan(a_lo), 0.0) / span
                seen[ia] *= 1.0 - np.clip(cov2[ib] * blocked, 0.0, 1.0)
            fraction = float(seen.sum()) / total if total > 0 else 0.0
            truth[c.ident] = LandmarkTruth(float(wrap_to_pi(centre - yaw)),
                                           float(min(max(fraction, 0.0), 1.0)), d, half)
        for lm in world.landmarks:  # camera inside a landmark: present but invisible
            if lm.ident not in truth:
                b = math.atan2(lm.y - y, lm.x - x) - yaw
                truth[lm.ident] = LandmarkTruth(float(wrap_to_pi(b)), 0.0,
                                                math.hypot(lm.x - x, lm.y - y), math.pi / 2)
        # paint far to near
        light = (math.cos(0.7), math.sin(0.7))
        for _, c, centre, _, cols, cov, lo, hi, perp, _ in geometry:
            if cols.size == 0:
                continue
            focal = 1.0 / geo.tan_pixel
            rows_hi = int(np.clip(math.floor(self.height / 2 - float(hi.max()) * focal),
                                  0, self.height))
            rows_lo = int(np.clip(math.floor(self.height / 2 - float(lo.min()) * focal) + 1,
                                  0, self.height))
            if rows_lo <= rows_hi:
                continue
            band_top = t_top_rows[rows_hi:rows_lo, None]
            band_bot = t_bot_rows[rows_hi:rows_lo, None]
            vcov = np.clip((np.minimum(hi[None, :], band_top) - np.maximum(lo[None, :], band_bot))
                           / geo.tan_pixel, 0.0, 1.0)
            alpha = (vcov * cov[None, :]).astype(np.float32)
            # Lambert shading of the lit side plus a soft view term: normal at the hit point
            normal_angle = centre + math.pi - np.arcsin(np.clip(perp / c.radius, -1.0, 1.0))
            nx, ny = np.cos(normal_angle), np.sin(normal_angle)
            lambert = np.maximum(nx * light[0] + ny * light[1], 0.0)
            facing = np.sqrt(np.maximum(1.0 - (perp / c.radius) ** 2, 0.0))
            shade = (0.62 + 0.18 * lambert + 0.2 * facing).astype(np.float32)
            colour = np.asarray(c.colour, np.float32)[None, None, :] * shade[None, :, None]
            region = image[rows_hi:rows_lo, cols].astype(np.float32)
            region += alpha[..., None] * (colour - region)
            image[rows_hi:rows_lo, cols] = np.clip(region + 0.5, 0, 255).astype(np.uint8)
            self._painted[cols] = True
        return truth

    # -- camera effects ------------------------------------------------------------------
    def exposure_gain(self, t: float) -> float:
        """Return the deterministic part of the auto-exposure gain at time ``t``."""
        e = self.effects
        return 1.0 + e.exposure_amplitude * math.sin(_TWO_PI * t / e.exposure_period)

    def _apply_effects(self, image: np.ndarray, t: float) -> np.ndarray:
        e = self.effects
        if e.blur_sigma > 0 and self._bg_scale > 1:
            image = self._blur_painted(image, e.blur_sigma)
        elif e.blur_sigma > 0:
            image = self._blur_all(image, e.blur_sigma)
        gain = self.exposure_gain(t)
        if e.exposure_jitter > 0:
            gain *= 1.0 + e.exposure_jitter * float(self._rng.standard_normal())
        if e.noise_sigma > 0:  # gain * image + noise, saturated, in one pass
            image = cv2.addWeighted(image, gain, self._noise_view(image.shape), 1.0,
                                    -float(_NOISE_ZERO))
        elif abs(gain - 1.0) > 1e-6:
            image = cv2.convertScaleAbs(image, alpha=gain)
        if e.jpeg_quality > 0:
            ok, buffer = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY,
                                                      int(e.jpeg_quality)])
            decoded = cv2.imdecode(buffer, cv2.IMREAD_COLOR) if ok else None
            if decoded is not None:
                image = decoded
        return image

    @staticmethod
    def _blur_all(image: np.ndarray, sigma: float) -> np.ndarray:
        """Gaussian blur of the whole panorama, across its seam (it wraps around)."""
        pad = int(math.ceil(3.0 * sigma))
        wide = cv2.copyMakeBorder(image, 0, 0, pad, pad, cv2.BORDER_WRAP)
        return cv2.GaussianBlur(wide, (0, 0), sigma)[:, pad:pad + image.shape[1]]

    def _blur_painted(self, image: np.ndarray, sigma: float) -> np.ndarray:
        """Blur only the columns near drawn cylinders.

        The background was ray-cast at a lower resolution and upsampled bilinearly, which
        low-passes it already; the sharp (anti-aliased) cylinder edges are what the optics
        must soften.  The result equals :meth:`_blur_all` on those columns.
        """
        pad = int(math.ceil(3.0 * sigma))
        w = image.shape[1]
        out_cols = self._painted.copy()
        for k in range(1, pad + 1):
            out_cols |= np.roll(self._painted, k) | np.roll(self._painted, -k)
        if out_cols.all():
            return self._blur_all(image, sigma)
        if not out_cols.any():
            return image
        start = int(np.argmin(out_cols))  # a column left alone: runs do not wrap from here
        rolled = np.roll(out_cols, -start).astype(np.int8)
        edges = np.diff(np.concatenate([[0], rolled, [0]]))
        for a, b in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]):
            cols = (np.arange(a - pad, b + pad) + start) % w
            blurred = cv2.GaussianBlur(np.ascontiguousarray(image[:, cols]), (0, 0), sigma)
            image[:, cols[pad:-pad]] = blurred[:, pad:-pad]
        return image

    def _noise_view(self, shape: tuple[int, ...]) -> np.ndarray:
        """Return a (H, W, 3) uint8 noise field (zero at ``_NOISE_ZERO``).

        A random window of a seeded noise bank twice the image size: drawing fresh
        Gaussian noise for every pixel would cost more than the rendering.
        """
        h, w = shape[0], shape[1]
        if self._noise is None or self._noise.shape[0] < 2 * h:
            noise = self._rng.normal(float(_NOISE_ZERO), self.effects.noise_sigma,
                                     size=(2 * h, 2 * w, 3))
            self._noise = np.clip(np.round(noise), 0, 255).astype(np.uint8)
        r = int(self._rng.integers(0, h))
        c = int(self._rng.integers(0, w))
        return self._noise[r:r + h, c:c + w]
