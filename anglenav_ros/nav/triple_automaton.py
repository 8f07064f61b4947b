"""n >= 4 landmarks (paper, Sec. VI): the Fig. 6 automaton on one landmark triple at a time."""

from __future__ import annotations

from itertools import combinations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import cyclic_separations, wrap_pi_array
from anglenav_ros.nav.automaton_config import AutomatonConfig
from anglenav_ros.nav.batch_automaton import (
    BASIC_CERTAIN,
    IDLE,
    REACHED,
    BatchAutomaton,
)
from anglenav_ros.nav.laws import basic_motion

__all__ = ["HANDOVER_RECOVERY", "STALL_IMPROVEMENT", "TRIPLE_SWITCH_FACTOR",
           "BatchTripleAutomaton", "triple_spreads"]

FloatArray = NDArray[np.float64]

# Hidden observations a view with the whole triple in sight takes off the hand-over count.
HANDOVER_RECOVERY = 0.5
# The stall count restarts when the all-pair error comes under this share of its best.
STALL_IMPROVEMENT = 0.9
# A triple whose own goal test holds is left for the next one only while the all-pair
# error is above this many goal tolerances (else the robot is nearly there).
TRIPLE_SWITCH_FACTOR = 10.0


def triple_spreads(goal_bearings: FloatArray, triples: NDArray[np.intp]) -> FloatArray:
    """(G, T) angle each goal sees each triple's landmarks spread over, up to 4 pi / 3.

    2 pi minus the widest gap between the three bearings: above pi exactly when the
    goal lies inside the triple's triangle (widest gap under pi), small far from it.
    """
    t = np.sort(np.mod(goal_bearings[:, triples], 2.0 * np.pi), axis=-1)  # (G, T, 3)
    gaps = np.diff(np.concatenate((t, t[..., :1] + 2.0 * np.pi), axis=-1), axis=-1)
    return np.asarray(2.0 * np.pi - gaps.max(axis=-1))


