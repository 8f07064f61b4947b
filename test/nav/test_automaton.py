"""Fig. 6 automaton: every rule on hand-built configurations, noise, lost, batch = scalar."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from anglenav_ros.common.errors import ConfigError, SnapshotError
from anglenav_ros.nav.angles import cyclic_separations
from anglenav_ros.nav.automaton import (
    STATES,
    AutomatonConfig,
    BatchAutomaton,
    HybridAutomaton,
    State,
    inside_landmark_goal_circle,
    rule1_goal_in_triangle,
    rule2_goal_in_h,
    rule3_applicable,
    rule3_goal_in_circle,
    rule4_landmark_loop,
    rule4_unreachable,
)
from anglenav_ros.nav.laws import basic_law, complementary_law
from anglenav_ros.nav.rules import RuleId
from anglenav_ros.nav.snapshot import Snapshot, bearings_at, snapshot_at

LAB = np.array([[4.5, 5.0], [7.5, 5.0], [6.0, 3.0]])
GOALS = {"A": (6.0, 4.3), "F": (6.0, 5.8), "C": (6.0, 1.2), "D": (2.5, 6.5),
         "B": (10.0, 2.0), "E": (2.0, 2.0)}


def seps(p: tuple) -> np.ndarray:
    return cyclic_separations(bearings_at(LAB, p))


def test_rule1_triangle_only() -> None:
    assert rule1_goal_in_triangle(seps(GOALS["A"]))
    for name in "FCDBE":
        assert not rule1_goal_in_triangle(seps(GOALS[name])), name


def test_rule2_needs_a_in_triangle_and_flags_h() -> None:
    a_in = seps((6.0, 4.0))
    assert rule2_goal_in_h(a_in, seps(GOALS["C"])) and rule2_goal_in_h(a_in, seps(GOALS["D"]))
    for name in "FBE":
        assert not rule2_goal_in_h(a_in, seps(GOALS[name])), name
    assert not rule2_goal_in_h(seps((11.0, 1.0)), seps(GOALS["D"]))  # A outside: undecided


def test_inside_landmark_goal_circle_matches_geometry() -> None:
    rng = np.random.default_rng(5)
    t = np.array(GOALS["B"])
    gs = seps(tuple(t))
    pts = rng.uniform(-2, 14, (3000, 2))
    inside = inside_landmark_goal_circle(cyclic_separations(bearings_at(LAB, pts)), gs)
    for k in range(3):
        p1, p2 = LAB[k], LAB[(k + 1) % 3]
        # circle through p1, p2, t
        a = np.array([p2 - p1, t - p1]) * 2
        rhs = np.array([p2 @ p2 - p1 @ p1, t @ t - p1 @ p1])
        c = np.linalg.solve(a, rhs)
        r = np.linalg.norm(p1 - c)
        d = np.linalg.norm(pts - c, axis=1)
        clear = np.abs(d - r) > 1e-6
        assert np.array_equal(inside[clear, k], (d < r)[clear])


def test_rule3_preconditions_and_decision() -> None:
    # A (11, 1) across L2-L3 (B's NLP) from B?  B and (11, 1) are on the same side: no.
    b = seps(GOALS["B"])
    assert not rule3_applicable(seps((11.0, 1.0)), b, 1)
    # A (1, 7) is across line L2-L3 from B, inside no landmark-goal circle.
    assert rule3_applicable(seps((1.0, 7.0)), b, 1)
    # never for a goal in the triangle
    assert not rule3_applicable(seps((11.0, 7.0)), seps(GOALS["A"]), 0)
    assert rule3_goal_in_circle(0, 1) and not rule3_goal_in_circle(1, 1)
    assert not rule3_goal_in_circle(-1, 1)


def test_rule4_predicate() -> None:
    assert rule4_unreachable(0.2, 0.1, 0.01, 0.05)
    assert not rule4_unreachable(0.104, 0.1, 0.01, 0.05)
    assert_allclose(rule4_unreachable([0.3, 0.1], [0.1, 0.1], 0.01, 0.5), [True, False])


def test_rule4_landmark_loop_counts_passes_through_one_landmark() -> None:
    assert rule4_landmark_loop([0, 4, 1], 4) and not rule4_landmark_loop([3, 3, 3], 4)
    # E from above L1: the robot crosses L1 back and forth (as the basic law does when
    # its trajectory ends on L1); every crossing flips L1's bearing by ~pi.
    aut = HybridAutomaton(snapshot_at(LAB, GOALS["E"]))
    above, below = (4.5, 5.0 + 1e-3), (4.5 + 1e-4, 5.0 - 1e-3)
    states = [aut.step(snapshot_at(LAB, p)).state for p in [above, above, below, below] * 3]
    assert states[:4] == [State.BASIC_UNCERTAIN] * 4
    assert states[-1] == State.COMPLEMENTARY
    assert aut._batch.decided_by[0] == 6


def test_rule4_landmark_loop_ignores_one_frame_outliers() -> None:
    """A landmark misdetected for single frames (bearing off by ~pi) is not a pass."""
    aut = HybridAutomaton(snapshot_at(LAB, GOALS["E"]))
    good = snapshot_at(LAB, (1.0, 1.0))
    bad = Snapshot(good.ids, good.bearings + np.array([np.pi, 0.0, 0.0]))
    for _ in range(6):
        for snap in (good, good, bad):
            assert aut.step(snap).state == State.BASIC_UNCERTAIN
    assert aut._batch.passes.max() == 0


def test_rule4_landmark_loop_counts_smooth_circling() -> None:
    aut = HybridAutomaton(snapshot_at(LAB, GOALS["B"]))
    loop = [(6.0 + 0.3 * np.cos(a), 3.0 + 0.3 * np.sin(a)) for a in np.linspace(0, 5 * np.pi, 250)]
    states = [aut.step(snapshot_at(LAB, p)).state for p in loop]
    assert states[50] == State.BASIC_UNCERTAIN  # half a turn: nothing yet
    assert states[-1] == State.COMPLEMENTARY and aut._batch.decided_by[0] == 6


def run(goal_xy: tuple, start: tuple, cfg: AutomatonConfig | None = None,
        noise: float = 0.0, steps: int = 4000) -> tuple[HybridAutomaton, np.ndarray]:
    """Closed loop on a point robot (positions only make the bearings)."""
    rng = np.random.default_rng(11)
    aut = HybridAutomaton(snapshot_at(LAB, goal_xy), cfg)
    p = np.array(start, dtype=float)
    for _ in range(steps):
        b = bearings_at(LAB, p) + rng.normal(0.0, noise, 3)
        d = aut.step(Snapshot(("L1", "L2", "L3"), b))
        if d.state == State.REACHED:
            break
        m = d.motion
        r = np.linalg.norm(LAB - p, axis=1).min()
        step = min(0.03, 0.2 * r, 0.3 * np.linalg.norm(m) * r)
        p = p + step * m / max(np.linalg.norm(m), 1e-12)
    return aut, p


@pytest.mark.parametrize(("goal", "start", "rule", "final", "commit"), [
    ("A", (1.0, 7.0), "rule1_goal_in_triangle", State.BASIC_CERTAIN, False),
    ("D", (6.0, 4.0), "rule2_goal_in_h", State.BASIC_CERTAIN, False),
    ("F", (11.0, 1.0), "rule3_goal_in_circle", State.BASIC_CERTAIN, True),
    ("B", (1.0, 7.0), "rule3_goal_in_circle", State.COMPLEMENTARY, False),
    ("B", (6.0, 4.0), "rule4_unreachable", State.COMPLEMENTARY, False),
])
def test_each_rule_fires_in_closed_loop(goal: str, start: tuple, rule: str,
                                        final: State, commit: bool) -> None:
    aut, p = run(GOALS[goal], start, AutomatonConfig(rule3_commits_basic=commit))
    assert aut.history[:2] == [State.IDLE, State.BASIC_UNCERTAIN]
    assert final in aut.history and aut.history[-1] == State.REACHED
    assert aut.step(snapshot_at(LAB, p)).state == State.REACHED
    assert np.linalg.norm(p - GOALS[goal]) < 0.1
    assert aut._batch.decided_by[0] == [
        "", "rule1_goal_in_triangle", "rule2_goal_in_h", "rule3_goal_in_circle",
        "rule4_unreachable"].index(rule)


def test_rule3_inside_outcome_keeps_watching_by_default() -> None:
    aut, p = run(GOALS["F"], (11.0, 1.0))
    assert aut.history == [State.IDLE, State.BASIC_UNCERTAIN, State.REACHED]
    assert np.linalg.norm(p - GOALS["F"]) < 0.1


def test_rule4_with_noisy_bearings() -> None:
    """0.1 deg bearing noise: the filter and hysteresis keep the decision right."""
    aut, p = run(GOALS["B"], (6.0, 4.0), AutomatonConfig(goal_tolerance=np.deg2rad(0.5)),
                 noise=np.deg2rad(0.1))
    assert State.COMPLEMENTARY in aut.history and aut.history[-1] == State.REACHED
    assert np.linalg.norm(p - GOALS["B"]) < 0.3


def test_decision_motion_matches_laws() -> None:
    goal = snapshot_at(LAB, GOALS["A"])
    aut = HybridAutomaton(goal)
    cur = snapshot_at(LAB, (1.0, 7.0), heading=0.4)
    d = aut.step(cur)
    assert d.law == "basic" and d.state == State.BASIC_CERTAIN
    assert_allclose(d.motion, basic_law(cur, goal))
    aut_c = HybridAutomaton(snapshot_at(LAB, GOALS["B"]), law="complementary")
    dc = aut_c.step(cur)
    assert dc.law == "complementary"
    assert_allclose(dc.motion, complementary_law(cur, snapshot_at(LAB, GOALS["B"])))


def test_lost_resume_reset_and_errors() -> None:
    goal = snapshot_at(LAB, GOALS["B"])
    aut = HybridAutomaton(goal)
    assert aut.state == State.IDLE and aut.history == [State.IDLE]
    aut.step(snapshot_at(LAB, (6.0, 4.0)))
    lost = aut.step(None)
    assert lost.state == State.LOST and not np.any(lost.motion) and lost.law == "none"
    again = aut.step(snapshot_at(LAB, (6.0, 4.0)))
    assert again.state == State.BASIC_UNCERTAIN
    assert aut.history == [State.IDLE, State.BASIC_UNCERTAIN, State.LOST,
                           State.BASIC_UNCERTAIN]
    with pytest.raises(SnapshotError, match="differ"):
        aut.step(Snapshot(("L1", "L2", "X"), np.zeros(3)))
    aut.reset()
    assert aut.state == State.IDLE and aut.history == [State.IDLE]


def test_config_validation() -> None:
    with pytest.raises(ConfigError, match="goal_tolerance"):
        AutomatonConfig(goal_tolerance=0.0)
    with pytest.raises(ConfigError, match="filter_alpha"):
        AutomatonConfig(filter_alpha=1.5)
    with pytest.raises(ConfigError, match="confirm_count"):
        AutomatonConfig(confirm_count=0)


def test_batch_agrees_with_scalar_automata() -> None:
    rng = np.random.default_rng(2)
    goals = rng.uniform(0, 12, (12, 2)) * [1, 8 / 12]
    starts = rng.uniform(0, 12, (30, 2)) * [1, 8 / 12]
    gs = cyclic_separations(bearings_at(LAB, goals))
    batch = BatchAutomaton(gs)
    scalars = [HybridAutomaton(snapshot_at(LAB, g)) for g in goals]
    for s in starts:  # a jumpy observation sequence exercises every rule's bookkeeping
        b = bearings_at(LAB, np.repeat(s[None], len(goals), 0))
        motion = batch.step(b)
        for k, aut in enumerate(scalars):
            d = aut.step(Snapshot(("L1", "L2", "L3"), b[k]))
            assert d.state.value == ["idle", "basic_uncertain", "basic_certain",
                                     "complementary", "reached", "lost"][batch.state[k]]
            assert_allclose(d.motion, motion[k], atol=1e-12)


def test_four_landmarks_reach_a_goal_on_the_triangle_circle() -> None:
    """Sec. VI: a 4th landmark resolves the circle; the triple automaton switches triples.

    In the paper's order (L1, L2, L3 first) the first triple stops on the wrong point
    of its circle and the robot moves on; the default order reaches it as well.
    """
    four = np.vstack((LAB, [[9.0, 6.5]]))
    ids = ("L1", "L2", "L3", "L4")
    centre, radius = np.array([6.0, 4.5625]), 1.5625
    goal_xy = centre + radius * np.array([np.cos(2.4), np.sin(2.4)])  # on the L1L2L3 circle
    for order in ("configured", "spread"):
        aut = HybridAutomaton(snapshot_at(four, goal_xy, ids=ids),
                              AutomatonConfig(triple_order=order))
        p = np.array([10.0, 1.0])
        for _ in range(6000):
            d = aut.step(snapshot_at(four, p, heading=0.3, ids=ids))
            if d.state == State.REACHED:
                break
            m = np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]]) @ d.motion
            r = np.linalg.norm(four - p, axis=1).min()
            step = min(0.03, 0.2 * r, 0.3 * np.linalg.norm(m) * r)
            p = p + step * m / max(np.linalg.norm(m), 1e-12)
        assert d.state == State.REACHED, order
        assert np.linalg.norm(p - goal_xy) < 0.05, order
        if order == "configured":
            assert aut._batch.stage[0] >= 1  # the first triple stopped on the wrong point


def test_triple_automaton_never_reports_a_triple_goal_as_reached() -> None:
    """Four landmarks, one triple: stopping elsewhere on its circle is not REACHED."""
    from anglenav_ros.nav.automaton import BatchTripleAutomaton
    from anglenav_ros.nav.snapshot import bearings_at

    landmarks = np.array([[4.5, 5.0], [7.5, 5.0], [6.0, 3.0], [9.0, 6.5]])
    centre, radius = np.array([6.0, 4.5625]), 1.5625
    goal = centre + radius * np.array([np.cos(2.2), np.sin(2.2)])  # on the L1L2L3 circle
    auto = BatchTripleAutomaton(bearings_at(landmarks, goal)[None],
                                AutomatonConfig(triple_order="configured"), law="hybrid",
                                max_triples=1)
    position = np.array([2.0, 2.0])
    tolerance = auto.config.goal_tolerance
    for _ in range(4000):
        bearings = bearings_at(landmarks, position)[None]
        motion = auto.step(bearings)[0]
        if auto.state[0] == 4:  # REACHED
            assert auto.error[0] < tolerance, np.linalg.norm(position - goal)
            break
        norm = np.linalg.norm(motion)
        if norm > 0:
            position = position + 0.02 * motion / max(norm, 1.0)
    # Wherever it ended, a REACHED state always means the all-pair test held.
    if auto.state[0] == 4:
        assert np.linalg.norm(position - goal) < 0.05


def test_triple_automaton_leaves_out_the_ignored_landmarks_of_a_row() -> None:
    """A row ignoring L2 homes on L1, L3, L4 alone, whatever L2's bearing says."""
    from anglenav_ros.common.errors import ConfigError
    from anglenav_ros.nav.automaton import BatchTripleAutomaton
    from anglenav_ros.nav.snapshot import bearings_at

    landmarks = np.array([[4.5, 5.0], [7.5, 5.0], [6.0, 3.0], [9.0, 6.5]])
    goals = np.array([[3.0, 2.0], [3.0, 2.0]])
    ignore = np.array([[False, True, False, False], [False] * 4])
    auto = BatchTripleAutomaton(bearings_at(landmarks, goals), ignore=ignore)
    assert auto.triples[0].tolist() == [[0, 2, 3]] * 4  # its one triple without L2
    # the other row: widest spread first, as (3, 2) sees them 45, 29.7, 45, 18.4 deg wide
    assert auto.triples[1].tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 3], [1, 2, 3]]
    rng = np.random.default_rng(3)
    position = np.repeat([[10.0, 1.0]], 2, axis=0)
    for _ in range(6000):
        bearings = bearings_at(landmarks, position)
        bearings[:, 1] = rng.uniform(-np.pi, np.pi, 2)  # L2's reading is noise
        motion = auto.step(bearings)
        if auto.state[0] == 4:
            break
        norm = np.linalg.norm(motion, axis=1, keepdims=True)
        r = np.linalg.norm(landmarks[None] - position[:, None], axis=-1).min(axis=1)[:, None]
        step = np.minimum(np.minimum(0.03, 0.2 * r), 0.3 * norm * r)
        position = position + step * motion / np.maximum(norm, 1e-12)
    assert auto.state[0] == 4 and np.linalg.norm(position[0] - goals[0]) < 0.05
    assert auto.state[1] != 4  # the row that needs L2 is misled by it
    # at the goal, a kept landmark unread is no pass of the goal test
    at_goal = BatchTripleAutomaton(bearings_at(landmarks, goals[:1]), ignore=ignore[:1])
    bearings = bearings_at(landmarks, goals[:1])
    bearings[0, 3] = np.nan
    with np.errstate(invalid="ignore"):  # the rules' winding count of a NaN bearing
        for _ in range(10):
            at_goal.step(bearings)
    assert at_goal.state[0] != 4 and not np.isfinite(at_goal.error[0])
    with pytest.raises(ConfigError, match="3 landmarks kept"):
        BatchTripleAutomaton(bearings_at(landmarks, goals[:1]),
                             ignore=[[True, True, False, False]])


