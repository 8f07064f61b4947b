"""In-process episodes (renderer -> tracker -> automaton -> shaper -> base) and the experiment."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from anglenav_ros.cli import experiment as experiment_cli
from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.command_shaping import ShaperGains
from anglenav_ros.sim.episode import EpisodeConfig, EpisodeResult, TruthSensor, run_episode
from anglenav_ros.sim.experiment import markdown_report, sample_starts, summarise_goal
from anglenav_ros.sim.render import Effects, Renderer
from anglenav_ros.sim.world import World, load_lab_world

FAST = ShaperGains(k_linear=20.0)


@pytest.fixture(scope="module")
def lab() -> World:
    return load_lab_world()


@pytest.fixture(scope="module")
def ideal(lab: World) -> Renderer:
    return Renderer(lab, effects=Effects.none())


def test_short_episode_with_the_real_tracker_reaches_the_goal(lab: World) -> None:
    goal = (*lab.goals["A"], 0.5)
    result = run_episode(lab, goal, (5.5, 4.0, -2.0), gains=FAST, seed=3,
                         config=EpisodeConfig(max_time=60.0))
    assert result.reached, result.summary()
    assert result.final_error_m < 0.02
    assert result.states[0] == "idle" and result.states[-1] == "reached"
    assert result.laws == ["basic"]  # goal in the triangle: rule 1, basic law (Sec. IV-B)
    assert result.rules[0] == "rule1_goal_in_triangle"
    assert result.path_length_m >= result.straight_line_m * 0.99
    assert result.path.shape[1] == 4 and result.frames == result.path.shape[0] - 1


def test_episodes_are_deterministic_under_a_seed(lab: World, ideal: Renderer) -> None:
    def run(seed: int) -> EpisodeResult:
        return run_episode(lab, (*lab.goals["A"], 0.0), (5.0, 3.9, 1.0), renderer=ideal,
                           sensor=TruthSensor(), gains=FAST, seed=seed, slip=0.02,
                           config=EpisodeConfig(max_time=6.0, bearing_noise=0.001))

    a, b, c = run(1), run(1), run(2)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.final_pose == b.final_pose
    assert not np.array_equal(a.path, c.path)


@pytest.mark.slow
def test_complementary_goal_with_ideal_bearings(lab: World, ideal: Renderer) -> None:
    """Goal B lies outside circle and H: the hybrid system switches to Algorithm 1."""
    result = run_episode(lab, (*lab.goals["B"], 0.0), (9.0, 1.0, 2.0), renderer=ideal,
                         sensor=TruthSensor(), gains=FAST,
                         config=EpisodeConfig(max_time=300.0, camera_rate=5.0))
    assert result.reached, result.summary()
    assert "complementary" in result.laws
    assert result.final_error_m < 0.05


def test_collision_and_timeout_end_a_run(lab: World, ideal: Renderer) -> None:
    # from inside the triangle straight at L3 on the way to C: without the range guard
    # (no range sensor) the B21R footprint hits it
    hit = run_episode(lab, (*lab.goals["C"], 0.0), (6.0, 4.2, -math.pi / 2), renderer=ideal,
                      sensor=TruthSensor(), gains=FAST,
                      config=EpisodeConfig(max_time=30.0, range_beams=0))
    assert not hit.reached and hit.failure == "collision with L3"
    assert math.hypot(hit.final_pose[0] - 6.0, hit.final_pose[1] - 3.0) < 0.15 + 0.26
    slow = run_episode(lab, (*lab.goals["A"], 0.0), (3.0, 6.0, 0.0), renderer=ideal,
                       sensor=TruthSensor(), config=EpisodeConfig(max_time=1.0))
    assert not slow.reached and slow.failure == "timeout" and slow.sim_time_s >= 1.0


def test_bad_episode_settings() -> None:
    with pytest.raises(ConfigError, match="camera_rate"):
        EpisodeConfig(camera_rate=0.0)
    with pytest.raises(ConfigError, match="bearing_noise"):
        EpisodeConfig(bearing_noise=-1.0)


def test_random_starts_are_free_and_away_from_the_goal(lab: World) -> None:
    rng = np.random.default_rng(0)
    starts = sample_starts(lab, lab.goals["A"], 200, rng, clearance=0.2, min_distance=1.0)
    for x, y, yaw in starts:
        assert lab.collides(x, y, lab.robot_radius + 0.2) is None
        assert math.hypot(x - 6.0, y - 4.3) >= 1.0
        assert -math.pi <= yaw <= math.pi
    xs = np.array([s[0] for s in starts])
    assert xs.min() < 2.0 and xs.max() > 10.0  # across the whole room


def _result(reached: bool, error: float, failure: str = "") -> EpisodeResult:
    return EpisodeResult(goal=(0, 0, 0), start=(3, 4, 0), final_pose=(error, 0, 0),
                         reached=reached, final_error_m=error, sim_time_s=10.0,
                         path_length_m=6.0, straight_line_m=5.0,
                         states=["idle", "basic_uncertain", "reached"], laws=["basic"],
                         rules=[], failure=failure)


def test_summary_statistics_and_markdown() -> None:
    runs = [_result(True, 0.01), _result(True, 0.03), _result(False, 2.0, "timeout"),
            _result(True, 0.5)]
    g = summarise_goal(runs, 0.10, ["rest", "rest", "h", "rest"])
    assert g["success_rate"] == 0.5
    assert g["mean_error_cm"] == pytest.approx(2.0)
    assert g["std_error_cm"] == pytest.approx(math.sqrt(2.0))
    assert g["path_ratio"] == pytest.approx(1.2)
    assert g["failures"] == {"timeout": 1, "reached too far": 1}
    assert g["by_start_region"]["h"]["success_rate"] == 0.0
    g.update(goal_region="rest", paper_mean_error_cm=4.65, paper_std_error_cm=2.1)
    text = markdown_report({"goals": {"B": g}, "speed": {"sim_time_s": 40.0,
                                                         "wall_time_s": 2.0,
                                                         "real_time_factor": 20.0}})
    assert "| B | rest | 4 | 50.0 % | 2.00 | 1.41 | 4.65 |" in text
    assert "20.0x real time" in text


@pytest.mark.slow
def test_experiment_cli_writes_the_table(tmp_path: Path) -> None:
    out = tmp_path / "t.json"
    md = tmp_path / "t.md"
    code = experiment_cli.main(["--runs", "1", "--goals", "A", "--sensing", "truth",
                                "--k-linear", "20", "--max-time", "150", "--seed", "4",
                                "--jobs", "1", "--json", str(out), "--md", str(md),
                                "--quiet"])
    assert code == 0
    data = json.loads(out.read_text())
    for key in ("mean_error_cm", "std_error_cm", "success_rate", "mean_time_s", "path_ratio"):
        assert key in data["A"]
    assert data["A"]["runs"] == 1 and data["speed"]["real_time_factor"] > 0
    assert "Table II-like" in md.read_text()
    assert experiment_cli.main(["--goals", "Z", "--runs", "1", "--quiet"]) == 2


def test_solid_landmarks_mode_steers_round_a_landmark_in_the_way() -> None:
    """Goal B from (10, 7): the basic law heads into L2; keep-out takes the robot round it."""
    from anglenav_ros.sim.episode import EpisodeConfig, TruthSensor, run_episode
    from anglenav_ros.sim.world import load_lab_world

    world = load_lab_world()
    goal, start = (10.0, 2.0, 0.0), (10.0, 7.0, 0.0)
    # no range sensor: the landmark widths alone must keep the base off L2
    plain = run_episode(world, goal, start, sensor=TruthSensor(),
                        config=EpisodeConfig(max_time=120.0, range_beams=0), seed=1)
    solid = run_episode(world, goal, start, sensor=TruthSensor(),
                        config=EpisodeConfig(max_time=120.0, solid_landmarks=True,
                                             range_beams=0), seed=1)
    assert plain.failure.startswith("collision")
    assert not solid.failure.startswith("collision"), solid.failure


@pytest.mark.slow
def test_experiment_results_do_not_depend_on_the_number_of_processes(lab: World) -> None:
    from anglenav_ros.sim.experiment import ExperimentSettings, run_experiment

    # The real tracker and renderer: the per-process state --jobs could change.
    settings = ExperimentSettings(runs=2, seed=5, sensing="tracker",
                                  episode=EpisodeConfig(max_time=8.0, solid_landmarks=True))
    one = run_experiment(lab, settings, ["A", "C"], jobs=1)
    two = run_experiment(lab, settings, ["A", "C"], jobs=2)
    for name in ("A", "C"):
        for a, b in zip(one["runs"][name], two["runs"][name], strict=True):
            assert a["frames"] > 20 and a["final_pose"] != a["start"]  # it did drive
            assert a["final_pose"] == b["final_pose"] and a["states"] == b["states"]
    assert two["speed"]["jobs"] == 2 and two["speed"]["overall_real_time_factor"] > 0
    with pytest.raises(ConfigError, match="jobs"):
        run_experiment(lab, settings, ["A"], jobs=0)


def test_a_goal_in_a_landmarks_shadow_is_recorded_bridged_and_reached() -> None:
    """Goal (9.0, 5.05), L1 wholly behind L2: recorded bridged, and the full loop homes to it.

    Solid landmarks on; the goal is walked into, as the node's capture does it.

    Ideal bearings of what is visible (a sliver of 2 % or more is seen) from (2, 2),
    (10, 2) and (1, 7); the real tracker on the rendered panorama from (2, 2), where
    on the way L3 goes behind L2 too (a second hidden landmark, whose width the goal
    test needs, must not stop the base).
    """
    from anglenav_ros.nav.automaton import AutomatonConfig

    world = load_lab_world()
    goal = (9.0, 5.05, 0.0)
    bridging = AutomatonConfig(bridge_occlusion=True)
    solid = EpisodeConfig(max_time=300.0, solid_landmarks=True)
    for start in ((2.0, 2.0, 0.0), (10.0, 2.0, 1.0), (1.0, 7.0, 0.0)):
        result = run_episode(world, goal, start, sensor=TruthSensor(min_visible=0.02),
                             automaton_config=bridging, seed=1, config=solid)
        assert result.reached, (start, result.summary())
        assert result.final_error_m < 0.05, (start, result.final_error_m)
    tracked = run_episode(world, goal, (2.0, 2.0, 0.0), automaton_config=bridging, seed=1,
                          config=solid)
    assert tracked.reached and tracked.final_error_m < 0.05, tracked.summary()
    # without solid landmarks the goal snapshot still lacks L1, and nothing is recorded
    plain = run_episode(world, goal, (10.0, 2.0, 1.0), sensor=TruthSensor(min_visible=0.02),
                        config=EpisodeConfig(max_time=10.0), seed=1)
    assert plain.failure == "goal snapshot incomplete"


@pytest.mark.slow
@pytest.mark.parametrize("start", [(10.0, 2.0, 1.0), (1.0, 7.0, 0.0)])
def test_the_tracker_loop_reaches_the_shadow_goal_from_other_starts(start) -> None:
    from anglenav_ros.nav.automaton import AutomatonConfig

    result = run_episode(load_lab_world(), (9.0, 5.05, 0.0), start, seed=1,
                         automaton_config=AutomatonConfig(bridge_occlusion=True),
                         config=EpisodeConfig(max_time=300.0, solid_landmarks=True))
    assert result.reached and result.final_error_m < 0.05, result.summary()
