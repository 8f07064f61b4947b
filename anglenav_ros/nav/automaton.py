"""The hybrid automaton of Fig. 6 / Sec. IV-B: choose the basic or the complementary law.

States (Fig. 6): *basic uncertain* (follow the basic law, test the rules),
*basic certain* and *complementary* (terminal, follow that law), plus *reached*
(goal test of Sec. II-B held ``reached_count`` times in a row), *idle* (before the
first observation) and *lost* (the caller had no full snapshot).

The rules, tested in the paper's order while basic uncertain, use bearings only:

1. :func:`rule1_goal_in_triangle`: every separation of T in retinotopic order is
   below pi (for n > 3: T inside the landmarks' convex hull).
2. :func:`rule2_goal_in_h`: A is inside the triangle and T's retinotopic order
   differs from A's.  Tested at every observation, so it fires as soon as the
   robot, following the basic law, passes through the triangle.
3. :func:`rule3_applicable` / :func:`rule3_goal_in_circle`: armed at the first
   observation when A is across the NLP line from T, inside no landmark-goal
   circle and T is not in the triangle; the robot then crosses the triangle and,
   on leaving it, T is outside the circle exactly when the last landmark-goal
   circle entered was the NLP one.  The paper compares unsigned angles to test
   "inside a landmark-goal circle"; that test also fires inside the circle's
   mirror image about the landmark line, so we use the exact oriented form
   :func:`inside_landmark_goal_circle`.  A crossing with no circle entered
   decides nothing (rule 4 still watches).  By default only the "outside the
   circle" outcome acts (switch to complementary); "inside" leaves the robot
   basic uncertain, i.e. on the basic law with rule 4 still watching
   (``rule3_commits_basic``; the study shows "inside" misjudges goals just
   outside the circle, where the landmark-goal circles nearly coincide).
4. :func:`rule4_unreachable`: once the NLP difference is under
   ``nlp_threshold`` (the robot is at the NLP landmark-goal circle) the non-NLP
   differences must keep falling; when their sum rises above its running minimum
   by ``max(rise_margin, rise_ratio * minimum)`` for ``confirm_count``
   observations, the goal is not reachable by the basic law: switch to the
   complementary law.  Monitoring starts after ``confirm_count`` observations
   at the NLP circle (a quick pass near a landmark is ignored) and stops (the
   minimum resets) when the NLP difference grows past ``2 * nlp_threshold``.
   The paper gives no thresholds: the defaults (2 deg, rise by 50 % or 3 deg)
   are the ones the reachability study supports (see the README's study).

   Our addition, :func:`rule4_landmark_loop`: the basic law's trajectory for a
   goal outside C and H often ends on a landmark without ever settling on the
   NLP circle (the paper's T5/T6 "reach one of the landmarks").  Seen from the
   robot, passing through or right by landmark k turns its bearing by about pi
   relative to its neighbours, and circling it turns it smoothly; ``loop_count``
   (4) half-turns around one landmark switch to the complementary law.  (A
   second addition, ``rule4_no_progress`` on the total error, is kept
   switchable but off: it misfires on goals in H,
   whose basic-law paths first raise the total error while crossing the
   triangle.)

Noise.  The rules and the goal test see exponentially filtered differences
``e <- e + filter_alpha * wrap(e_new - e)`` (wrap-safe), membership tests on A
use a margin (``hull_margin``, ``circle_margin``) as hysteresis, and every
transition made from A's observations needs ``confirm_count`` consecutive
agreeing observations.  The motion vector always uses the raw current bearings.

Solid landmarks (our additions for a real robot; the paper's robot is a point
and its landmarks are points, Sec. II-A, and it leaves obstacle avoidance to be
combined with the laws, Sec. I).  Given the landmarks' apparent widths,
:meth:`HybridAutomaton.step` bends the law's motion vector around a landmark
that looks too wide, i.e. too near (:func:`anglenav_ros.nav.laws.keep_out_motion`):
the basic law's field runs straight into landmarks (T5/T6 of Sec. II-C-1).
:meth:`HybridAutomaton.step_partial` takes whatever landmarks were seen; with
``bridge_occlusion`` (off by default: the homing node's rule is that a missing
landmark stops the base) one landmark hidden behind a nearer one is carried at
the occluder's bearing instead of stopping the robot in its shadow for ever.

The transition code is vectorised (:class:`BatchAutomaton`, used by the
reachability study over thousands of goals); :class:`HybridAutomaton` is the
per-robot wrapper (a batch of one) with history and lost-snapshot handling.
For n >= 4 landmarks :class:`BatchTripleAutomaton` runs the same automaton on
one landmark triple at a time (Sec. VI: more landmarks resolve the circle).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import TWO_PI, _mod_2pi, cyclic_separations, largest_gap
from anglenav_ros.nav.laws import (
    basic_motion,
    complementary_motion,
    keep_out_motion,
    nearest_pair_index,
)
from anglenav_ros.nav.snapshot import Snapshot, check_compatible, retinotopic_key

__all__ = [
    "AutomatonConfig",
    "BatchAutomaton",
    "BatchTripleAutomaton",
    "Decision",
    "HybridAutomaton",
    "State",
    "inside_landmark_goal_circle",
    "keep_out_widths",
    "relative_bearings",
    "rule1_goal_in_triangle",
    "rule2_goal_in_h",
    "rule3_applicable",
    "rule3_goal_in_circle",
    "rule4_landmark_loop",
    "rule4_unreachable",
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


# Integer codes used by the vectorised automaton (index into _STATES).
IDLE, BASIC_UNCERTAIN, BASIC_CERTAIN, COMPLEMENTARY, REACHED, LOST = range(6)
# n >= 4: a triple whose own goal test holds is left for the next one only while the
# all-pair error is above this many goal tolerances (else the robot is nearly there).
TRIPLE_SWITCH_FACTOR = 10.0
_STATES = (State.IDLE, State.BASIC_UNCERTAIN, State.BASIC_CERTAIN, State.COMPLEMENTARY,
           State.REACHED, State.LOST)
#: Rule codes stored in :attr:`BatchAutomaton.decided_by` (0 = not decided by a rule).
RULE_NAMES = ("", "rule1_goal_in_triangle", "rule2_goal_in_h", "rule3_goal_in_circle",
              "rule4_unreachable", "rule4_no_progress", "rule4_landmark_loop")


@dataclass
class AutomatonConfig:
    """Thresholds of the automaton (angles in rad).

    goal_tolerance: goal test, every |Delta theta_ij| under it (Sec. II-B).
    reached_count: consecutive observations under ``goal_tolerance`` to reach.
    filter_alpha: weight of a new observation in the rule filter (1 = no filter).
    confirm_count: consecutive observations a rule on A must hold before it fires.
    hull_margin: A is in the triangle when its widest gap is < pi - margin and
        leaves it when the gap is > pi + margin (hysteresis for rules 2-3).
    circle_margin: hysteresis of "A inside a landmark-goal circle" (rule 3).
    nlp_threshold: rule 4 starts watching when |Delta theta_nlp| is under it.
    rise_margin, rise_ratio: rule 4 fires when the non-NLP error sum exceeds its
        running minimum by max(rise_margin, rise_ratio * minimum).
    progress_margin, progress_ratio: the no-progress check (our addition to rule 4)
        fires when the total error sum exceeds its running minimum by
        max(progress_margin, progress_ratio * minimum).
    loop_count: passes through the same landmark (basic uncertain) that mean the
        basic law's trajectory ends on that landmark (rule4_landmark_loop).
    rule3_commits_basic: let rule 3's "T in the circle" outcome make the basic law
        certain (off: the robot is already on the basic law, and the study shows
        that outcome is wrong for goals just outside the circle; only its
        "T outside the circle" outcome switches, to the complementary law).
    use_rule1 ... use_rule4, use_progress, use_loop: switch rules off for studies.
    keepout_start_width, keepout_full_width: apparent landmark widths (rad) between
        which the motion vector is bent around the landmark (laws.keep_out_motion);
        acts only when the caller passes widths to :meth:`HybridAutomaton.step`.
        Defaults: 0.3 m cylinders seen from 1.2 m and 0.65 m centre distance (a
        0.26 m robot touches one at 0.41 m); see :func:`keep_out_widths`.
    bridge_occlusion: (off by default) in :meth:`HybridAutomaton.step_partial`, a
        single missing landmark whose last bearing lay within the apparent width of
        a nearer visible landmark is taken as hidden behind it, at
        the occluder's bearing, for at most ``bridge_max_frames`` observations
        (900: 90 s at 10 Hz; a B21R alone needs pi / 0.1 rad/s = 31 s to turn round
        before it can drive out of a shadow, and 300 observations ran out on it).
    bridge_first_frames: the same limit before the first complete observation, when
        nothing says the missing landmark is behind another rather than unseen for
        another reason.  Default 900 as well: a start exactly in a shadow (the robot
        on the line through two landmarks, about 9 % of the lab room) can need a
        B21R's half turn plus a slow drive along the strip, and 300 ran out on one
        such start in the noise sweep; lower it for a stricter start rule.
    """

    goal_tolerance: float = float(np.deg2rad(0.3))
    reached_count: int = 3
    filter_alpha: float = 0.5
    confirm_count: int = 3
    hull_margin: float = float(np.deg2rad(0.5))
    circle_margin: float = float(np.deg2rad(0.2))
    nlp_threshold: float = float(np.deg2rad(2.0))
    rise_margin: float = float(np.deg2rad(3.0))
    rise_ratio: float = 0.5
    progress_margin: float = float(np.deg2rad(60.0))
    progress_ratio: float = 0.5
    use_rule1: bool = True
    use_rule2: bool = True
    use_rule3: bool = True
    use_rule4: bool = True
    use_progress: bool = False
    rule3_commits_basic: bool = False
    loop_count: int = 4
    use_loop: bool = True
    keepout_start_width: float = float(2.0 * np.arcsin(0.15 / 1.2))
    keepout_full_width: float = float(2.0 * np.arcsin(0.15 / 0.65))
    bridge_occlusion: bool = False
    bridge_max_frames: int = 900
    bridge_first_frames: int = 900

    def __post_init__(self) -> None:
        positive = ("goal_tolerance", "nlp_threshold")
        non_negative = ("hull_margin", "circle_margin", "rise_margin", "rise_ratio",
                        "progress_margin", "progress_ratio")
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"automaton {name} must be finite and > 0, got {value!r}")
        for name in non_negative:
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError(f"automaton {name} must be finite and >= 0, got {value!r}")
        if not 0.0 < self.filter_alpha <= 1.0:
            raise ConfigError(
                f"automaton filter_alpha must be in (0, 1], got {self.filter_alpha!r}")
        if not (np.isfinite(self.keepout_start_width) and np.isfinite(self.keepout_full_width)
                and 0.0 < self.keepout_start_width < self.keepout_full_width < np.pi):
            raise ConfigError(
                "automaton keepout widths need 0 < keepout_start_width < "
                f"keepout_full_width < pi, got {self.keepout_start_width!r}, "
                f"{self.keepout_full_width!r}")
        for name in ("reached_count", "confirm_count", "loop_count", "bridge_max_frames",
                     "bridge_first_frames"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ConfigError(f"automaton {name} must be an integer >= 1, got {value!r}")


def keep_out_widths(landmark_radius: float, robot_radius: float, start_clearance: float,
                    full_clearance: float) -> tuple[float, float]:
    """Apparent widths (rad) of a cylinder of ``landmark_radius`` when keep-out starts/is full.

    The clearances (m) are between the robot's edge and the landmark's surface; the
    width of a cylinder at centre distance d is 2 asin(r / d).  Use the result for
    ``AutomatonConfig.keepout_start_width`` / ``keepout_full_width``.
    """
    r = float(landmark_radius)
    d_start = r + float(robot_radius) + float(start_clearance)
    d_full = r + float(robot_radius) + float(full_clearance)
    if not (r > 0 and 0 < d_full < d_start and r < d_full):
        raise ConfigError(f"keep-out: need landmark radius > 0 and 0 <= full clearance < "
                          f"start clearance, got r={landmark_radius!r}, robot "
                          f"{robot_radius!r}, clearances {start_clearance!r}, "
                          f"{full_clearance!r}")
    return float(2.0 * np.arcsin(r / d_start)), float(2.0 * np.arcsin(r / d_full))


@dataclass(frozen=True)
class Decision:
    """Result of one automaton step: state, motion (2,) robot frame, error, law, rule."""

    state: State
    motion: FloatArray
    error: float
    law: str
    rule: str = ""
    extras: dict[str, float] = field(default_factory=dict)


# --------------------------------------------------------------------------- predicates


def relative_bearings(separations: ArrayLike) -> FloatArray:
    """Bearings relative to landmark 0 rebuilt from cyclic separations, shape (..., n)."""
    s = np.asarray(separations, dtype=float)
    rel = np.zeros_like(s)
    rel[..., 1:] = np.cumsum(s[..., :-1], axis=-1)
    return rel


def _in_hull(separations: ArrayLike, margin: float = 0.0) -> BoolArray:
    return np.asarray(largest_gap(relative_bearings(separations)) < np.pi - margin)


def rule1_goal_in_triangle(goal_separations: ArrayLike) -> BoolArray:
    """Rule 1: T is in the triangle iff every consecutive separation (retinotopic order) < pi.

    For n > 3 this is "T inside the landmarks' convex hull".
    """
    return _in_hull(goal_separations)


def rule2_goal_in_h(current_separations: ArrayLike, goal_separations: ArrayLike,
                    hull_margin: float = 0.0) -> BoolArray:
    """Rule 2: T is in H iff A is in the triangle and T's retinotopic order differs from A's."""
    cur = np.asarray(current_separations, dtype=float)
    order_a = retinotopic_key(relative_bearings(cur))
    order_t = retinotopic_key(relative_bearings(goal_separations))
    differs = np.any(order_a != order_t, axis=-1)
    return np.asarray(_in_hull(cur, hull_margin) & differs)


def inside_landmark_goal_circle(current_separations: ArrayLike, goal_separations: ArrayLike,
                                margin: float = 0.0) -> BoolArray:
    """A strictly inside the circle through L_i, L_j and T, per pair, shape (..., n).

    Exact oriented test: with theta' on T's side, A is inside when its separation
    lies between theta' and theta' + pi on the side that widens the angle, i.e.
    ``wrap(theta - theta') * (pi - theta') > 0`` (by more than ``margin``).
    """
    cur = np.asarray(current_separations, dtype=float)
    goal = np.asarray(goal_separations, dtype=float)
    offset = np.pi - np.mod(np.pi - (cur - goal), TWO_PI)  # wrap to (-pi, pi]
    return np.asarray(offset * np.sign(np.pi - goal) > margin)


def rule3_applicable(current_separations: ArrayLike, goal_separations: ArrayLike,
                     nlp: ArrayLike) -> BoolArray:
    """Rule 3 preconditions (A across the NLP line from T, in no landmark-goal circle).

    T must also not be in the triangle.
    """
    cur = np.asarray(current_separations, dtype=float)
    goal = np.asarray(goal_separations, dtype=float)
    k = np.asarray(nlp)[..., None]
    side_a = np.take_along_axis(cur, k, axis=-1)[..., 0] < np.pi
    side_t = np.take_along_axis(goal, k, axis=-1)[..., 0] < np.pi
    inside_any = np.any(inside_landmark_goal_circle(cur, goal), axis=-1)
    return np.asarray((side_a != side_t) & ~inside_any & ~rule1_goal_in_triangle(goal))


def rule3_goal_in_circle(last_circle_entered: ArrayLike, nlp: ArrayLike) -> BoolArray:
    """Rule 3 decision on leaving the triangle: T in the circle iff last circle is not the NLP's.

    ``-1`` (no landmark-goal circle entered) decides nothing: False.
    """
    last = np.asarray(last_circle_entered)
    return np.asarray((last >= 0) & (last != np.asarray(nlp)))


def rule4_landmark_loop(passes: ArrayLike, loop_count: int) -> BoolArray:
    """Rule 4, landmark case (our addition): the basic law keeps circling a landmark.

    ``passes`` (..., n) counts, per landmark, half-turns of its bearing relative to
    its neighbours: a jump of more than pi/2 between two observations (the robot
    went through or right past it) counts one, and so does every pi of smooth
    winding around it.  The basic law's trajectory for a goal outside C and H can
    end on (or loop around) a landmark instead of the NLP circle (paper,
    Sec. II-C-1: T5, T6 "reach one of the landmarks"); ``loop_count`` half-turns
    around one landmark mean exactly that.
    """
    return np.asarray(np.any(np.asarray(passes) >= loop_count, axis=-1))


def rule4_unreachable(non_nlp_error: ArrayLike, running_minimum: ArrayLike,
                      rise_margin: float, rise_ratio: float) -> BoolArray:
    """Rule 4: the non-NLP differences rose above their running minimum (not reachable)."""
    err = np.asarray(non_nlp_error, dtype=float)
    low = np.asarray(running_minimum, dtype=float)
    return np.asarray(err > low + np.maximum(rise_margin, rise_ratio * low))


# --------------------------------------------------------------------------- batch


class BatchAutomaton:
    """The Fig. 6 automaton for G goals at once (struct of arrays; no per-goal Python loop).

    ``goal_separations`` is (G, n).  :meth:`step` takes current bearings (G, n)
    (robot frame) and returns motion vectors (G, 2) in the same frame; ``state``
    holds integer state codes (see ``_STATES``).  :meth:`select` drops rows.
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
        self._prev_pair = (np.arange(n) - 1) % n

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

    def step(self, bearings: ArrayLike) -> FloatArray:
        """Advance every row by one observation; return motion vectors (G, 2)."""
        cfg = self.config
        b = np.asarray(bearings, dtype=float)
        sep = cyclic_separations(b)
        raw = self.goal - sep
        raw = np.pi - np.mod(np.pi - raw, TWO_PI)  # wrapped differences, (-pi, pi]
        fresh = self.fresh
        if fresh.any():
            self.error_f[fresh] = raw[fresh]
            self.prev_sep[fresh] = sep[fresh]
            self.fresh[:] = False
        upd = raw - self.error_f
        upd = np.pi - np.mod(np.pi - upd, TWO_PI)
        ef = self.error_f + cfg.filter_alpha * upd
        self.error_f = np.pi - np.mod(np.pi - ef, TWO_PI)
        abs_err = np.abs(self.error_f)
        self.error = abs_err.max(axis=-1)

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
                self.in_triangle[idle] = _in_hull(sep_f, cfg.hull_margin)

        uncertain = state == BASIC_UNCERTAIN
        if uncertain.any():
            self._apply_rules(np.flatnonzero(uncertain), sep)
        self.prev_sep = sep

        moving = (state == BASIC_UNCERTAIN) | (state == BASIC_CERTAIN) | (state == COMPLEMENTARY)
        self.last_law = np.where(moving, state, self.last_law).astype(np.int8)
        under = moving & (self.error < cfg.goal_tolerance)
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

    def _apply_rules(self, rows: NDArray[np.intp], sep: FloatArray) -> None:
        """Rules 1-4 (Sec. IV-B) for the basic-uncertain ``rows``, in the paper's order."""
        cfg = self.config
        state = self.state
        goal = self.goal[rows]
        err = self.error_f[rows]
        sep_f = _mod_2pi(goal - err)
        undecided = np.ones(rows.shape[0], dtype=bool)

        def decide(mask: BoolArray, new_state: int, rule: int) -> None:
            hit = undecided & mask
            if hit.any():
                state[rows[hit]] = new_state
                self.decided_by[rows[hit]] = rule
                undecided[hit] = False

        if cfg.use_rule1:
            decide(self.goal_in_triangle[rows], BASIC_CERTAIN, 1)

        # Triangle membership of A with hysteresis (shared by rules 2 and 3).
        gap = largest_gap(relative_bearings(sep_f))
        was_in = self.in_triangle[rows]
        now_in = np.where(was_in, gap < np.pi + cfg.hull_margin, gap < np.pi - cfg.hull_margin)
        self.in_triangle[rows] = now_in

        if cfg.use_rule2:
            order_a = retinotopic_key(relative_bearings(sep_f))
            order_t = retinotopic_key(relative_bearings(goal))
            hit2 = now_in & (gap < np.pi - cfg.hull_margin) & np.any(order_a != order_t, axis=-1)
            streak = np.where(hit2, self.rule2_streak[rows] + 1, 0)
            self.rule2_streak[rows] = streak
            decide(streak >= cfg.confirm_count, BASIC_CERTAIN, 2)

        if cfg.use_rule3:
            armed = self.rule3_armed[rows] & undecided
            if armed.any():
                value = np.pi - np.mod(np.pi - (sep_f - goal), TWO_PI)
                value = value * np.sign(np.pi - goal)
                prev_inside = self.inside[rows]
                inside = np.where(prev_inside, value > -cfg.circle_margin,
                                  value > cfg.circle_margin)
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
                nlp = self.nlp[rows]
                in_circle = rule3_goal_in_circle(last, nlp)
                if cfg.rule3_commits_basic:
                    decide(leaving & in_circle, BASIC_CERTAIN, 3)
                decide(leaving & (last == nlp), COMPLEMENTARY, 3)
                self.rule3_armed[rows[leaving]] = False

        if cfg.use_rule4:
            abs_err = np.abs(err)
            nlp_err = abs_err[np.arange(rows.shape[0]), self.nlp[rows]]
            other = np.where(self._non_nlp[rows], abs_err, 0.0).sum(axis=-1)
            # monitoring counts observations at the NLP circle; it starts to watch
            # after confirm_count of them (a quick pass near a landmark is ignored).
            mon = self.monitoring[rows]
            near = np.where(mon > 0, nlp_err < 2.0 * cfg.nlp_threshold,
                            nlp_err < cfg.nlp_threshold)
            mon = np.where(near, np.minimum(mon + 1, cfg.confirm_count), 0)
            watching = mon >= cfg.confirm_count
            run_min = np.where(watching, np.minimum(self.run_min[rows], other), np.inf)
            rising = watching & rule4_unreachable(other, run_min, cfg.rise_margin,
                                                  cfg.rise_ratio)
            streak = np.where(rising, self.rise_streak[rows] + 1, 0)
            self.monitoring[rows] = mon
            self.run_min[rows] = run_min
            self.rise_streak[rows] = streak
            decide(streak >= cfg.confirm_count, COMPLEMENTARY, 4)

        if cfg.use_progress:
            total = np.abs(err).sum(axis=-1)
            total_min = np.minimum(self.total_min[rows], total)
            rising = rule4_unreachable(total, total_min, cfg.progress_margin,
                                       cfg.progress_ratio)
            streak = np.where(rising, self.progress_streak[rows] + 1, 0)
            self.total_min[rows] = total_min
            self.progress_streak[rows] = streak
            decide(streak >= cfg.confirm_count, COMPLEMENTARY, 5)

        if cfg.use_loop:
            # A pass through (or right next to) landmark k turns its bearing by ~pi
            # between two observations: theta_{k-1,k} and theta_{k,k+1} both jump.
            # Circling landmark k smoothly turns its bearing relative to its two
            # neighbours: (w_{k-1} - w_k) / 2 of the unwrapped separation changes w.
            change = np.pi - np.mod(np.pi - (sep[rows] - self.prev_sep[rows]), TWO_PI)
            big = np.abs(change) > 0.5 * np.pi
            prev = self._prev_pair
            passed = big & big[:, prev]  # pairs k-1 and k: landmark k
            # A jump that reverts at the very next observation is a tracker outlier,
            # not a pass: a pass is counted one observation late, unless it reverted.
            pending = self.pending_pass[rows]
            passes = self.passes[rows] + (pending & ~passed)
            self.pending_pass[rows] = passed & ~pending
            self.passes[rows] = passes
            small = np.where(big, 0.0, change)
            winding = self.winding[rows] + 0.5 * (small[:, prev] - small)
            self.winding[rows] = winding
            half_turns = passes + np.floor(np.abs(winding) / np.pi).astype(np.int32)
            decide(rule4_landmark_loop(half_turns, cfg.loop_count), COMPLEMENTARY, 6)


