"""Plane geometry of the landmark configuration: the circle through three landmarks (Sec. II-C)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.common.errors import ConfigError

__all__ = ["circumcircle"]


def circumcircle(landmarks: ArrayLike) -> tuple[NDArray[np.float64], float]:
    """Centre (2,) and radius of the circle through the first three landmarks.

    Raises ConfigError when they are collinear (relative tolerance: the determinant
    against the squared coordinate scale).
    """
    p = np.asarray(landmarks, dtype=float)[:3]
    if p.shape != (3, 2):
        raise ConfigError(f"need three (x, y) landmarks for the circumcircle, got {p.tolist()}")
    (ax, ay), (bx, by), (cx, cy) = p
    d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if abs(d) < 1e-12 * max(1.0, float(np.abs(p).max()) ** 2):
        raise ConfigError(f"landmarks {p.tolist()} are collinear: no circumscribed circle")
    a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
    uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    centre = np.array([ux, uy])
    return centre, float(np.hypot(ax - ux, ay - uy))
