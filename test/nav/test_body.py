"""Body mode: silhouettes, the batch occlusion bridge, goal-aware keep-out, the study."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import wrap_pi_array
from anglenav_ros.nav.automaton import (
    REACHED,
    AutomatonConfig,
    BatchTripleAutomaton,
    HybridAutomaton,
    State,
)
from anglenav_ros.nav.body import BodyConfig
from anglenav_ros.nav.reachability import (
    COLLISION,
    LAB_EXTENT,
    LAB_LANDMARKS,
    SimConfig,
    goal_grid,
    goal_view,
    region_summary,
    simulate,
    simulate_paths,
)
from anglenav_ros.nav.snapshot import Snapshot, bearings_at
from anglenav_ros.nav.solid_landmarks import (
    BRIDGE_SIDE_OFFSET,
    BatchOcclusionBridge,
    KeepOut,
    apparent_widths,
    cut_edge_weight,
    cut_sides,
    ignored_goal_landmarks,
    silhouettes,
    uncover_motion,
    whole_edge_bearings,
    width_match_motion,
)
from anglenav_ros.nav.triple_automaton import triple_spreads

B21R = BodyConfig(robot_radius=0.26, landmark_radius=0.15)
IDS = ("L1", "L2", "L3")


def view(p: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    pos = np.array([p])
    d = np.linalg.norm(LAB_LANDMARKS[None] - pos[:, None], axis=-1)
    return bearings_at(LAB_LANDMARKS, pos), d


def test_silhouettes_hide_or_cut_a_farther_landmark() -> None:
    # On the L1-L2 line east of L2: L1 wholly behind L2.
    b, d = view((9.0, 5.0))
    seen, widths = silhouettes(b, d, 0.15, 0.01)
    assert np.isnan(seen[0, 0]) and np.isnan(widths[0, 0])
    assert seen[0, 1] == pytest.approx(b[0, 1]) and widths[0, 1] == pytest.approx(
        float(apparent_widths(d[0, 1], 0.15)))
    # A little off the line: a sliver of L1 shows on the far side of L2.
    b, d = view((9.0, 5.25))
    seen, widths = silhouettes(b, d, 0.15, 0.001)
    full = float(apparent_widths(d[0, 0], 0.15))
    assert 0.0 < widths[0, 0] < full
    half_l2 = 0.5 * float(apparent_widths(d[0, 1], 0.15))
    # the sliver runs from L2's edge to L1's own far edge
    lo, hi = seen[0, 0] - 0.5 * widths[0, 0], seen[0, 0] + 0.5 * widths[0, 0]
    assert hi == pytest.approx(b[0, 1] - half_l2, abs=1e-9)
    assert lo == pytest.approx(b[0, 0] - 0.5 * full, abs=1e-9)
    # far from every line: all as they are
    b, d = view((2.0, 2.0))
    seen, widths = silhouettes(b, d, 0.15, 0.01)
    assert np.allclose(seen, b) and np.allclose(widths, apparent_widths(d, 0.15))


def test_batch_bridge_fills_the_hidden_landmark_at_its_occluder() -> None:
    bridge = BatchOcclusionBridge(2, 3, max_frames=2, first_frames=1)
    b0, d0 = view((9.0, 5.3))
    w0 = apparent_widths(d0, 0.15)
    both_b, both_w = np.repeat(b0, 2, 0), np.repeat(w0, 2, 0)
    filled, bridged, lost = bridge.fill(both_b, both_w)
    assert not bridged.any() and not lost.any() and np.array_equal(filled, both_b)
    b1, d1 = view((9.0, 5.0))
    s1, w1 = silhouettes(b1, d1, 0.15, 0.01)
    rows_b = np.vstack((s1, b0))  # row 0: L1 hidden behind L2; row 1: complete
    rows_w = np.vstack((w1, w0))
    for _ in range(2):
        filled, bridged, lost = bridge.fill(rows_b, rows_w)
        assert bridged.tolist() == [True, False] and not lost.any()
        assert filled[0, 0] == filled[0, 1] == s1[0, 1]
    filled, bridged, lost = bridge.fill(rows_b, rows_w)  # max_frames used up
    assert lost.tolist() == [True, False]


def test_keep_out_lets_the_robot_approach_a_goal_near_a_landmark() -> None:
    cfg = AutomatonConfig()
    toward = np.array([[1.0, 0.0]])  # straight at a landmark dead ahead
    bearing = np.array([[0.0, 2.0, -2.0]])
    at_55cm = np.array([[float(apparent_widths(0.55, 0.15)), 0.05, 0.05]])
    plain = KeepOut(1, 3, cfg.keepout_start_width, cfg.keepout_full_width)
    bent, acted = plain.apply(toward, bearing, at_55cm)
    assert acted[0] and bent[0] @ toward[0] <= 1e-9  # full keep-out: no approach at all
    goal_50cm = np.array([[float(apparent_widths(0.5, 0.15)), 0.05, 0.05]])
    aware = KeepOut(1, 3, cfg.keepout_start_width, cfg.keepout_full_width, goal_50cm,
                    cfg.keepout_contact_width)
    bent, acted = aware.apply(toward, bearing, at_55cm)
    assert not acted[0] and np.array_equal(bent, toward)  # farther than the goal: free
    at_43cm = np.array([[float(apparent_widths(0.43, 0.15)), 0.05, 0.05]])
    bent, acted = aware.apply(toward, bearing, at_43cm)
    assert acted[0] and bent[0] @ toward[0] <= 1e-9  # still never touches it (0.41 m)


def test_hybrid_automaton_reaches_a_goal_half_a_metre_from_l3_with_the_goal_widths() -> None:
    goal_xy = np.array([6.0, 2.5])  # 0.5 m south of L3
    def widths_at(p: np.ndarray) -> dict[str, float]:
        d = np.linalg.norm(LAB_LANDMARKS - p, axis=1)
        return dict(zip(IDS, apparent_widths(d, 0.15).tolist()))

    goal = Snapshot(IDS, bearings_at(LAB_LANDMARKS, goal_xy))
    outcome = {}
    for aware in (False, True):
        aut = HybridAutomaton(goal, AutomatonConfig(goal_tolerance=np.deg2rad(0.05)),
                              goal_widths=widths_at(goal_xy) if aware else None)
        p = np.array([6.0, 0.5])
        for _ in range(3000):
            d = aut.step(Snapshot(IDS, bearings_at(LAB_LANDMARKS, p)), widths_at(p))
            if d.state == State.REACHED:
                break
            gap = np.linalg.norm(LAB_LANDMARKS - p, axis=1).min() - 0.41
            step = min(0.02, 0.2 * max(gap, 0.01))
            p = p + step * d.motion / max(np.linalg.norm(d.motion), 1e-12)
            assert np.linalg.norm(LAB_LANDMARKS - p, axis=1).min() > 0.41
        outcome[aware] = float(np.linalg.norm(p - goal_xy))
    assert outcome[True] < 0.02 and outcome[False] > 0.1


def test_body_study_counts_collisions_apart_and_never_carries_through() -> None:
    goals = goal_grid(LAB_EXTENT, 10)
    # a round robot among thin posts (r = 0: no width, no keep-out): the basic law's
    # paths that end on a landmark now end in a collision
    thin = simulate(LAB_LANDMARKS, (2.0, 2.0), goals, "basic",
                    SimConfig(body=BodyConfig(0.26, 0.0)))
    summary = region_summary(thin, LAB_LANDMARKS)
    assert np.sum(thin.exit_code == COLLISION) > 0
    assert summary["collision_fraction"] == pytest.approx(
        np.mean(thin.exit_code[~thin.excluded] == COLLISION))
    ends = np.linalg.norm(thin.final[:, None] - LAB_LANDMARKS[None], axis=-1).min(-1)
    assert np.all(ends[~thin.excluded] >= 0.26)
    point = region_summary(simulate(LAB_LANDMARKS, (2.0, 2.0), goals, "basic"), LAB_LANDMARKS)
    assert "collision_fraction" not in point  # the point study's summary is unchanged


def test_body_study_reaches_the_lab_plane_from_e() -> None:
    goals = goal_grid(LAB_EXTENT, 14)
    result = simulate(LAB_LANDMARKS, (2.0, 2.0), goals, "hybrid", SimConfig(body=B21R))
    summary = region_summary(result, LAB_LANDMARKS)
    assert summary["outside_circle_band_and_clearance_fraction"] >= 0.97
    assert summary["collision_fraction"] == 0.0
    paths = simulate_paths(LAB_LANDMARKS, (1.0, 7.0), np.array([[10.0, 2.0], [6.0, 6.2]]),
                           "hybrid", SimConfig(body=B21R))
    for record in paths:
        d = np.linalg.norm(record.positions[:, None] - LAB_LANDMARKS[None], axis=-1)
        assert d.min() >= B21R.contact and not record.collided
        assert record.reached


def test_goals_in_a_shadow_are_recorded_bridged_and_inside_contact_excluded() -> None:
    cfg = SimConfig(body=B21R)
    goals = np.array([[9.0, 5.0], [7.5, 5.3], [2.0, 2.0]])  # L1 behind L2; in contact; clear
    recorded, widths, recordable, occluders = goal_view(LAB_LANDMARKS, goals, cfg)
    assert recordable.tolist() == [True, True, True]
    # L1 wholly hidden at (9, 5): recorded at L2's bearing, L2 its occluder
    assert occluders[0].tolist() == [1, -1, -1] and (occluders[1:] == -1).all()
    assert abs(wrap_pi_array(recorded[0, :1] - recorded[0, 1:2]))[0] < 1e-8
    assert np.isnan(widths[0, 0])
    result = simulate(LAB_LANDMARKS, (1.0, 1.0), goals, "hybrid", cfg)
    assert result.excluded.tolist() == [False, True, False]
    with pytest.raises(ConfigError, match="contact"):
        simulate(LAB_LANDMARKS, (7.5, 5.3), goals, "hybrid", cfg)
    with pytest.raises(ConfigError):
        BodyConfig(-0.1, 0.15)


def test_the_study_reaches_goals_in_a_landmarks_shadow() -> None:
    cfg = SimConfig(body=B21R)
    # wholly hidden landmarks there: L1 behind L2, L2 behind L1, L3 behind L1 / L2,
    # L1 behind L3, L1 behind L2 far out
    goals = np.array([[9.0, 5.05], [1.5, 4.95], [3.0, 7.0], [9.0, 7.0], [6.9, 1.8],
                      [11.0, 4.98]])
    occluders = goal_view(LAB_LANDMARKS, goals, cfg)[3]
    assert (occluders >= 0).any(axis=-1).all()
    for start in ((2.0, 2.0), (1.0, 7.0), (6.0, 4.2)):
        result = simulate(LAB_LANDMARKS, start, goals, "hybrid", cfg)
        assert result.reached.all(), (start, result.final[~result.reached])
        assert not result.excluded.any()


def _body_view(p: np.ndarray, landmarks: np.ndarray = LAB_LANDMARKS,
               ids: tuple[str, ...] = IDS) -> tuple[dict[str, float], dict[str, float]]:
    """What a panoramic camera at p sees of 0.15 m cylinders (hidden: absent)."""
    d = np.linalg.norm(landmarks - p, axis=1)
    seen, widths = silhouettes(bearings_at(landmarks, p)[None], d[None], 0.15, 0.0123)
    keep = np.isfinite(seen[0])
    return ({i: float(b) for i, b, k in zip(ids, seen[0], keep) if k},
            {i: float(w) for i, w, k in zip(ids, widths[0], keep) if k})


def _home(aut: HybridAutomaton, start: tuple[float, float],
          landmarks: np.ndarray = LAB_LANDMARKS, ids: tuple[str, ...] = IDS) -> tuple:
    """Drive a body on ``aut``'s motion until REACHED or LOST; the last decision, where.

    The body never touches a landmark (asserted at every step).
    """
    p = np.array(start)
    decision = None
    for _ in range(6000):
        decision = aut.step_partial(*_body_view(p, landmarks, ids))
        if decision.state in (State.REACHED, State.LOST):
            break
        gap = np.linalg.norm(landmarks - p, axis=1).min() - 0.41
        step = min(0.02, 0.2 * max(gap, 0.01), 0.5 * max(decision.error, 1e-4))
        p = p + step * decision.motion / max(np.linalg.norm(decision.motion), 1e-12)
        assert np.linalg.norm(landmarks - p, axis=1).min() > 0.41
    return decision, p


def _shadow_goal(p: np.ndarray) -> tuple[Snapshot, dict[str, float], dict[str, str]]:
    """The goal snapshot taken at p: L1 hidden there, recorded at its occluder L2."""
    bearings, widths = _body_view(p)
    assert "L1" not in bearings and "L2" in bearings
    # on the side of L2 where L1 went behind it (the bridge's last sighting)
    true = bearings_at(LAB_LANDMARKS, p)
    side = np.sign(wrap_pi_array(np.array([true[0] - bearings["L2"]])))[0]
    at = bearings["L2"] + side * BRIDGE_SIDE_OFFSET
    return Snapshot.from_mapping({**bearings, "L1": at}, IDS), widths, {"L1": "L2"}


def test_hybrid_automaton_reaches_a_goal_in_a_shadow() -> None:
    goal_xy = np.array([9.2, 5.03])  # L1 wholly behind L2
    goal, goal_widths, occluders = _shadow_goal(goal_xy)
    config = AutomatonConfig(goal_tolerance=np.deg2rad(0.02), bridge_occlusion=True)
    for start in ((10.0, 2.0), (4.0, 7.5), (1.0, 1.0)):
        aut = HybridAutomaton(goal, config, goal_widths=goal_widths,
                              goal_occluders=occluders)
        decision, p = _home(aut, start)
        assert decision is not None and decision.state == State.REACHED, (start, p)
        assert decision.extras.get("occluded") == 1.0  # reached on the bridged view
        assert np.linalg.norm(p - goal_xy) < 0.05, (start, p)


def test_goal_test_takes_a_bridged_view_only_against_a_goal_bridged_alike() -> None:
    goal_xy = np.array([9.2, 5.03])
    goal, goal_widths, occluders = _shadow_goal(goal_xy)
    bearings, widths = _body_view(goal_xy)
    config = AutomatonConfig(bridge_occlusion=True)
    # the goal's own bridged view passes the goal test
    aut = HybridAutomaton(goal, config, goal_widths=goal_widths, goal_occluders=occluders)
    states = [aut.step_partial(bearings, widths).state for _ in range(config.reached_count)]
    assert states[-1] == State.REACHED
    # the same bearings against a goal recorded unbridged do not
    plain = HybridAutomaton(goal, config, goal_widths=goal_widths)
    for _ in range(2 * config.reached_count):
        assert plain.step_partial(bearings, widths).state != State.REACHED
    # nor a complete view with the goal's bearings against the bridged goal
    aut = HybridAutomaton(goal, config, goal_widths=goal_widths, goal_occluders=occluders)
    full = {**widths, "L1": widths["L2"]}
    for _ in range(2 * config.reached_count):
        assert aut.step_partial(goal.as_dict(), full).state != State.REACHED
    # a view bridged behind another occluder is not the goal's either
    other = HybridAutomaton(goal, config, goal_widths=goal_widths,
                            goal_occluders={"L1": "L3"})
    for _ in range(2 * config.reached_count):
        assert other.step_partial(bearings, widths).state != State.REACHED
    with pytest.raises(ValueError):
        HybridAutomaton(goal, config, goal_occluders=occluders)  # no widths


def test_width_term_moves_away_from_a_wide_occluder_and_towards_a_narrow_one() -> None:
    bearings = np.array([[0.3, 0.3, 2.0]])  # L1 bridged at its occluder L2's bearing
    occluders = np.array([[1, -1, -1]])
    goal_widths = np.array([[np.nan, 0.10, 0.05]])
    u = np.array([np.cos(0.3), np.sin(0.3)])
    for now, sign in ((0.14, -1.0), (0.07, 1.0)):
        motion, error = width_match_motion(bearings, np.array([[np.nan, now, 0.05]]),
                                           goal_widths, occluders)
        assert sign * (motion[0] @ u) > 0 and np.linalg.norm(motion[0]) < 1.0
        assert error[0] == pytest.approx(abs(0.10 - now) / max(0.10, now))
    motion, error = width_match_motion(bearings, np.array([[np.nan, 0.10, 0.07]]),
                                       goal_widths, occluders)
    assert np.allclose(motion, 0.0) and error[0] == 0.0  # only the occluder's width counts
    # ... unless every landmark's is asked for (in the goal's shadow): L3 looks wider
    # than at the goal, so the term points away from it
    motion, error = width_match_motion(bearings, np.array([[np.nan, 0.10, 0.07]]),
                                       goal_widths, occluders, every_landmark=True)
    assert motion[0] @ np.array([np.cos(2.0), np.sin(2.0)]) < 0
    assert error[0] == pytest.approx(0.02 / 0.07)
    none, err = width_match_motion(bearings, np.array([[np.nan, 0.2, 0.2]]), goal_widths,
                                   np.full((1, 3), -1))
    assert np.allclose(none, 0.0) and err[0] == 0.0  # goal recorded unbridged: no term


def test_cli_body_mode_writes_the_body_figures(tmp_path: Path) -> None:
    # The command draws with matplotlib, which the core's Python 3.12 run does not have.
    pytest.importorskip("matplotlib")
    from anglenav_ros.cli.reachability import main

    out = tmp_path / "body"
    assert main(["--grid", "8", "--robot-radius", "0.26", "--landmark-radius", "0.15",
                 "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    for key in ("collision_fraction", "outside_circle_band_and_clearance_fraction",
                "clearance_m"):
        assert key in summary
    assert summary["robot_radius_m"] == 0.26 and summary["landmark_radius_m"] == 0.15
    assert "reached_fraction_outside_band_and_clearance" in summary["regions"]["rest"]
    assert main(["--grid", "8", "--robot-radius", "-1", "--out", str(out), "--quiet"]) == 2


def test_two_landmarks_going_behind_one_are_both_bridged() -> None:
    """Obtuse triangle, 0.66 m west of L1: L2 and L3 both behind it (26 deg wide)."""
    obtuse = np.array([[3.0, 4.0], [9.0, 4.0], [6.0, 5.2]])
    bridge = BatchOcclusionBridge(1, 3, max_frames=900, first_frames=900)
    path = np.linspace([2.0, 2.6], [2.345, 3.9], 80)
    for p in path:
        d = np.linalg.norm(obtuse - p, axis=1)[None]
        seen, widths = silhouettes(bearings_at(obtuse, p)[None], d, 0.15, 0.0123)
        filled, bridged, lost = bridge.fill(seen, widths)
        assert not lost[0]
    assert np.isnan(seen[0, 1:]).all() and bridged[0]  # both hidden at the end
    assert filled[0, 1] == filled[0, 2] == seen[0, 0]  # ... and carried at L1's bearing


def test_bridged_frames_count_the_travel_they_stand_for() -> None:
    bridge = BatchOcclusionBridge(1, 3, max_frames=10, first_frames=10)
    b0, d0 = view((9.0, 5.3))
    bridge.fill(b0, apparent_widths(d0, 0.15))
    b1, d1 = view((9.0, 5.0))
    s1, w1 = silhouettes(b1, d1, 0.15, 0.01)
    assert bridge.fill(s1, w1, cost=4.0)[1][0] and bridge.fill(s1, w1, cost=4.0)[1][0]
    assert bridge.fill(s1, w1, cost=4.0)[1][0]  # 8 < 10 frames before this one
    assert bridge.fill(s1, w1, cost=4.0)[2][0]  # 12 frames: lost


def test_bench_covers_the_body_mode(tmp_path: Path) -> None:
    from anglenav_ros.benchmarks.reachability import main

    out = tmp_path / "bench.json"
    assert main(["--grid", "5", "--budget", "40", "--robot-radius", "0.26",
                 "--landmark-radius", "0.15", "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures["robot_radius_m"] == 0.26 and figures["goals"] == 25
    for key in ("adaptive_reached_outside_band_and_clearance",
                "baseline_reached_outside_band_and_clearance", "adaptive_collision_fraction",
                "speedup"):
        assert key in figures


def test_views_bridged_as_the_goal_are_not_limited_by_the_frame_count() -> None:
    b0, d0 = view((9.0, 5.3))
    b1, d1 = view((9.0, 5.0))  # L1 wholly behind L2
    s1, w1 = silhouettes(b1, d1, 0.15, 0.01)
    for expected, still_bridged in ((None, False), (np.array([[1, -1, -1]]), True)):
        bridge = BatchOcclusionBridge(1, 3, max_frames=10, first_frames=10)
        bridge.fill(b0, apparent_widths(d0, 0.15))
        for _ in range(5):
            _, bridged, lost = bridge.fill(s1, w1, cost=4.0, expected=expected)
        assert bridged[0] == still_bridged and lost[0] == (not still_bridged)
        if still_bridged:
            assert bridge.occluder[0].tolist() == [1, -1, -1]


OBTUSE = np.array([[3.0, 4.0], [9.0, 4.0], [6.0, 5.2]])


def _obtuse_view(p: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Silhouettes (bearings, widths) and centre distances of the obtuse triangle from p."""
    pos = np.array([p])
    d = np.linalg.norm(OBTUSE[None] - pos[:, None], axis=-1)
    seen, widths = silhouettes(bearings_at(OBTUSE, pos), d, 0.15, B21R.min_visible_width)
    return seen, widths, d