class BatchTripleAutomaton:
    """n >= 4 landmarks (paper, Sec. VI): the Fig. 6 automaton on one triple at a time.

    Three landmarks leave one ambiguity, their circle, where every point has the
    goal's separations.  With more landmarks every triple has its own circle, and
    two such circles meet only at landmarks, so a goal is near at most one of
    them.  The automaton runs on the first triple (the first three configured
    landmarks); when that triple's goal test holds but the separations of all n
    cyclic pairs do not (the robot stopped at the wrong point of the triple's
    circle), it switches to the next triple and starts again from IDLE there.
    REACHED needs every |Delta theta| of the n cyclic pairs under the tolerance.
    Same interface as :class:`BatchAutomaton`, but built from goal *bearings*.
    """

    def __init__(self, goal_bearings: ArrayLike, config: AutomatonConfig | None = None,
                 law: str = "hybrid", max_triples: int = 4) -> None:
        from itertools import combinations

        b = np.array(goal_bearings, dtype=float, ndmin=2)
        g, n = b.shape
        if n < 4:
            raise ConfigError(f"BatchTripleAutomaton needs >= 4 landmarks, got {n}")
        self.config = config or AutomatonConfig()
        self.triples = [np.array(t) for t in combinations(range(n), 3)][:max_triples]
        self.autos = [BatchAutomaton(cyclic_separations(b[:, t]), self.config, law)
                      for t in self.triples]
        self.goal = cyclic_separations(b)
        self.stage = np.zeros(g, dtype=np.int32)
        self.state = np.full(g, IDLE, dtype=np.int8)
        self.decided_by = np.zeros(g, dtype=np.int8)
        self.error = np.full(g, np.inf)
        self.full_streak = np.zeros(g, dtype=np.int32)
        self.last_law = np.zeros(g, dtype=np.int8)

    def __len__(self) -> int:
        return int(self.state.shape[0])

    def select(self, keep: ArrayLike) -> None:
        """Keep only the rows ``keep``, in place."""
        for auto in self.autos:
            auto.select(keep)
        for name in ("goal", "stage", "state", "decided_by", "error", "full_streak",
                     "last_law"):
            setattr(self, name, getattr(self, name)[keep])

    def mark_stale(self, rows: NDArray[np.intp] | None = None) -> None:
        """Re-seed the filters of every triple at the next observation."""
        for auto in self.autos:
            auto.mark_stale(rows)

    def step(self, bearings: ArrayLike) -> FloatArray:
        """Advance every row by one observation; return motion vectors (G, 2)."""
        cfg = self.config
        b = np.asarray(bearings, dtype=float)
        motion = np.zeros((b.shape[0], 2))
        was_reached = self.state == REACHED
        for s, (t, auto) in enumerate(zip(self.triples, self.autos)):
            rows = self.stage == s
            if not rows.any():
                continue
            m = auto.step(b[:, t])
            motion[rows] = m[rows]
            self.state[rows] = auto.state[rows]
            self.decided_by[rows] = auto.decided_by[rows]
            self.last_law[rows] = auto.last_law[rows]
        raw = self.goal - cyclic_separations(b)
        self.error = np.abs(np.pi - np.mod(np.pi - raw, TWO_PI)).max(axis=-1)
        under = self.error < cfg.goal_tolerance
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
            motion[rows] = basic_motion(b[rows], self.goal[rows])
            self.state[rows] = BASIC_CERTAIN
        self.state[full_ok | was_reached] = REACHED
        motion[self.state == REACHED] = 0.0
        return motion


