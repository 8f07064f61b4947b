"""Setting the tracker up from one labelled frame: regions, learned limits, colour shares.

The ROS-free part of ``calibrate`` (:mod:`anglenav_ros.cli.calibrate`) that does not
depend on the camera model: which pixels the labelled rectangles hold
(:func:`region_masks`), the gap, width and aspect limits of each landmark learned from
its blob in the frame (:func:`learned_limits`) and how much of the useful image each
colour model claims (:func:`useful_shares`).  For the ring's centre and radii and a
landmark's band see :mod:`anglenav_ros.vision.ring_calibration`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.vision.camera import CatadioptricCamera, PanoramicCamera
from anglenav_ros.vision.tracker import BlobTracker
from anglenav_ros.vision.tracker_config import TrackerConfig

__all__ = ["Box", "largest_gap", "learned_limits", "region_bearings", "region_masks",
           "usable_mask", "useful_shares"]

#: A pixel rectangle (x0, y0, x1, y1), x1 and y1 exclusive.
Box = tuple[int, int, int, int]


def usable_mask(camera: PanoramicCamera, height: int, width: int) -> np.ndarray:
    """Pixels of a ``height`` x ``width`` image the camera uses (a ring's annulus)."""
    if not isinstance(camera, CatadioptricCamera):
        return np.ones((height, width), bool)
    v, u = np.mgrid[:height, :width]
    r = np.hypot(u - camera.cx, v - camera.cy)
    mask: np.ndarray = (r >= camera.r_inner) & (r <= camera.r_outer)
    return mask


def region_masks(image: np.ndarray, regions: Sequence[tuple[str, Box]],
                 backgrounds: Sequence[Box], camera: PanoramicCamera
                 ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Masks of each landmark's region, of the unlabelled pixels and of the backgrounds.

    All within the camera's useful image; background rectangles are taken out of the
    regions.  Raises ConfigError for a rectangle outside the image or the ring.
    """
    h, w = image.shape[:2]
    usable = usable_mask(camera, h, w)
    masks = {}
    labelled = np.zeros((h, w), bool)
    for ident, (x0, y0, x1, y1) in regions:
        if x1 > w or y1 > h:
            raise ConfigError(f"--region {ident}:{x0},{y0},{x1},{y1} leaves the {w}x{h} image")
        m = np.zeros((h, w), bool)
        m[y0:y1, x0:x1] = True
        labelled |= m
        masks[ident] = m & usable
        if not masks[ident].any():
            raise ConfigError(f"--region {ident}: lies outside the camera's useful ring")
    background = np.zeros((h, w), bool)
    for x0, y0, x1, y1 in backgrounds:
        if x1 > w or y1 > h:
            raise ConfigError(f"--background {x0},{y0},{x1},{y1} leaves the {w}x{h} image")
        background[y0:y1, x0:x1] = True
    background &= usable
    for ident in masks:
        masks[ident] &= ~background
    return masks, usable & ~labelled & ~background, background


def region_bearings(camera: PanoramicCamera, mask: np.ndarray) -> np.ndarray:
    """Bearings (rad) of the pixels of ``mask``."""
    v, u = np.nonzero(mask)
    if isinstance(camera, CatadioptricCamera):
        return np.asarray(camera.bearing_at(u, v), dtype=float)
    return np.asarray(camera.bearing_of_column(u), dtype=float)


def _in_region(bearing: float, bearings: np.ndarray) -> bool:
    """True when ``bearing`` lies among ``bearings`` (or within 0.02 rad of one)."""
    if bearings.size == 0:
        return False
    offsets = np.remainder(bearings - bearing + math.pi, 2 * math.pi) - math.pi
    return bool(offsets.min() <= 1e-9 <= offsets.max() or np.abs(offsets).min() < 0.02)


def largest_gap(on: np.ndarray, columns: np.ndarray, width: int) -> int:
    """Longest run of off columns between on ones inside the region's columns."""
    centre = math.atan2(np.sin(columns * 2 * math.pi / width).mean(),
                        np.cos(columns * 2 * math.pi / width).mean()) * width / (2 * math.pi)
    rel = np.remainder(columns - centre + width / 2, width) - width / 2
    span = np.arange(int(np.floor(rel.min())), int(np.ceil(rel.max())) + 1)
    inside = on[np.remainder(np.round(centre + span).astype(int), width)]
    hits = np.flatnonzero(inside)
    if hits.size < 2:
        return 0
    return int(np.diff(hits).max() - 1)


def learned_limits(config: TrackerConfig, image: np.ndarray,
                    pixels: dict[str, np.ndarray]) -> TrackerConfig:
    """Gap, width and aspect limits from each landmark's blob in the calibration frame.

    ``pixels``: each landmark's pixels in ``image``.  The gap closed inside a run is
    the widest one inside the labelled landmark plus one column, and for a landmark on
    its own band at least 35 % of its width (a goal split by something in front of
    it); width limits a third to three times the blob's, aspect 0.4 to 2.5 times.
    """
    panorama, pano_camera = config.camera.to_panorama(image)
    detector = BlobTracker(config).detector
    on = detector.columns_on(detector.column_votes(panorama)[1])
    search = []
    for k, ident in enumerate(config.landmark_ids, start=1):
        bearings = region_bearings(config.camera, pixels[ident])
        columns = np.asarray(pano_camera.column_of_bearing(bearings), dtype=float)
        gap = largest_gap(on[k - 1], columns, pano_camera.width) if columns.size else 0
        current = config.landmark(ident)
        if (current.radii is not None or current.rows is not None) and columns.size:
            # Something in front may split the landmark: close gaps up to a third of it.
            rel = np.remainder(columns - columns[0] + pano_camera.width / 2,
                               pano_camera.width)
            gap = max(gap, int(0.35 * (rel.max() - rel.min())))
        search.append(replace(current, max_gap_px=min(64, max(config.detection.max_gap_px,
                                                             gap + 1))))
    config = replace(config, search=tuple(search))
    tracker = BlobTracker(config)
    candidates = tracker.detector.detect(panorama)
    search = []
    for k, ident in enumerate(config.landmark_ids, start=1):
        bearings = region_bearings(config.camera, pixels[ident])
        # The limits are the landmark's as its band sees it, not a far end's view.
        blobs = [c for c in candidates if c.label == k and not c.far
                 and _in_region(c.bearing, bearings)]
        current = config.landmark(ident)
        if not blobs:
            search.append(current)
            continue
        best = max(blobs, key=lambda c: c.width)
        shape = tracker.detector.shape(panorama, best)
        width = math.degrees(best.width)
        limits: dict[str, Any] = {"min_width_deg": width / 3.0,
                                  "max_width_deg": min(360.0, 3.0 * width)}
        if shape is not None:
            limits.update(min_aspect=0.4 * shape.aspect, max_aspect=2.5 * shape.aspect,
                          min_fill=min(config.detection.min_fill, 0.8 * shape.fill))
        search.append(replace(current, **limits))
    return replace(config, search=tuple(search))


def useful_shares(tracker: BlobTracker, image: np.ndarray) -> list[float]:
    """Share of the camera's useful image each colour model claims (models' order)."""
    h, w = image.shape[:2]
    pixels = image[usable_mask(tracker.config.camera, h, w)]
    labels = tracker.classifier.classify(np.ascontiguousarray(pixels))
    counts = np.bincount(labels.ravel(), minlength=len(tracker.config.models) + 1)
    return [float(c) / max(labels.size, 1) for c in counts[1:]]