def test_a_cut_landmark_is_seen_at_its_whole_edge_whether_cut_or_not() -> None:
    # From (1.08, 2.96) L1 (2.1 m off, 7.9 deg wide) hides the CCW part of L3.
    seen, widths, d = _obtuse_view((1.08, 2.96))
    cuts = cut_sides(seen, widths, 1e-9)
    assert cuts[0, 0] == 0.0 and cuts[0, 1] == 0.0
    assert cuts[0, 2] == pytest.approx(widths[0, 0])  # cut on its CCW side, by L1
    assert 0.0 < widths[0, 2] < float(apparent_widths(d[0, 2], 0.15))
    # The whole (CW) edge is L3's tangent from the camera, cut or whole: near the
    # goal (cut at 1.05, 2.9 and 1.1, 3.0, whole at 1.0, 2.8) the feature is one smooth
    # function of the position.
    for p in ((1.08, 2.96), (1.05, 2.9), (1.1, 3.0), (1.0, 2.8), (0.555, 2.547)):
        s, w, dist = _obtuse_view(p)
        edge = whole_edge_bearings(s, w, cuts)
        centre = bearings_at(OBTUSE, np.array([p]))
        tangent = wrap_pi_array(centre[0, 2] - np.arcsin(0.15 / dist[0, 2]))
        assert edge[0, 2] == pytest.approx(tangent, abs=1e-9), p
        assert edge[0, 0] == s[0, 0] and edge[0, 1] == s[0, 1]  # whole at the goal


