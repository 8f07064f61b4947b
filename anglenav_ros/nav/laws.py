"""The basic control law (Eq. 1-2) and the complementary law (Algorithm 1).

Every law has an array kernel working on bearings shaped (..., n) (used by the
vectorised reachability study) and a Snapshot-level wrapper (used by the
automaton and the homing node); the wrappers call the kernels, so both agree.

Pairs.  For n landmarks the pairs are the cyclic neighbours (i, i+1 mod n) of
the configured order.  Their separations fix every other separation
(theta_ik = theta_ij + theta_jk mod 2*pi), so together they hold all the angular
information of a snapshot; each landmark sits in exactly two pairs, so none is
weighted more than another.  For n = 3 they are the paper's (ij, jk, ki).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.nav.angles import TWO_PI, cyclic_separations, wrap_to_pi
from anglenav_ros.nav.snapshot import Snapshot, check_compatible

__all__ = [
    "angular_errors",
    "basic_law",
    "basic_motion",
    "bend_away",
    "bisectors",
    "complementary_law",
    "complementary_motion",
    "component_vectors",
    "eq1_magnitude",
    "goal_reached",
    "keep_out_motion",
    "nearest_landmark_pair",
    "nearest_pair_index",
    "pi_difference",
    "separation_differences",
]

FloatArray = NDArray[np.float64]


def separation_differences(bearings: ArrayLike, goal_separations: ArrayLike) -> FloatArray:
    """Delta theta_ij = theta'_ij - theta_ij in (-2*pi, 2*pi), shape (..., n) (Sec. II-A)."""
    return np.asarray(goal_separations, dtype=float) - cyclic_separations(bearings)


def eq1_magnitude(delta: ArrayLike) -> FloatArray:
    """Signed magnitude of Eq. 1 for Delta theta_ij in (-2*pi, 2*pi).

    ``delta`` when -pi <= delta <= pi; ``2*pi - delta`` when delta > pi;
    ``-2*pi - delta`` when delta < -pi.  Continuous, zero at 0 and +-2*pi.
    """
    d = np.asarray(delta, dtype=float)
    return np.where(d > np.pi, TWO_PI - d, np.where(d < -np.pi, -TWO_PI - d, d))


def bisectors(bearings: ArrayLike) -> FloatArray:
    """Unit bisector vectors delta_ij of theta_ij in the robot frame, shape (..., n, 2).

    The bisector of the CCW angle from L_i to L_j points at bearing
    ``b_i + theta_ij / 2`` (for theta_ij > pi it points away from both landmarks).
    """
    b = np.asarray(bearings, dtype=float)
    direction = b + 0.5 * cyclic_separations(b)
    return np.stack((np.cos(direction), np.sin(direction)), axis=-1)


def component_vectors(bearings: ArrayLike, goal_separations: ArrayLike) -> FloatArray:
    """Component vectors M_ij of Eq. 1, shape (..., n, 2), robot frame."""
    b = np.asarray(bearings, dtype=float)
    magnitude = eq1_magnitude(separation_differences(b, goal_separations))
    return magnitude[..., None] * bisectors(b)


def basic_motion(bearings: ArrayLike, goal_separations: ArrayLike) -> FloatArray:
    """Basic law, Eq. 2: M = sum of the M_ij, shape (..., 2), robot frame."""
    return np.asarray(component_vectors(bearings, goal_separations).sum(axis=-2))


def pi_difference(separations: ArrayLike) -> FloatArray:
    """pi-difference |pi - theta_ij| of separations in [0, 2*pi) (Sec. II-C-3)."""
    return np.abs(np.pi - np.asarray(separations, dtype=float))


def nearest_pair_index(goal_separations: ArrayLike) -> NDArray[np.intp]:
    """Index of the nearest landmark pair (smallest pi-difference), shape (...,)."""
    return np.argmin(pi_difference(goal_separations), axis=-1)


def complementary_motion(bearings: ArrayLike, goal_separations: ArrayLike,
                         nlp: ArrayLike) -> FloatArray:
    """Complementary law (Algorithm 1): M = M_nlp - sum of the other M_ij, shape (..., 2).

    ``nlp`` is the pair index (shape (...,)) computed once from the goal.
    """
    comps = component_vectors(bearings, goal_separations)
    n = comps.shape[-2]
    sign = np.where(np.arange(n) == np.asarray(nlp)[..., None], 1.0, -1.0)
    return np.asarray((sign[..., None] * comps).sum(axis=-2))


def angular_errors(bearings: ArrayLike, goal_separations: ArrayLike) -> FloatArray:
    """|Delta theta_ij| as an angle (wrapped to [0, pi]), shape (..., n): the goal-test input."""
    return np.abs(np.asarray(wrap_to_pi(separation_differences(bearings, goal_separations))))


def basic_law(current: Snapshot, goal: Snapshot) -> FloatArray:
    """Motion vector of the basic law (Eq. 1-2), shape (2,), robot frame.

    Raises SnapshotError when the snapshots hold different landmarks.
    """
    current = check_compatible(current, goal)
    return basic_motion(current.bearings, goal.separations())


def nearest_landmark_pair(goal: Snapshot) -> int:
    """Index k of the NLP (pair (k, k+1 mod n)) of the goal snapshot (Sec. II-C-3)."""
    return int(nearest_pair_index(goal.separations()))


