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
* :class:`BatchOcclusionBridge` (:class:`OcclusionBridge` for one robot): one landmark
  hidden behind a nearer one is carried at the occluder's bearing instead of stopping
  the robot in its shadow for ever; :func:`uncover_motion` backs away from one that
  hides all the others.
* :func:`silhouettes`: what a panoramic camera at the robot's centre sees of solid
  cylinders (bearing and width of each landmark's visible part; hidden ones missing),
  for the study's body mode.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.nav.angles import wrap_pi_array
from anglenav_ros.nav.laws import basic_motion, bend_away

__all__ = ["BRIDGE_SIDE_OFFSET", "BatchOcclusionBridge", "KeepOut", "OcclusionBridge",
           "apparent_widths", "bridge_hidden", "bridged_goal_bearings", "bridged_goal_motion",
           "cut_edge_weight", "cut_sides", "goal_shadow_motion", "hidden_occluders",
           "UNCOVER_MOTION", "ignored_goal_landmarks", "silhouettes", "uncover_motion",
           "whole_edge_bearings", "width_match_motion"]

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
    near it): chosen when the landmark first looks wider than its start width while M
    heads toward it (M's side of it), kept until it looks narrow again or M runs
    mostly tangent the other way round (``TURN_SLOPE``), where it turns with M.

    ``goal_widths`` (G, n), optional: each landmark's apparent width in the goal's own
    view.  A goal near landmark k (seen wider than ``start_width`` from the goal) must
    be reachable, so for k the keep-out starts only at the goal's width and is full
    halfway (in width) between it and ``contact_width`` (the width at contact): the
    robot may come as close to k as the goal is, and still not touch it.
    """

    AWAY_COS = 0.5  # M pointing within 60 deg of straight away from a landmark: left alone
    # the side turns with M where M's part across a landmark's direction is more than
    # this times its part towards it (45 deg off; 63 deg for rows going round one)
    TURN_SLOPE = 1.0
    TURN_SLOPE_GOING_ROUND = 2.0

    def __init__(self, count: int, n: int, start_width: float, full_width: float,
                 goal_widths: ArrayLike | None = None,
                 contact_width: float | None = None) -> None:
        if not (np.isfinite(start_width) and np.isfinite(full_width)
                and 0.0 < start_width < full_width):
            raise ValueError(f"keep-out widths need 0 < start < full, got {start_width!r}, "
                             f"{full_width!r}")
        self.start_width = float(start_width)
        self.full_width = float(full_width)
        self.side = np.zeros((count, n))
        self.start = np.full((count, n), self.start_width)
        self.full = np.full((count, n), self.full_width)
        if goal_widths is not None:
            contact = np.pi if contact_width is None else float(contact_width)
            g = np.broadcast_to(np.array(goal_widths, dtype=float, ndmin=2), (count, n))
            near_goal = np.isfinite(g) & (g > self.start_width)
            g = np.minimum(g, contact)
            self.start = np.where(near_goal, g, self.start)
            self.full = np.where(near_goal, np.maximum(self.full_width, 0.5 * (g + contact)),
                                 self.full)
            self.full = np.maximum(self.full, self.start + 1e-6)

    def select(self, keep: NDArray[np.bool_] | NDArray[np.intp]) -> None:
        """Keep only the rows ``keep``, in place."""
        self.side = self.side[keep]
        self.start = self.start[keep]
        self.full = self.full[keep]

    def reset(self) -> None:
        """Forget every side taken."""
        self.side[:] = 0.0

    def apply(self, motion: ArrayLike, bearings: ArrayLike, widths: ArrayLike,
              going_round: ArrayLike | None = None) -> tuple[FloatArray, BoolArray]:
        """Bent motion (G, 2) and whether the keep-out changed it (G,).

        ``bearings`` and ``widths`` are (G, n) rad, robot frame; a non-finite width is
        unknown and leaves that landmark alone.  The bending is
        :func:`anglenav_ros.nav.laws.keep_out_motion`'s, per landmark thresholds.
        ``going_round`` (G,) bools, optional: rows that keep their way round a landmark
        (:meth:`_keep_going_round`; the automaton passes its basic-uncertain rows).
        """
        motion_in = np.array(motion, dtype=float, ndmin=2)
        w_all = np.array(widths, dtype=float, ndmin=2)
        near_all = np.isfinite(w_all) & (w_all > self.start)
        self.side[~near_all] = 0.0
        rows = np.flatnonzero(near_all.any(axis=-1))
        acted = np.zeros(motion_in.shape[0], dtype=bool)
        if rows.size == 0:
            return motion_in, acted
        out = motion_in.copy()
        go = None if going_round is None else np.asarray(going_round, dtype=bool)[rows]
        out[rows], acted[rows] = self._apply_rows(
            rows, motion_in[rows], np.array(bearings, dtype=float, ndmin=2)[rows], w_all[rows],
            near_all[rows], go)
        return out, acted

    def _apply_rows(self, rows: NDArray[np.intp], motion_in: FloatArray, b: FloatArray,
                    w: FloatArray, near: BoolArray, going_round: BoolArray | None
                    ) -> tuple[FloatArray, BoolArray]:
        """:meth:`apply` on the rows with a near landmark."""
        m = motion_in
        side = self.side[rows]
        cos, sin = np.cos(b), np.sin(b)
        towards = m[:, :1] * cos + m[:, 1:] * sin
        across = m[:, 1:] * cos - m[:, :1] * sin
        new = near & (side == 0.0) & (towards > 0.0)
        side[new] = np.where(across[new] < 0.0, -1.0, 1.0)
        # M mostly tangent the other way round: the law itself now goes round that
        # way (the side is for M pointing at the landmark); turning M over would make
        # the robot shuttle on the keep-out ring.  Rows going round a landmark (below)
        # must keep circling for rule 4b: they turn only when M is nearer tangent.
        slope = np.full(m.shape[0], self.TURN_SLOPE) if going_round is None else np.where(
            going_round, self.TURN_SLOPE_GOING_ROUND, self.TURN_SLOPE)
        turned = near & (side != 0.0) & (across * side < 0.0) & (
            np.abs(across) > slope[:, None] * towards)
        side[turned] = -side[turned]
        self.side[rows] = side
        if going_round is not None:
            m = self._keep_going_round(m, near & going_round[:, None], side, towards, across,
                                       cos, sin, w)
        start, full = self.start[rows], self.full[rows]
        share = np.where(np.isfinite(w), (w - start) / (full - start), np.nan)
        bent = bend_away(m, b, share, side)
        return bent, np.any(bent != motion_in, axis=-1)

    def _keep_going_round(self, m: FloatArray, near: BoolArray, sides: FloatArray,
                          towards: FloatArray, across: FloatArray, cos: FloatArray,
                          sin: FloatArray, w: FloatArray) -> FloatArray:
        """Near the widest near landmark, keep M's way round it on the side taken.

        Where the basic law's field runs into a landmark (its trajectory ends there,
        Sec. II-C-1) a point robot passes through it, and rule 4b counts the passes; a
        body goes round.  Bending alone stops where the field turns back along the
        keep-out ring (M tangent, the other way): the robot would hover there, the
        law undecided.  So while the robot is going round a landmark, M's tangential
        part is mirrored to the side taken unless M points clearly away from the
        landmark (more than ``AWAY_COS`` of its length outward), where the law leads
        off by itself; the winding round it then tells rule 4b (half-turns).
        """
        k = np.argmax(np.where(near, w, -np.inf), axis=-1)
        r = np.arange(m.shape[0])
        t, a, side = towards[r, k], across[r, k], sides[r, k]
        norm = np.sqrt((m * m).sum(axis=-1))
        flip = near[r, k] & (side != 0.0) & (a * side < 0.0) & (t > -self.AWAY_COS * norm)
        if not flip.any():
            return m
        tangent = np.stack((-sin[r, k], cos[r, k]), axis=-1)
        return np.where(flip[:, None], m - 2.0 * a[:, None] * tangent, m)


def silhouettes(bearings: ArrayLike, distances: ArrayLike, landmark_radius: float,
                min_width: float) -> tuple[FloatArray, FloatArray]:
    """Bearings and apparent widths (G, n) of the visible parts of cylinders; NaN = hidden.

    Every landmark is a cylinder of ``landmark_radius`` at the given centre bearing and
    distance from the camera.  A nearer cylinder looks wider (one radius for all), so
    it hides either the whole of a farther one or one side of it: what is left is one
    arc, whose centre and width are what a tracker reports (the "visible sliver").
    Arcs narrower than ``min_width`` (rad) are not seen.
    """
    b = np.array(bearings, dtype=float, ndmin=2)
    d = np.array(distances, dtype=float, ndmin=2)
    half = 0.5 * apparent_widths(d, landmark_radius)
    lo, hi = -half.copy(), half.copy()  # visible arc of j, relative to its centre
    n = b.shape[-1]
    for j in range(n):
        for i in range(n):
            if i == j:
                continue
            nearer = d[:, i] < d[:, j]
            offset = wrap_pi_array(b[:, i] - b[:, j])  # occluder's centre seen from j's
            o_lo, o_hi = offset - half[:, i], offset + half[:, i]
            # the occluder is the wider arc, so it covers one end of j's arc (or all)
            cut_hi = nearer & (o_lo < hi[:, j]) & (o_hi >= hi[:, j])
            cut_lo = nearer & (o_hi > lo[:, j]) & (o_lo <= lo[:, j])
            hi[:, j] = np.where(cut_hi, np.minimum(hi[:, j], o_lo), hi[:, j])
            lo[:, j] = np.where(cut_lo, np.maximum(lo[:, j], o_hi), lo[:, j])
    width = hi - lo
    seen = width >= min_width
    centre = b + 0.5 * (lo + hi)
    return (np.where(seen, wrap_pi_array(centre), np.nan), np.where(seen, width, np.nan))


def cut_sides(bearings: ArrayLike, widths: ArrayLike, tolerance: float) -> FloatArray:
    """Which side of each visible landmark a wider one cuts off, and by what, (G, n).

    +W: the arc's CCW end touches the CW end of a landmark W wide (the nearer landmark
    hides j's CCW part); -W the other way round; 0 whole (or hidden, or no width).
    What a camera sees of a partly hidden landmark: its sliver ends where the
    occluder's silhouette begins (within ``tolerance`` rad,
    ``AutomatonConfig.cut_touch_tolerance``).
    """
    b = np.array(bearings, dtype=float, ndmin=2)
    w = np.array(widths, dtype=float, ndmin=2)
    out = np.zeros(b.shape)
    n = b.shape[-1]
    for j in range(n):
        for i in range(n):
            if i == j:
                continue
            with np.errstate(invalid="ignore"):
                wider = w[:, i] > w[:, j]
                gap = wrap_pi_array(b[:, i] - b[:, j])
                high = np.abs(gap - 0.5 * (w[:, i] + w[:, j])) <= tolerance
                low = np.abs(gap + 0.5 * (w[:, i] + w[:, j])) <= tolerance
            out[:, j] = np.where(wider & high, w[:, i], np.where(wider & low, -w[:, i],
                                                                 out[:, j]))
    return out


def cut_edge_weight(error: ArrayLike, full_error: float, none_error: float) -> FloatArray:
    """How much of the whole-edge shift applies at automaton ``error`` (1 near the goal).

    1 under ``full_error``, 0 over ``none_error``, linear between (an infinite error,
    before the first step, gives 0).
    """
    e = np.asarray(error, dtype=float)
    return np.asarray(np.clip((none_error - e) / (none_error - full_error), 0.0, 1.0))


def whole_edge_bearings(bearings: ArrayLike, widths: ArrayLike, cuts: ArrayLike,
                        weight: ArrayLike | None = None) -> FloatArray:
    """Bearings with each landmark cut at the goal moved to its other, whole edge.

    ``cuts`` (G, n) from :func:`cut_sides` on the goal snapshot.  A partly hidden
    landmark's sliver centre is no fixed feature of the world: the goal's separations
    taken with it are also those of another place where nothing is hidden (a false
    goal 0.2-1 m off, where the laws converge).  The edge away from the occluder is
    the tangent to the cylinder from the camera, a bearing that varies smoothly
    whether or not the other edge is hidden, so the goal snapshot and every
    observation use it instead (landmarks without a width are left as they are).
    ``weight`` (G,), optional: the part of the shift applied per row
    (:func:`cut_edge_weight`).
    """
    b = np.array(bearings, dtype=float, ndmin=2)
    w = np.array(widths, dtype=float, ndmin=2)
    c = np.broadcast_to(np.asarray(cuts, dtype=float), b.shape)
    reach = np.minimum(np.nan_to_num(w), np.abs(c))
    shift = np.where(np.isfinite(w) & (c != 0.0), -0.5 * np.sign(c) * reach, 0.0)
    if weight is not None:
        shift = shift * np.asarray(weight, dtype=float).reshape(-1, 1)
    return np.asarray(wrap_pi_array(b + shift))


def hidden_occluders(bearings: ArrayLike, distances: ArrayLike, seen: ArrayLike,
                     landmark_radius: float) -> NDArray[np.intp]:
    """Which visible landmark hides each wholly hidden one, (G, n); -1 where seen or none.

    ``bearings``/``distances`` are the landmarks' centres, ``seen`` what
    :func:`silhouettes` reports (NaN = hidden).  The occluder of a hidden j is the
    nearer visible landmark whose silhouette covers j's centre bearing (of several, the
    nearest): the landmark j went behind as the robot came there, which the occlusion
    bridge tracks on the robot.
    """
    b = np.array(bearings, dtype=float, ndmin=2)
    d = np.array(distances, dtype=float, ndmin=2)
    vis = np.isfinite(np.array(seen, dtype=float, ndmin=2))
    half = 0.5 * apparent_widths(d, landmark_radius)
    g, n = b.shape
    out = np.full((g, n), -1, dtype=np.intp)
    for j in range(n):
        hidden = ~vis[:, j]
        if not hidden.any():
            continue
        best = np.full(g, np.inf)
        for i in range(n):
            if i == j:
                continue
            covers = (vis[:, i] & (d[:, i] < d[:, j])
                      & (np.abs(wrap_pi_array(b[:, j] - b[:, i])) <= half[:, i]))
            take = hidden & covers & (d[:, i] < best)
            out[:, j] = np.where(take, i, out[:, j])
            best = np.where(take, d[:, i], best)
    return out


BRIDGE_SIDE_OFFSET = 1e-9  # rad: a bridged goal landmark's offset to the side it went behind


def bridge_hidden(seen: ArrayLike, occluders: ArrayLike, sides: ArrayLike | None = None
                  ) -> FloatArray:
    """``seen`` (G, n) with each hidden landmark put at its occluder's bearing (NaN if none).

    ``sides`` (G, n), optional: +1 / -1, the side (CCW / CW of the occluder's centre)
    each hidden landmark went behind it, as the bridge last saw it.  The landmark is
    then put ``BRIDGE_SIDE_OFFSET`` to that side: the separation to its occluder is
    0+ or 2 pi-, the retinotopic order the goal really has.  (Exactly 0 would read as
    one order on both sides of the landmark line, and the law, continuous across the
    line near it, would be driven the wrong way far from it.)
    """
    s = np.array(seen, dtype=float, ndmin=2)
    occ = np.asarray(occluders, dtype=np.intp).reshape(s.shape)
    at = np.take_along_axis(s, np.maximum(occ, 0), axis=-1)
    if sides is not None:
        at = wrap_pi_array(at + BRIDGE_SIDE_OFFSET * np.sign(
            np.asarray(sides, dtype=float).reshape(s.shape)))
    return np.where(np.isfinite(s), s, np.where(occ >= 0, at, np.nan))


def width_match_motion(bearings: ArrayLike, widths: ArrayLike, goal_widths: ArrayLike,
                       goal_occluders: ArrayLike, every_landmark: bool = False
                       ) -> tuple[FloatArray, FloatArray]:
    """Width-matching term for goals recorded with a landmark bridged, and its error.

    A goal snapshot taken where landmark j is wholly hidden behind O holds j at O's
    bearing (:func:`bridge_hidden`).  The bearing terms then fix only the angles to O
    and the others: a circle through O, which the shadow crosses along an arc, so the
    goal is not isolated by bearings there.  O's apparent width fixes the distance to
    O: for every occluder O of the goal (``goal_occluders`` (G, n), -1 = none) the
    term is ``e_O * u_O`` with ``e_O = (w_goal - w) / max(w_goal, w)`` in (-1, 1) (about
    the relative distance error) and ``u_O`` the unit vector at O's bearing: the robot
    moves away from O where O looks wider than in the goal view, towards it where it
    looks narrower.  Returns the term (G, 2) and max |e_O| (G,), 0 for rows without a
    bridged goal and inf where an occluder's width is not seen now (no goal test).

    ``every_landmark``: on rows with a bridged goal, the term and the error cover every
    landmark with a width in both views, not only the occluders.  In the shadow the
    angle A-O and O's width leave two points, the goal and its mirror image across the
    diameter of the circle through A, O and the goal; when both lie in the shadow the
    camera sees the same there but for A's width, which tells them apart.
    """
    b = np.array(bearings, dtype=float, ndmin=2)
    w = np.array(widths, dtype=float, ndmin=2)
    gw = np.broadcast_to(np.array(goal_widths, dtype=float, ndmin=2), b.shape)
    occ = np.broadcast_to(np.array(goal_occluders, dtype=np.intp, ndmin=2), b.shape)
    g, n = b.shape
    is_occ = np.zeros((g, n), dtype=bool)
    rows = np.arange(g)
    for j in range(n):
        there = occ[:, j] >= 0
        is_occ[rows[there], occ[there, j]] = True
    if every_landmark:
        is_occ = is_occ | (is_occ.any(axis=-1, keepdims=True) & np.isfinite(gw))
    known = is_occ & np.isfinite(w) & np.isfinite(gw) & np.isfinite(b)
    e = np.where(known, (gw - w) / np.maximum(np.maximum(gw, w), 1e-12), 0.0)
    bz = np.where(np.isfinite(b), b, 0.0)
    motion = np.stack(((e * np.cos(bz)).sum(axis=-1), (e * np.sin(bz)).sum(axis=-1)), axis=-1)
    err = np.abs(e).max(axis=-1) if n else np.zeros(g)
    err = np.where((is_occ & ~known).any(axis=-1), np.inf, err)
    return motion, err


SHADOW_ALIGN_ERROR = 0.1  # width error (relative) above which the goal's shadow is followed


def goal_shadow_motion(bearings: ArrayLike, goal_separations: ArrayLike,
                       width_motion: ArrayLike, width_error: ArrayLike,
                       goal_occluders: ArrayLike) -> FloatArray:
    """Motion (G, 2) in the goal's own shadow: the basic law (Eq. 1-2) plus the width term.

    Where the view is bridged as the goal was (hidden j at occluder O in both), the
    separations of (j, A) and (A, O) carry the same error with opposite bisectors, so
    they add in the basic law and cancel in the complementary law (Algorithm 1, M_nlp
    minus the others): there the complementary law would leave only the width term
    and never correct the angle A-O.  So the basic law over every cyclic pair, whose
    sink is the goal, plus :func:`width_match_motion`'s term, is used there whatever
    the automaton's law.  The shadow is a strip about a landmark wide running away
    from O, the goal in it: while O's width is off by more than ``SHADOW_ALIGN_ERROR``
    the part across O's direction of the basic law and of the width term (the other
    landmarks' widths pull sideways too) is scaled down (to nothing at twice that), so
    the robot runs along the strip to the goal's distance instead of leaving it
    sideways, and corrects the angle A-O near there.  (Scaling the basic law's part
    alone left robots at the strip's edge, the width term pushing them out and the law
    outside pulling them back in.)
    """
    b = np.array(bearings, dtype=float, ndmin=2)
    basic = np.asarray(basic_motion(b, goal_separations))
    occ = np.array(goal_occluders, dtype=np.intp, ndmin=2)
    first = np.take_along_axis(occ, np.argmax(occ >= 0, axis=-1)[:, None], axis=-1)[:, 0]
    at = np.take_along_axis(b, np.maximum(first, 0)[:, None], axis=-1)[:, 0]
    u = np.stack((np.cos(at), np.sin(at)), axis=-1)
    total = basic + np.asarray(width_motion)
    radial = (total * u).sum(axis=-1, keepdims=True) * u
    e = np.asarray(width_error, dtype=float).reshape(-1)
    keep = np.clip(2.0 - np.abs(e) / SHADOW_ALIGN_ERROR, 0.0, 1.0)[:, None]
    keep = np.where((first >= 0)[:, None], keep, 1.0)
    return np.asarray(radial + keep * (total - radial))


def bridged_goal_motion(motion: ArrayLike, bearings: ArrayLike, widths: ArrayLike,
                        goal_separations: ArrayLike, goal_widths: ArrayLike,
                        goal_occluders: ArrayLike, as_goal: ArrayLike) -> FloatArray:
    """The law's motion (G, 2) for goals recorded with landmarks bridged (others as given).

    In the goal's own shadow (``as_goal``: the view bridged as the goal's) the robot
    follows :func:`goal_shadow_motion` with every landmark's width matched; outside it
    the automaton's law, whose bearings lead into the shadow (an occluders' width term
    beside the shadow was tried and lost goals).  The per-robot automaton and the
    study's body mode both call this after the automaton's step (its goal test used
    :func:`width_match_motion`'s every-landmark error).
    """
    m = np.array(motion, dtype=float, ndmin=2).copy()
    b = np.array(bearings, dtype=float, ndmin=2)
    w = np.array(widths, dtype=float, ndmin=2)
    occ = np.broadcast_to(np.array(goal_occluders, dtype=np.intp, ndmin=2), b.shape)
    rows = np.flatnonzero(np.asarray(as_goal, dtype=bool).reshape(-1)
                          & (occ >= 0).any(axis=-1))
    if rows.size:
        gw = np.broadcast_to(np.array(goal_widths, dtype=float, ndmin=2), b.shape)
        width_motion, error = width_match_motion(b[rows], w[rows], gw[rows], occ[rows],
                                                 every_landmark=True)
        goal = np.broadcast_to(np.array(goal_separations, dtype=float, ndmin=2), b.shape)
        m[rows] = goal_shadow_motion(b[rows], goal[rows], width_motion, error, occ[rows])
    return m


class BatchOcclusionBridge:
    """Which visible landmark hides each missing one, for G robots (n >= 3 landmarks).

    :meth:`fill` takes the bearings and widths seen, (G, n) with NaN for a missing
    landmark (and an unknown width).  The bridge remembers where each landmark was last
    seen (or last bridged).  When landmark j goes missing, its occluder is the visible
    landmark i that, at that last sighting, held j's bearing within its apparent width
    (i looking wider than j), widened by how far i has moved since against the other
    visible landmarks (a turn of the robot moves every bearing alike and must not
    count); of several such i, the one whose bearing lay closest to j's.  A landmark
    never seen yet is taken to be behind the widest landmark seen (an occluder is
    nearer than what it hides).  The occluder is kept while j stays hidden and i in
    view; near a landmark that looks wide several farther ones can be behind it, each
    bridged.  j is taken at i's bearing (Eq. 1-2 are continuous across the landmark
    line, so no side has to be chosen), for at most ``max_frames`` bridged
    observations in a row (``first_frames`` before any complete one); :meth:`fill`'s
    ``cost`` says how many observations one call stands for (1 on the robot).

    ``expected`` (G, n), optional in :meth:`fill`: the goal snapshot's own occluders
    (-1 = seen at the goal).  A row bridged exactly as its goal was recorded is where
    the goal's view is (its goal lies in that shadow): those observations are not
    limited by the frame count, and a missing landmark for which tracking found no
    occluder is put behind the goal's occluder when that one is in view.
    """

    def __init__(self, count: int, n: int, max_frames: int, first_frames: int) -> None:
        self.max_frames = int(max_frames)
        self.first_frames = int(first_frames)
        self.last_bearings = np.zeros((count, n))
        self.last_widths = np.full((count, n), np.nan)
        self.seen = np.zeros((count, n), dtype=bool)
        self.occluder = np.full((count, n), -1, dtype=np.intp)
        self.has_full = np.zeros(count, dtype=bool)
        self.frames = np.zeros(count)
        # the side (+1 CCW, -1 CW of the occluder's centre) each hidden landmark went
        # behind it, from its last sighting; 0 = seen or never bridged
        self.side = np.zeros((count, n))
        self.side_of = np.full((count, n), -1, dtype=np.intp)  # occluder that side is of

    _ROWS = ("last_bearings", "last_widths", "seen", "occluder", "has_full", "frames",
             "side", "side_of")

    def select(self, keep: NDArray[np.bool_] | NDArray[np.intp]) -> None:
        """Keep only the rows ``keep``, in place."""
        for name in self._ROWS:
            setattr(self, name, getattr(self, name)[keep])

    def reset(self) -> None:
        """Forget every sighting, occluder and bridged count."""
        self.last_widths[:] = np.nan
        self.seen[:] = False
        self.occluder[:] = -1
        self.has_full[:] = False
        self.frames[:] = 0.0
        self.side[:] = 0.0
        self.side_of[:] = -1

    def hold_left_out(self, bearings: ArrayLike, left_out: ArrayLike,
                      fallback: ArrayLike) -> FloatArray:
        """``bearings`` (G, n) with each left-out landmark out of sight held in place.

        A landmark the goal leaves out (:func:`ignored_goal_landmarks`) is no gap to
        bridge: the law does not use its bearing.  Missing, it stays where the bridge
        last saw it (``fallback`` (G, n) if never), with no width, so it hides nothing
        and bends nothing.
        """
        b = np.array(bearings, dtype=float, ndmin=2)
        gone = np.asarray(left_out, dtype=bool) & ~np.isfinite(b)
        return np.where(gone, np.where(self.seen, self.last_bearings,
                                       np.asarray(fallback, dtype=float)), b)

    def occluders(self, bearings: ArrayLike, widths: ArrayLike) -> NDArray[np.intp]:
        """Occluder index (G, n) of each missing landmark; -1 where seen or none found.

        Does not change the bridge's memory (:meth:`fill` does).
        """
        b = np.array(bearings, dtype=float, ndmin=2)
        w = np.array(widths, dtype=float, ndmin=2)
        g, n = b.shape
        visible = np.isfinite(b)
        out = np.full((g, n), -1, dtype=np.intp)
        some = (~visible).any(axis=-1) & visible.any(axis=-1)
        if n < 3 or not some.any():
            return out
        rows = np.flatnonzero(some)
        bv, wv, vis = b[rows], w[rows], visible[rows]
        known = vis & np.isfinite(wv)
        widest = np.argmax(np.where(known, wv, -np.inf), axis=-1)
        first = np.where(known.any(axis=-1), widest, -1)
        last_b, last_w = self.last_bearings[rows], self.last_widths[rows]
        seen, kept = self.seen[rows], self.occluder[rows]
        bz = np.where(vis, bv, 0.0)  # missing bearings out of the arithmetic
        # How far each visible i moved against the other visible landmarks since it was
        # last seen (a turn of the robot moves every bearing alike).
        moved = np.full((rows.size, n), -np.inf)
        for i in range(n):
            others = np.zeros(rows.size, dtype=bool)
            for k in range(n):
                if k == i:
                    continue
                there = vis[:, k]
                turn = np.abs(wrap_pi_array((bz[:, i] - bz[:, k])
                                            - (last_b[:, i] - last_b[:, k])))
                moved[:, i] = np.where(there, np.maximum(moved[:, i], turn), moved[:, i])
                others |= there
            alone = np.abs(wrap_pi_array(bz[:, i] - last_b[:, i]))
            moved[:, i] = np.where(others, moved[:, i], alone)
        r = np.arange(rows.size)
        for j in range(n):
            hidden = ~vis[:, j]
            if not hidden.any():
                continue
            keep = hidden & (kept[:, j] >= 0) & vis[r, np.maximum(kept[:, j], 0)]
            width_j = last_w[:, j]
            best_gap = np.full(rows.size, np.inf)
            best = np.full(rows.size, -1, dtype=np.intp)
            for i in range(n):
                if i == j:
                    continue
                ok = known[:, i] & np.isfinite(width_j) & (wv[:, i] > width_j)
                gap = np.abs(wrap_pi_array(last_b[:, j] - last_b[:, i]))
                take = ok & (gap <= wv[:, i] + moved[:, i]) & (gap < best_gap)
                best = np.where(take, i, best)
                best_gap = np.where(take, gap, best_gap)
            chosen = np.where(keep, kept[:, j], np.where(seen[:, j], best, first))
            out[rows, j] = np.where(hidden, chosen, -1)
        return out

    def fill(self, bearings: ArrayLike, widths: ArrayLike, cost: ArrayLike = 1.0,
             expected: ArrayLike | None = None) -> tuple[FloatArray, BoolArray, BoolArray]:
        """Bearings with the bridged landmarks filled in, which rows were bridged, which lost.

        Lost rows (a landmark missing and not bridged) keep NaN where it was missing.
        After the call :attr:`occluder` holds each row's occluders (-1 = seen or lost).
        """
        b = np.array(bearings, dtype=float, ndmin=2)
        w = np.array(widths, dtype=float, ndmin=2)
        missing = ~np.isfinite(b)
        complete = ~missing.any(axis=-1)
        self.has_full |= complete
        self.frames[complete] = 0.0
        occluder = self.occluders(b, w)
        as_goal = np.zeros(b.shape[0], dtype=bool)
        if expected is not None:
            exp = np.broadcast_to(np.asarray(expected, dtype=np.intp), b.shape)
            in_view = np.take_along_axis(~missing, np.maximum(exp, 0), axis=-1)
            occluder = np.where(missing & (occluder < 0) & (exp >= 0) & in_view, exp, occluder)
            as_goal = ~complete & np.all(np.where(missing, occluder, -1) == exp, axis=-1)
        limit = np.where(self.has_full, self.max_frames, self.first_frames)
        found = np.all(~missing | (occluder >= 0), axis=-1)
        bridged = ~complete & found & ((self.frames < limit) | as_goal)
        filled = b.copy()
        rows = np.flatnonzero(bridged)
        if rows.size:
            at = np.take_along_axis(b[rows], np.maximum(occluder[rows], 0), axis=-1)
            filled[rows] = np.where(missing[rows], at, b[rows])
            charged = np.where(as_goal, 0.0, np.broadcast_to(np.asarray(cost, dtype=float),
                                                             bridged.shape))
            self.frames[rows] += charged[rows]
        vis = ~missing
        self._note_sides(vis, np.where(missing & bridged[:, None], occluder, -1))
        # Remember every sighting; a bridged landmark is remembered where it was put
        # (with its last width), so one hidden behind a landmark that goes behind
        # another in turn follows it.
        self.last_bearings = np.where(vis | bridged[:, None], np.nan_to_num(filled),
                                      self.last_bearings)
        self.last_widths = np.where(vis, w, self.last_widths)
        self.seen |= vis
        self.occluder = np.where(missing & bridged[:, None], occluder, -1)
        return filled, bridged, ~complete & ~bridged

    def _note_sides(self, visible: BoolArray, occluder: NDArray[np.intp]) -> None:
        """Side of its (new) occluder each hidden landmark was last seen on; 0 when seen.

        Taken from the bearings before this frame's update: the hidden landmark's last
        sighting (or where it was last put) against its occluder's last bearing.
        """
        at = np.take_along_axis(self.last_bearings, np.maximum(occluder, 0), axis=-1)
        side = np.where(wrap_pi_array(self.last_bearings - at) < 0.0, -1.0, 1.0)
        fresh = (occluder >= 0) & (occluder != self.side_of)
        self.side = np.where(visible, 0.0, np.where(fresh, side, self.side))
        self.side_of = np.where(visible, -1, np.where(occluder >= 0, occluder, self.side_of))


class OcclusionBridge:
    """:class:`BatchOcclusionBridge` for one robot, on ``{id: value}`` mappings."""

    def __init__(self, ids: tuple[str, ...], max_frames: int, first_frames: int) -> None:
        self.ids = ids
        self.batch = BatchOcclusionBridge(1, len(ids), max_frames, first_frames)

    def reset(self) -> None:
        """Forget the last complete observation and the bridged count."""
        self.batch.reset()

    def fill(self, seen: Mapping[str, float], widths: Mapping[str, float] | None,
             expected: NDArray[np.intp] | None = None) -> dict[str, float] | None:
        """Every id's bearing, one hidden landmark bridged; None when that is not possible.

        ``widths`` None (unknown) bridges nothing.  A complete ``seen`` comes back as is.
        ``expected`` (n,): the goal's occluder indices (:meth:`BatchOcclusionBridge.fill`).
        """
        b = np.array([float(seen.get(i, np.nan)) for i in self.ids])
        w = np.array([float(widths.get(i, np.nan)) if widths is not None else np.nan
                      for i in self.ids])
        if widths is None and not np.all(np.isfinite(b)):
            return None
        filled, _, lost = self.batch.fill(
            b[None, :], w[None, :], expected=None if expected is None else expected[None, :])
        if lost[0]:
            return None
        return {i: float(v) for i, v in zip(self.ids, filled[0])}

    def occluders(self) -> NDArray[np.intp]:
        """The last :meth:`fill`'s occluder index per landmark (n,), -1 = seen or none."""
        return np.asarray(self.batch.occluder[0])

    def hidden(self) -> dict[str, tuple[str, float]]:
        """The last :meth:`fill`'s bridged landmarks: ``{hidden: (occluder, side)}``.

        ``side`` is +1 / -1: the hidden landmark went behind its occluder on the CCW /
        CW side (its last sighting), the side :func:`bridged_goal_bearings` offsets it to.
        Only landmarks seen since the last :meth:`reset` count: of one never seen, the
        bridge guesses the occluder (the widest in view) and cannot know the side.
        """
        occ, side, seen = self.batch.occluder[0], self.batch.side[0], self.batch.seen[0]
        return {self.ids[j]: (self.ids[int(occ[j])], float(side[j]))
                for j in range(len(self.ids)) if occ[j] >= 0 and seen[j] and side[j] != 0.0}


