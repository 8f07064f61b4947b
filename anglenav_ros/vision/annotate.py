"""Debug drawings of what the tracker sees: detections, the searched ring or band, class maps.

* :func:`draw_detections`: the camera image with a ray per detection (id, bearing in
  degrees, confidence);
* :func:`annotate_frame`: a sheet for a person setting a camera up (and the tracker
  node's ``debug_image``): the camera image
  with the useful ring (catadioptric) or the searched band (cylindrical) and each
  landmark's own band drawn, the detections with ids, bearings and confidences, every
  candidate blob the detector found (thin, grey when not chosen), and under it the
  unwrapped panorama and each colour model's class map (the pixels it claims, in the
  landmark's colour, with its band's first and last rows drawn, its far end's
  dashed and its moved bands' (``band_shifts``) dotted);
* :func:`class_map`: the class map alone.

They only read the tracker; nothing here changes a track.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import cv2
import numpy as np

from anglenav_ros.vision.camera import CatadioptricCamera, CylindricalCamera
from anglenav_ros.vision.colour import ColourClassifier

if TYPE_CHECKING:
    from anglenav_ros.vision.tracker import BlobTracker, Detection
    from anglenav_ros.vision.tracker_config import TrackerConfig

__all__ = ["annotate_frame", "class_map", "claimed_fractions", "draw_detections"]

_WHITE = (255, 255, 255)
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _text(image: np.ndarray, label: str, at: tuple[int, int], colour: tuple[int, int, int],
          scale: float = 0.4) -> None:
    cv2.putText(image, label, at, _FONT, scale, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(image, label, at, _FONT, scale, colour, 1, cv2.LINE_AA)


def draw_detections(image: np.ndarray, detections: Mapping[str, Detection],
                    config: TrackerConfig) -> np.ndarray:
    """Copy of ``image`` with a ray per detection (id, bearing in degrees, confidence)."""
    out = image.copy()
    colours = {m.ident: tuple(int(c) for c in m.display_bgr) for m in config.models}
    camera = config.camera
    h, w = out.shape[:2]
    for ident, d in detections.items():
        colour = colours.get(ident, (255, 255, 255))
        label = f"{ident} {math.degrees(d.bearing):.2f} ({d.confidence:.2f})"
        if isinstance(camera, CatadioptricCamera):
            (u0, u1), (v0, v1) = camera.pixel_of([d.bearing, d.bearing],
                                                 [camera.r_inner, camera.r_outer])
            p0, p1 = (int(round(u0)), int(round(v0))), (int(round(u1)), int(round(v1)))
        else:
            u = int(round(float(camera.column_of_bearing(d.bearing))))
            p0, p1 = (u, 0), (u, h - 1)
        cv2.line(out, p0, p1, (255, 255, 255), 3)
        cv2.line(out, p0, p1, colour, 1)
        text_at = (min(max(p1[0] + 3, 0), w - 90), max(min(p1[1], h - 4) if p1[1] > 12 else 12,
                                                       12))
        cv2.putText(out, label, text_at, cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 2)
        cv2.putText(out, label, text_at, cv2.FONT_HERSHEY_SIMPLEX, 0.35, colour, 1)
    return out


def class_map(classifier: ColourClassifier, image: np.ndarray) -> np.ndarray:
    """Each pixel of ``image`` painted its colour model's display colour; background black."""
    palette = np.zeros((len(classifier.models) + 1, 3), np.uint8)
    for k, model in enumerate(classifier.models, start=1):
        palette[k] = model.display_bgr
    out: np.ndarray = palette[classifier.classify(image)]
    return out


def _ray_ends(camera: CatadioptricCamera | CylindricalCamera, bearing: float,
              height: int, radii: tuple[float, float] | None = None
              ) -> tuple[tuple[int, int], tuple[int, int]]:
    if isinstance(camera, CatadioptricCamera):
        r0, r1 = radii if radii is not None else (camera.r_inner, camera.r_outer)
        (u0, u1), (v0, v1) = camera.pixel_of([bearing, bearing], [r0, r1])
        return (int(round(u0)), int(round(v0))), (int(round(u1)), int(round(v1)))
    u = int(round(float(camera.column_of_bearing(bearing))))
    return (u, 0), (u, height - 1)


