"""The rules of the hybrid automaton (paper, Sec. IV-B), one predicate each, bearings only.

Each rule is a vectorised predicate over separations shaped (..., n); the automaton
(:class:`anglenav_ros.nav.batch_automaton.BatchAutomaton`) calls exactly these, with
its hysteresis passed as arguments (``margin`` with the previous membership ``was``),
so the unit tests of the predicates test the code that runs.  :class:`RuleId` names
the rule that decided a goal.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.nav.angles import largest_gap, wrap_pi_array
from anglenav_ros.nav.snapshot import retinotopic_key

__all__ = [
    "RULE_NAMES",
    "RuleId",
    "at_nlp_circle",
    "count_landmark_passes",
    "in_triangle",
    "inside_landmark_goal_circle",
    "relative_bearings",
    "rule1_goal_in_triangle",
    "rule2_goal_in_h",
    "rule3_applicable",
    "rule3_goal_in_circle",
    "rule4_landmark_loop",
    "rule4_no_progress",
    "rule4_unreachable",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class RuleId(IntEnum):
    """The rule that decided a goal's law (0: none yet); ``label`` is its predicate's name."""

    NONE = 0
    GOAL_IN_TRIANGLE = 1
    GOAL_IN_H = 2
    GOAL_IN_CIRCLE = 3
    UNREACHABLE = 4
    NO_PROGRESS = 5
    LANDMARK_LOOP = 6

    @property
    def label(self) -> str:
        """Name of the rule's predicate ('' for NONE), as reports and summaries show it."""
        return RULE_NAMES[int(self)]


#: Predicate name per :class:`RuleId` value (index = rule id; '' = not decided by a rule).
RULE_NAMES = ("", "rule1_goal_in_triangle", "rule2_goal_in_h", "rule3_goal_in_circle",
              "rule4_unreachable", "rule4_no_progress", "rule4_landmark_loop")


def relative_bearings(separations: ArrayLike) -> FloatArray:
    """Bearings relative to landmark 0 rebuilt from cyclic separations, shape (..., n)."""
    s = np.asarray(separations, dtype=float)
    rel = np.zeros_like(s)
    rel[..., 1:] = np.cumsum(s[..., :-1], axis=-1)
    return rel


def in_triangle(separations: ArrayLike, margin: float = 0.0,
                was: ArrayLike | None = None) -> BoolArray:
    """The observer is inside the landmarks' triangle (hull for n > 3), with hysteresis.

    Inside when the widest gap between bearings is below pi (Sec. IV-B rule 1).  With
    ``was`` (the previous answer, (...,)) the test is ``gap < pi + margin`` for an
    observer that was inside and ``gap < pi - margin`` for one that was not; without
    it, ``gap < pi - margin``.
    """
    gap = np.asarray(largest_gap(relative_bearings(separations)))
    if was is None:
        return np.asarray(gap < np.pi - margin)
    return np.asarray(np.where(np.asarray(was, dtype=bool), gap < np.pi + margin,
                               gap < np.pi - margin))


def rule1_goal_in_triangle(goal_separations: ArrayLike) -> BoolArray:
    """Rule 1: T is in the triangle iff every consecutive separation (retinotopic order) < pi.

    For n > 3 this is "T inside the landmarks' convex hull".
    """
    return in_triangle(goal_separations)


def rule2_goal_in_h(current_separations: ArrayLike, goal_separations: ArrayLike,
                    hull_margin: float = 0.0) -> BoolArray:
    """Rule 2: T is in H iff A is in the triangle and T's retinotopic order differs from A's.

    A counts as in the triangle when its widest gap is below ``pi - hull_margin``.
    """
    cur = np.asarray(current_separations, dtype=float)
    order_a = retinotopic_key(relative_bearings(cur))
    order_t = retinotopic_key(relative_bearings(goal_separations))
    differs = np.any(order_a != order_t, axis=-1)
    return np.asarray(in_triangle(cur, hull_margin) & differs)