def test_a_partly_hidden_goal_landmark_makes_no_false_goal() -> None:
    """The sliver centre's separations also hold 0.67 m off, where nothing is hidden."""
    goal_xy, false_xy = (1.08, 2.96), (0.555, 2.547)
    goal_b, goal_w, _ = _obtuse_view(goal_xy)
    false_b, false_w, _ = _obtuse_view(false_xy)
    sep = np.diff(np.degrees(goal_b[0])), np.diff(np.degrees(false_b[0]))
    assert np.allclose(sep[0], sep[1], atol=0.02)  # the ambiguity, as seen
    goal = Snapshot(IDS, goal_b[0])
    aut = HybridAutomaton(goal, AutomatonConfig(goal_tolerance=1e-4, reached_count=1),
                          goal_widths=dict(zip(IDS, goal_w[0].tolist())))
    for _ in range(5):
        decision = aut.step(Snapshot(IDS, false_b[0]), dict(zip(IDS, false_w[0].tolist())))
    assert decision.state != State.REACHED and decision.error > 1e-3
    for _ in range(40):  # the rule filter forgets the false place
        decision = aut.step(goal, dict(zip(IDS, goal_w[0].tolist())))
    assert decision.state == State.REACHED
    # The study, from a start in H: these goals ended 0.2-1 m off on a false match.
    goals = np.array([goal_xy, (0.6, 2.64), (1.32, 3.12), (1.8, 3.28)])
    result = simulate(OBTUSE, (6.0, 7.5), goals, "hybrid", SimConfig(body=B21R))
    assert result.reached.all(), np.linalg.norm(result.final - goals, axis=1)


