"""Range guard (clearance.py) and the simulated range sensor (World.ranges)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.clearance import ClearanceConfig, keep_clear_motion, nearest_per_sector
from anglenav_ros.sim.episode import EpisodeConfig, TruthSensor, run_episode
from anglenav_ros.sim.render import Effects, Renderer
from anglenav_ros.sim.world import load_lab_world

BEAMS = np.linspace(-math.pi, math.pi, 24, endpoint=False)


def test_world_ranges_hit_walls_and_landmarks() -> None:
    world = load_lab_world()
    # from (6, 2) facing +x: east wall 6 m ahead, L3's surface 0.85 m to the left
    ranges = world.ranges(6.0, 2.0, 0.0, np.array([0.0, math.pi / 2, -math.pi / 2, math.pi]))
    assert_allclose(ranges, [6.0, 0.85, 2.0, 6.0], atol=1e-9)
    # turning the robot turns the beams
    assert_allclose(world.ranges(6.0, 2.0, math.pi / 2, np.array([0.0])), [0.85], atol=1e-9)
    assert world.ranges(6.0, 2.0, 0.0, np.array([0.0]), max_range=3.0)[0] == math.inf


def test_guard_leaves_motion_alone_when_nothing_is_near() -> None:
    m = np.array([0.3, 0.1])
    assert_allclose(keep_clear_motion(m, [0.0, 1.0], [2.0, math.inf]), m)


def test_guard_removes_the_approach_component_at_full_range() -> None:
    cfg = ClearanceConfig(start_range=0.8, full_range=0.4)
    m = np.array([1.0, 0.2])  # mostly straight at a wall dead ahead
    bent = keep_clear_motion(m, [0.0], [0.3], cfg)
    assert bent[0] == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(bent) == pytest.approx(np.linalg.norm(m))
    assert bent[1] > 0  # along the wall, on M's own side
    half = keep_clear_motion(m, [0.0], [0.6], cfg)  # halfway: half the approach left
    assert half[0] == pytest.approx(0.5, abs=1e-12)
    away = np.array([-1.0, 0.0])  # moving away from the wall: untouched
    assert_allclose(keep_clear_motion(away, [0.0], [0.3], cfg), away)


def test_nearest_per_sector_ignores_invalid_returns() -> None:
    angles = np.array([0.01, 0.02, 3.0, -3.0, 1.5])
    ranges = np.array([2.0, 1.0, np.nan, 0.05, 9.0])
    b, r = nearest_per_sector(angles, ranges, 8, range_min=0.1, range_max=5.0)
    assert_allclose(b, [0.02])
    assert_allclose(r, [1.0])
    with pytest.raises(ValueError, match="angles but"):
        nearest_per_sector([0.0], [1.0, 2.0], 4)


@pytest.mark.parametrize("kwargs", [{"start_range": 0.3, "full_range": 0.4},
                                    {"full_range": 0.0}, {"sectors": 0},
                                    {"start_range": math.nan}])
def test_clearance_config_is_checked(kwargs: dict[str, float]) -> None:
    with pytest.raises(ConfigError, match="clearance"):
        ClearanceConfig(**kwargs)


def test_the_guard_keeps_a_run_along_the_north_wall_off_it() -> None:
    # The basic law's path from just north-east of L2 to goal D follows the north wall
    # (y ~ 7.9 for a point robot); without the guard the 0.26 m base hits it.
    world = load_lab_world()
    goal, start = (*world.goals["D"], 2.48), (7.938, 5.538, 1.766)

    def run(beams: int) -> str:
        cfg = EpisodeConfig(max_time=60.0, range_beams=beams, solid_landmarks=True)
        renderer = Renderer(world, effects=Effects.none(), seed=1)
        return run_episode(world, goal, start, renderer=renderer, sensor=TruthSensor(),
                           config=cfg, seed=1).failure

    assert run(0) == "collision with wall"
    assert run(24) == "timeout"  # still homing along the wall when the time is up


def test_the_nearest_of_several_returns_past_full_range_is_the_one_kept_clear() -> None:
    # A corner: the south wall 0.20 m away (listed first), the west wall 0.30 m away;
    # both are nearer than full_range.  The nearer wall's constraint must hold whatever
    # the beam order: M keeps no component toward it.
    cfg = ClearanceConfig(start_range=0.76, full_range=0.38)
    m = np.array([math.cos(-2.2), math.sin(-2.2)])  # into the corner
    south, west = -math.pi / 2, math.pi
    for bearings, ranges in (([south, west], [0.20, 0.30]), ([west, south], [0.30, 0.20])):
        bent = keep_clear_motion(m, bearings, ranges, cfg)
        toward_south = bent @ np.array([math.cos(south), math.sin(south)])
        assert toward_south <= 1e-12