def inside_landmark_goal_circle(current_separations: ArrayLike, goal_separations: ArrayLike,
                                margin: float = 0.0, was: ArrayLike | None = None
                                ) -> BoolArray:
    """A strictly inside the circle through L_i, L_j and T, per pair, shape (..., n).

    Exact oriented test: with theta' on T's side, A is inside when its separation
    lies between theta' and theta' + pi on the side that widens the angle, i.e.
    ``v = wrap(theta - theta') * sign(pi - theta') > margin``.  With ``was`` (the
    previous answer per pair) the hysteresis of rule 3: a pair that was inside stays
    inside while ``v > -margin``.
    """
    cur = np.asarray(current_separations, dtype=float)
    goal = np.asarray(goal_separations, dtype=float)
    value = wrap_pi_array(cur - goal) * np.sign(np.pi - goal)
    if was is None:
        return np.asarray(value > margin)
    return np.asarray(np.where(np.asarray(was, dtype=bool), value > -margin, value > margin))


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

    ``-1`` (no landmark-goal circle entered) decides nothing: False here, and the
    "outside the circle" outcome is ``last >= 0 & ~rule3_goal_in_circle(last, nlp)``.
    """
    last = np.asarray(last_circle_entered)
    return np.asarray((last >= 0) & (last != np.asarray(nlp)))


def at_nlp_circle(nlp_error: ArrayLike, threshold: float, was: ArrayLike | None = None
                  ) -> BoolArray:
    """Rule 4's precondition: the robot is at the NLP landmark-goal circle.

    That is |Delta theta_nlp| under ``threshold``; with ``was``, one already there
    stays until ``2 * threshold``.
    """
    err = np.asarray(nlp_error, dtype=float)
    if was is None:
        return np.asarray(err < threshold)
    return np.asarray(np.where(np.asarray(was, dtype=bool), err < 2.0 * threshold,
                               err < threshold))


def rule4_unreachable(non_nlp_error: ArrayLike, running_minimum: ArrayLike,
                      rise_margin: float, rise_ratio: float) -> BoolArray:
    """Rule 4: the non-NLP differences rose above their running minimum (not reachable).

    Fires when the error exceeds the minimum by ``max(rise_margin, rise_ratio * min)``.
    """
    err = np.asarray(non_nlp_error, dtype=float)
    low = np.asarray(running_minimum, dtype=float)
    return np.asarray(err > low + np.maximum(rise_margin, rise_ratio * low))


def rule4_no_progress(total_error: ArrayLike, running_minimum: ArrayLike,
                      progress_margin: float, progress_ratio: float) -> BoolArray:
    """Rule 4, no-progress form (our addition, off by default): the total error rose.

    Fires when it exceeds its running minimum by ``max(progress_margin,
    progress_ratio * min)``.
    """
    return rule4_unreachable(total_error, running_minimum, progress_margin, progress_ratio)


def count_landmark_passes(change: ArrayLike) -> tuple[BoolArray, FloatArray]:
    """Per landmark k: did it pass (bearing jump ~pi), and its smooth winding increment.

    ``change`` (..., n) is the wrapped change of each cyclic separation since the last
    observation.  A pass through (or right by) landmark k turns its bearing by about
    pi: theta_{k-1,k} and theta_{k,k+1} both jump by more than pi/2.  Circling k turns
    its bearing relative to both neighbours: the increment is half the difference of
    the two separations' (small) changes.  Input of :func:`rule4_landmark_loop`.
    """
    c = np.asarray(change, dtype=float)
    n = c.shape[-1]
    prev = (np.arange(n) - 1) % n
    big = np.abs(c) > 0.5 * np.pi
    passed = big & big[..., prev]  # pairs k-1 and k: landmark k
    small = np.where(big, 0.0, c)
    return np.asarray(passed), 0.5 * (small[..., prev] - small)


def rule4_landmark_loop(passes: ArrayLike, loop_count: int) -> BoolArray:
    """Rule 4, landmark case (our addition): the basic law keeps circling a landmark.

    ``passes`` (..., n) counts, per landmark, half-turns of its bearing relative to
    its neighbours: a jump of more than pi/2 between two observations (the robot
    went through or right past it) counts one, and so does every pi of smooth
    winding around it (:func:`count_landmark_passes`).  The basic law's trajectory
    for a goal outside C and H can end on (or loop around) a landmark instead of the
    NLP circle (paper, Sec. II-C-1: T5, T6 "reach one of the landmarks");
    ``loop_count`` half-turns around one landmark mean exactly that.
    """
    return np.asarray(np.any(np.asarray(passes) >= loop_count, axis=-1))
