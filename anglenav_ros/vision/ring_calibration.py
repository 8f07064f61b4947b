"""Setting a camera up from one frame: ring centre and radii, landmark search limits.

Used by ``calibrate`` (:mod:`anglenav_ros.cli.calibrate`); ROS-free.

* :func:`find_lens_centre`: the optical centre of a catadioptric image.  A camera
  looking at a convex mirror sees its own lens reflected at the mirror's apex, a dark
  disc ringed by the lens barrel, concentric with the optical axis.  The Hough circle
  transform (OpenCV ``HOUGH_GRADIENT`` on the median-filtered grey image) proposes
  circles of radius 4-12 % of the image's smaller side centred within 15 % of it from
  the image centre (larger circles are the robot's or the camera's own body: a
  camera board, a hand holding the mirror); the strongest 60 are grouped by centre
  (within 4 px), each group of three or more is refined by a least-squares circle fit
  to the edge points near it, and the fit with the most edge points is returned.  The
  lens edges propose the same centre, so the group is the lens and not a wheel or a
  ball; on the robot cameras' frames the fit agrees within 1 px from frame to frame.
  That circle may be the camera mount's opening round a much smaller lens, several
  pixels off the axis: a complete circle 0.2-0.5 of its radius across and concentric
  with it to 0.15 of its radius (the lens pupil) then gives the centre instead.  The
  filters, thresholds and tolerances are in pixels, set on frames 711-1072 px high, so
  a frame under :data:`WORK_SIDE` (640 px) a side is searched upsampled to it.  A
  second estimate, ``method="concentric"``, takes the point about which the edges form
  the most complete concentric circles (lens, barrel and mount are concentric about the
  axis, the robot's body is not); ``calibrate`` checks the fit against it.
* :func:`find_mirror_rim`: the circle fitted (least squares) to the mirror's outer edge
  (bright mirror against the dark surround), leaving out edge points on the image
  border.  The rim need not be centred on the optical axis (a mirror mounted off-axis
  or tilted): it gives the outer limit of the useful ring, not its centre.  Against a
  bright surround (a white wall, a window) the largest bright area is not the mirror:
  :func:`plausible_rim` keeps a rim only when it encloses the lens reflection well
  inside it, centred near it.
* :func:`auto_radii`: the useful ring about a centre: outside the lens reflection,
  inside the mirror rim and the image.
* :func:`landmark_radii` (ring) and :func:`landmark_rows` (panorama): a landmark's own
  band and band vote from where its labelled pixels lie; :func:`is_compact`: whether
  it is a ball (searched on moved copies of its band too, ``band_shifts``).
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
    "find_lens_centres",
    "find_mirror_rim",
    "is_compact",
    "landmark_radii",
    "landmark_rows",
    "plausible_rim",
]


@dataclass(frozen=True)
class Circle:
    """A circle in image pixels; ``support``: how many votes or edge points made it.

    ``pupil_radius``: for a lens centre taken from the lens pupil inside a wider circle
    (:func:`find_lens_centre`), the pupil's radius; None otherwise.
    """

    cx: float
    cy: float
    radius: float
    support: int
    pupil_radius: float | None = None


def _grey(image: np.ndarray) -> np.ndarray:
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ImageError(f"expected an HxWx3 uint8 BGR image, got shape {image.shape} "
                         f"dtype {image.dtype}")
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


#: Smaller image side (px) below which the lens search works on an upsampled copy: its
#: median filter, Hough accumulator threshold, edge thresholds and fit tolerances are
#: in pixels, set on images of 711-1072 px.
WORK_SIDE = 640


def find_lens_centre(image: np.ndarray, proposals: int = 60, cluster_px: float = 4.0,
                     max_radius: float = 0.12, min_circles: int = 3,
                     method: str = "fit") -> Circle:
    """Centre of the lens reflection at the mirror apex (see the module docstring).

    The strongest ``proposals`` Hough circles (radius 4 % to ``max_radius`` of the
    image's smaller side) are grouped by centre (within ``cluster_px``).  ``method``
    ``"fit"``: each group of at least ``min_circles`` is refined by a least-squares fit
    to its edge points and the fit with the most edge points wins (the most complete
    circle: a lens edge all round, not arcs of the robot's parts).  ``"concentric"`` (a
    second estimate that fails differently, which ``calibrate`` checks the first
    against; it shares the groups, the edges and the pupil step): each such group seeds
    a search for the point about which the edges form the most complete concentric
    circles (:func:`_concentric_score`), the best point wins, and the radius is that of
    the group circle refitted about it with the most edge points (else the winning
    group's).  Either is
    then moved to a lens pupil inside (:func:`_inner_pupil`).  ``radius`` is the fitted
    circle's, ``support`` the number of circles of its group.  Raises ImageError when no
    circle is found near the image centre.  An image whose smaller side is under
    :data:`WORK_SIDE` px is searched upsampled to it (bicubic), ``cluster_px`` with it.
    """
    return find_lens_centres(image, (method,), proposals, cluster_px, max_radius,
                             min_circles)[method]


def find_lens_centres(image: np.ndarray, methods: tuple[str, ...] = ("fit", "concentric"),
                      proposals: int = 60, cluster_px: float = 4.0, max_radius: float = 0.12,
                      min_circles: int = 3) -> dict[str, Circle]:
    """:func:`find_lens_centre` by each of ``methods``, sharing the filters and proposals."""
    unknown = [m for m in methods if m not in ("fit", "concentric")]
    if unknown or not methods:
        raise ValueError(f"method must be 'fit' or 'concentric', got {unknown or methods!r}")
    grey = _grey(image)
    scale = WORK_SIDE / min(grey.shape)
    if scale <= 1.0:
        return _lens_centres(grey, proposals, cluster_px, max_radius, min_circles, methods)
    big = cv2.resize(grey, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    found = _lens_centres(big, proposals, cluster_px * scale, max_radius, min_circles,
                          methods)

    def back(x: float) -> float:  # pixel i covers [i - 0.5, i + 0.5] in both images
        return (x + 0.5) / scale - 0.5

    return {m: Circle(float(back(c.cx)), float(back(c.cy)), float(c.radius / scale), c.support,
                      None if c.pupil_radius is None else float(c.pupil_radius / scale))
            for m, c in found.items()}


def _lens_centres(grey: np.ndarray, proposals: int, cluster_px: float, max_radius: float,
                  min_circles: int, methods: tuple[str, ...]) -> dict[str, Circle]:
    grey = cv2.medianBlur(grey, 5)
    h, w = grey.shape
    side = min(h, w)
    found = cv2.HoughCircles(grey, cv2.HOUGH_GRADIENT, dp=1, minDist=1, param1=80,
                             param2=20, minRadius=int(0.04 * side),
                             maxRadius=int(max_radius * side))
    if found is None:
        raise ImageError("no lens reflection found: no circle near the image centre "
                         "(give --center CX,CY)")
    circles = found[0]
    near = np.hypot(circles[:, 0] - w / 2.0, circles[:, 1] - h / 2.0) < 0.15 * side
    circles = circles[near][:proposals]
    if circles.shape[0] == 0:
        raise ImageError("no lens reflection found near the image centre "
                         "(give --center CX,CY)")
    edges = cv2.Canny(grey, 40, 100)
    v, u = np.nonzero(edges)
    edge_points = np.column_stack([u, v]).astype(float)
    out = {}
    for method in methods:
        if method == "concentric":
            lens = _concentric_lens(grey, u, v, edge_points, circles, cluster_px, min_circles)
        else:
            lens = _fitted_lens(edge_points, circles, cluster_px, min_circles)
        pupil = _inner_pupil(grey, edge_points, lens)
        out[method] = lens if pupil is None else Circle(pupil[0], pupil[1], lens.radius,
                                                        lens.support, pupil[2])
    return out


def _fitted_lens(edge_points: NDArray[np.float64], circles: NDArray[np.float32],
                 cluster_px: float, min_circles: int) -> Circle:
    """The ``"fit"`` method of :func:`find_lens_centre`."""
    best: tuple[tuple[bool, int, int], Circle] | None = None
    for group in _centre_groups(circles, cluster_px):
        cx, cy = float(group[:, 0].mean()), float(group[:, 1].mean())
        radius = float(np.median(group[:, 2]))
        fit = _refine_circle(edge_points, cx, cy, radius)
        points, circle = fit if fit is not None else (0, (cx, cy, radius))
        score = (bool(group.shape[0] >= min_circles), points, int(group.shape[0]))
        if best is None or score > best[0]:
            best = (score, Circle(*circle, int(group.shape[0])))
    assert best is not None
    return best[1]


def _concentric_lens(grey: np.ndarray, u: NDArray[np.intp], v: NDArray[np.intp],
                     edge_points: NDArray[np.float64], circles: NDArray[np.float32],
                     cluster_px: float, min_circles: int) -> Circle:
    """The ``"concentric"`` method of :func:`find_lens_centre`."""
    side = float(min(grey.shape))
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)[v, u]
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)[v, u]
    norm = np.hypot(gx, gy) + 1e-6
    normals = np.column_stack([gx / norm, gy / norm]).astype(float)
    groups = _centre_groups(circles, cluster_px)
    if any(g.shape[0] >= min_circles for g in groups):
        groups = [g for g in groups if g.shape[0] >= min_circles]
    best: tuple[float, float, float, np.ndarray] | None = None
    for group in groups:
        score, cx, cy = _concentric_centre(edge_points, normals, float(group[:, 0].mean()),
                                           float(group[:, 1].mean()), side)
        if best is None or score > best[0]:
            best = (score, cx, cy, group)
    assert best is not None
    _, cx, cy, winner = best
    # Without a refit about the centre, the radius of the group that led to it.
    radius, most = float(np.median(winner[:, 2])), 0
    for group in groups:
        fit = _refine_circle(edge_points, cx, cy, float(np.median(group[:, 2])))
        if fit is not None and fit[0] > most \
                and math.hypot(fit[1][0] - cx, fit[1][1] - cy) <= cluster_px:
            most, radius = fit[0], fit[1][2]
    return Circle(float(cx), float(cy), float(radius), int(winner.shape[0]))


#: Cosine of the largest angle (20 deg) between an edge's gradient and the radius for
#: the edge to count towards a circle about the point (:func:`_concentric_score`).
_RADIAL_COS = math.cos(math.radians(20.0))


def _concentric_score(points: NDArray[np.float64], normals: NDArray[np.float64],
                      cx: float, cy: float, r_low: float, r_high: float) -> float:
    """How completely the edges ring ``(cx, cy)``: the sum of its well-covered circles.

    Only edge points whose intensity gradient (unit ``normals``) lies within 20 deg of
    the radius count: a circle about the point, not a line through it.  Each 1-px ring
    between ``r_low`` and ``r_high`` is covered by the share of its 72 five-degree
    sectors holding such a point (the larger of two adjacent rings: an edge spans about
    two); the shares above 0.35 are summed.  The lens, its barrel and the mount are
    concentric about the optical axis, a wheel or a cable is not.
    """
    dx, dy = points[:, 0] - cx, points[:, 1] - cy
    d = np.hypot(dx, dy)
    keep = (d > r_low) & (d < r_high)
    dx, dy, d = dx[keep], dy[keep], d[keep]
    radial = np.abs(dx * normals[keep, 0] + dy * normals[keep, 1]) > _RADIAL_COS * d
    rings = d[radial].astype(int)
    sectors = ((np.arctan2(dy[radial], dx[radial]) + math.pi) * (72 / (2 * math.pi))
               ).astype(int) % 72
    cells = np.unique(rings * 72 + sectors)
    cover = np.bincount(cells // 72, minlength=int(r_high) + 2) / 72.0
    cover = np.maximum(cover[:-1], cover[1:])
    return float(cover[cover > 0.35].sum())


def _concentric_centre(points: NDArray[np.float64], normals: NDArray[np.float64],
                       cx: float, cy: float, side: float) -> tuple[float, float, float]:
    """(score, cx, cy): :func:`_concentric_score` maximised about a seed ``(cx, cy)``.

    Rings of radius 1 % to 15 % of ``side``; a grid of 7 x 7 points 0.4 % of ``side``
    apart about the seed, then 9 x 9 points 0.1 % apart about the best of those.
    """
    r_low, r_high = 0.01 * side, 0.15 * side
    near = np.hypot(points[:, 0] - cx, points[:, 1] - cy) < r_high + 0.02 * side
    points, normals = points[near], normals[near]
    score = _concentric_score(points, normals, cx, cy, r_low, r_high)
    for span, step in ((0.012 * side, 0.004 * side), (0.004 * side, 0.001 * side)):
        offsets = np.arange(-span, span + 0.5 * step, step)
        x0, y0 = cx, cy
        for a in offsets:
            for b in offsets:
                s = _concentric_score(points, normals, x0 + a, y0 + b, r_low, r_high)
                if s > score:
                    score, cx, cy = s, x0 + a, y0 + b
    return score, cx, cy


def _inner_pupil(grey: np.ndarray, edge_points: NDArray[np.float64], outer: Circle,
                 sizes: tuple[float, float] = (0.2, 0.5), near: float = 0.15,
                 completeness: float = 0.45) -> tuple[float, float, float] | None:
    """Centre of the lens pupil inside the circle found (the camera mount's opening).

    A small lens seen through a wide mount (a hand-held rig) shows as a complete circle
    ``sizes`` (fractions of ``outer``'s radius) across, concentric with the opening to
    within ``near`` of its radius; the opening itself may sit several pixels off the
    optical axis.  Hough circles of that size near ``outer``'s centre (the strongest 20)
    are each refined like the outer ones and kept when their edge points cover
    ``completeness`` of the circumference; the most complete one (edge points per unit
    radius) is returned as (cx, cy, radius), None when there is none
    (the robot cameras: the opening is the lens barrel's own rim).
    """
    low, high = (round(f * outer.radius) for f in sizes)
    if low < 6:
        return None
    found = cv2.HoughCircles(grey, cv2.HOUGH_GRADIENT, dp=1, minDist=1, param1=80,
                             param2=20, minRadius=low, maxRadius=high)
    if found is None:
        return None
    circles = found[0]
    circles = circles[np.hypot(circles[:, 0] - outer.cx, circles[:, 1] - outer.cy)
                      < near * outer.radius][:20]
    best: tuple[float, tuple[float, float, float]] | None = None
    for cx0, cy0, r0 in circles.tolist():  # each on its own: they differ in radius
        fit = _refine_circle(edge_points, cx0, cy0, r0)
        if fit is None:
            continue
        points, (cx, cy, radius) = fit
        if points < completeness * 2.0 * math.pi * radius or not low <= radius <= high \
                or math.hypot(cx - outer.cx, cy - outer.cy) > near * outer.radius:
            continue
        if best is None or points > best[0]:
            best = (points / radius, (cx, cy, radius))
    return None if best is None else best[1]


def _centre_groups(circles: NDArray[np.float32], cluster_px: float) -> list[np.ndarray]:
    """Circles grouped greedily by centre: the largest group within ``cluster_px`` first."""
    groups = []
    left = np.arange(circles.shape[0])
    while left.size:
        rest = circles[left]
        apart = np.hypot(rest[:, None, 0] - rest[None, :, 0],
                         rest[:, None, 1] - rest[None, :, 1]) <= cluster_px
        members = apart[int(apart.sum(axis=1).argmax())]
        groups.append(rest[members])
        left = left[~members]
    return groups


def _fit_circle(points: NDArray[np.float64]) -> tuple[float, float, float]:
    """Least-squares (algebraic) circle through points shaped (N, 2)."""
    a = np.column_stack([2.0 * points, np.ones(points.shape[0])])
    b = (points ** 2).sum(axis=1)
    (cx, cy, c), *_ = np.linalg.lstsq(a, b, rcond=None)
    return float(cx), float(cy), float(math.sqrt(max(c + cx * cx + cy * cy, 0.0)))


def _refine_circle(edge_points: NDArray[np.float64], cx: float, cy: float, radius: float,
                   band: float = 0.1) -> tuple[int, tuple[float, float, float]] | None:
    """(inlier count, circle) fitted to the edge points within ``band`` of a proposal.

    The Hough accumulator is quantised to whole pixels and votes of nearby edges blur
    it; a least-squares fit to the edge's own points, refitted on those within
    6, 4, 3, 2, 2 px of the last fit, is sub-pixel.  None when fewer than 20 edge points
    support the fit or it drifts off the proposal (to another edge).
    """
    d = np.hypot(edge_points[:, 0] - cx, edge_points[:, 1] - cy)
    points = edge_points[(d > (1.0 - band) * radius) & (d < (1.0 + band) * radius)]
    fit = (cx, cy, radius)
    inliers = points
    for tolerance in (6.0, 4.0, 3.0, 2.0, 2.0):
        residual = np.abs(np.hypot(points[:, 0] - fit[0], points[:, 1] - fit[1]) - fit[2])
        inliers = points[residual < tolerance]
        if inliers.shape[0] < 20:
            return None
        fit = _fit_circle(inliers)
    if math.hypot(fit[0] - cx, fit[1] - cy) > band * radius:
        return None
    return int(inliers.shape[0]), fit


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
    cx, cy, radius = _fit_circle(points)
    return Circle(cx, cy, radius, int(points.shape[0]))


def plausible_rim(rim: Circle | None, cx: float, cy: float, image_size: tuple[int, int],
                  inner: float = 0.0) -> Circle | None:
    """``rim`` when it can be the mirror about the centre ``(cx, cy)``, else None.

    The mirror's rim encloses the centre with room for the ring: its centre lies within
    15 % of the image's smaller side of ``(cx, cy)`` and it reaches at least twice
    ``inner`` (the lens reflection's radius) and a quarter of that side beyond it all
    round.  A rim fitted to a bright wall or window fails this.
    """
    if rim is None:
        return None
    side = min(image_size)
    off = math.hypot(rim.cx - cx, rim.cy - cy)
    if off > 0.15 * side or rim.radius - off < max(2.0 * inner, 0.25 * side):
        return None
    return rim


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


#: A landmark is compact (:func:`is_compact`) when its labelled pixels' extent across
#: the ring (arc length at their median radius) and their radial extent are within this
#: factor of each other.  The real frames' balls measure 0.9-1.1, their goals 2.7-6.4.
COMPACT_SHAPE = 2.0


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


def is_compact(camera: CatadioptricCamera, mask: NDArray[np.bool_]) -> bool:
    """Whether a landmark's labelled pixels (``mask``) form a compact blob on the ring.

    Compact: as wide across the ring as it is thick along it, within a factor
    :data:`COMPACT_SHAPE` either way (a ball, which rolls nearer and farther; a goal is
    wide, a post seen on a ring long along the radius).
    """
    v, u = np.nonzero(mask)
    if v.size < 20:
        return False  # too few to say (:func:`landmark_radii` refuses them)
    radius = np.hypot(u - camera.cx, v - camera.cy)
    angle = np.arctan2(v - camera.cy, u - camera.cx)
    turned = np.remainder(angle - angle[0] + math.pi, 2.0 * math.pi)  # no seam inside
    low, high = np.percentile(radius, [2, 98])
    across = float(np.subtract(*np.percentile(turned, [98, 2]))) * float(np.median(radius))
    thick = max(float(high - low), 4.0)
    return thick / COMPACT_SHAPE < across < COMPACT_SHAPE * thick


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