def test_the_whole_edge_is_weighed_in_near_the_goal_only() -> None:
    weights = cut_edge_weight(np.array([0.0, 0.03, 0.06, np.inf]), 0.02, 0.04)
    assert weights == pytest.approx([1.0, 0.5, 0.0, 0.0])
    b, w = np.array([[0.1, 0.5, 1.0]]), np.array([[0.05, 0.02, 0.1]])
    cuts = np.array([[0.0, 0.1, 0.0]])  # the middle one cut on its CCW side
    half = whole_edge_bearings(b, w, cuts, np.array([0.5]))
    assert half[0, 1] == pytest.approx(0.5 - 0.25 * 0.02)
    assert half[0, 0] == pytest.approx(0.1) and half[0, 2] == pytest.approx(1.0)
    with pytest.raises(ConfigError, match="cut edge"):
        AutomatonConfig(cut_edge_full_error=0.1, cut_edge_none_error=0.05)


FOUR = np.vstack((LAB_LANDMARKS, [[9.0, 6.5]]))
FOUR_IDS = ("L1", "L2", "L3", "L4")
# Goals south-west of L3: L4 wholly hidden there (behind L2, or L3 for the last).
L4_SHADOW_GOALS = np.array([[3.72, 1.2], [2.76, 0.72], [3.96, 0.72]])


