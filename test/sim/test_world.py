"""World: the lab scene from YAML, clear errors on bad scene files, geometry helpers."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.sim.world import World, load_lab_world, parse_colour, parse_pose


def test_lab_scene_matches_the_design() -> None:
    world = load_lab_world()
    assert world.landmark_ids == ("L1", "L2", "L3")
    assert [(lm.x, lm.y) for lm in world.landmarks] == [(4.5, 5.0), (7.5, 5.0), (6.0, 3.0)]
    assert all(lm.radius == 0.15 and lm.height == 1.5 for lm in world.landmarks)
    cx, cy, r = world.circumcircle()
    assert (cx, cy, r) == pytest.approx((6.0, 4.5625, 1.5625))
    assert world.goals["A"] == (6.0, 4.3) and set(world.goals) == set("ABCDEF")
    assert world.camera_height == 1.0
    assert (world.room.x_max, world.room.y_max) == (12.0, 8.0)


def test_true_bearings_interval_and_sign() -> None:
    world = load_lab_world()
    b = world.true_bearings(6.0, 1.2, 0.0)
    assert b["L3"] == pytest.approx(math.pi / 2)  # straight left of a robot facing +x
    b = world.true_bearings(6.0, 1.2, math.pi / 2)
    assert b["L3"] == pytest.approx(0.0)
    b = world.true_bearings(7.0, 3.0, 0.0)
    assert b["L3"] == pytest.approx(math.pi)


def test_collisions_with_landmarks_and_walls() -> None:
    world = load_lab_world()
    assert world.collides(6.0, 3.3) == "L3"
    assert world.collides(0.1, 4.0) == "wall"
    assert world.collides(6.0, 1.2) is None


def test_occluder_walks_back_and_forth() -> None:
    person = load_lab_world("lab_busy").occluders[0]
    assert person.position(0.0) == pytest.approx((1.0, 4.0))
    assert person.position(10.0 / 0.8) == pytest.approx((11.0, 4.0))
    total = 10.0 + 3.0 + 10.0
    assert person.position(2 * total / 0.8) == pytest.approx((1.0, 4.0))


def test_parse_pose_and_colour() -> None:
    goals = {"A": (6.0, 4.3)}
    assert parse_pose("a", goals=goals) == (6.0, 4.3, 0.0)
    assert parse_pose("1,2,0.5") == (1.0, 2.0, 0.5)
    assert parse_pose([1, 2]) == (1.0, 2.0, 0.0)
    with pytest.raises(ConfigError, match="x,y"):
        parse_pose("Z", goals=goals)
    assert parse_colour("#ff0000", "c") == (0, 0, 255)
    with pytest.raises(ConfigError, match="unknown colour"):
        parse_colour("purpleish", "where")


@pytest.mark.parametrize(("text", "match"), [
    ("world: {landmarks: []}", "need at least 3"),
    ("world: {landmarks: [{x: 1, y: 1}, {x: 2, y: 1}, {x: 40, y: 1}]}", "not inside the room"),
    ("world: {landmarks: [{id: a, x: 1, y: 1}, {id: a, x: 2, y: 1}, {x: 3, y: 2}]}",
     "duplicate"),
    ("world: {landmarks: [{x: 1, y: 1, colour: mauve}, {x: 2, y: 1}, {x: 3, y: 2}]}",
     "colour"),
    ("world: {landmarks: [{x: one, y: 1}, {x: 2, y: 1}, {x: 3, y: 2}]}", "expected a number"),
    ("world: [1, 2", "not valid YAML"),
])
def test_bad_scene_files_name_the_file_and_key(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as info:
        World.from_yaml(path)
    assert "scene.yaml" in str(info.value)


def test_missing_scene_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="nothere.yaml"):
        World.from_yaml(tmp_path / "nothere.yaml")