def _scaled(image: np.ndarray, width: int) -> np.ndarray:
    h, w = image.shape[:2]
    height = max(1, int(round(h * width / w)))
    return cv2.resize(image, (width, height), interpolation=cv2.INTER_NEAREST)


def annotate_frame(tracker: BlobTracker, image: np.ndarray,
                   detections: Mapping[str, Detection]) -> np.ndarray:
    """The debug sheet of the frame ``tracker`` last processed (see the module docstring).

    ``image`` is that frame (BGR) and ``detections`` what :meth:`BlobTracker.process`
    returned for it.  The sheet is as wide as the image.
    """
    config = tracker.config
    camera = config.camera
    colours = {m.ident: m.display_bgr for m in config.models}
    top = image.copy()
    h, w = top.shape[:2]
    if isinstance(camera, CatadioptricCamera):
        centre = (int(round(camera.cx)), int(round(camera.cy)))
        for radius in (camera.r_inner, camera.r_outer):
            cv2.circle(top, centre, int(round(radius)), _WHITE, 1, cv2.LINE_AA)
        cv2.drawMarker(top, centre, _WHITE, cv2.MARKER_CROSS, 16, 1)
        for s in config.search:
            if s.radii is not None:
                for radius in s.radii:
                    cv2.circle(top, centre, int(round(radius)), colours[s.ident], 1,
                               cv2.LINE_AA)
    else:
        for row in tracker.detector.rows[[0, -1]]:
            cv2.line(top, (0, int(row)), (w - 1, int(row)), _WHITE, 1)
    for c in tracker.last_candidates:
        p0, p1 = _ray_ends(camera, c.bearing, h)
        cv2.line(top, p0, p1, (128, 128, 128), 1, cv2.LINE_AA)
    for ident, d in detections.items():
        colour = colours.get(ident, _WHITE)
        p0, p1 = _ray_ends(camera, d.bearing, h)
        cv2.line(top, p0, p1, _WHITE, 3, cv2.LINE_AA)
        cv2.line(top, p0, p1, colour, 1, cv2.LINE_AA)
        at = (min(max(p1[0] + 4, 0), w - 120), min(max(p1[1], 14), h - 4))
        _text(top, f"{ident} {math.degrees(d.bearing):.1f} deg ({d.confidence:.2f})", at,
              colour)
    sheets = [top]
    panorama = tracker.last_panorama
    if panorama is not None:
        pano = panorama.copy()
        maps = class_map(tracker.classifier, panorama)
        for k, ident in enumerate(config.landmark_ids):
            rows = tracker.detector.label_rows(k + 1)
            for row in (rows[0], rows[-1]):
                cv2.line(maps, (0, int(row)), (pano.shape[1] - 1, int(row)),
                         colours[ident], 1)
            far = tracker.detector.far_end_rows(k + 1)
            for row in (far[:1].tolist() + far[-1:].tolist()):  # dashed: the far end
                for u in range(0, pano.shape[1], 12):
                    cv2.line(maps, (u, int(row)), (min(u + 5, pano.shape[1] - 1), int(row)),
                             colours[ident], 1)
            for (label, _), detector in tracker.moved_bands.items():  # dotted: moved bands
                if label == k + 1:
                    moved = detector.label_rows(label)
                    for row in (int(moved[0]), int(moved[-1])):
                        maps[row, ::6] = colours[ident]
        sheets += [_scaled(pano, w), _scaled(maps, w)]
        claimed = ", ".join(
            f"{ident} {100.0 * share:.1f}%" for ident, share in
            zip(config.landmark_ids, claimed_fractions(tracker.classifier, panorama)))
        _text(sheets[-1], f"class map, share of the panorama: {claimed}", (4, 14), _WHITE)
    return np.vstack(sheets)


def claimed_fractions(classifier: ColourClassifier, image: np.ndarray) -> list[float]:
    """Fraction of ``image``'s pixels each colour model claims (in the models' order)."""
    counts = np.bincount(classifier.classify(image).ravel(),
                         minlength=len(classifier.models) + 1)
    total = max(int(counts.sum()), 1)
    return [float(c) / total for c in counts[1:]]
