"""Recording a goal in a landmark's shadow as the robot captures it (node and episode).

The occlusion bridge tracks the side each landmark went behind its occluder; the goal
snapshot holds it there (``bridged_goal_bearings``), exactly as the study records it.
"""

from __future__ import annotations

import numpy as np
import pytest

from anglenav_ros.nav.angles import wrap_pi_array
from anglenav_ros.nav.automaton import AutomatonConfig, HybridAutomaton, State
from anglenav_ros.nav.reachability import LAB_LANDMARKS
from anglenav_ros.nav.snapshot import Snapshot, bearings_at
from anglenav_ros.nav.solid_landmarks import (
    BRIDGE_SIDE_OFFSET,
    OcclusionBridge,
    bridged_goal_bearings,
    silhouettes,
)

IDS = ("L1", "L2", "L3")
GOAL = np.array([9.2, 5.03])  # L1 wholly behind L2, north of the line L1-L2


def _view(p: np.ndarray) -> tuple[dict[str, float], dict[str, float]]:
    d = np.linalg.norm(LAB_LANDMARKS - p, axis=1)
    seen, widths = silhouettes(bearings_at(LAB_LANDMARKS, p)[None], d[None], 0.15, 0.0123)
    keep = np.isfinite(seen[0])
    return ({i: float(b) for i, b, k in zip(IDS, seen[0], keep) if k},
            {i: float(w) for i, w, k in zip(IDS, widths[0], keep) if k})


def _walk_in(start: tuple[float, float], goal: np.ndarray = GOAL) -> OcclusionBridge:
    bridge = OcclusionBridge(IDS, 10_000, 10_000)
    for t in np.linspace(0.0, 1.0, 40):
        assert bridge.fill(*_view((1.0 - t) * np.array(start) + t * goal)) is not None
    return bridge


@pytest.mark.parametrize("start, side", [((9.2, 5.6), -1.0), ((9.2, 4.4), 1.0)])
def test_the_bridge_knows_the_occluder_and_the_side_it_went_behind(start, side) -> None:
    bridge = _walk_in(start)
    assert bridge.hidden() == {"L1": ("L2", side)}
    # the side is that of the last sighting: L1 was seen beside L2 on that side
    last = _view(np.array(start) * 0.975 + GOAL * 0.025)[0]
    assert np.sign(wrap_pi_array(np.array([last["L1"] - last["L2"]])))[0] == side
    bearings = bridged_goal_bearings(_view(GOAL)[0], IDS, bridge.hidden())
    assert wrap_pi_array(np.array([bearings["L1"] - bearings["L2"]]))[0] == pytest.approx(
        side * BRIDGE_SIDE_OFFSET, abs=1e-15)
    # seeing the landmark again forgets its side and occluder
    bridge.fill(*_view(np.array(start)))
    assert bridge.hidden() == {}
    assert (bridge.batch.side == 0.0).all()


def test_recorded_from_the_goals_side_as_the_study_records_it() -> None:
    # walking in from the goal's side of the line L1-L2 (north), the bridge's side is
    # the side of L2 where L1's centre lies at the goal
    bridge = _walk_in((9.2, 5.6))
    true = bearings_at(LAB_LANDMARKS, GOAL)
    bearings = bridged_goal_bearings(_view(GOAL)[0], IDS, bridge.hidden())
    geometric = np.sign(wrap_pi_array(np.array([true[0] - bearings["L2"]])))[0]
    assert bridge.hidden()["L1"][1] == geometric


def test_the_recorded_goal_is_reached_on_its_own_bridged_view() -> None:
    bridge = _walk_in((9.2, 5.6))
    bearings, widths = _view(GOAL)
    goal = Snapshot.from_mapping(bridged_goal_bearings(bearings, IDS, bridge.hidden()), IDS)
    config = AutomatonConfig(bridge_occlusion=True)
    aut = HybridAutomaton(goal, config, goal_widths=widths,
                          goal_occluders={k: o for k, (o, _) in bridge.hidden().items()})
    states = [aut.step_partial(bearings, widths).state for _ in range(config.reached_count)]
    assert states[-1] == State.REACHED


def test_a_landmark_missing_and_not_behind_one_in_view_is_refused() -> None:
    bearings, _ = _view(GOAL)
    with pytest.raises(ValueError, match=r"\['L1'\] missing"):
        bridged_goal_bearings(bearings, IDS, {})
    with pytest.raises(ValueError, match="missing"):
        bridged_goal_bearings({"L3": bearings["L3"]}, IDS, {"L1": ("L2", 1.0)})
    with pytest.raises(ValueError, match="missing"):
        bridged_goal_bearings(bearings, IDS, {"L1": ("L1", 1.0)})
    # every landmark in view: nothing bridged, bearings unchanged
    full = {"L1": 0.1, "L2": 1.0, "L3": 2.0}
    assert bridged_goal_bearings(full, IDS, {"L1": ("L2", 1.0)}) == full


def test_a_second_hidden_landmark_keeps_the_error_finite_and_no_goal_test() -> None:
    """Homing to the bridged goal, L3 hidden behind L2 elsewhere (L3's width unseen).

    The goal test cannot pass on that view, but the error stays the bearings' own: it
    sets the speed on the robot, and an infinite one stopped the base there for good.
    """
    bridge = _walk_in((9.2, 5.6))
    bearings, widths = _view(GOAL)
    goal = Snapshot.from_mapping(bridged_goal_bearings(bearings, IDS, bridge.hidden()), IDS)
    aut = HybridAutomaton(goal, AutomatonConfig(bridge_occlusion=True),
                          goal_widths={**widths, "L3": 0.1},
                          goal_occluders={"L1": "L2"})
    p = np.array([8.217, 6.171])  # L3 wholly behind L2 there
    seen, seen_widths = _view(p)
    assert sorted(seen) == ["L1", "L2"]
    for _ in range(10):
        decision = aut.step_partial(seen, seen_widths)
        assert decision.state not in (State.REACHED, State.LOST)
        assert np.isfinite(decision.error) and decision.error > 0.05
        assert np.linalg.norm(decision.motion) > 0.0