# --------------------------------------------------------------------------- keep-out, occlusion


def _lab_snapshot(x: float, y: float, yaw: float = 0.0) -> Snapshot:
    return snapshot_at(LAB, np.array([x, y]), yaw, ("L1", "L2", "L3"))


def test_widths_bend_the_motion_around_a_near_landmark() -> None:
    goal = _lab_snapshot(*GOALS["B"])
    plain, bent = HybridAutomaton(goal), HybridAutomaton(goal)
    here = _lab_snapshot(7.5, 5.6, yaw=-np.pi / 2)  # 0.6 m above L2, heading at it
    far = {"L1": 0.1, "L2": 0.1, "L3": 0.1}
    near = {"L1": 0.1, "L2": 2.0 * np.arcsin(0.15 / 0.6), "L3": 0.1}
    m_plain = plain.step(here).motion
    assert_allclose(bent.step(here, far).motion, m_plain)
    decision = bent.step(here, near)
    to_l2 = np.array([np.cos(here.bearings[1]), np.sin(here.bearings[1])])
    assert m_plain @ to_l2 > 0  # the basic law drives into L2 here (the case)
    assert decision.motion @ to_l2 <= 1e-9 and decision.extras["keep_out"] == 1.0
    assert np.linalg.norm(decision.motion) == pytest.approx(np.linalg.norm(m_plain), rel=0.05)