def test_a_goal_landmark_wholly_hidden_at_the_goal_is_left_out_with_four() -> None:
    cfg = SimConfig(body=B21R)
    occluders = goal_view(FOUR, L4_SHADOW_GOALS, cfg)[3]
    assert occluders[:, 3].tolist() == [1, 1, 2] and (occluders[:, :3] < 0).all()
    assert ignored_goal_landmarks(occluders).tolist() == [[False] * 3 + [True]] * 3
    # with three landmarks a hidden one is needed: never left out
    assert not ignored_goal_landmarks(np.array([[-1, -1, 0]])).any()
    for start in ((6.0, 4.2), (1.0, 7.0)):
        result = simulate(FOUR, start, L4_SHADOW_GOALS, "hybrid", cfg)
        assert result.reached.all(), (start, result.final[~result.reached])
        assert not (result.exit_code == COLLISION).any()


def test_hybrid_automaton_leaves_out_a_goal_landmark_hidden_at_the_goal() -> None:
    """The node's automaton: L4 hidden at the goal is neither bridged nor tested."""
    goal_xy = L4_SHADOW_GOALS[0]
    bearings, goal_widths = _body_view(goal_xy, FOUR, FOUR_IDS)
    assert "L4" not in bearings
    goal = Snapshot.from_mapping({**bearings, "L4": bearings["L2"] + BRIDGE_SIDE_OFFSET},
                                 FOUR_IDS)
    config = AutomatonConfig(goal_tolerance=np.deg2rad(0.02), bridge_occlusion=True)
    for start in ((6.0, 4.2), (10.0, 2.0)):
        aut = HybridAutomaton(goal, config, goal_widths=goal_widths,
                              goal_occluders={"L4": "L2"})
        assert aut.goal_ignored.tolist() == [False, False, False, True]
        assert not aut.goal_bridged  # no width matching against L2
        decision, p = _home(aut, start, FOUR, FOUR_IDS)
        assert decision is not None and decision.state == State.REACHED, (start, p)
        assert "L4" not in _body_view(p, FOUR, FOUR_IDS)[0]  # reached with L4 out of sight
        assert np.linalg.norm(p - goal_xy) < 0.05, (start, p)


OBTUSE = np.array([[3.0, 4.0], [9.0, 4.0], [6.0, 5.2]])
# L2 wholly behind L1 there; on the way in, from T, L3 goes behind L1 too
OBTUSE_BEHIND_L1 = np.array([2.04, 4.08])


def test_uncover_backs_away_from_a_landmark_that_hides_every_other() -> None:
    motion = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.3, 0.1]])
    bearings = np.deg2rad([[30.0, 30.0, 30.0], [30.0, 30.0, 80.0], [30.0, 30.0, 30.0],
                           [30.0, 30.0, 30.0]])
    occluders = np.array([[-1, 0, 0], [-1, 0, -1], [-1, 0, 0], [-1, 0, 0]])
    goal_occluders = np.array([[-1, 0, -1], [-1, 0, -1], [-1, 0, 0], [-1, 0, -1]])
    out, acted = uncover_motion(motion, bearings, occluders, goal_occluders)
    # row 0: only L1 seen, the goal saw two, the law stands: straight away from L1
    # row 1: two seen; row 2: the goal itself is hidden alike; row 3: the law still
    # moves the robot (round L1, towards a goal near it): all keep their motion
    assert acted.tolist() == [True, False, False, False]
    np.testing.assert_allclose(out[0], -np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)]))
    np.testing.assert_array_equal(out[1:], motion[1:])
    # a landmark the goal leaves out does not count as seen
    four = uncover_motion(np.zeros((1, 2)), np.zeros((1, 4)), [[-1, 0, 0, -1]],
                          [[-1, 0, -1, -1]], ignored=[[False, False, False, True]])[1]
    assert four.tolist() == [True]


