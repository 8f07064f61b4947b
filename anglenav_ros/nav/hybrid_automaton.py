"""The per-robot hybrid automaton (Fig. 6): one goal snapshot, history, lost and solid landmarks.

A batch of one of :class:`anglenav_ros.nav.batch_automaton.BatchAutomaton` (three
landmarks) or :class:`anglenav_ros.nav.triple_automaton.BatchTripleAutomaton`
(n >= 4), with the keep-out and occlusion bridging of
:mod:`anglenav_ros.nav.solid_landmarks` around it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from anglenav_ros.nav.automaton_config import AutomatonConfig
from anglenav_ros.nav.batch_automaton import IDLE, STATES, BatchAutomaton, State
from anglenav_ros.nav.rules import RuleId
from anglenav_ros.nav.snapshot import Snapshot, check_compatible
from anglenav_ros.nav.solid_landmarks import (
    KeepOut,
    OcclusionBridge,
    bridged_goal_motion,
    cut_edge_weight,
    cut_sides,
    ignored_goal_landmarks,
    uncover_motion,
    whole_edge_bearings,
    width_match_motion,
)
from anglenav_ros.nav.triple_automaton import BatchTripleAutomaton

__all__ = ["Decision", "HybridAutomaton"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Decision:
    """Result of one automaton step: state, motion (2,) robot frame, error, law, rule."""

    state: State
    motion: FloatArray
    error: float
    law: str
    rule: str = ""
    extras: dict[str, float] = field(default_factory=dict)


class HybridAutomaton:
    """Per-robot hybrid automaton (Fig. 6) for one goal snapshot.

    ``step(current)`` takes the current snapshot (or ``None`` when the caller
    has no complete, fresh snapshot: the state becomes LOST, the motion is zero
    and the next full snapshot resumes where it left off).  No clock inside:
    the caller handles time and staleness.  Raises SnapshotError when the
    current snapshot holds other landmarks than the goal.

    ``goal_occluders`` ``{hidden id: occluder id}``, optional: the goal snapshot was
    taken where those landmarks were wholly hidden, and holds each at its occluder's
    bearing (as the occlusion bridge carries it).  Such a goal is reached only on a view
    bridged the same way (:meth:`step_partial`), and in that view the occluder's width
    is matched to the goal's (``goal_widths`` must hold it;
    :func:`~anglenav_ros.nav.solid_landmarks.width_match_motion`): the bearings alone
    fix only a circle there.
    """

    def __init__(self, goal: Snapshot, config: AutomatonConfig | None = None,
                 law: str = "hybrid", goal_widths: Mapping[str, float] | None = None,
                 goal_occluders: Mapping[str, str] | None = None) -> None:
        self.goal = goal
        self.goal_widths = None if goal_widths is None else np.array(
            [float(goal_widths.get(i, np.nan)) for i in goal.ids])
        index = {name: k for k, name in enumerate(goal.ids)}
        self.goal_occluders = np.full(goal.n, -1, dtype=np.intp)
        for hidden, occluder in (goal_occluders or {}).items():
            if hidden not in index or occluder not in index or hidden == occluder:
                raise ValueError(f"goal occluder {hidden!r} -> {occluder!r}: both must be "
                                 f"other goal landmarks of {goal.ids}")
            self.goal_occluders[index[hidden]] = index[occluder]
        # n >= 4: a landmark wholly hidden at the goal is left out where three others
        # were seen (they fix the goal); it is neither bridged nor part of the goal test.
        self.goal_ignored = ignored_goal_landmarks(self.goal_occluders[None, :])[0]
        self.goal_occluders[self.goal_ignored] = -1
        self.goal_bridged = bool((self.goal_occluders >= 0).any())
        if self.goal_bridged and (self.goal_widths is None or not np.all(np.isfinite(
                self.goal_widths[self.goal_occluders[self.goal_occluders >= 0]]))):
            raise ValueError("a goal recorded with a landmark bridged needs its occluder's "
                             "width in goal_widths")
        self.config = config or AutomatonConfig()
        self.law = law
        # A goal landmark partly hidden behind a wider one is seen at its whole edge
        # (in the goal and in every observation with widths): its sliver's centre
        # would also match another place where nothing is hidden.
        self.goal_cuts = np.zeros(goal.n)
        if self.goal_widths is not None:
            self.goal_cuts = cut_sides(goal.bearings[None, :], self.goal_widths[None, :],
                                       self.config.cut_touch_tolerance)[0]
        self._law_goal = goal
        if np.any(self.goal_cuts != 0.0) and self.goal_widths is not None:
            edges = whole_edge_bearings(goal.bearings[None, :], self.goal_widths[None, :],
                                        self.goal_cuts[None, :])[0]
            self._law_goal = Snapshot(goal.ids, edges)
        self._goal_separations = self._law_goal.separations()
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

    @property
    def triple(self) -> tuple[str, ...]:
        """Ids of the landmarks the law runs on: the active triple (n >= 4), else all."""
        batch = self._batch
        if isinstance(batch, BatchTripleAutomaton):
            return tuple(self.goal.ids[int(k)] for k in batch.triples[0, int(batch.stage[0])])
        return self.goal.ids

    def reset(self) -> None:
        """Forget everything but the goal: back to IDLE."""
        self._batch: BatchAutomaton | BatchTripleAutomaton
        if self.goal.n == 3:
            self._batch = BatchAutomaton(self._goal_separations[None, :], self.config, self.law)
        else:
            self._batch = BatchTripleAutomaton(self._law_goal.bearings[None, :],
                                               self.config, self.law,
                                               ignore=self.goal_ignored[None, :])
        self._resume = State.IDLE
        self.state = State.IDLE
        self.history: list[State] = [State.IDLE]
        self.last_error = float("nan")
        cfg = self.config
        self._keep_out = KeepOut(1, self.goal.n, cfg.keepout_start_width,
                                 cfg.keepout_full_width, self.goal_widths,
                                 cfg.keepout_contact_width)
        self._bridge = OcclusionBridge(self.goal.ids, cfg.bridge_max_frames,
                                       cfg.bridge_first_frames)

    def _enter(self, state: State) -> None:
        self.state = state
        if self.history[-1] != state:
            self.history.append(state)

    def step(self, current: Snapshot | None,
             widths: Mapping[str, float] | None = None, goal_test: bool = True,
             bridged_as_goal: bool = False, estimated: bool = False) -> Decision:
        """Process one observation; return the state, motion vector and error.

        ``widths`` (optional): apparent angular width (rad) of each landmark, e.g. the
        tracker's ``Detection.width``.  When given, the law's motion vector is bent
        around landmarks wider than ``config.keepout_start_width``
        (:class:`anglenav_ros.nav.solid_landmarks.KeepOut`); a missing id counts as
        unknown.  ``goal_test`` False: this observation cannot count toward the goal test.
        ``bridged_as_goal``: the observation is bridged exactly as the goal snapshot was
        (:meth:`step_partial` says so); a goal recorded bridged is reached only then, and
        only then is its occluder's width matched.  ``estimated``: a hidden landmark's
        bearing was filled in (:meth:`step_partial`; a landmark cut by a wider one
        counts too, from ``widths``); rule 4 does not watch the error rise on it
        (:meth:`BatchAutomaton.step`).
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
        w = None if widths is None else np.array([float(widths.get(i, np.nan))
                                                   for i in current.ids])
        width_error: FloatArray | None = None
        w_now = np.full(self.goal.n, np.nan) if w is None else w
        if w is not None and np.any(cut_sides(current.bearings[None, :], w[None, :],
                                              self.config.cut_touch_tolerance) != 0.0):
            estimated = True  # a partly hidden landmark: its sliver's centre is no bearing
        if w is not None and np.any(self.goal_cuts != 0.0):
            # n >= 4: the per-triple automaton's error jumps as triples change; full shift
            weight = None if self.goal.n != 3 else cut_edge_weight(
                batch.error, self.config.cut_edge_full_error, self.config.cut_edge_none_error)
            current = Snapshot(current.ids, whole_edge_bearings(
                current.bearings[None, :], w[None, :], self.goal_cuts[None, :], weight)[0])
        if self.goal_bridged and self.goal_widths is not None:
            goal_test = goal_test and bridged_as_goal
            width_error = width_match_motion(
                current.bearings[None, :], w_now[None, :], self.goal_widths[None, :],
                self.goal_occluders[None, :], every_landmark=True)[1]
            if not np.isfinite(width_error[0]):
                # a width the goal has is not seen now (e.g. a second landmark hidden):
                # no goal test, but the error stays the bearings' own, which sets the
                # speed on the robot (an infinite one would stop the base for good)
                goal_test, width_error = False, None
        motion = batch.step(current.bearings[None, :], goal_test, width_error, estimated)[0]
        self.last_error = float(batch.error[0])
        state = STATES[int(batch.state[0])]
        self._enter(state)
        extras: dict[str, float] = {}
        if state == State.REACHED:
            motion = self._zero.copy()
        elif self.goal_bridged and self.goal_widths is not None:
            motion = bridged_goal_motion(motion[None, :], current.bearings[None, :],
                                         w_now[None, :], self._goal_separations[None, :],
                                         self.goal_widths[None, :],
                                         self.goal_occluders[None, :], [bridged_as_goal])[0]
        if state != State.REACHED and w is not None:
            bent, acted = self._keep_out.apply(motion[None, :], current.bearings[None, :],
                                               w[None, :], [state == State.BASIC_UNCERTAIN])
            if acted[0]:
                extras["keep_out"] = 1.0
            motion = bent[0]
        law = {State.BASIC_UNCERTAIN: "basic", State.BASIC_CERTAIN: "basic",
               State.COMPLEMENTARY: "complementary"}.get(state, "none")
        rule = RuleId(int(batch.decided_by[0])).label
        return Decision(state, motion, self.last_error, law, rule, extras)

    def _hand_over(self, in_view: NDArray[np.bool_]) -> dict[str, float]:
        """Count this observation against the triple (n >= 4); extras if it handed over.

        :meth:`~anglenav_ros.nav.triple_automaton.BatchTripleAutomaton.hand_over`:
        ``{"triple_handover": 1}``, with ``"triple_stall": 1`` when the triple got
        nowhere (rather than held a landmark hidden); ``{}`` otherwise.
        """
        batch = self._batch
        if not isinstance(batch, BatchTripleAutomaton) or self.state == State.REACHED:
            return {}
        if not batch.hand_over(in_view[None, :])[0]:
            return {}
        if batch.stalled[0]:
            return {"triple_handover": 1.0, "triple_stall": 1.0}
        return {"triple_handover": 1.0}

    def step_partial(self, bearings: Mapping[str, float],
                     widths: Mapping[str, float] | None = None) -> Decision:
        """Step on whatever landmarks were seen: ``{id: bearing}`` (missing ids absent).

        Every goal landmark seen: :meth:`step` on that snapshot (with ``widths``).
        Otherwise LOST (zero motion, as :meth:`step` with ``None``), unless
        ``config.bridge_occlusion`` is on and a visible landmark i hides each missing
        landmark j: at j's last sighting (or where it was last bridged) its bearing lay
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
        ``extras["occluded"]`` is 1, the goal test cannot pass on such an observation
        (unless the goal was recorded bridged the same way, ``goal_occluders``: then
        it is the goal's own view, not limited by the frame count), and after
        ``bridge_max_frames`` bridged observations in a row the robot is
        LOST after all.  Without bridging a robot stopped in a landmark's shadow sees
        the same thing for ever; with it, the law keeps moving it, and the shadow (a
        strip about one landmark wide) is left within a few observations.  For any
        n >= 3.  Where every other landmark is behind one and the law's motion
        vanishes, the robot backs straight away from it
        (:func:`~anglenav_ros.nav.solid_landmarks.uncover_motion`,
        ``extras["uncover"]`` 1).  With n >= 4, a triple that has held a landmark
        hidden for ``triple_handover_frames`` observations, or got nowhere for
        ``triple_stall_frames``, hands over to the next triple wholly in view (a stalled
        one with none starts its own afresh; ``extras["triple_handover"]`` 1, and
        ``extras["triple_stall"]`` 1 for a stall).
        """
        ids = self.goal.ids
        seen = {i: float(bearings[i]) for i in ids if i in bearings}
        left_out = [ids[k] for k in np.flatnonzero(self.goal_ignored) if ids[k] not in seen]
        if left_out:  # held where last seen (never seen yet: at the goal's bearing)
            held = self._bridge.batch.hold_left_out(
                [[seen.get(i, np.nan) for i in ids]], self.goal_ignored[None, :],
                self.goal.bearings[None, :])[0]
            seen.update({i: float(held[ids.index(i)]) for i in left_out})
            if widths is not None:
                widths = {i: w for i, w in widths.items() if i not in left_out}
        missing = [i for i in ids if i not in seen]
        if not missing:
            self._bridge.fill(seen, widths)  # remembered as the last complete view
            handed_over = self._hand_over(np.ones(self.goal.n, dtype=bool))
            decision = self.step(Snapshot.from_mapping(seen, ids), widths)
            return decision if not handed_over else Decision(
                decision.state, decision.motion, decision.error, decision.law,
                decision.rule, {**decision.extras, **handed_over})
        expected = self.goal_occluders if self.goal_bridged else None
        filled = self._bridge.fill(seen, widths, expected) \
            if self.config.bridge_occlusion else None
        if filled is None:
            return self.step(None)
        # A bridged observation counts for the goal test only against a goal bridged
        # the same way (same hidden landmarks, same occluders).
        as_goal = self.goal_bridged and bool(np.all(self._bridge.occluders()
                                                    == self.goal_occluders))
        view = Snapshot.from_mapping(filled, ids)
        handed_over = self._hand_over(self._bridge.occluders() < 0)
        decision = self.step(view, widths, goal_test=as_goal, bridged_as_goal=as_goal,
                             estimated=True)
        extras = {**decision.extras, "occluded": 1.0, **handed_over}
        motion = decision.motion
        if decision.state != State.REACHED:
            backed, acted = uncover_motion(motion[None, :], view.bearings[None, :],
                                           self._bridge.occluders()[None, :],
                                           self.goal_occluders[None, :],
                                           self.goal_ignored[None, :])
            if acted[0]:
                motion = backed[0]
                extras["uncover"] = 1.0
        return Decision(decision.state, motion, decision.error, decision.law,
                        decision.rule, extras)