def test_step_partial_bridges_a_landmark_hidden_behind_another_only_when_enabled() -> None:
    goal = _lab_snapshot(*GOALS["B"])
    widths = {"L1": 0.08, "L2": 0.15, "L3": 0.1}
    before = _lab_snapshot(9.0, 5.02)  # nearly on the L1-L2 line, east of L2
    after = {"L2": float(before.bearings[1]), "L3": float(before.bearings[2])}
    off = HybridAutomaton(goal)
    off.step_partial(dict(zip(before.ids, before.bearings.tolist())), widths)
    assert off.step_partial(after, widths).state == State.LOST
    on = HybridAutomaton(goal, AutomatonConfig(bridge_occlusion=True, bridge_max_frames=2))
    on.step_partial(dict(zip(before.ids, before.bearings.tolist())), widths)
    decision = on.step_partial(after, widths)
    assert decision.state == State.BASIC_UNCERTAIN and decision.extras["occluded"] == 1.0
    assert np.linalg.norm(decision.motion) > 0
    on.step_partial(after, widths)
    assert on.step_partial(after, widths).state == State.LOST  # bridge_max_frames used up
    # a missing landmark far from every visible one is lost, bridging or not
    fresh = HybridAutomaton(goal, AutomatonConfig(bridge_occlusion=True))
    away = _lab_snapshot(9.0, 3.0)
    fresh.step_partial(dict(zip(away.ids, away.bearings.tolist())), widths)
    assert fresh.step_partial({"L2": float(away.bearings[1]), "L3": float(away.bearings[2])},
                              widths).state == State.LOST