def test_the_study_backs_out_when_every_other_landmark_goes_behind_one() -> None:
    """Obtuse triangle, from T: without uncover the body stops 0.68 m from L1 for good."""
    cfg = SimConfig(body=B21R)
    occluders = goal_view(OBTUSE, OBTUSE_BEHIND_L1[None], cfg)[3]
    assert occluders.tolist() == [[-1, 0, -1]]
    result = simulate(OBTUSE, (6.0, 4.4), OBTUSE_BEHIND_L1[None], "hybrid", cfg)
    assert result.reached.all(), result.final
    assert not (result.exit_code == COLLISION).any()


def test_hybrid_automaton_backs_out_when_every_other_landmark_goes_behind_one() -> None:
    """The node's automaton, on the complementary law 0.68 m from L1 with L2 and L3 behind it.

    Bridged at L1's bearing they cancel in Algorithm 1: without uncover the robot
    stands there until the bridge's frames run out and it is LOST.
    """
    bearings, goal_widths = _body_view(OBTUSE_BEHIND_L1, OBTUSE)
    assert "L2" not in bearings
    goal = Snapshot.from_mapping({**bearings, "L2": bearings["L1"] - BRIDGE_SIDE_OFFSET},
                                 IDS)
    config = AutomatonConfig(bridge_occlusion=True)
    aut = HybridAutomaton(goal, config, law="complementary", goal_widths=goal_widths,
                          goal_occluders={"L2": "L1"})
    p = np.array([2.337, 3.8685])
    assert list(_body_view(p, OBTUSE)[0]) == ["L1"]
    decision = None
    for _ in range(config.bridge_first_frames + 5):
        seen, widths = _body_view(p, OBTUSE)
        decision = aut.step_partial(seen, widths)
        assert decision.state != State.LOST
        if len(seen) > 1:
            break
        assert decision.extras.get("uncover") == 1.0
        away = (p - OBTUSE[0]) / np.linalg.norm(p - OBTUSE[0])
        direction = decision.motion / np.linalg.norm(decision.motion)
        np.testing.assert_allclose(direction, away, atol=0.05)
        p = p + 0.02 * direction
    assert len(_body_view(p, OBTUSE)[0]) > 1  # L3 came out from behind L1


def test_keep_out_follows_the_law_round_the_other_way_unless_going_round() -> None:
    cfg = AutomatonConfig()
    width = 0.5 * (cfg.keepout_start_width + cfg.keepout_full_width)
    b, w = np.zeros((1, 3)), np.array([[width, 0.05, 0.05]])
    b[0, 1:] = (2.0, -2.0)  # L2, L3 far off to the sides, narrow
    at_l1_ccw = np.array([[1.0, 0.2]])  # heading at L1, a little CCW: side +1 taken
    # then mostly tangent, CW: 59 deg off L1's direction, past the 45 deg at which the
    # side turns, short of the 63 deg for a row going round L1 (rule 4b's winding)
    cw_tangent = np.array([[0.6, -1.0]])
    for going_round, ccw_after in ((False, False), (True, True)):
        keep = KeepOut(1, 3, cfg.keepout_start_width, cfg.keepout_full_width)
        keep.apply(at_l1_ccw, b, w, [going_round])
        assert keep.side[0, 0] == 1.0
        out = keep.apply(cw_tangent, b, w, [going_round])[0][0]
        # across L1's direction (bearing 0): +y is CCW
        assert (out[1] > 0.0) == ccw_after, (going_round, out)
        assert keep.side[0, 0] == (1.0 if ccw_after else -1.0)


def test_rule4_does_not_give_up_an_h_goal_on_a_shadows_estimates() -> None:
    """Obtuse triangle, from (6, 2) to H beyond L1: rule 4 held on the shadow's estimates.

    The way in passes L3's shadow behind L1, then both others cut by it; rule 4
    watching those estimates sent the robot on the complementary law, 4.8 m off at
    the budget.
    """
    goal = np.array([[1.08, 3.44]])
    result = simulate(OBTUSE, (6.0, 2.0), goal, "hybrid", SimConfig(body=B21R))
    assert result.reached.all(), result.final


FOUR = np.array([[4.5, 5.0], [7.5, 5.0], [6.0, 3.0], [9.0, 6.5]])
FOUR_IDS = ("L1", "L2", "L3", "L4")
# H goals north-east of L4: on the way in, L2 goes behind L4 (22 deg wide 0.7 m off)
L2_BEHIND_L4_GOALS = np.array([[10.44, 7.28], [9.96, 7.12], [9.96, 6.16]])


def test_a_triple_long_without_a_landmark_hands_over_to_one_in_view() -> None:
    goals = L2_BEHIND_L4_GOALS[:2]
    # (the combination order, to name the triples the count moves through)
    config = AutomatonConfig(triple_handover_frames=10, triple_order="configured")
    auto = BatchTripleAutomaton(bearings_at(FOUR, goals), config)
    l2_out = np.array([[True, False, True, True]] * 2)
    every = np.ones((2, 4), dtype=bool)
    assert auto.triples[0].tolist() == [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]
    for _ in range(3):  # 9 hidden observations, then 18 whole ones: back to zero
        assert not auto.hand_over(l2_out, 3.0).any()
    assert not auto.hand_over(every, 17.0).any() and auto.hidden_frames.tolist() == [0.5, 0.5]
    assert not auto.hand_over(every).any() and auto.hidden_frames.tolist() == [0.0, 0.0]
    for _ in range(9):
        assert not auto.hand_over(l2_out).any()
    auto.state[1] = REACHED  # a row at its goal stays
    moved = auto.hand_over(l2_out)
    assert moved.tolist() == [True, False]
    # (0, 1, 3) still holds L2: the first later triple wholly in view is (0, 2, 3)
    assert auto.stage.tolist() == [2, 0] and auto.hidden_frames[0] == 0.0
    # on the last triple with one of its own out of view there is none later: it stays
    auto.stage[0] = 3
    for _ in range(12):
        assert not auto.hand_over(np.array([[True, True, False, True]] * 2))[0]
    assert auto.stage[0] == 3
    # shuttling in and out of a shadow's edge (one hidden, one whole) adds up
    shuttle = BatchTripleAutomaton(bearings_at(FOUR, goals[:1]), config)
    moved_at = None
    for k in range(60):
        if shuttle.hand_over(l2_out[:1] if k % 2 == 0 else every[:1])[0]:
            moved_at = k
            break
    assert moved_at == 36 and shuttle.stage[0] == 2  # 19 hidden, 18 whole: 19 - 9 = 10


