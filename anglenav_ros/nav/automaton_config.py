"""Thresholds of the hybrid automaton (:class:`AutomatonConfig`) and the keep-out widths."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anglenav_ros.common.errors import ConfigError

__all__ = ["TRIPLE_ORDERS", "AutomatonConfig", "keep_out_widths"]

TRIPLE_ORDERS = ("spread", "configured")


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
    keepout_contact_width: apparent width at contact (0.41 m); with the goal's own
        widths (``HybridAutomaton(goal_widths=...)``) a landmark the goal sees wider
        than ``keepout_start_width`` is kept out from the goal's width on, fully
        halfway between it and contact, so a goal near a landmark stays reachable.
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
    triple_handover_frames: n >= 4 (:meth:`~anglenav_ros.nav.triple_automaton.
        BatchTripleAutomaton.hand_over`): observations (100: 10 s at 10 Hz; each one
        with the triple whole takes half of one off) the current triple may hold a
        landmark out of view before the robot moves to the next triple wholly in
        view.  Behind a wide landmark the bridged bearing is up to half its width
        off, and robots near it held still on that estimate until the bridge ran
        out; much sooner (30) cut short triples that were only passing behind a
        landmark on their way.
    triple_stall_frames: n >= 4: observations (1000: 100 s at 10 Hz) the all-pair
        error may go without coming under 0.9 of its best before the robot moves to
        the next triple wholly in view, or starts its own afresh (``hand_over``).
        With a body, a triple's law can hold the robot on a landmark's keep-out ring
        or shuttle it near one until the budget ran out; a point robot is carried
        through instead.
    triple_order: n >= 4, the order the robot goes through the triples in.
        ``"spread"`` (default): widest first, by the angle the goal sees the triple's
        three landmarks spread over (2 pi minus their widest gap: above pi when the
        goal lies in their triangle), so a goal runs first on a triple around it,
        else on the one it sees widest.  ``"configured"``: combination order of the landmarks, (L1,
        L2, L3) first.  With five landmarks far goals on (L1, L2, L3) made the
        basic law's far excursions, where a body's camera lost the landmarks.
    cut_touch_tolerance: landmark arcs whose ends are this close (rad) touch: a goal
        landmark whose arc touches a wider one's is taken as partly hidden (cut), and
        with the goal's widths it is seen at its whole edge, in the goal snapshot and in
        every observation (:func:`~anglenav_ros.nav.solid_landmarks.whole_edge_bearings`).
        Default two columns of a 1024-column panorama.
    cut_edge_full_error, cut_edge_none_error: the whole edge replaces the centre fully
        while the automaton's error is under the first (2 deg), not at all above the
        second (5 deg), linearly between: the false place lies near the goal in angle,
        and far from it a robot circling the cut landmark close by (complementary law)
        steered by a tangent point off its centre and lost goals.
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
    keepout_contact_width: float = float(2.0 * np.arcsin(0.15 / 0.41))
    bridge_occlusion: bool = False
    bridge_max_frames: int = 900
    bridge_first_frames: int = 900
    triple_handover_frames: int = 100
    triple_stall_frames: int = 1000
    triple_order: str = "spread"
    cut_touch_tolerance: float = float(2.0 * 2.0 * np.pi / 1024)
    cut_edge_full_error: float = float(np.deg2rad(2.0))
    cut_edge_none_error: float = float(np.deg2rad(5.0))

    def __post_init__(self) -> None:
        positive = ("goal_tolerance", "nlp_threshold")
        non_negative = ("hull_margin", "circle_margin", "rise_margin", "rise_ratio",
                        "progress_margin", "progress_ratio", "cut_touch_tolerance")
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
        if not (np.isfinite(self.keepout_contact_width)
                and self.keepout_full_width < self.keepout_contact_width <= np.pi):
            raise ConfigError(
                "automaton keepout_contact_width must be in (keepout_full_width, pi], got "
                f"{self.keepout_contact_width!r}")
        if not (np.isfinite(self.cut_edge_none_error)
                and 0.0 <= self.cut_edge_full_error < self.cut_edge_none_error):
            raise ConfigError(
                "automaton cut edge errors need 0 <= cut_edge_full_error < "
                f"cut_edge_none_error, got {self.cut_edge_full_error!r}, "
                f"{self.cut_edge_none_error!r}")
        if self.triple_order not in TRIPLE_ORDERS:
            raise ConfigError(f"automaton triple_order must be one of {TRIPLE_ORDERS}, "
                              f"got {self.triple_order!r}")
        for name in ("reached_count", "confirm_count", "loop_count", "bridge_max_frames",
                     "bridge_first_frames", "triple_handover_frames",
                     "triple_stall_frames"):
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
