"""Interior walls: the building scene, what walls hide from the camera, tracker and ranges."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.sim.render import Effects, Renderer
from anglenav_ros.sim.world import World, load_lab_world
from anglenav_ros.vision.tracker import BlobTracker, TrackerConfig

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def building() -> World:
    return World.from_yaml(ROOT / "config" / "building.yaml")


def room_of(x: float) -> int:
    return int(x // 14.0)


def test_building_has_three_rooms_ten_landmarks_and_a_long_path(building: World) -> None:
    assert len(building.landmarks) >= 9 and len(building.walls) >= 4
    assert {room_of(lm.x) for lm in building.landmarks} == {0, 1, 2}
    path = np.array(building.teach_path)
    assert float(np.hypot(*np.diff(path, axis=0).T).sum()) >= 30.0
    for a, b in zip(path[:-1], path[1:]):  # the taught path is free and keeps off landmarks
        for f in np.linspace(0.0, 1.0, 50):
            p = a + f * (b - a)
            assert building.collides(*p) is None, p
            assert min(math.hypot(lm.x - p[0], lm.y - p[1]) for lm in building.landmarks) > 1.2


def test_no_landmark_set_is_seen_along_the_whole_path(building: World) -> None:
    path = np.array(building.teach_path)
    seen_all = set(building.landmark_ids)
    for a, b in zip(path[:-1], path[1:]):
        for f in np.linspace(0.0, 1.0, 20):
            p = a + f * (b - a)
            seen_all &= {lm.ident for lm in building.landmarks
                         if building.line_of_sight(p[0], p[1], lm.x, lm.y)}
    assert len(seen_all) < 3


def test_walls_stop_the_robot_and_the_range_sensor(building: World) -> None:
    assert building.collides(14.1, 2.0) == "wall"
    assert building.collides(14.0, 4.5) is None  # in the doorway
    ranges = building.ranges(13.0, 2.0, 0.0, np.array([0.0, math.pi]))
    assert ranges[0] == pytest.approx(1.0)  # the interior wall, 1 m ahead
    assert ranges[1] == pytest.approx(13.0)  # the outer wall behind
    through_door = building.ranges(12.0, 4.5, 0.0, np.array([0.0]))
    assert through_door[0] > 10.0


def test_walls_hide_landmarks_from_the_camera_and_the_tracker(building: World) -> None:
    config = TrackerConfig.from_yaml(ROOT / "config" / "tracker_building.yaml")
    renderer = Renderer(building, camera=config.camera, effects=Effects(), seed=3)
    frame = renderer.render(8.0, 2.5, 0.3)  # room A, away from the doorway's view
    truth = {k: v.visible_fraction for k, v in frame.truth.items()}
    seen = set(BlobTracker(config).process(frame.image))
    for lm in building.landmarks:
        if room_of(lm.x) == 0:
            assert truth[lm.ident] > 0.99 and lm.ident in seen
        elif truth[lm.ident] == 0.0:
            assert lm.ident not in seen
    hidden = [lm.ident for lm in building.landmarks if truth[lm.ident] == 0.0]
    assert len(hidden) >= 5  # most of rooms B and C
    assert all(not building.line_of_sight(8.0, 2.5, building.landmark(i).x,
                                          building.landmark(i).y) for i in hidden)
    # through the doorway some of room B is seen, and nothing of room C
    frame = renderer.render(13.3, 4.5, 0.0)
    seen = set(BlobTracker(config).process(frame.image))
    assert {"L7", "L8"} <= seen and not seen & {"L5", "L6", "L9", "L10", "L11"}


def test_a_landmark_half_behind_a_door_frame_is_partly_visible(building: World) -> None:
    renderer = Renderer(building, effects=Effects.none())
    lm = building.landmark("L5")  # (15.5, 1.5); the door frame edge is (14, 3.8)
    # on the line through the frame edge and L4, half of L4 is hidden
    d = np.array([lm.x - 14.0, lm.y - 3.8])
    p = np.array([14.0, 3.8]) - 2.0 * d / np.hypot(*d)
    fraction = renderer.render(float(p[0]), float(p[1]), 0.0).truth["L5"].visible_fraction
    assert 0.3 < fraction < 0.7


def test_wall_errors_name_the_key(tmp_path: Path) -> None:
    bad = tmp_path / "s.yaml"
    base = ("world:\n  landmarks:\n    - {x: 1, y: 1}\n    - {x: 2, y: 1}\n"
            "    - {x: 1, y: 2}\n")
    bad.write_text(base + "  walls:\n    - {from: [0, 0], to: [1]}\n")
    with pytest.raises(ConfigError, match=r"walls\[0\].to"):
        World.from_yaml(bad)
    bad.write_text(base + "  walls:\n    - {from: [1, 0], to: [1, 3]}\n")
    with pytest.raises(ConfigError, match=r"stands in walls\[0\]"):
        World.from_yaml(bad)
    bad.write_text(base + "  teach_path: [[1, 5]]\n")
    with pytest.raises(ConfigError, match="at least two points"):
        World.from_yaml(bad)


def test_a_scene_without_walls_renders_as_before() -> None:
    lab = load_lab_world()
    assert lab.walls == () and lab.teach_path == ()
    image = Renderer(lab, effects=Effects.none()).render(6.0, 1.2, 0.0).image
    assert image.shape == (256, 1024, 3)
