"""The Fig. 6 automaton vectorised over G goals (struct of arrays, no per-goal Python loop).

Used by the reachability study over thousands of goals and, as a batch of one, by the
per-robot :class:`anglenav_ros.nav.hybrid_automaton.HybridAutomaton`.  The rules are
the predicates of :mod:`anglenav_ros.nav.rules`, called with the automaton's
hysteresis; this module holds only their bookkeeping (filters, streaks, memories).
"""

from __future__ import annotations

from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import _mod_2pi, cyclic_separations, wrap_pi_array
from anglenav_ros.nav.automaton_config import AutomatonConfig
from anglenav_ros.nav.laws import basic_motion, complementary_motion, nearest_pair_index
from anglenav_ros.nav.rules import (
    RuleId,
    at_nlp_circle,
    count_landmark_passes,
    in_triangle,
    inside_landmark_goal_circle,
    rule1_goal_in_triangle,
    rule2_goal_in_h,
    rule3_applicable,
    rule3_goal_in_circle,
    rule4_landmark_loop,
    rule4_no_progress,
    rule4_unreachable,
)

__all__ = [
    "BASIC_CERTAIN",
    "BASIC_UNCERTAIN",
    "COMPLEMENTARY",
    "IDLE",
    "LOST",
    "REACHED",
    "STATES",
    "BatchAutomaton",
    "State",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class State(str, Enum):
    """Discrete states of the hybrid system (Fig. 6), with idle/reached/lost around them."""

    IDLE = "idle"
    BASIC_UNCERTAIN = "basic_uncertain"
    BASIC_CERTAIN = "basic_certain"
    COMPLEMENTARY = "complementary"
    REACHED = "reached"
    LOST = "lost"


# Integer codes used by the vectorised automaton (index into STATES).
IDLE, BASIC_UNCERTAIN, BASIC_CERTAIN, COMPLEMENTARY, REACHED, LOST = range(6)
STATES = (State.IDLE, State.BASIC_UNCERTAIN, State.BASIC_CERTAIN, State.COMPLEMENTARY,
          State.REACHED, State.LOST)


class BatchAutomaton:
    """The Fig. 6 automaton for G goals at once.

    ``goal_separations`` is (G, n).  :meth:`step` takes current bearings (G, n)
    (robot frame) and returns motion vectors (G, 2) in the same frame; ``state``
    holds integer state codes (see ``STATES``), ``decided_by`` a :class:`RuleId`
    value per row.  :meth:`select` drops rows.
    """

    def __init__(self, goal_separations: ArrayLike, config: AutomatonConfig | None = None,
                 law: str = "hybrid") -> None:
        if law not in ("hybrid", "basic", "complementary"):
            raise ConfigError(f"law must be hybrid, basic or complementary, got {law!r}")
        goal = np.array(goal_separations, dtype=float, ndmin=2)
        self.config = config or AutomatonConfig()
        self.law = law
        self.goal = goal
        g, n = goal.shape
        self.n = n
        self.nlp = nearest_pair_index(goal)
        self.goal_in_triangle = rule1_goal_in_triangle(goal)
        self.state = np.full(g, IDLE, dtype=np.int8)
        self.decided_by = np.zeros(g, dtype=np.int8)
        self.error_f = np.zeros((g, n))
        self.error = np.full(g, np.inf)
        self.fresh = np.ones(g, dtype=bool)
        self.reached_streak = np.zeros(g, dtype=np.int32)
        self.rule2_streak = np.zeros(g, dtype=np.int32)
        self.rule3_armed = np.zeros(g, dtype=bool)
        self.in_triangle = np.zeros(g, dtype=bool)
        self.was_in_triangle = np.zeros(g, dtype=bool)
        self.inside = np.zeros((g, n), dtype=bool)
        self.last_circle = np.full(g, -1, dtype=np.int32)
        self.monitoring = np.zeros(g, dtype=np.int32)
        self.run_min = np.full(g, np.inf)
        self.rise_streak = np.zeros(g, dtype=np.int32)
        self.total_min = np.full(g, np.inf)
        self.progress_streak = np.zeros(g, dtype=np.int32)
        self.last_law = np.zeros(g, dtype=np.int8)  # last moving state (1-3), 0 = none
        self.prev_sep = np.zeros((g, n))
        self.passes = np.zeros((g, n), dtype=np.int32)
        self.winding = np.zeros((g, n))
        self.pending_pass = np.zeros((g, n), dtype=bool)
        self._non_nlp = np.arange(n)[None, :] != self.nlp[:, None]

    def __len__(self) -> int:
        return int(self.state.shape[0])

    _ROWS = ("goal", "nlp", "goal_in_triangle", "state", "decided_by", "error_f", "error",
             "fresh", "reached_streak", "rule2_streak", "rule3_armed", "in_triangle",
             "was_in_triangle", "inside", "last_circle", "monitoring", "run_min",
             "rise_streak", "total_min", "progress_streak", "last_law", "prev_sep", "passes",
             "winding", "pending_pass", "_non_nlp")

    def select(self, keep: ArrayLike) -> None:
        """Keep only the rows ``keep`` (boolean mask or indices), in place."""
        for name in self._ROWS:
            setattr(self, name, getattr(self, name)[keep])

    def reset_rows(self, rows: NDArray[np.intp]) -> None:
        """Put ``rows`` back to IDLE (same goals), forgetting their rule bookkeeping."""
        rows = np.asarray(rows, dtype=np.intp)
        if rows.size == 0:
            return
        fresh = BatchAutomaton(self.goal[rows], self.config, self.law)
        for name in self._ROWS:
            getattr(self, name)[rows] = getattr(fresh, name)

    def mark_stale(self, rows: NDArray[np.intp] | None = None) -> None:
        """Re-seed the filters at the next observation (after a gap in the data)."""
        if rows is None:
            self.fresh[:] = True
        else:
            self.fresh[np.asarray(rows, dtype=np.intp)] = True

    def step(self, bearings: ArrayLike, goal_test: bool | ArrayLike = True,
             extra_error: ArrayLike | None = None,
             estimated: bool | ArrayLike = False) -> FloatArray:
        """Advance every row by one observation; return motion vectors (G, 2).

        ``goal_test`` (bool or (G,) bools): where False, this observation cannot count
        toward the goal test (Sec. II-B) and restarts its streak, e.g. an observation in
        which a hidden landmark's bearing was filled in.  ``extra_error`` (G,),
        optional: a further error the goal test needs under the tolerance, kept in
        ``error`` (the width match of a goal recorded with a landmark bridged,
        :func:`anglenav_ros.nav.solid_landmarks.width_match_motion`).  ``estimated``
        (bool or (G,) bools): the bearings hold a hidden landmark carried at its
        occluder's bearing (off by up to the occluder's half width) or a partly hidden
        one estimated from its sliver; rule 4's rising error is not watched on such an
        observation (its streak and running minimum are kept as they were): the jump
        at a shadow's edge is the estimate's, not the law's, and it made rule 4 give
        up goals the basic law reaches.
        """
        cfg = self.config
        b = np.asarray(bearings, dtype=float)
        sep = cyclic_separations(b)
        raw = wrap_pi_array(self.goal - sep)  # wrapped differences, (-pi, pi]
        fresh = self.fresh
        if fresh.any():
            self.error_f[fresh] = raw[fresh]
            self.prev_sep[fresh] = sep[fresh]
            self.fresh[:] = False
        # Exponential filter, wrap-safe: e <- e + alpha * wrap(e_new - e).
        upd = wrap_pi_array(raw - self.error_f)
        self.error_f = wrap_pi_array(self.error_f + cfg.filter_alpha * upd)
        self.error = np.abs(self.error_f).max(axis=-1)
        if extra_error is not None:
            self.error = np.maximum(self.error, np.asarray(extra_error, dtype=float))

        state = self.state
        idle = state == IDLE
        if idle.any():
            start = {"hybrid": BASIC_UNCERTAIN, "basic": BASIC_CERTAIN,
                     "complementary": COMPLEMENTARY}[self.law]
            state[idle] = start
            if self.law == "hybrid" and cfg.use_rule3:
                sep_f = _mod_2pi(self.goal[idle] - self.error_f[idle])
                self.rule3_armed[idle] = rule3_applicable(sep_f, self.goal[idle],
                                                          self.nlp[idle])
                self.inside[idle] = inside_landmark_goal_circle(sep_f, self.goal[idle])
                self.in_triangle[idle] = in_triangle(sep_f, cfg.hull_margin)

        uncertain = state == BASIC_UNCERTAIN
        if uncertain.any():
            held = np.broadcast_to(np.asarray(estimated, dtype=bool), state.shape)
            self._apply_rules(np.flatnonzero(uncertain), sep, held)
        self.prev_sep = sep

        moving = (state == BASIC_UNCERTAIN) | (state == BASIC_CERTAIN) | (state == COMPLEMENTARY)
        self.last_law = np.where(moving, state, self.last_law).astype(np.int8)
        under = moving & (self.error < cfg.goal_tolerance) & np.asarray(goal_test, dtype=bool)
        self.reached_streak = np.where(under, self.reached_streak + 1, 0)
        done = under & (self.reached_streak >= cfg.reached_count)
        state[done] = REACHED

        motion = np.zeros((b.shape[0], 2))
        basic_rows = (state == BASIC_UNCERTAIN) | (state == BASIC_CERTAIN)
        comp_rows = state == COMPLEMENTARY
        if basic_rows.all():
            motion = basic_motion(b, self.goal)
        elif basic_rows.any():
            motion[basic_rows] = basic_motion(b[basic_rows], self.goal[basic_rows])
        if comp_rows.all():
            motion = complementary_motion(b, self.goal, self.nlp)
        elif comp_rows.any():
            motion[comp_rows] = complementary_motion(b[comp_rows], self.goal[comp_rows],
                                                     self.nlp[comp_rows])
        return motion

    def _apply_rules(self, rows: NDArray[np.intp], sep: FloatArray,
                     estimated: BoolArray) -> None:
        """Rules 1-4 (Sec. IV-B) for the basic-uncertain ``rows``, in the paper's order.

        The rules see the filtered separations; each one that must hold
        ``confirm_count`` observations keeps its streak here.  ``estimated`` (G,):
        :meth:`step`'s, which rule 4 does not watch.
        """
        cfg = self.config
        state = self.state
        goal = self.goal[rows]
        err = self.error_f[rows]
        sep_f = _mod_2pi(goal - err)
        undecided = np.ones(rows.shape[0], dtype=bool)

        def decide(mask: BoolArray, new_state: int, rule: RuleId) -> None:
            hit = undecided & mask
            if hit.any():
                state[rows[hit]] = new_state
                self.decided_by[rows[hit]] = int(rule)
                undecided[hit] = False

        if cfg.use_rule1:
            decide(self.goal_in_triangle[rows], BASIC_CERTAIN, RuleId.GOAL_IN_TRIANGLE)

        # A in the triangle, with hysteresis (rule 3 watches it being left).
        was_in = self.in_triangle[rows]
        now_in = in_triangle(sep_f, cfg.hull_margin, was=was_in)
        self.in_triangle[rows] = now_in

        if cfg.use_rule2:
            hit2 = rule2_goal_in_h(sep_f, goal, cfg.hull_margin)
            streak = np.where(hit2, self.rule2_streak[rows] + 1, 0)
            self.rule2_streak[rows] = streak
            decide(streak >= cfg.confirm_count, BASIC_CERTAIN, RuleId.GOAL_IN_H)

        if cfg.use_rule3:
            armed = self.rule3_armed[rows] & undecided
            if armed.any():
                prev_inside = self.inside[rows]
                inside = inside_landmark_goal_circle(sep_f, goal, cfg.circle_margin,
                                                     was=prev_inside)
                entered = inside & ~prev_inside
                last = self.last_circle[rows]
                # Highest-index circle entered this step; several at once are rare.
                any_entered = entered.any(axis=-1)
                newest = self.n - 1 - np.argmax(entered[:, ::-1], axis=-1)
                last = np.where(armed & any_entered, newest, last)
                self.last_circle[rows] = last
                self.inside[rows] = inside
                was = self.was_in_triangle[rows] | now_in
                self.was_in_triangle[rows] = was
                leaving = armed & was & ~now_in & was_in
                in_circle = rule3_goal_in_circle(last, self.nlp[rows])
                if cfg.rule3_commits_basic:
                    decide(leaving & in_circle, BASIC_CERTAIN, RuleId.GOAL_IN_CIRCLE)
                decide(leaving & (last >= 0) & ~in_circle, COMPLEMENTARY, RuleId.GOAL_IN_CIRCLE)
                self.rule3_armed[rows[leaving]] = False

        if cfg.use_rule4:
            abs_err = np.abs(err)
            nlp_err = abs_err[np.arange(rows.shape[0]), self.nlp[rows]]
            other = np.where(self._non_nlp[rows], abs_err, 0.0).sum(axis=-1)
            # monitoring counts observations at the NLP circle; it starts to watch
            # after confirm_count of them (a quick pass near a landmark is ignored).
            mon = self.monitoring[rows]
            near = at_nlp_circle(nlp_err, cfg.nlp_threshold, was=mon > 0)
            mon = np.where(near, np.minimum(mon + 1, cfg.confirm_count), 0)
            watching = mon >= cfg.confirm_count
            held = estimated[rows]
            run_min = np.where(watching, np.where(held, self.run_min[rows], np.minimum(
                self.run_min[rows], other)), np.inf)
            rising = watching & ~held & rule4_unreachable(other, run_min, cfg.rise_margin,
                                                          cfg.rise_ratio)
            streak = np.where(rising, self.rise_streak[rows] + 1,
                              np.where(watching & held, self.rise_streak[rows], 0))
            self.monitoring[rows] = mon
            self.run_min[rows] = run_min
            self.rise_streak[rows] = streak
            decide(streak >= cfg.confirm_count, COMPLEMENTARY, RuleId.UNREACHABLE)

        if cfg.use_progress:
            total = np.abs(err).sum(axis=-1)
            total_min = np.minimum(self.total_min[rows], total)
            rising = rule4_no_progress(total, total_min, cfg.progress_margin,
                                       cfg.progress_ratio)
            streak = np.where(rising, self.progress_streak[rows] + 1, 0)
            self.total_min[rows] = total_min
            self.progress_streak[rows] = streak
            decide(streak >= cfg.confirm_count, COMPLEMENTARY, RuleId.NO_PROGRESS)

        if cfg.use_loop:
            passed, turn = count_landmark_passes(wrap_pi_array(sep[rows] - self.prev_sep[rows]))
            # A jump that reverts at the very next observation is a tracker outlier,
            # not a pass: a pass is counted one observation late, unless it reverted.
            pending = self.pending_pass[rows]
            passes = self.passes[rows] + (pending & ~passed)
            self.pending_pass[rows] = passed & ~pending
            self.passes[rows] = passes
            winding = self.winding[rows] + turn
            self.winding[rows] = winding
            half_turns = passes + np.floor(np.abs(winding) / np.pi).astype(np.int32)
            decide(rule4_landmark_loop(half_turns, cfg.loop_count), COMPLEMENTARY,
                   RuleId.LANDMARK_LOOP)