class BatchTripleAutomaton:
    """n >= 4 landmarks (paper, Sec. VI): the Fig. 6 automaton on one triple at a time.

    Three landmarks leave one ambiguity, their circle, where every point has the
    goal's separations.  With more landmarks every triple has its own circle, and
    two such circles meet only at landmarks, so a goal is near at most one of
    them.  Each goal goes through its triples in ``AutomatonConfig.triple_order``:
    ``spread``, widest first as its snapshot sees them (:func:`triple_spreads`; a
    triangle around the goal beats any other), or ``configured``, combination order.
    The automaton runs on the first; when that triple's goal test holds but the
    separations of all n cyclic pairs do not (the robot stopped at the wrong point of
    the triple's circle), it switches to the next triple and starts again from IDLE.
    A robot with a body can lose one of its triple's landmarks behind another for
    long (the bridge holds it at the occluder's bearing, up to half that one's width
    off, and the law can hold still on that estimate), or be held by its triple's law
    on a landmark's keep-out ring: :meth:`hand_over` then moves it to the next
    triple wholly in view.
    REACHED needs every |Delta theta| of the n cyclic pairs under the tolerance.
    Same interface as :class:`BatchAutomaton`, but built from goal *bearings*.
    """

    def __init__(self, goal_bearings: ArrayLike, config: AutomatonConfig | None = None,
                 law: str = "hybrid", max_triples: int | None = None,
                 ignore: ArrayLike | None = None) -> None:
        """Build the triples' automata for goals (G, n) of bearings.

        ``ignore`` (G, n) bools, optional: goal landmarks a row leaves out (at least
        three others kept): its triples, its all-pair goal test and its finishing law
        use the other landmarks only (a landmark wholly hidden at the goal).
        ``max_triples``: how many triples a row may go through, in
        ``config.triple_order`` (None: all of them; with five landmarks the first four
        in combination order all hold L1, and a robot with L1 hidden had none to hand
        over to).
        """
        b = np.array(goal_bearings, dtype=float, ndmin=2)
        g, n = b.shape
        if n < 4:
            raise ConfigError(f"BatchTripleAutomaton needs >= 4 landmarks, got {n}")
        skip = np.zeros((g, n), dtype=bool) if ignore is None else \
            np.array(np.broadcast_to(np.asarray(ignore, dtype=bool), (g, n)))
        if np.any((~skip).sum(axis=-1) < 3):
            raise ConfigError("BatchTripleAutomaton: every goal needs 3 landmarks kept")
        self.config = config or AutomatonConfig()
        every = np.array(list(combinations(range(n), 3)), dtype=np.intp)
        count = every.shape[0] if max_triples is None else min(max_triples, every.shape[0])
        # Row g's k-th triple: the k-th in config.triple_order of those it keeps whole.
        usable = ~skip[:, every].any(axis=-1)  # (G, T)
        score = triple_spreads(b, every) if self.config.triple_order == "spread" else \
            np.broadcast_to(-np.arange(every.shape[0], dtype=float), usable.shape)
        score = np.where(usable, score, -np.inf)
        order = np.argsort(-score, axis=-1, kind="stable")
        last = usable.sum(axis=-1) - 1
        self.triples = np.empty((g, count, 3), dtype=np.intp)
        for k in range(count):
            self.triples[:, k] = every[order[np.arange(g), np.minimum(k, last)]]
        self.autos = [BatchAutomaton(
            cyclic_separations(np.take_along_axis(b, self.triples[:, k], axis=1)),
            self.config, law) for k in range(count)]
        # The all-pair goal over the kept landmarks: cyclic pairs of each row's kept
        # ones, in the configured order (rows keeping all n: the n cyclic pairs).
        self.kept = np.argsort(skip, axis=-1, kind="stable")  # kept columns first
        self.kept_count = (~skip).sum(axis=-1)
        self.goal = self._kept_separations(b)
        self.stage = np.zeros(g, dtype=np.int32)
        self.state = np.full(g, IDLE, dtype=np.int8)
        self.decided_by = np.zeros(g, dtype=np.int8)
        self.error = np.full(g, np.inf)
        self.full_streak = np.zeros(g, dtype=np.int32)
        self.last_law = np.zeros(g, dtype=np.int8)
        # observations the current triple has held a landmark out of view (net of
        # HANDOVER_RECOVERY per observation with it whole)
        self.hidden_frames = np.zeros(g)
        # best all-pair error since the start or the last hand-over, and observations
        # since the error last came under STALL_IMPROVEMENT of it
        self.best_error = np.full(g, np.inf)
        self.stall_frames = np.zeros(g)
        self.stalled = np.zeros(g, dtype=bool)

    def _kept_separations(self, bearings: FloatArray) -> FloatArray:
        """(G, n) cyclic separations of each row's kept landmarks, zero-padded."""
        b = np.take_along_axis(bearings, self.kept, axis=-1)
        out = np.zeros(b.shape)
        for c in np.unique(self.kept_count):
            sel = self.kept_count == c
            out[sel, :c] = cyclic_separations(b[sel, :c])
        return out

    def __len__(self) -> int:
        return int(self.state.shape[0])

    def select(self, keep: ArrayLike) -> None:
        """Keep only the rows ``keep``, in place."""
        for auto in self.autos:
            auto.select(keep)
        for name in ("triples", "kept", "kept_count", "goal", "stage", "state",
                     "decided_by", "error", "full_streak", "last_law", "hidden_frames",
                     "best_error", "stall_frames", "stalled"):
            setattr(self, name, getattr(self, name)[keep])

    def hand_over(self, in_view: ArrayLike, frames: ArrayLike = 1.0) -> NDArray[np.bool_]:
        """Count the current triples' hidden and stalled observations; move rows at a limit.

        ``in_view`` (G, n): landmarks seen in this observation (a bridged one is not);
        ``frames`` (G,) or scalar: observations it stands for (1 on the robot).  Call it
        before :meth:`step` with the same observation.  Returns the rows moved.

        *Hidden:* each observation with a landmark of the triple out of view adds
        ``frames``; each with the triple wholly in view takes ``HANDOVER_RECOVERY`` of
        that off (a robot that shuttles in and out of a shadow's edge, the bridged
        estimate turning the law back each time, hands over too; one that passes
        behind a landmark now and then on its way does not).  At
        ``config.triple_handover_frames`` the row goes to the first later triple whose
        three landmarks are all in view.
        *Stalled:* observations since the all-pair error last came under
        ``STALL_IMPROVEMENT`` times its best (since the start or the last hand-over)
        count, at least one per call (a robot standing still still looks).  At
        ``config.triple_stall_frames`` the row goes to the next triple wholly in view
        after its own, wrapping round, and with none it starts its own one again: a
        triple whose law holds the robot on a landmark's keep-out ring, or shuttling,
        gets nowhere however long it runs, and Fig. 6 run afresh from where it stands
        can decide otherwise.  Not while the all-pair error is under
        ``TRIPLE_SWITCH_FACTOR`` goal tolerances.  A moved row starts Fig. 6 again from
        IDLE, from where it stands; a row at REACHED stays.
        """
        seen = np.asarray(in_view, dtype=bool)
        count = len(self.autos)
        r = np.arange(self.stage.shape[0])
        whole = np.stack([np.all(seen[r[:, None], self.triples[:, s]], axis=-1)
                          for s in range(count)], axis=-1)  # (G, T)
        own = whole[r, self.stage]
        f = np.broadcast_to(np.asarray(frames, dtype=float), own.shape)
        self.hidden_frames = np.where(
            own, np.maximum(self.hidden_frames - HANDOVER_RECOVERY * f, 0.0),
            self.hidden_frames + f)
        running = self.state != REACHED
        # other triples: a row with fewer triples than the others repeats its last one
        own_triple = self.triples[r, self.stage]
        other = whole & ~np.all(self.triples == own_triple[:, None, :], axis=-1)
        later = other & (np.arange(count)[None, :] > self.stage[:, None])
        hidden = (self.hidden_frames >= self.config.triple_handover_frames) & running & \
            later.any(axis=-1)
        better = self.error < STALL_IMPROVEMENT * self.best_error
        self.best_error = np.where(better, self.error, self.best_error)
        self.stall_frames = np.where(better, 0.0, self.stall_frames + np.maximum(f, 1.0))
        # nearly there (as for the switch in step): no reason to give up the triple
        near = self.error < TRIPLE_SWITCH_FACTOR * self.config.goal_tolerance
        stalled = (self.stall_frames >= self.config.triple_stall_frames) & running & \
            ~near & ~hidden
        moved = hidden | stalled
        self.stalled = stalled  # of the last call: which moves were for a stall
        if moved.any():
            # hidden: the first later triple in view; stalled: the same, else the first
            # other one in view, else its own one again
            rows = np.flatnonzero(moved)
            ahead = later[rows].any(axis=-1)
            elsewhere = np.where(other[rows].any(axis=-1), np.argmax(other[rows], axis=-1),
                                 self.stage[rows])
            self.stage[rows] = np.where(ahead, np.argmax(later[rows], axis=-1), elsewhere)
            for s, auto in enumerate(self.autos):
                auto.reset_rows(rows[self.stage[rows] == s])
            self.state[rows] = IDLE
            self.hidden_frames[rows] = 0.0
            self.stall_frames[rows] = 0.0
            self.best_error[rows] = np.inf
        return moved

    def mark_stale(self, rows: NDArray[np.intp] | None = None) -> None:
        """Re-seed the filters of every triple at the next observation."""
        for auto in self.autos:
            auto.mark_stale(rows)

    def step(self, bearings: ArrayLike, goal_test: bool | ArrayLike = True,
             extra_error: ArrayLike | None = None,
             estimated: bool | ArrayLike = False) -> FloatArray:
        """Advance every row by one observation; return motion vectors (G, 2).

        ``goal_test``, ``extra_error`` and ``estimated`` as in
        :meth:`BatchAutomaton.step` (False: this observation counts for no goal test,
        the triple's nor the all-pair one).
        """
        cfg = self.config
        b = np.asarray(bearings, dtype=float)
        motion = np.zeros((b.shape[0], 2))
        was_reached = self.state == REACHED
        for s, auto in enumerate(self.autos):
            rows = self.stage == s
            if not rows.any():
                continue
            m = auto.step(np.take_along_axis(b, self.triples[:, s], axis=1), goal_test,
                          extra_error, estimated)
            motion[rows] = m[rows]
            self.state[rows] = auto.state[rows]
            self.decided_by[rows] = auto.decided_by[rows]
            self.last_law[rows] = auto.last_law[rows]
        # (the padding is zero in both: a NaN bearing of a kept landmark stays NaN)
        raw = self.goal - self._kept_separations(b)
        self.error = np.abs(wrap_pi_array(raw)).max(axis=-1)
        if extra_error is not None:
            self.error = np.maximum(self.error, np.asarray(extra_error, dtype=float))
        under = (self.error < cfg.goal_tolerance) & np.asarray(goal_test, dtype=bool)
        self.full_streak = np.where(under, self.full_streak + 1, 0)
        sub_done = self.state == REACHED
        full_ok = self.full_streak >= cfg.reached_count
        # Close to the goal a triple's (filtered) goal test can pass on bearing noise
        # before the all-pair one: that is no reason to give up the triple.
        near = self.error < TRIPLE_SWITCH_FACTOR * cfg.goal_tolerance
        switch = sub_done & ~full_ok & ~near & (self.stage < len(self.autos) - 1)
        if switch.any():
            rows = np.flatnonzero(switch)
            self.stage[rows] += 1
            for s, auto in enumerate(self.autos):
                auto.reset_rows(rows[self.stage[rows] == s])
            self.state[rows] = IDLE
        # A triple's REACHED is never the robot's: only the all-pair goal test is.
        # Rows whose triple is done but not all pairs finish on the n-landmark basic
        # law (Eq. 1-2 over the n cyclic pairs), whose sink is the goal nearby.
        finishing = sub_done & ~full_ok & ~switch
        if finishing.any():
            rows = np.flatnonzero(finishing)
            kept = np.take_along_axis(b[rows], self.kept[rows], axis=-1)
            for c in np.unique(self.kept_count[rows]):
                sel = self.kept_count[rows] == c
                motion[rows[sel]] = basic_motion(kept[sel, :c], self.goal[rows[sel], :c])
            self.state[rows] = BASIC_CERTAIN
        self.state[full_ok | was_reached] = REACHED
        motion[self.state == REACHED] = 0.0
        return motion