@pytest.mark.parametrize("entry_side", [1.0, -1.0])
def test_bridged_motion_still_heads_on_after_the_robot_crossed_the_shadow(
        entry_side: float) -> None:
    # L2 hidden behind L3, robot south-west of L3 homing to C (the basic law's path
    # crosses the L2-L3 line there).  Whichever side L2 went behind L3 on, the bridged
    # motion must agree with the motion on the true bearings on either side of the line.
    goal = _lab_snapshot(*GOALS["C"])
    l2, l3 = np.array([7.5, 5.0]), np.array([6.0, 3.0])
    along = (l3 - l2) / np.linalg.norm(l3 - l2)
    normal = np.array([-along[1], along[0]])
    on_line = l3 + 1.4 * along
    widths = {"L1": 0.05, "L2": 0.08, "L3": 2.0 * np.arcsin(0.15 / 1.4)}
    for now_side in (1.0, -1.0):
        auto = HybridAutomaton(goal, AutomatonConfig(bridge_occlusion=True))
        before = _lab_snapshot(*(on_line + 0.3 * entry_side * normal))
        auto.step_partial(dict(zip(before.ids, before.bearings.tolist())), widths)
        here = _lab_snapshot(*(on_line + 0.02 * now_side * normal))
        seen = {"L1": float(here.bearings[0]), "L3": float(here.bearings[2])}
        bridged = auto.step_partial(seen, widths)
        assert bridged.extras["occluded"] == 1.0
        true_motion = basic_law(here, goal)
        cos = bridged.motion @ true_motion / (np.linalg.norm(bridged.motion)
                                              * np.linalg.norm(true_motion))
        assert cos > np.cos(np.deg2rad(15.0))