def bridged_goal_bearings(seen: Mapping[str, float], ids: tuple[str, ...] | list[str],
                          hidden: Mapping[str, tuple[str, float]]) -> dict[str, float]:
    """A goal snapshot's bearings with wholly hidden landmarks recorded bridged.

    ``seen`` holds the visible landmarks' bearings, ``hidden`` ``{hidden: (occluder,
    side)}`` (:meth:`OcclusionBridge.hidden`).  Each hidden landmark is put at its
    occluder's bearing, ``BRIDGE_SIDE_OFFSET`` to ``side`` (:func:`bridge_hidden`), as
    the goal of ``HybridAutomaton(..., goal_occluders=...)`` expects.  ValueError when
    a landmark of ``ids`` is neither seen nor hidden behind a seen one.
    """
    order = list(ids)
    problems = [k for k in order if k not in seen and (
        k not in hidden or hidden[k][0] not in seen or hidden[k][0] == k)]
    if problems:
        raise ValueError(f"landmark(s) {problems} missing and not hidden behind a landmark "
                         "in view")
    index = {k: i for i, k in enumerate(order)}
    b = np.array([float(seen.get(k, np.nan)) for k in order])
    occ = np.array([index[hidden[k][0]] if k not in seen else -1 for k in order],
                   dtype=np.intp)
    sides = np.array([float(hidden[k][1]) if k not in seen else 0.0 for k in order])
    out = bridge_hidden(b[None], occ[None], sides[None])[0]
    return {k: float(v) for k, v in zip(order, out)}