def test_the_study_reaches_h_goals_where_a_triples_landmark_hides_long() -> None:
    """Four landmarks, from T: L2 behind L4 held the robots still until they were lost.

    In the triples' combination order (L1, L2, L3) then (L1, L2, L4), and without
    the stall hand-over (which also moves these robots on, later), the hidden count
    alone makes the difference; the defaults reach them too.
    """
    result = simulate(FOUR, (6.0, 4.2), L2_BEHIND_L4_GOALS, "hybrid", SimConfig(body=B21R))
    assert result.reached.all(), result.final
    for frames, reached in ((100, True), (10 ** 9, False)):
        automaton = AutomatonConfig(triple_handover_frames=frames, triple_order="configured",
                                    triple_stall_frames=10 ** 9)
        run = simulate(FOUR, (6.0, 4.2), L2_BEHIND_L4_GOALS, "hybrid",
                       SimConfig(body=B21R, automaton=automaton))
        assert (run.reached.all() if reached else not run.reached.any()), (frames, run.final)


def test_hybrid_automaton_hands_over_when_a_triples_landmark_stays_hidden() -> None:
    """The node's automaton 0.4 m from an H goal with L2 behind L4: it changes triple."""
    goal_seen, goal_widths = _body_view(L2_BEHIND_L4_GOALS[0], FOUR, FOUR_IDS)
    assert set(goal_seen) == set(FOUR_IDS)
    config = AutomatonConfig(bridge_occlusion=True)
    aut = HybridAutomaton(Snapshot.from_mapping(goal_seen, FOUR_IDS), config,
                          goal_widths=goal_widths)
    assert aut.triple == ("L1", "L2", "L3")
    p = np.array([10.3, 7.64])
    seen, widths = _body_view(p, FOUR, FOUR_IDS)
    assert "L2" not in seen and len(seen) == 3
    for k in range(config.triple_handover_frames):
        decision = aut.step_partial(seen, widths)
        assert decision.state != State.LOST
        last = k == config.triple_handover_frames - 1
        assert decision.extras.get("triple_handover") == (1.0 if last else None), k
        assert "triple_stall" not in decision.extras  # it was the hidden count
    assert aut.triple == ("L1", "L3", "L4")
    assert decision.state == State.BASIC_UNCERTAIN  # Fig. 6 afresh from where it stands


def test_with_five_landmarks_a_hidden_l1_has_a_triple_to_hand_over_to() -> None:
    """Every triple is kept: the first four of five landmarks' ten all hold L1."""
    five = np.array([[8.29, 6.48], [3.95, 3.39], [1.87, 3.46], [2.66, 6.33], [6.35, 4.25]])
    config = AutomatonConfig(triple_handover_frames=5)
    auto = BatchTripleAutomaton(bearings_at(five, np.array([[6.6, 3.6]])), config)
    assert auto.triples.shape == (1, 10, 3)
    l1_l3_out = np.array([[False, True, False, True, True]])
    for _ in range(4):
        assert not auto.hand_over(l1_l3_out)[0]
    assert auto.hand_over(l1_l3_out)[0]
    assert auto.triples[0, auto.stage[0]].tolist() == [1, 3, 4]


FIVE = np.array([[4.7, 4.09], [9.9, 1.79], [7.19, 3.76], [7.91, 6.2], [1.72, 5.72]])