def test_a_turn_in_the_shadow_does_not_change_which_landmark_is_the_occluder() -> None:
    # South-west of L3 on the L2-L3 line, L2 hidden behind L3.  A B21R turns in place
    # there for half a minute; turning moves every bearing alike, so L1 (wider than L2
    # was) must not become the "occluder" however far its bearing swings.
    goal = _lab_snapshot(*GOALS["E"])
    l2, l3 = np.array([7.5, 5.0]), np.array([6.0, 3.0])
    along = (l3 - l2) / np.linalg.norm(l3 - l2)
    here_xy = l3 + 2.9 * along
    widths = {"L1": 0.07, "L2": 0.05, "L3": 2.0 * np.arcsin(0.15 / 2.9)}
    auto = HybridAutomaton(goal, AutomatonConfig(bridge_occlusion=True))
    before = _lab_snapshot(*(here_xy + 0.1 * np.array([-along[1], along[0]])))
    auto.step_partial(dict(zip(before.ids, before.bearings.tolist())), widths)
    for turn in np.deg2rad([0.0, 10.0, 25.0, 40.0]):
        here = _lab_snapshot(*here_xy, yaw=float(turn))
        seen = {"L1": float(here.bearings[0]), "L3": float(here.bearings[2])}
        decision = auto.step_partial(seen, widths)
        assert decision.extras["occluded"] == 1.0
        behind_l3 = Snapshot(here.ids, np.array([seen["L1"], seen["L3"], seen["L3"]]))
        assert_allclose(decision.motion, basic_law(behind_l3, goal), atol=1e-12)


