"""Solid landmarks: keep-out around landmarks that look wide, and occlusion bridging.

Our additions for a robot of real size (the paper's robot and landmarks are points,
Sec. II-A; it leaves obstacle avoidance to be combined with the laws, Sec. I).  The
same code serves the homing node and the simulated experiment (through
:class:`anglenav_ros.nav.hybrid_automaton.HybridAutomaton`) and the reachability
study's body mode (vectorised over goals).

* :class:`KeepOut`: bend the law's motion vector around a landmark whose apparent
  width (rad) is above ``start_width``, fully tangent at ``full_width``
  (:func:`anglenav_ros.nav.laws.keep_out_motion`), going round on the side first taken
  until the landmark looks narrow again.
* :class:`OcclusionBridge`: one landmark hidden behind a nearer one is carried at the
  occluder's bearing instead of stopping the robot in its shadow for ever.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.nav.angles import wrap_to_pi
from anglenav_ros.nav.laws import keep_out_motion

__all__ = ["KeepOut", "OcclusionBridge", "apparent_widths"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def apparent_widths(distances: ArrayLike, landmark_radius: float) -> FloatArray:
    """Angular width (rad) of a cylinder of ``landmark_radius`` seen from ``distances``.

    ``2 asin(r / d)``; pi from inside or on the cylinder.
    """
    d = np.asarray(distances, dtype=float)
    ratio = np.clip(float(landmark_radius) / np.maximum(d, 1e-300), 0.0, 1.0)
    return np.asarray(2.0 * np.arcsin(ratio))


class KeepOut:
    """Keep-out for G robots at once (a batch of one for a single robot).

    ``side`` (G, n) remembers the way round each landmark (+1 CCW, -1 CW, 0 = not
    near it): chosen when the landmark first looks wider than ``start_width`` while M
    heads toward it (M's side of it), kept until it looks narrow again.
    """

    def __init__(self, count: int, n: int, start_width: float, full_width: float) -> None:
        self.start_width = float(start_width)
        self.full_width = float(full_width)
        self.side = np.zeros((count, n))

    def select(self, keep: NDArray[np.bool_] | NDArray[np.intp]) -> None:
        """Keep only the rows ``keep``, in place."""
        self.side = self.side[keep]

    def reset(self) -> None:
        """Forget every side taken."""
        self.side[:] = 0.0

    def apply(self, motion: ArrayLike, bearings: ArrayLike, widths: ArrayLike
              ) -> tuple[FloatArray, BoolArray]:
        """Bent motion (G, 2) and whether the keep-out changed it (G,).

        ``bearings`` and ``widths`` are (G, n) rad, robot frame; a non-finite width is
        unknown and leaves that landmark alone.
        """
        m = np.array(motion, dtype=float, ndmin=2)
        b = np.array(bearings, dtype=float, ndmin=2)
        w = np.array(widths, dtype=float, ndmin=2)
        near = np.isfinite(w) & (w > self.start_width)
        self.side[~near] = 0.0
        cos, sin = np.cos(b), np.sin(b)
        towards = m[:, :1] * cos + m[:, 1:] * sin
        across = m[:, 1:] * cos - m[:, :1] * sin
        new = near & (self.side == 0.0) & (towards > 0.0)
        self.side[new] = np.where(across[new] < 0.0, -1.0, 1.0)
        if not near.any():
            return m, np.zeros(m.shape[0], dtype=bool)
        bent = keep_out_motion(m, b, w, self.start_width, self.full_width, self.side)
        return bent, np.any(bent != m, axis=-1)


class OcclusionBridge:
    """Which visible landmark hides the single missing one (one robot, three landmarks).

    Call :meth:`complete` on every full observation; :meth:`occluder` on a partial
    one.  At the last complete observation the missing landmark j's bearing lay
    within the apparent width of a visible landmark i that looked wider than j, plus
    how far i has moved since against the other visible landmark (a turn of the robot
    does not count); of several such i, the one whose bearing lay closest to j's.
    With no complete observation yet, i is the widest landmark seen (an occluder is
    nearer than what it hides).  ``frames`` counts bridged observations in a row.
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget the last complete observation and the bridged count."""
        self.last_full: tuple[dict[str, float], dict[str, float]] | None = None
        self.frames = 0

    def complete(self, bearings: Mapping[str, float],
                 widths: Mapping[str, float] | None) -> None:
        """Remember a complete observation (every landmark seen)."""
        self.last_full = (dict(bearings), dict(widths) if widths is not None else {})
        self.frames = 0

    def occluder(self, missing: list[str], seen: Mapping[str, float],
                 widths: Mapping[str, float] | None, n: int) -> str | None:
        """The visible landmark hiding the single ``missing`` one, or None."""
        if len(missing) != 1 or n != 3 or widths is None:
            return None
        if self.last_full is None:
            # Hidden from the first observation on (e.g. started in a shadow): the
            # occluder is nearer than the hidden landmark, so it is the widest one seen.
            known = {i: float(widths[i]) for i in seen if np.isfinite(widths.get(i, np.nan))}
            return max(known, key=known.__getitem__) if known else None
        last_bearings, last_widths = self.last_full
        j = missing[0]
        width_j = float(last_widths.get(j, np.nan))

        def wrapped(angle: float) -> float:
            return abs(wrap_to_pi(angle))

        best: tuple[float, str] | None = None
        for i, bearing in seen.items():
            width_i = float(widths.get(i, np.nan))
            if not (np.isfinite(width_i) and np.isfinite(width_j) and width_i > width_j):
                continue
            gap = wrapped(last_bearings[j] - last_bearings[i])
            # How far i moved against the other visible landmark since (a turn of the
            # robot moves every bearing alike and must not count).
            moved = max((wrapped((bearing - seen[k]) - (last_bearings[i] - last_bearings[k]))
                         for k in seen if k != i), default=wrapped(bearing - last_bearings[i]))
            # Silhouettes touching means gap <= (w_i + w_j) / 2 < w_i; the tracker's
            # width of a half-hidden j is only its visible sliver, so test against w_i.
            if gap <= width_i + moved and (best is None or gap < best[0]):
                best = (gap, i)
        return None if best is None else best[1]