def ignored_goal_landmarks(occluders: NDArray[np.intp]) -> NDArray[np.bool_]:
    """(G, n) goal landmarks an n >= 4 automaton leaves out: wholly hidden at the goal.

    Where at least three others are seen, those fix the goal (their circle aside) and a
    bridged bearing, off by up to the occluder's half width, is no help.
    """
    hidden = np.asarray(occluders) >= 0
    if hidden.shape[-1] < 4:
        return np.zeros(hidden.shape, dtype=bool)
    return hidden & ((~hidden).sum(axis=-1) >= 3)[..., None]


UNCOVER_MOTION = 1e-6  # |M| at or below which the robot stands (the shaper's min_motion)


def uncover_motion(motion: ArrayLike, bearings: ArrayLike, occluders: ArrayLike,
                   goal_occluders: ArrayLike, ignored: ArrayLike | None = None
                   ) -> tuple[FloatArray, BoolArray]:
    """Back away from a landmark that hides every other one; which rows did.

    Close to a landmark that looks wide, the others can all go behind it.  Bridged at
    its bearing (:class:`BatchOcclusionBridge`), they make every separation zero: the
    law's motion vanishes (or points anywhere), and a robot there stays for ever,
    until the bridge's frames run out and it stops.  Where at most one landmark is
    seen (``occluders`` (G, n), -1 = seen; ``ignored`` ones left out of the goal do
    not count), the goal's view (``goal_occluders``) had at least two, and the motion
    is no more than ``UNCOVER_MOTION`` (a base would not follow it), the motion is a
    unit vector straight away from the occluder's bearing: the landmark looks
    narrower at every step and the hidden ones come out from behind it.  (A motion
    that still moves the robot is kept: next to a goal close to that landmark the
    law's motion, bent round it by the keep-out, is the way there; backing away from
    every such view lost those goals.)  Other rows keep ``motion``.
    """
    m = np.array(motion, dtype=float, ndmin=2).copy()
    b = np.array(bearings, dtype=float, ndmin=2)
    occ = np.array(occluders, dtype=np.intp, ndmin=2)
    goal_occ = np.broadcast_to(np.array(goal_occluders, dtype=np.intp, ndmin=2), occ.shape)
    left_out = np.zeros(occ.shape, dtype=bool) if ignored is None else np.broadcast_to(
        np.array(ignored, dtype=bool, ndmin=2), occ.shape)
    seen_now = ((occ < 0) & ~left_out).sum(axis=-1)
    seen_at_goal = ((goal_occ < 0) & ~left_out).sum(axis=-1)
    still = np.sqrt((m * m).sum(axis=-1)) <= UNCOVER_MOTION
    rows = still & (seen_now <= 1) & (seen_at_goal >= 2) & (occ >= 0).any(axis=-1)
    if rows.any():
        first = np.argmax(occ[rows] >= 0, axis=-1)
        by = np.take_along_axis(occ[rows], first[:, None], axis=-1)
        at = np.take_along_axis(b[rows], by, axis=-1)[:, 0]
        m[rows] = -np.stack((np.cos(at), np.sin(at)), axis=-1)
    return m, np.asarray(rows)