def test_bridged_observations_never_reach_the_goal() -> None:
    goal = _lab_snapshot(9.0, 5.02)
    auto = HybridAutomaton(goal, AutomatonConfig(bridge_occlusion=True))
    full = dict(zip(goal.ids, goal.bearings.tolist()))
    widths = {"L1": 0.08, "L2": 0.15, "L3": 0.1}
    auto.step_partial(full, widths)
    hidden = {"L2": full["L2"], "L3": full["L3"]}
    for _ in range(6):
        assert auto.step_partial(hidden, widths).state != State.REACHED
    states = [auto.step_partial(full, widths).state for _ in range(3)]
    assert states[-1] == State.REACHED


def test_keepout_config_is_checked() -> None:
    from anglenav_ros.nav.automaton import keep_out_widths

    with pytest.raises(ConfigError):
        AutomatonConfig(keepout_start_width=0.5, keepout_full_width=0.3)
    start, full = keep_out_widths(0.15, 0.26, 0.79, 0.24)
    assert start == pytest.approx(AutomatonConfig().keepout_start_width)
    assert full == pytest.approx(AutomatonConfig().keepout_full_width)
    with pytest.raises(ConfigError):
        keep_out_widths(0.15, 0.26, 0.1, 0.2)


def test_bridging_before_any_complete_view_is_short_lived() -> None:
    # Homing starts with L2 missing and no complete view yet: nothing says it is behind
    # L3 rather than unseen, so bridging lasts bridge_first_frames only, then LOST.
    goal = _lab_snapshot(*GOALS["C"])
    here = _lab_snapshot(2.0, 2.0)
    seen = {"L1": float(here.bearings[0]), "L3": float(here.bearings[2])}
    widths = {"L1": 0.05, "L3": 0.06}
    auto = HybridAutomaton(goal, AutomatonConfig(bridge_occlusion=True, bridge_first_frames=4,
                                                 bridge_max_frames=50))
    states = [auto.step_partial(seen, widths).state for _ in range(6)]
    assert states[:4] == [State.BASIC_UNCERTAIN] * 4 and states[4:] == [State.LOST] * 2
    with pytest.raises(ConfigError, match="bridge_first_frames"):
        AutomatonConfig(bridge_first_frames=0)


