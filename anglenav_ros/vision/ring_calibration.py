"""Setting a camera up from one frame: ring centre and radii, landmark search limits.

Used by ``calibrate`` (:mod:`anglenav_ros.cli.calibrate`); ROS-free.

* :func:`find_lens_centre`: the optical centre of a catadioptric image.  A camera
  looking at a convex mirror sees its own lens reflected at the mirror's apex, a dark
  disc ringed by the lens barrel, concentric with the optical axis.  The Hough circle
  transform (OpenCV ``HOUGH_GRADIENT`` on the median-filtered grey image) proposes
  circles of radius 4-20 % of the image's smaller side centred within 15 % of it from
  the image centre; the strongest 20 are clustered (centres within 4 px) and the
  biggest cluster's mean centre is returned.  The barrel's inner and outer edges
  propose the same centre, so the cluster is the lens and not a wheel or a ball.
* :func:`find_mirror_rim`: the circle fitted (least squares) to the mirror's outer edge
  (bright mirror against the dark surround), leaving out edge points on the image
  border.  The rim need not be centred on the optical axis (a mirror mounted off-axis
  or tilted): it gives the outer limit of the useful ring, not its centre.
* :func:`auto_radii`: the useful ring about a centre: outside the lens reflection,
  inside the mirror rim and the image.
* :func:`landmark_radii` (ring) and :func:`landmark_rows` (panorama): a landmark's own
  band and band vote from where its labelled pixels lie.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from anglenav_ros.common.errors import ConfigError, ImageError
from anglenav_ros.vision.camera import CatadioptricCamera

__all__ = [
    "Circle",
    "auto_radii",
    "find_lens_centre",
    "find_mirror_rim",
    "landmark_radii",
    "landmark_rows",
]


@dataclass(frozen=True)
class Circle:
    """A circle in image pixels; ``support``: how many votes or edge points made it."""

    cx: float
    cy: float
    radius: float
    support: int


def _grey(image: np.ndarray) -> np.ndarray:
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ImageError(f"expected an HxWx3 uint8 BGR image, got shape {image.shape} "
                         f"dtype {image.dtype}")
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


def find_lens_centre(image: np.ndarray, proposals: int = 20,
                     cluster_px: float = 4.0) -> Circle:
    """Centre of the lens reflection at the mirror apex (see the module docstring).

    ``radius`` is the cluster's smallest circle (the lens opening; the barrel's outer
    edge is not always found).  Raises ImageError when no circle is found near the
    image centre.
    """
    grey = cv2.medianBlur(_grey(image), 5)
    h, w = grey.shape
    side = min(h, w)
    found = cv2.HoughCircles(grey, cv2.HOUGH_GRADIENT, dp=1, minDist=1, param1=80,
                             param2=20, minRadius=int(0.04 * side),
                             maxRadius=int(0.2 * side))
    if found is None:
        raise ImageError("no lens reflection found: no circle near the image centre "
                         "(give --center CX,CY)")
    circles = found[0]
    near = np.hypot(circles[:, 0] - w / 2.0, circles[:, 1] - h / 2.0) < 0.15 * side
    circles = circles[near][:proposals]
    if circles.shape[0] == 0:
        raise ImageError("no lens reflection found near the image centre "
                         "(give --center CX,CY)")
    apart = np.hypot(circles[:, None, 0] - circles[None, :, 0],
                     circles[:, None, 1] - circles[None, :, 1])
    members = apart <= cluster_px
    best = int(members.sum(axis=1).argmax())
    cluster = circles[members[best]]
    return Circle(float(cluster[:, 0].mean()), float(cluster[:, 1].mean()),
                  float(cluster[:, 2].min()), int(cluster.shape[0]))


def find_mirror_rim(image: np.ndarray, dark: float = 40.0) -> Circle:
    """Least-squares circle through the mirror's outer edge (brighter than ``dark``).

    Raises ImageError when too few rim points lie inside the image.
    """
    grey = _grey(image)
    h, w = grey.shape
    mask = cv2.morphologyEx((grey > dark).astype(np.uint8), cv2.MORPH_CLOSE,
                            np.ones((9, 9), np.uint8))
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise ImageError("no mirror found: the image is dark everywhere")
    points = max(contours, key=cv2.contourArea)[:, 0, :].astype(float)
    inside = (points[:, 0] > 2) & (points[:, 0] < w - 3) & (points[:, 1] > 2) \
        & (points[:, 1] < h - 3)
    points = points[inside]
    if points.shape[0] < 20:
        raise ImageError("mirror rim not found inside the image (give --radii R_IN,R_OUT)")
    a = np.column_stack([2.0 * points, np.ones(points.shape[0])])
    b = (points ** 2).sum(axis=1)
    (cx, cy, c), *_ = np.linalg.lstsq(a, b, rcond=None)
    return Circle(float(cx), float(cy), float(math.sqrt(c + cx * cx + cy * cy)),
                  int(points.shape[0]))


def auto_radii(image_size: tuple[int, int], cx: float, cy: float,
               lens: Circle | None, rim: Circle | None,
               margin: float = 2.0) -> tuple[float, float]:
    """``(r_inner, r_outer)`` of the useful ring about ``(cx, cy)``.

    Outer: inside the rim circle all round (its radius less the centres' distance) and
    inside the image (``image_size`` = (width, height)), less ``margin`` px.  Inner:
    1.5 lens-opening radii (the lens barrel and the robot's own body round it), or
    a fifth of the outer radius without a lens fit.
    """
    w, h = image_size
    outer = min(cx, w - 1.0 - cx, cy, h - 1.0 - cy)
    if rim is not None:
        outer = min(outer, rim.radius - math.hypot(rim.cx - cx, rim.cy - cy))
    outer -= margin
    inner = 1.5 * lens.radius if lens is not None else 0.2 * outer
    if not 0.0 <= inner < outer - 8.0:
        raise ConfigError(f"no useful ring about ({cx:.1f}, {cy:.1f}): inner radius "
                          f"{inner:.1f} px, outer {outer:.1f} px (give --radii R_IN,R_OUT)")
    return float(inner), float(outer)


def landmark_radii(camera: CatadioptricCamera, mask: NDArray[np.bool_], reach: float = 1.0
                   ) -> tuple[tuple[float, float], float]:
    """A landmark's radial band and band vote from its labelled pixels (``mask``).

    The pixels' radii (2nd to 98th percentile) span ``thickness``; the band reaches
    ``reach`` thicknesses further each way (the landmark seen nearer or farther),
    clipped to the ring, and a column needs 40 % of the thickness in the band's rows.
    """
    v, u = np.nonzero(mask)
    return _band(np.hypot(u - camera.cx, v - camera.cy), camera.r_inner, camera.r_outer,
                 reach, "ring")


def landmark_rows(height: int, mask: NDArray[np.bool_], reach: float = 1.0
                  ) -> tuple[tuple[float, float], float]:
    """:func:`landmark_radii` for a cylindrical panorama ``height`` rows high: its rows."""
    v, _ = np.nonzero(mask)
    return _band(v.astype(float), 0.0, height - 1.0, reach, "image")


def _band(positions: NDArray[np.float64], lowest: float, highest: float, reach: float,
          where: str) -> tuple[tuple[float, float], float]:
    if positions.size < 20:
        raise ConfigError(f"too few landmark pixels in the region to place it on the {where}")
    low, high = (float(x) for x in np.percentile(positions, [2, 98]))
    thickness = max(high - low, 4.0)
    near = max(lowest, low - reach * thickness)
    far = min(highest, high + reach * thickness)
    if far - near < 4.0:
        raise ConfigError(f"the region lies outside the {where} ({low:.0f}-{high:.0f} px; "
                          f"usable {lowest:.0f}-{highest:.0f} px)")
    vote = min(1.0, max(0.05, 0.4 * min(thickness, far - near) / (far - near)))
    return (near, far), vote
