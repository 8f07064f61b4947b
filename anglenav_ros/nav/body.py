"""A robot of real size among solid cylindrical landmarks, for G robots at once (study body mode).

The paper's robot and landmarks are points (Sec. II-A): a point robot that reaches a
landmark is carried through it in the point study.  :class:`BodyView` gives the law
what a robot of radius R with a panoramic camera at its centre would get among
cylinders of radius r: the visible part of each landmark (a nearer one hides all or
one side of a farther one; :func:`~anglenav_ros.nav.solid_landmarks.silhouettes`),
the hidden one bridged at its occluder's bearing
(:class:`~anglenav_ros.nav.solid_landmarks.BatchOcclusionBridge`) and the motion bent
around landmarks that look wide (:class:`~anglenav_ros.nav.solid_landmarks.KeepOut`),
the same code the homing node runs through the per-robot automaton.  Contact (centre
distance under R + r) is the study's collision.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.automaton_config import AutomatonConfig, keep_out_widths
from anglenav_ros.nav.solid_landmarks import (
    BatchOcclusionBridge,
    KeepOut,
    apparent_widths,
    bridged_goal_motion,
    cut_edge_weight,
    cut_sides,
    silhouettes,
    uncover_motion,
    whole_edge_bearings,
    width_match_motion,
)

__all__ = ["BodyConfig", "BodyView"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


EXACT_TOUCH = 1e-9  # rad: touching arcs in exact silhouettes (a camera needs ~2 columns)


@dataclass(frozen=True)
class BodyConfig:
    """Sizes (m) of the robot and the landmarks, and the keep-out clearances.

    robot_radius, landmark_radius: R and r; contact at centre distance R + r.
    start_clearance, full_clearance: gap (m) between the robot's edge and a landmark's
        surface where the keep-out starts / is full (0.79 m and 0.24 m: the homing
        node's widths for a 0.26 m robot and 0.15 m cylinders, 1.2 m and 0.65 m).
    min_visible_width: the narrowest visible sliver (rad) the tracker still reports
        (two columns of a 1024-column panorama).
    goal_aware: keep-out thresholds per landmark from the goal's own view (a goal near a
        landmark stays reachable, :class:`~anglenav_ros.nav.solid_landmarks.KeepOut`).
    frame_length: travel (m) that one camera observation stands for (0.05: 0.5 m/s at
        10 Hz).  The study's steps are not frames; a bridged step counts its length in
        frames against the bridge's frame limits, as the robot's clock would.
    """

    robot_radius: float
    landmark_radius: float
    start_clearance: float = 0.79
    full_clearance: float = 0.24
    min_visible_width: float = float(2.0 * 2.0 * np.pi / 1024)
    goal_aware: bool = True
    frame_length: float = 0.05

    def __post_init__(self) -> None:
        if not (np.isfinite(self.frame_length) and self.frame_length > 0):
            raise ConfigError(f"body frame_length must be > 0 m, got {self.frame_length!r}")
        for name in ("robot_radius", "landmark_radius", "start_clearance", "full_clearance",
                     "min_visible_width"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError(f"body {name} must be finite and >= 0, got {value!r}")
        if self.robot_radius + self.landmark_radius <= 0:
            raise ConfigError("body mode needs robot_radius + landmark_radius > 0")

    @property
    def contact(self) -> float:
        """Centre distance (m) at which robot and landmark touch."""
        return self.robot_radius + self.landmark_radius

    def automaton_config(self, base: AutomatonConfig) -> AutomatonConfig:
        """``base`` with the keep-out widths of these sizes and clearances.

        And ``cut_touch_tolerance`` for the study's exact silhouettes (1e-9 rad).
        """
        if self.landmark_radius <= 0:
            return base
        start, full = keep_out_widths(self.landmark_radius, self.robot_radius,
                                      self.start_clearance, self.full_clearance)
        contact = float(apparent_widths(self.contact, self.landmark_radius))
        # the study's silhouettes are exact: arcs touch only where one cuts the other
        return AutomatonConfig(**{**base.__dict__, "keepout_start_width": start,
                                  "keepout_full_width": full,
                                  "keepout_contact_width": contact,
                                  "cut_touch_tolerance": EXACT_TOUCH})


class BodyView:
    """What G robot bodies see, and their keep-out, one observation at a time."""

    def __init__(self, body: BodyConfig, landmarks: FloatArray, count: int,
                 goal_widths: FloatArray | None, config: AutomatonConfig,
                 goal_occluders: NDArray[np.intp] | None = None,
                 goal_cuts: FloatArray | None = None,
                 ignored: NDArray[np.bool_] | None = None) -> None:
        """``goal_widths`` (count, n): the landmarks' widths as the goal snapshots saw them.

        ``goal_occluders`` (count, n): the landmark each goal snapshot bridged a wholly
        hidden one at (-1 = seen at the goal; :func:`goal_view` in the study).
        ``goal_cuts`` (count, n): the side a nearer landmark cuts each goal landmark
        on (:func:`~anglenav_ros.nav.solid_landmarks.cut_sides`, 0 = whole); those
        landmarks are seen at their whole edge.
        ``ignored`` (count, n): goal landmarks the automaton leaves out
        (:func:`~anglenav_ros.nav.solid_landmarks.ignored_goal_landmarks`): never bridged,
        never a reason to be lost, no part of the goal test.
        """
        self.body = body
        self.landmarks = landmarks
        n, g = landmarks.shape[0], count
        self.goal_widths = np.full((g, n), np.nan) if goal_widths is None else goal_widths
        self.ignored = np.zeros((g, n), dtype=bool) if ignored is None \
            else np.asarray(ignored, dtype=bool)
        self.goal_occluders = np.full((g, n), -1, dtype=np.intp) if goal_occluders is None \
            else np.where(self.ignored, -1, np.asarray(goal_occluders, dtype=np.intp))
        self.goal_cuts = np.zeros((g, n)) if goal_cuts is None else np.asarray(goal_cuts,
                                                                                dtype=float)
        self.goal_bridged: BoolArray = np.asarray((self.goal_occluders >= 0).any(axis=-1))
        self.edge_errors = (config.cut_edge_full_error, config.cut_edge_none_error)
        self.cut_tolerance = config.cut_touch_tolerance
        self.keep_out: KeepOut | None = None
        if body.landmark_radius > 0 and goal_widths is not None:
            self.keep_out = KeepOut(
                g, n, config.keepout_start_width, config.keepout_full_width,
                goal_widths if body.goal_aware else None, config.keepout_contact_width)
        self.cost = np.ones(g)
        self.bridge = BatchOcclusionBridge(g, n, config.bridge_max_frames,
                                           config.bridge_first_frames)
        # rows whose last observe() held a bearing estimated for a hidden or cut landmark
        self.estimated: BoolArray = np.zeros(g, dtype=bool)

    def select(self, keep: NDArray[np.bool_]) -> None:
        """Keep only the rows ``keep``, in place."""
        if self.keep_out is not None:
            self.keep_out.select(keep)
        self.bridge.select(keep)
        self.cost = self.cost[keep]
        self.goal_widths = self.goal_widths[keep]
        self.goal_occluders = self.goal_occluders[keep]
        self.goal_cuts = self.goal_cuts[keep]
        self.ignored = self.ignored[keep]
        self.goal_bridged = self.goal_bridged[keep]

    def distances(self, positions: FloatArray) -> FloatArray:
        """Centre distances (G, n) from the robots to the landmarks."""
        d = self.landmarks[None, :, :] - positions[:, None, :]
        return np.asarray(np.sqrt((d * d).sum(axis=-1)))

    def moved(self, lengths: FloatArray) -> None:
        """The robots just moved by ``lengths`` (m): the next bridged observations' cost."""
        self.cost = np.maximum(lengths / self.body.frame_length, 1e-3)

    def observe(self, bearings: FloatArray, distances: FloatArray,
                error: FloatArray | None = None
                ) -> tuple[FloatArray, FloatArray, BoolArray, BoolArray]:
        """Bearings for the law, widths seen, rows whose goal test may pass, lost rows.

        The goal test may pass on a complete view against a goal recorded complete,
        or on a view bridged exactly as the goal was (same hidden landmarks, same
        occluders), never otherwise.  Lost rows (a landmark hidden and not bridged) get
        the true bearings, only so the caller can step the automaton before ending
        them: a robot that cannot see a goal landmark stops.  ``error`` (G,): the
        automaton's last error, which weighs the whole-edge shift of cut goal landmarks
        (None: full shift).
        """
        r = self.body.landmark_radius
        if r <= 0:
            none = np.zeros(bearings.shape[0], dtype=bool)
            self.estimated = none
            return bearings, np.full(bearings.shape, np.nan), ~none, none
        seen, widths = silhouettes(bearings, distances, r, self.body.min_visible_width)
        if self.ignored.any():  # (never seen yet: where it truly is)
            seen = self.bridge.hold_left_out(seen, self.ignored, bearings)
        cost = self.cost if self.cost.shape[0] == seen.shape[0] else 1.0
        filled, bridged, lost = self.bridge.fill(seen, widths, cost, self.goal_occluders)
        # bearings the law gets that are estimates: a hidden landmark at its occluder,
        # a partly hidden one at its sliver (shifted to its whole edge below)
        cut = np.any(cut_sides(seen, widths, self.cut_tolerance) != 0.0, axis=-1)
        self.estimated = bridged | cut
        filled[lost] = bearings[lost]
        weight = None if error is None else cut_edge_weight(error, *self.edge_errors)
        filled = whole_edge_bearings(filled, widths, self.goal_cuts, weight)
        as_goal = np.all(self.bridge.occluder == self.goal_occluders, axis=-1) & ~lost
        return filled, widths, as_goal, lost

    def width_error(self, bearings: FloatArray, widths: FloatArray) -> FloatArray | None:
        """The goal test's width error (G,) for goals recorded bridged; None if none was.

        :func:`~anglenav_ros.nav.solid_landmarks.width_match_motion` over every landmark.
        """
        if not self.goal_bridged.any():
            return None
        return width_match_motion(bearings, widths, self.goal_widths, self.goal_occluders,
                                  every_landmark=True)[1]

    def bridged_goal(self, motion: FloatArray, bearings: FloatArray, widths: FloatArray,
                     goal_separations: FloatArray, as_goal: BoolArray) -> FloatArray:
        """:func:`~anglenav_ros.nav.solid_landmarks.bridged_goal_motion` for these goals."""
        if not self.goal_bridged.any():
            return motion
        return bridged_goal_motion(motion, bearings, widths, goal_separations,
                                   self.goal_widths, self.goal_occluders, as_goal)

    def bend(self, motion: FloatArray, bearings: FloatArray, widths: FloatArray,
             uncertain: NDArray[np.bool_]) -> FloatArray:
        """The keep-out applied to the law's motion (G, 2).

        ``uncertain``: rows on the basic law still testing the rules (they keep their
        way round a landmark).
        """
        if self.keep_out is None:
            return motion
        return self.keep_out.apply(motion, bearings, widths, uncertain)[0]

    def uncover(self, motion: FloatArray, bearings: FloatArray) -> FloatArray:
        """:func:`~anglenav_ros.nav.solid_landmarks.uncover_motion` for these robots."""
        if self.body.landmark_radius <= 0:
            return motion
        return uncover_motion(motion, bearings, self.bridge.occluder, self.goal_occluders,
                              self.ignored)[0]