def _along_the_nlp_circle(goal: np.ndarray, nlp: int, offsets: np.ndarray) -> np.ndarray:
    """Points on the circle through the goal's NLP landmarks and the goal."""
    p1, p2 = LAB[nlp], LAB[(nlp + 1) % 3]
    m = 2.0 * np.array([p2 - p1, goal - p1])
    centre = np.linalg.solve(m, np.array([p2 @ p2 - p1 @ p1, goal @ goal - p1 @ p1]))
    radius = np.linalg.norm(p1 - centre)
    t = np.arctan2(*(goal - centre)[::-1]) + offsets
    return centre + radius * np.stack((np.cos(t), np.sin(t)), axis=-1)


def test_rule4_does_not_watch_the_error_rise_on_estimated_bearings() -> None:
    """Rule 4 fires on the error rising along the NLP circle, not on bridged estimates."""
    goal = np.array([10.0, 2.0])
    separations = cyclic_separations(bearings_at(LAB, goal[None]))
    offsets = np.concatenate([np.linspace(0.6, 0.3, 8), np.linspace(0.3, 0.9, 12)])
    for estimated_from, gives_up in ((len(offsets), True), (8, False)):
        aut = BatchAutomaton(separations, AutomatonConfig(), "hybrid")
        path = _along_the_nlp_circle(goal, int(aut.nlp[0]), offsets)
        for k, p in enumerate(path):  # closer to the goal, then away from it
            aut.step(bearings_at(LAB, p[None]), estimated=k >= estimated_from)
        assert (aut.decided_by[0] == RuleId.UNREACHABLE) == gives_up
        assert (STATES[int(aut.state[0])] == State.COMPLEMENTARY) == gives_up


def test_per_robot_automaton_passes_estimated_views_to_rule4() -> None:
    goal = np.array([10.0, 2.0])
    ids = ("L1", "L2", "L3")
    goal_snapshot = Snapshot(ids, bearings_at(LAB, goal[None])[0])
    offsets = np.concatenate([np.linspace(0.6, 0.3, 8), np.linspace(0.3, 0.9, 12)])
    for estimated, final in ((False, State.COMPLEMENTARY), (True, State.BASIC_UNCERTAIN)):
        aut = HybridAutomaton(goal_snapshot, AutomatonConfig())
        path = _along_the_nlp_circle(goal, aut.nlp, offsets)
        for k, p in enumerate(path):
            view = Snapshot(ids, bearings_at(LAB, p[None])[0])
            decision = aut.step(view, estimated=estimated and k >= 8)
        assert decision.state == final