# --------------------------------------------------------------------------- scalar


class HybridAutomaton:
    """Per-robot hybrid automaton (Fig. 6) for one goal snapshot.

    ``step(current)`` takes the current snapshot (or ``None`` when the caller
    has no complete, fresh snapshot: the state becomes LOST, the motion is zero
    and the next full snapshot resumes where it left off).  No clock inside:
    the caller handles time and staleness.  Raises SnapshotError when the
    current snapshot holds other landmarks than the goal.
    """

    def __init__(self, goal: Snapshot, config: AutomatonConfig | None = None,
                 law: str = "hybrid") -> None:
        self.goal = goal
        self.config = config or AutomatonConfig()
        self.law = law
        self._goal_separations = goal.separations()
        self._zero = np.zeros(2)
        self._zero.flags.writeable = False
        self.reset()

    @property
    def nlp(self) -> int:
        """Index k of the goal's nearest landmark pair (k, k+1 mod n) of the active triple."""
        batch = self._batch
        if isinstance(batch, BatchTripleAutomaton):
            return int(batch.autos[int(batch.stage[0])].nlp[0])
        return int(batch.nlp[0])

    def reset(self) -> None:
        """Forget everything but the goal: back to IDLE."""
        self._batch: BatchAutomaton | BatchTripleAutomaton
        if self.goal.n == 3:
            self._batch = BatchAutomaton(self._goal_separations[None, :], self.config, self.law)
        else:
            self._batch = BatchTripleAutomaton(self.goal.bearings[None, :], self.config,
                                               self.law)
        self._resume = State.IDLE
        self.state = State.IDLE
        self.history: list[State] = [State.IDLE]
        self.last_error = float("nan")
        self._last_full: tuple[dict[str, float], dict[str, float]] | None = None
        self._keepout_side = np.zeros(self.goal.n)
        self._bridged = 0

    def _enter(self, state: State) -> None:
        self.state = state
        if self.history[-1] != state:
            self.history.append(state)

    def step(self, current: Snapshot | None,
             widths: Mapping[str, float] | None = None) -> Decision:
        """Process one observation; return the state, motion vector and error.

        ``widths`` (optional): apparent angular width (rad) of each landmark, e.g. the
        tracker's ``Detection.width``.  When given, the law's motion vector is bent
        around landmarks wider than ``config.keepout_start_width``
        (:func:`anglenav_ros.nav.laws.keep_out_motion`); a missing id counts as unknown.
        """
        if current is None:
            if self.state not in (State.LOST, State.IDLE, State.REACHED):
                self._resume = self.state
                self._batch.mark_stale()
            if self.state != State.REACHED:
                self._enter(State.LOST)
            return Decision(self.state, self._zero.copy(), self.last_error, "none")
        current = check_compatible(current, self.goal)
        batch = self._batch
        before = int(batch.state[0])
        if before == IDLE and self.law == "hybrid":
            self._enter(State.BASIC_UNCERTAIN)
        elif self.state == State.LOST:
            self._enter(self._resume)
        motion = batch.step(current.bearings[None, :])[0]
        self.last_error = float(batch.error[0])
        state = _STATES[int(batch.state[0])]
        self._enter(state)
        extras: dict[str, float] = {}
        if state == State.REACHED:
            motion = self._zero.copy()
        elif widths is not None:
            cfg = self.config
            w = np.array([float(widths.get(i, np.nan)) for i in current.ids])
            b = current.bearings
            # Go round a landmark on the side first taken, until it looks narrow again.
            near = np.isfinite(w) & (w > cfg.keepout_start_width)
            self._keepout_side[~near] = 0.0
            towards = motion @ np.stack((np.cos(b), np.sin(b)))
            across = motion @ np.stack((-np.sin(b), np.cos(b)))
            new = near & (self._keepout_side == 0.0) & (towards > 0.0)
            self._keepout_side[new] = np.where(across[new] < 0.0, -1.0, 1.0)
            bent = keep_out_motion(motion, b, w, cfg.keepout_start_width,
                                   cfg.keepout_full_width, self._keepout_side)
            if not np.array_equal(bent, motion):
                extras["keep_out"] = 1.0
            motion = bent
        law = {State.BASIC_UNCERTAIN: "basic", State.BASIC_CERTAIN: "basic",
               State.COMPLEMENTARY: "complementary"}.get(state, "none")
        rule = RULE_NAMES[int(batch.decided_by[0])]
        return Decision(state, motion, self.last_error, law, rule, extras)

    def step_partial(self, bearings: Mapping[str, float],
                     widths: Mapping[str, float] | None = None) -> Decision:
        """Step on whatever landmarks were seen: ``{id: bearing}`` (missing ids absent).

        Every goal landmark seen: :meth:`step` on that snapshot (with ``widths``).
        Otherwise LOST (zero motion, as :meth:`step` with ``None``), unless
        ``config.bridge_occlusion`` is on, exactly one landmark j is missing, and a
        visible landmark i hides it: at the last complete observation j's bearing lay
        within the apparent width of i, which looked wider than j (their silhouettes
        touched or nearly so), plus how far i has moved since against the other
        visible landmark (a turn of the robot does not count); of several such i, the
        one whose bearing lay closest to j's.  i is nearer, so j is hidden behind it:
        the robot is on the line through both, Sec. II-A's collinear case.  With no
        complete observation yet, i is the widest landmark seen (an occluder is nearer
        than what it hides), for at most ``bridge_first_frames`` observations.

        Then j is taken at i's current bearing: its true bearing is within i's
        half-width of it, on a side the robot cannot see, so the centre is the
        estimate with the least worst-case error.  (Eq. 1-2 are continuous across the
        landmark line, where theta_ij jumps between 0 and 2 pi, so no side has to be
        chosen.  Keeping the side j was last seen on was tried first: once the robot
        had crossed the line inside the shadow, that estimate was off by a whole width
        and turned the motion back, and the robot shuttled in and out of the shadow.)
        ``extras["occluded"]`` is 1, the goal test cannot pass on such an observation,
        and after ``bridge_max_frames`` bridged observations in a row the robot is
        LOST after all.  Without bridging a robot stopped in a landmark's shadow sees
        the same thing for ever; with it, the law keeps moving it, and the shadow (a
        strip about one landmark wide) is left within a few observations.  Only for
        three landmarks.
        """
        ids = self.goal.ids
        seen = {i: float(bearings[i]) for i in ids if i in bearings}
        missing = [i for i in ids if i not in seen]
        if not missing:
            snap = Snapshot.from_mapping(seen, ids)
            self._last_full = (dict(seen), dict(widths) if widths is not None else {})
            self._bridged = 0
            return self.step(snap, widths)
        occluder = self._occluder(missing, seen, widths) if self.config.bridge_occlusion \
            else None
        limit = (self.config.bridge_max_frames if self._last_full is not None
                 else self.config.bridge_first_frames)
        if occluder is None or self._bridged >= limit:
            return self.step(None)
        self._bridged += 1
        filled = dict(seen)
        filled[missing[0]] = seen[occluder]
        batch = self._batch
        assert isinstance(batch, BatchAutomaton)
        batch.reached_streak[:] = -1  # a bridged observation never counts for the goal
        decision = self.step(Snapshot.from_mapping(filled, ids), widths)
        batch.reached_streak[:] = 0
        return Decision(decision.state, decision.motion, decision.error, decision.law,
                        decision.rule, {**decision.extras, "occluded": 1.0})

    def _occluder(self, missing: list[str], seen: Mapping[str, float],
                  widths: Mapping[str, float] | None) -> str | None:
        """The visible landmark hiding the single ``missing`` one, or None."""
        if len(missing) != 1 or self.goal.n != 3 or widths is None:
            return None
        if self._last_full is None:
            # Hidden from the first observation on (e.g. started in a shadow): the
            # occluder is nearer than the hidden landmark, so it is the widest one seen.
            known = {i: float(widths[i]) for i in seen if np.isfinite(widths.get(i, np.nan))}
            return max(known, key=known.__getitem__) if known else None
        last_bearings, last_widths = self._last_full
        j = missing[0]
        width_j = float(last_widths.get(j, np.nan))

        def wrapped(angle: float) -> float:
            return abs(float(np.pi - np.mod(np.pi - angle, 2.0 * np.pi)))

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