def test_each_goal_runs_first_on_the_triple_it_sees_widest() -> None:
    """Spread: 2 pi minus the widest gap, above pi exactly inside the triangle."""
    from itertools import combinations

    goals = goal_grid(LAB_EXTENT, 12)
    every = np.array(list(combinations(range(5), 3)))
    bearings = bearings_at(FIVE, goals)
    spread = triple_spreads(bearings, every)
    a, b, c = (FIVE[every[:, k]][None] for k in range(3))  # (1, T, 2) corners
    p = goals[:, None]

    def side(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.sign((v[..., 0] - u[..., 0]) * (p[..., 1] - u[..., 1])
                       - (v[..., 1] - u[..., 1]) * (p[..., 0] - u[..., 0]))

    inside = np.abs(side(a, b) + side(b, c) + side(c, a)) == 3
    assert np.array_equal(spread > np.pi, inside)
    auto = BatchTripleAutomaton(bearings)
    first = [every.tolist().index(t) for t in auto.triples[:, 0].tolist()]
    assert np.allclose(spread[np.arange(len(goals)), first], spread.max(axis=1))
    west = bearings_at(FIVE, np.array([[0.12, 3.92]]))
    assert np.rad2deg(triple_spreads(west, every[:1]))[0, 0] < 16.0
    assert BatchTripleAutomaton(west).triples[0, 0].tolist() == [0, 1, 4]
    configured = BatchTripleAutomaton(bearings, AutomatonConfig(triple_order="configured"))
    assert (configured.triples[:, 0] == [0, 1, 2]).all()
    with pytest.raises(ConfigError, match="triple_order"):
        AutomatonConfig(triple_order="nearest")


def test_a_far_goal_is_reached_on_its_widest_triple_not_on_the_first() -> None:
    """Five landmarks, from T, a goal 4.6 m west of L1, 2 m from L5.

    On (L1, L2, L3), which that goal sees 16 deg wide, the basic law drove the robot
    south 20 m, where the camera lost the landmarks; on the widest triple it homes.
    """
    goal = np.array([[0.12, 3.92]])
    result = simulate(FIVE, (8.5, 2.5), goal, "hybrid", SimConfig(body=B21R))
    assert result.reached.all(), result.final
    first = SimConfig(body=B21R, automaton=AutomatonConfig(triple_order="configured"))
    lost = simulate(FIVE, (8.5, 2.5), goal, "hybrid", first)
    assert not lost.reached.any() and np.linalg.norm(lost.final - goal) > 10.0, lost.final


def test_a_triple_that_gets_nowhere_hands_over_to_the_next_in_view() -> None:
    """The stall count: no error under 0.9 of its best for triple_stall_frames observations."""
    goals = L2_BEHIND_L4_GOALS[:2]
    config = AutomatonConfig(triple_stall_frames=20, triple_order="configured")
    auto = BatchTripleAutomaton(bearings_at(FOUR, goals), config)
    every = np.ones((2, 4), dtype=bool)
    auto.error[:] = 0.5
    assert not auto.hand_over(every).any() and auto.best_error.tolist() == [0.5, 0.5]
    auto.error[:] = [0.46, 0.44]  # only row 1 improves by more than a tenth
    for _ in range(19):  # a short step still counts as one observation
        assert not auto.hand_over(every, 0.01).any()
    assert auto.stall_frames.tolist() == [19.0, 18.0] and auto.best_error[1] == 0.44
    assert auto.hand_over(every).tolist() == [True, False]
    assert auto.stage.tolist() == [1, 0] and auto.state[0] == 0  # IDLE on the next one
    assert auto.best_error[0] == np.inf and auto.stall_frames[0] == 0.0
    # from the last triple it wraps round to the first wholly in view; a row whose
    # only triple in view is its own starts that one again (row 1, on (L1, L2, L3))
    auto.stage[0] = 3
    auto.state[1] = 2  # (BASIC_CERTAIN, to see it go back to IDLE)
    l4_out = np.array([[True, True, True, False]] * 2)
    calls = [auto.hand_over(l4_out).tolist() for _ in range(21)]
    assert calls[0] == [False, True] and auto.stage[1] == 0 and auto.state[1] == 0
    assert calls[20] == [True, False] and auto.stage.tolist() == [0, 0]
    assert [k for k, c in enumerate(calls) if c[1]] == [0]  # its count started again
    # a row left with one triple (L2 hidden at its goal) repeats it: it starts it again
    # every triple_stall_frames, and says so once each time
    lone = BatchTripleAutomaton(bearings_at(FOUR, goals[:1]), config,
                                ignore=[[False, True, False, False]])
    assert lone.triples[0].tolist() == [[0, 2, 3]] * 4
    lone.error[:] = 0.5
    moves = [k for k in range(50) if lone.hand_over(every[:1])[0] and lone.stalled[0]]
    assert moves == [20, 41] and lone.stage[0] == 0
    # nearly at the goal (under 10 goal tolerances) a stalled row keeps its triple
    auto.error[:] = 5.0 * config.goal_tolerance
    auto.stall_frames[:] = config.triple_stall_frames
    auto.best_error[:] = 0.0
    assert not auto.hand_over(every).any()


def test_the_study_reaches_goals_whose_first_triple_holds_the_body_on_a_ring() -> None:
    """Four landmarks, from T: the triple two goals see widest holds the body on a ring.

    (L1, L2, L4) first for goals north-west of L1: its law held the robot on L1's
    keep-out ring (the point robot runs into L1) until the budget ran out.
    """
    goals = np.array([[3.0, 7.6], [2.76, 7.92]])
    assert (BatchTripleAutomaton(bearings_at(FOUR, goals)).triples[:, 0] == [0, 1, 3]).all()
    result = simulate(FOUR, (6.0, 4.2), goals, "hybrid",
                      SimConfig(body=B21R, max_iterations=3000))
    assert result.reached.all(), result.final
    never = AutomatonConfig(triple_stall_frames=10 ** 9)
    held = simulate(FOUR, (6.0, 4.2), goals, "hybrid",
                    SimConfig(body=B21R, automaton=never, max_iterations=3000))
    assert not held.reached.any(), held.final
    ring = np.linalg.norm(held.final - FOUR[0], axis=1)
    assert ((0.41 < ring) & (ring < 0.8)).all(), ring  # on L1's keep-out ring, no contact


def test_hybrid_automaton_hands_over_from_a_triple_that_gets_nowhere() -> None:
    """The node's automaton held in one place changes triple after 1000 observations."""
    goal_seen, goal_widths = _body_view(np.array([3.0, 7.6]), FOUR, FOUR_IDS)
    config = AutomatonConfig(bridge_occlusion=True)
    aut = HybridAutomaton(Snapshot.from_mapping(goal_seen, FOUR_IDS), config,
                          goal_widths=goal_widths)
    assert aut.triple == ("L1", "L2", "L4")  # the goal sees it widest
    seen, widths = _body_view(np.array([3.95, 5.36]), FOUR, FOUR_IDS)  # on L1's ring
    assert len(seen) == 4
    moved_at = None
    for k in range(config.triple_stall_frames + 5):
        decision = aut.step_partial(seen, widths)  # the base does not move
        assert decision.state != State.REACHED
        if decision.extras.get("triple_handover"):
            assert decision.extras.get("triple_stall") == 1.0
            moved_at = k
            break
    # (the count runs before each step: the first step gives the error, the next one
    # sets the best, and the 1000 after it hand over)
    assert moved_at == config.triple_stall_frames + 1
    assert aut.triple == ("L1", "L3", "L4") and decision.state == State.BASIC_UNCERTAIN
