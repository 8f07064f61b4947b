"""Angle intervals, angular separations (paper, Sec. II-A) and circular means; array-friendly.

The one home of the angle helpers: wrap to (-pi, pi] (:func:`wrap_to_pi`, scalar or
array; :func:`wrap_pi_array` is its unchecked kernel for hot array paths), wrap to
[0, 2*pi), and the circular mean (:func:`mean_direction`, :func:`circular_mean`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "TWO_PI",
    "ccw_separation",
    "circular_mean",
    "cyclic_separations",
    "largest_gap",
    "mean_direction",
    "smallest_angle",
    "wrap_angle",
    "wrap_pi_array",
    "wrap_to_2pi",
    "wrap_to_pi",
]

TWO_PI = 2.0 * np.pi

FloatArray = NDArray[np.float64]


@overload
def wrap_to_pi(angle: float) -> float: ...
@overload
def wrap_to_pi(angle: ArrayLike) -> FloatArray | float: ...
def wrap_to_pi(angle: ArrayLike) -> FloatArray | float:
    """Normalise angles (rad) to the interval (-pi, pi].

    ``-pi`` maps to ``pi``.  A scalar in gives a Python float out; an array
    gives an array of the same shape.
    """
    a = np.asarray(angle, dtype=float)
    out = wrap_pi_array(a)
    # np.mod may round a tiny negative argument up to exactly 2*pi.
    out = np.where(out <= -np.pi, out + TWO_PI, out)
    out = np.where((a > -np.pi) & (a <= np.pi), a, out)  # in range: returned exactly
    return float(out) if out.ndim == 0 else out


def wrap_angle(angle: float) -> float:
    """Scalar fast path of :func:`wrap_to_pi`: one angle (rad) to (-pi, pi], no numpy.

    For per-value loops (the tracker's blobs, route bookkeeping), where a numpy call per
    value costs more than the arithmetic.
    """
    r = math.remainder(angle, TWO_PI)
    return math.pi if r <= -math.pi else r


def wrap_pi_array(angle: FloatArray) -> FloatArray:
    """Kernel of :func:`wrap_to_pi` for hot array paths: ``pi - mod(pi - a, 2 pi)``.

    Unlike :func:`wrap_to_pi` an angle already in range may come back an ulp off, and
    a tiny negative rounding can give exactly ``-pi``; the automaton's filters and
    the reachability study, which run it on (G, n) arrays every step, tolerate both.
    """
    return np.pi - np.mod(np.pi - angle, TWO_PI)


@overload
def wrap_to_2pi(angle: float) -> float: ...
@overload
def wrap_to_2pi(angle: ArrayLike) -> FloatArray | float: ...
def wrap_to_2pi(angle: ArrayLike) -> FloatArray | float:
    """Normalise angles (rad) to the interval [0, 2*pi).

    A scalar in gives a Python float out; an array gives an array.
    """
    a = np.asarray(angle, dtype=float)
    out = np.mod(a, TWO_PI)
    out = np.where(out >= TWO_PI, out - TWO_PI, out)
    out = np.where((a >= 0.0) & (a < TWO_PI), a, out)  # in range: returned exactly
    return float(out) if out.ndim == 0 else out


def ccw_separation(bearing_i: ArrayLike, bearing_j: ArrayLike) -> FloatArray | float:
    """Angular separation theta_ij in [0, 2*pi): counter-clockwise from L_i to L_j (Sec. II-A)."""
    return wrap_to_2pi(np.asarray(bearing_j, dtype=float) - np.asarray(bearing_i, dtype=float))


def cyclic_separations(bearings: ArrayLike) -> FloatArray:
    """Separations theta_{i,i+1 mod n} in [0, 2*pi) of bearings shaped (..., n).

    Pairs are taken cyclically in the configured order: (0,1), (1,2), ..., (n-1,0).
    Their sum is 2*pi*k where k is the winding of the configured order.
    """
    b = np.asarray(bearings, dtype=float)
    n = b.shape[-1]
    nxt = np.concatenate((b[..., 1:], b[..., :1]), axis=-1) if n > 1 else b
    return _mod_2pi(nxt - b)


def _mod_2pi(a: FloatArray) -> FloatArray:
    """Fast [0, 2*pi) for arrays (hot path of the vectorised study)."""
    out = np.mod(a, TWO_PI)
    out[out >= TWO_PI] = 0.0  # np.mod rounds a tiny negative up to 2*pi
    return out


def smallest_angle(separation: ArrayLike) -> FloatArray | float:
    """Unsigned angle in [0, pi] subtended by a landmark pair (Sec. IV-B, rule 3).

    This is ``min(theta, 2*pi - theta)`` of a separation in [0, 2*pi).
    """
    s = np.asarray(wrap_to_2pi(separation))
    out = np.minimum(s, TWO_PI - s)
    return float(out) if out.ndim == 0 else out


def largest_gap(bearings: ArrayLike) -> FloatArray | float:
    """Widest empty sector (rad, in (0, 2*pi]) between bearings shaped (..., n).

    The observer is strictly inside the convex hull of the landmarks exactly when
    this is below pi (paper, Sec. IV-B rule 1, written for any n).
    """
    b = np.sort(np.asarray(wrap_to_2pi(bearings)), axis=-1)
    gaps = np.diff(b, axis=-1)
    wrap_gap = b[..., 0] + TWO_PI - b[..., -1]
    out = np.maximum(np.max(gaps, axis=-1, initial=0.0), wrap_gap)
    return float(out) if np.ndim(out) == 0 else out


def mean_direction(angles: ArrayLike | Sequence[float], weights: ArrayLike | None = None,
                   min_resultant: float = 1e-12) -> tuple[float, float]:
    """Circular mean (rad, in (-pi, pi]) and mean resultant length (in [0, 1]) of ``angles``.

    The mean is atan2 of the (weighted) mean unit vector, right across the +-pi seam.
    Raises ValueError when there is no angle, the weights do not match, or the mean
    resultant length is below ``min_resultant`` (angles spread evenly round the circle:
    no mean direction).  The circular standard deviation is ``sqrt(-2 ln length)``.
    """
    values = [float(a) for a in np.asarray(angles, dtype=float).reshape(-1)] \
        if not isinstance(angles, list) else angles
    w = [1.0] * len(values) if weights is None else \
        [float(x) for x in np.asarray(weights, dtype=float).reshape(-1)]
    if not values or len(w) != len(values):
        raise ValueError(f"circular mean: need matching non-empty angles and weights, "
                         f"got {len(values)} angles and {len(w)} weights")
    s = sum(wi * math.sin(a) for wi, a in zip(w, values))
    c = sum(wi * math.cos(a) for wi, a in zip(w, values))
    total = max(sum(abs(x) for x in w), 1e-300)
    length = math.hypot(s, c) / total
    if not length >= min_resultant:
        raise ValueError("circular mean: the angles cancel out; no mean direction")
    mean = math.atan2(s, c)
    return (math.pi if mean <= -math.pi else mean), min(length, 1.0)


def circular_mean(angles: ArrayLike | Sequence[float], weights: ArrayLike | None = None) -> float:
    """Circular mean (rad, in (-pi, pi]) of ``angles``: :func:`mean_direction`'s mean."""
    return mean_direction(angles, weights)[0]
