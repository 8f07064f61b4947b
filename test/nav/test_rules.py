"""The rule predicates are the code the automaton runs; their hysteresis arguments."""

from __future__ import annotations

import numpy as np
import pytest

import anglenav_ros.nav.batch_automaton as batch_module
from anglenav_ros.nav.angles import cyclic_separations
from anglenav_ros.nav.automaton import (
    RULE_NAMES,
    AutomatonConfig,
    BatchAutomaton,
    HybridAutomaton,
    RuleId,
    State,
)
from anglenav_ros.nav.rules import (
    at_nlp_circle,
    count_landmark_passes,
    in_triangle,
    inside_landmark_goal_circle,
    rule2_goal_in_h,
)
from anglenav_ros.nav.snapshot import bearings_at, snapshot_at

LAB = np.array([[4.5, 5.0], [7.5, 5.0], [6.0, 3.0]])


def seps(p: tuple[float, float]) -> np.ndarray:
    return cyclic_separations(bearings_at(LAB, p))


def home(goal: tuple[float, float], start: tuple[float, float],
         cfg: AutomatonConfig | None = None, steps: int = 4000) -> HybridAutomaton:
    aut = HybridAutomaton(snapshot_at(LAB, goal), cfg)
    p = np.array(start, dtype=float)
    for _ in range(steps):
        d = aut.step(snapshot_at(LAB, p))
        if d.state == State.REACHED:
            break
        r = np.linalg.norm(LAB - p, axis=1).min()
        m = d.motion
        p = p + min(0.03, 0.2 * r, 0.3 * np.linalg.norm(m) * r) * m / max(
            np.linalg.norm(m), 1e-12)
    return aut


def test_the_automaton_decides_rule2_with_the_rule2_predicate(monkeypatch) -> None:
    """D (in H) from inside the triangle is rule 2's; replacing the predicate changes that."""
    assert home((2.5, 6.5), (6.0, 4.0)).step(snapshot_at(LAB, (6.0, 4.0))).rule == \
        "rule2_goal_in_h"
    calls: list[float] = []

    def never(current, goal, hull_margin=0.0):
        calls.append(hull_margin)
        return np.zeros(np.shape(current)[:-1], dtype=bool)

    monkeypatch.setattr(batch_module, "rule2_goal_in_h", never)
    cfg = AutomatonConfig(hull_margin=0.01)
    aut = home((2.5, 6.5), (6.0, 4.0), cfg)
    assert calls and set(calls) == {0.01}  # called with the automaton's hysteresis
    assert RuleId(int(aut._batch.decided_by[0])) != RuleId.GOAL_IN_H


def test_the_automaton_tests_circles_with_the_circle_predicate(monkeypatch) -> None:
    """B from H_3 is rule 3's (outside the circle); the circle test is the predicate's."""
    aut = home((10.0, 2.0), (1.0, 7.0))
    assert RuleId(int(aut._batch.decided_by[0])) == RuleId.GOAL_IN_CIRCLE
    margins: list[float] = []
    original = batch_module.inside_landmark_goal_circle

    def recording(current, goal, margin=0.0, was=None):
        margins.append(margin)
        return original(current, goal, margin, was)

    monkeypatch.setattr(batch_module, "inside_landmark_goal_circle", recording)
    aut = home((10.0, 2.0), (1.0, 7.0))
    assert RuleId(int(aut._batch.decided_by[0])) == RuleId.GOAL_IN_CIRCLE
    assert AutomatonConfig().circle_margin in margins


def test_hysteresis_of_the_triangle_test() -> None:
    # A point just outside the triangle's edge L1L2 (gap slightly above pi).
    s = seps((6.0, 5.003))
    assert not in_triangle(s) and not in_triangle(s, 0.01)
    assert in_triangle(s, 0.01, was=True)  # was inside: leaves only past pi + margin
    assert not in_triangle(s, 0.01, was=False)
    inner = seps((6.0, 4.997))
    assert in_triangle(inner) and not in_triangle(inner, 0.01, was=False)
    assert in_triangle(inner, 0.01, was=True)
    # rule 2 demands A inside by the margin
    d = seps((2.5, 6.5))
    assert rule2_goal_in_h(inner, d) and not rule2_goal_in_h(inner, d, 0.01)


def test_hysteresis_of_the_landmark_goal_circle_test() -> None:
    goal = seps((10.0, 2.0))
    cur = seps((9.0, 3.0))
    value = inside_landmark_goal_circle(cur, goal)
    margin = 1e3  # larger than any value: only "was inside" keeps a pair inside
    assert not inside_landmark_goal_circle(cur, goal, margin).any()
    assert inside_landmark_goal_circle(cur, goal, margin, was=np.ones(3, bool)).all()
    assert np.array_equal(inside_landmark_goal_circle(cur, goal, 0.0, was=value), value)


def test_hysteresis_of_rule4s_nlp_circle_test() -> None:
    assert at_nlp_circle(0.01, 0.02) and not at_nlp_circle(0.03, 0.02)
    assert at_nlp_circle(0.03, 0.02, was=True) and not at_nlp_circle(0.05, 0.02, was=True)
    assert not at_nlp_circle(0.03, 0.02, was=False)


def test_landmark_pass_counting() -> None:
    passed, turn = count_landmark_passes([[3.0, -3.0, 0.0]])  # pairs 0 and 1 jump: L2
    assert passed.tolist() == [[False, True, False]] and turn.tolist() == [[0.0, 0.0, 0.0]]
    passed, turn = count_landmark_passes([[0.1, -0.1, 0.0]])
    assert not passed.any() and np.allclose(turn, [[-0.05, 0.1, -0.05]])


def test_goal_test_can_be_turned_off_per_row() -> None:
    goal = seps((10.0, 2.0))
    auto = BatchAutomaton(np.stack((goal, goal)),
                          AutomatonConfig(reached_count=2))
    at_goal = np.stack([bearings_at(LAB, (10.0, 2.0))] * 2)
    for _ in range(5):
        auto.step(at_goal, goal_test=np.array([True, False]))
    assert auto.state.tolist() == [batch_module.REACHED, batch_module.BASIC_UNCERTAIN]
    assert auto.reached_streak[1] == 0
    auto.step(at_goal)
    auto.step(at_goal)
    assert auto.state[1] == batch_module.REACHED


def test_rule_ids_name_the_predicates() -> None:
    assert [r.label for r in RuleId] == list(RULE_NAMES)
    assert RuleId.GOAL_IN_H.label == "rule2_goal_in_h"
    with pytest.raises(ValueError):
        RuleId(7)