def complementary_law(current: Snapshot, goal: Snapshot, nlp: int | None = None
                      ) -> FloatArray:
    """Motion vector of the complementary law (Algorithm 1), shape (2,), robot frame.

    ``nlp`` defaults to :func:`nearest_landmark_pair` of the goal (compute it once
    per goal and pass it in, as the paper notes).
    """
    current = check_compatible(current, goal)
    k = nearest_landmark_pair(goal) if nlp is None else int(nlp)
    if not 0 <= k < goal.n:
        raise ValueError(f"nlp index {k} out of range for {goal.n} landmark pairs")
    return complementary_motion(current.bearings, goal.separations(), k)


def goal_reached(current: Snapshot, goal: Snapshot, tolerance: float) -> bool:
    """Goal test of Sec. II-B: every |Delta theta_ij| under ``tolerance`` rad."""
    current = check_compatible(current, goal)
    return bool(np.all(angular_errors(current.bearings, goal.separations()) < tolerance))


def keep_out_motion(motion: ArrayLike, bearings: ArrayLike, widths: ArrayLike,
                    start_width: float, full_width: float,
                    sides: ArrayLike | None = None) -> FloatArray:
    """Bend M tangentially around landmarks that look too wide (too near), shape (..., 2).

    The laws assume point landmarks (Sec. II-A); a real landmark is a solid body the
    basic law's field can run straight into (Sec. II-C-1: T5/T6 "reach one of the
    landmarks"), and the paper leaves obstacle avoidance to be combined with the laws
    (Sec. I).  The apparent angular width w_k of landmark k (what the tracker measures)
    grows as 2 asin(r / d) when the robot closes in, so it tells nearness without range.
    Above ``start_width`` M is rotated (its length kept, so the shaper's speed is too)
    away from landmark k, toward the tangent on M's side (CCW when M points straight
    at it), until its component toward k is (1 - s) of what it was, with
    s = (w_k - start) / (full - start) clipped to [0, 1]: at ``full_width`` M keeps
    no approach component at all.
    Components of M away from a landmark, and landmarks with non-finite widths
    (unknown), are left alone.  ``bearings`` and ``widths`` are (..., n) rad.
    ``sides`` (..., n), optional: +1 (CCW) / -1 (CW) forces the way around each
    landmark, 0 lets M's side choose (a caller keeping the side it started on goes
    round the landmark instead of dithering where M points straight at it).
    """
    if not (np.isfinite(start_width) and np.isfinite(full_width)
            and 0.0 < start_width < full_width):
        raise ValueError(f"keep-out widths need 0 < start < full, got {start_width!r}, "
                         f"{full_width!r}")
    w = np.array(widths, dtype=float, ndmin=2)
    known = np.isfinite(w)
    share = np.where(known, (w - start_width) / (full_width - start_width), np.nan)
    return bend_away(motion, bearings, share, sides)


def bend_away(motion: ArrayLike, bearings: ArrayLike, shares: ArrayLike,
              sides: ArrayLike | None = None) -> FloatArray:
    """Rotate M (length kept) away from obstacles at ``bearings``, shape (..., 2).

    ``shares`` (..., n) say how much of M's component toward each obstacle is removed,
    clipped to [0, 1]: 0 (or less) leaves it, 1 (or more) leaves M tangent to that
    obstacle; unclipped values above 1 rank obstacles nearer than full.  M is turned toward the
    tangent on its own side (CCW when it points straight at the obstacle), or on the
    side ``sides`` (..., n; +1 CCW, -1 CW, 0 = M's side) forces.  Obstacles are applied
    in increasing share, so the nearest one's constraint holds in the output.  The
    common kernel of the landmark keep-out (:func:`keep_out_motion`) and the range
    guard (:mod:`anglenav_ros.nav.clearance`).
    """
    m = np.array(motion, dtype=float, ndmin=2)
    b = np.array(bearings, dtype=float, ndmin=2)
    raw = np.nan_to_num(np.array(shares, dtype=float, ndmin=2), nan=-np.inf)
    share = np.clip(raw, 0.0, 1.0)
    rows = np.arange(b.shape[0])
    forced = np.zeros_like(b) if sides is None else np.array(sides, dtype=float, ndmin=2)
    # Order by the unclipped share (nearness): two obstacles past full share must still
    # be applied farthest first, so the nearest one's constraint is the one that holds.
    for k in np.argsort(raw, axis=-1, kind="stable").T:
        bk, sk = b[rows, k], share[rows, k]
        radial = np.stack((np.cos(bk), np.sin(bk)), axis=-1)
        tangent = np.stack((-np.sin(bk), np.cos(bk)), axis=-1)
        towards = (m * radial).sum(axis=-1)
        across = (m * tangent).sum(axis=-1)
        side = np.where(across < 0.0, -1.0, 1.0)
        side = np.where(forced[rows, k] != 0.0, np.sign(forced[rows, k]), side)
        act = (towards > 0.0) & (sk > 0.0)
        if not act.any():
            continue
        kept = (1.0 - sk) * towards
        # rotate M (same length) until only ``kept`` of it points at the obstacle
        lateral = side * np.sqrt(np.maximum((m * m).sum(axis=-1) - kept * kept, 0.0))
        bent = kept[:, None] * radial + lateral[:, None] * tangent
        m = np.where(act[:, None], bent, m)
    return m.reshape(np.shape(motion))
