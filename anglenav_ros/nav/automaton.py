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

Layout.  This module gathers the automaton's public names; the code lives in
small modules: the thresholds (:mod:`~anglenav_ros.nav.automaton_config`), the rule
predicates with their hysteresis as arguments (:mod:`~anglenav_ros.nav.rules`),
the vectorised transitions (:class:`BatchAutomaton` in
:mod:`~anglenav_ros.nav.batch_automaton`, used by the reachability study over
thousands of goals), the triple scheduler for n >= 4 landmarks
(:class:`BatchTripleAutomaton` in :mod:`~anglenav_ros.nav.triple_automaton`,
Sec. VI: more landmarks resolve the circle), keep-out and occlusion bridging
(:mod:`~anglenav_ros.nav.solid_landmarks`) and the per-robot wrapper
(:class:`HybridAutomaton` in :mod:`~anglenav_ros.nav.hybrid_automaton`, a batch of
one with history and lost-snapshot handling).
"""

from __future__ import annotations

from anglenav_ros.nav.automaton_config import AutomatonConfig, keep_out_widths
from anglenav_ros.nav.batch_automaton import (
    BASIC_CERTAIN,
    BASIC_UNCERTAIN,
    COMPLEMENTARY,
    IDLE,
    LOST,
    REACHED,
    STATES,
    BatchAutomaton,
    State,
)
from anglenav_ros.nav.hybrid_automaton import Decision, HybridAutomaton
from anglenav_ros.nav.rules import (
    RULE_NAMES,
    RuleId,
    inside_landmark_goal_circle,
    relative_bearings,
    rule1_goal_in_triangle,
    rule2_goal_in_h,
    rule3_applicable,
    rule3_goal_in_circle,
    rule4_landmark_loop,
    rule4_no_progress,
    rule4_unreachable,
)
from anglenav_ros.nav.solid_landmarks import KeepOut, OcclusionBridge
from anglenav_ros.nav.triple_automaton import TRIPLE_SWITCH_FACTOR, BatchTripleAutomaton

__all__ = [
    "BASIC_CERTAIN",
    "BASIC_UNCERTAIN",
    "COMPLEMENTARY",
    "IDLE",
    "LOST",
    "REACHED",
    "RULE_NAMES",
    "STATES",
    "TRIPLE_SWITCH_FACTOR",
    "AutomatonConfig",
    "BatchAutomaton",
    "BatchTripleAutomaton",
    "Decision",
    "HybridAutomaton",
    "KeepOut",
    "OcclusionBridge",
    "RuleId",
    "State",
    "inside_landmark_goal_circle",
    "keep_out_widths",
    "relative_bearings",
    "rule1_goal_in_triangle",
    "rule2_goal_in_h",
    "rule3_applicable",
    "rule3_goal_in_circle",
    "rule4_landmark_loop",
    "rule4_no_progress",
    "rule4_unreachable",
]
