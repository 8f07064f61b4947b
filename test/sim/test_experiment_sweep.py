"""The noise sweep's goal test: never finer than the bearing noise allows."""

from __future__ import annotations

import math

from anglenav_ros.cli.experiment import SWEEP_TOLERANCE_SIGMAS, sweep_automaton
from anglenav_ros.nav.automaton import AutomatonConfig


def test_sweep_goal_tolerance_is_at_least_four_sigma() -> None:
    base = AutomatonConfig(goal_tolerance=math.radians(0.3))
    assert sweep_automaton(base, 0.0).goal_tolerance == base.goal_tolerance
    assert sweep_automaton(base, 0.05).goal_tolerance == base.goal_tolerance
    raised = sweep_automaton(base, 0.3).goal_tolerance
    assert math.isclose(raised, math.radians(SWEEP_TOLERANCE_SIGMAS * 0.3))
    assert sweep_automaton(base, 1.0).reached_count == base.reached_count
