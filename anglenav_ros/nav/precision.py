"""Precision map: position error per unit of bearing noise at each goal (not in the paper).

With bearings phi_k(p) - psi + noise (heading psi unknown, i.e. only the angular
separations count), the Fisher information of (x, y, psi) is A^T A / sigma^2 with
A = [d phi / d p, -1] (n x 3).  The position covariance is sigma^2 times the
(x, y) block of (A^T A)^-1; its root trace, per radian of bearing noise, is the
map's value (metres per radian).  On the landmarks' circle A^T A is singular
(every point of the circle has the same separations), so the value blows up:
this is why the circle cannot be reached, and where homing is least accurate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["bearing_jacobian", "position_error_per_noise"]


def bearing_jacobian(landmarks: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """Gradient d phi_k / d(x, y) of landmark bearings at points (..., 2); shape (..., n, 2)."""
    lm = np.asarray(landmarks, dtype=float)
    p = np.asarray(points, dtype=float)
    d = lm - p[..., None, :]
    r2 = (d * d).sum(axis=-1)
    return np.stack((d[..., 1] / r2, -d[..., 0] / r2), axis=-1)


def position_error_per_noise(landmarks: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """Root-mean-square position error (m) per radian of bearing noise, shape (...,).

    ``inf`` where the position is not observable from the separations (on the
    circle through three landmarks when there are only three).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        jac = bearing_jacobian(landmarks, points)
    on_landmark = ~np.all(np.isfinite(jac), axis=(-1, -2))
    jac = np.where(on_landmark[..., None, None], 0.0, jac)
    a = np.concatenate((jac, -np.ones(jac.shape[:-1] + (1,))), axis=-1)
    info = np.einsum("...ki,...kj->...ij", a, a)
    det = np.linalg.det(info)
    scale = np.abs(info).max(axis=(-1, -2)) ** 3
    ok = (np.abs(det) > 1e-12 * scale) & ~on_landmark
    safe = np.where(ok[..., None, None], info, np.eye(3))
    cov = np.linalg.inv(safe)
    value = np.sqrt(np.clip(cov[..., 0, 0] + cov[..., 1, 1], 0.0, None))
    return np.where(ok, value, np.inf)
