"""The route experiment end to end: teach along a building's path, repeat it in reverse."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.automaton import AutomatonConfig
from anglenav_ros.nav.command_shaping import ShaperGains
from anglenav_ros.sim.render import Effects
from anglenav_ros.sim.route_experiment import RouteSettings, run_route_experiment
from anglenav_ros.sim.world import World

ROOT = Path(__file__).resolve().parents[2]


def settings(**kwargs) -> RouteSettings:
    """The homing node's goal test and gains, ideal bearings (the tracker is tested apart)."""
    s = RouteSettings(runs=1, sensing="truth", effects=Effects.none(),
                      automaton=AutomatonConfig(goal_tolerance=math.radians(0.03),
                                                bridge_occlusion=True),
                      gains=ShaperGains(k_linear=3.0), **kwargs)
    return replace(s, episode=replace(s.episode, solid_landmarks=True))


@pytest.mark.parametrize("direction", ["reverse", "forward"])
def test_an_l_shaped_building_is_taught_and_repeated_either_way(direction: str) -> None:
    world = World.from_yaml(ROOT / "config" / "building_l.yaml")
    result = run_route_experiment(world, settings(direction=direction))
    s = result["summary"]
    assert s["success_rate"] == 1.0 and s["collisions"] == 0
    assert s["mean_error_cm"] < 1.0
    assert s["path_ratio_max"] < 1.3
    assert s["route_length_m"] > 18.0
    assert len(s["landmark_sets"]) >= 3 and s["view_changes"]
    rooms = {i[0] for leg in result["taught"].route.legs for i in leg}
    assert rooms == {"A", "B", "C"}
    run = result["runs"][0]
    assert run.milestones_passed == s["milestones"] - 1
    taught = result["taught"]
    goal = taught.milestone_poses[0 if direction == "reverse" else -1]
    assert math.dist(run.final_pose[:2], goal[:2]) < 0.01
    assert s["direction"] == direction


def test_a_scene_without_a_teach_path_is_refused() -> None:
    world = World.from_yaml(ROOT / "config" / "lab.yaml")
    with pytest.raises(ConfigError, match="no teach_path"):
        run_route_experiment(world, settings())
