"""Reachability study: regions, a 41 x 41 regression per law, independent Eq. 1-2 map, CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.precision import position_error_per_noise
from anglenav_ros.nav.reachability import (
    LAB_EXTENT,
    LAB_LANDMARKS,
    LAB_START,
    REGIONS,
    SimConfig,
    circumcircle,
    classify_regions,
    goal_grid,
    region_summary,
    simulate,
)

GOALS = {"A": (6.0, 4.3), "F": (6.0, 5.8), "C": (6.0, 1.2), "D": (2.5, 6.5),
         "B": (10.0, 2.0), "E": (2.0, 2.0)}


def test_lab_circle_and_regions() -> None:
    centre, radius = circumcircle(LAB_LANDMARKS)
    np.testing.assert_allclose(centre, [6.0, 4.5625])
    assert radius == pytest.approx(1.5625)
    names = [REGIONS[k] for k in classify_regions(np.array(list(GOALS.values())), LAB_LANDMARKS)]
    assert names == ["triangle", "circle_minus_triangle", "h", "h", "rest", "rest"]
    with pytest.raises(ConfigError, match="collinear"):
        circumcircle([[0, 0], [1, 1], [2, 2]])


def test_grid_layout_row0_is_ymin() -> None:
    g = goal_grid((0.0, 4.0, 10.0, 12.0), 4).reshape(4, 4, 2)
    assert g[0, 0].tolist() == [0.5, 10.25] and g[0, 3, 0] == 3.5 and g[3, 0, 1] == 11.75


@pytest.fixture(scope="module")
def maps() -> dict:
    goals = goal_grid(LAB_EXTENT, 41)
    return {law: region_summary(simulate(LAB_LANDMARKS, LAB_START, goals, law), LAB_LANDMARKS)
            for law in ("basic", "complementary", "hybrid")}


def fractions(summary: dict) -> dict[str, float]:
    return {k: v["reached_fraction"] for k, v in summary["regions"].items()}


def test_regression_basic_law(maps: dict) -> None:
    """Sec. II-C-2: the basic law reaches C and H, nothing else (from E)."""
    f = fractions(maps["basic"])
    assert f["triangle"] == 1.0 and f["circle_minus_triangle"] >= 0.99 and f["h"] >= 0.99
    assert f["rest"] <= 0.01


def test_regression_complementary_law(maps: dict) -> None:
    """Fig. 5: the complementary law reaches (almost) the complement."""
    f = fractions(maps["complementary"])
    assert f["rest"] >= 0.99
    assert max(f["triangle"], f["circle_minus_triangle"], f["h"]) <= 0.01


def test_regression_hybrid(maps: dict) -> None:
    """The hybrid combines both laws.

    Measured at 41 x 41 from E: 1.0 in every region.  This grid puts goals right on
    the lines through two landmarks, where Eq. 1 makes the complementary law slow
    (up to ~12000 iterations): the default budget covers them.
    """
    f = fractions(maps["hybrid"])
    assert f["triangle"] == 1.0
    assert f["circle_minus_triangle"] >= 0.99
    assert f["h"] >= 0.99
    assert f["rest"] >= 0.99
    assert maps["hybrid"]["outside_circle_band_fraction"] >= 0.99
    assert maps["hybrid"]["reached_fraction"] > max(maps["basic"]["reached_fraction"],
                                                    maps["complementary"]["reached_fraction"])


def independent_map(goals: np.ndarray) -> np.ndarray:
    """Eq. 1-2 written again (pure Python) with a different integrator (fixed-gain Euler)."""
    from test_laws import independent_basic

    lm = LAB_LANDMARKS
    _, radius = circumcircle(lm)
    out = np.zeros(len(goals), dtype=bool)
    for k, t in enumerate(goals):
        p = np.array(LAB_START, dtype=float)
        for _ in range(1500):
            r = float(np.linalg.norm(lm - p, axis=1).min())
            if r < 1e-3 * radius:
                break
            m = independent_basic(lm, tuple(p), tuple(t))
            norm = math.hypot(*m)
            if norm < 1e-10:
                break
            p = p + min(0.15 * r, 0.3 * norm * r) * m / norm
        out[k] = np.linalg.norm(p - t) < 0.01 * radius
    return out


def test_basic_map_agrees_with_independent_implementation() -> None:
    goals = goal_grid(LAB_EXTENT, 15)
    ours = simulate(LAB_LANDMARKS, LAB_START, goals, "basic").reached
    theirs = independent_map(goals)
    assert np.mean(ours == theirs) >= 0.97


def test_precision_blows_up_on_the_circle() -> None:
    centre, radius = circumcircle(LAB_LANDMARKS)
    on = centre + radius * np.array([np.cos(2.0), np.sin(2.0)])
    near = centre + 0.9 * radius * np.array([np.cos(2.0), np.sin(2.0)])
    a = position_error_per_noise(LAB_LANDMARKS, np.array(GOALS["A"]))
    assert np.isfinite(a) and 0.5 < a < 20  # metres per radian: ~1-30 cm per degree
    assert position_error_per_noise(LAB_LANDMARKS, near) > a
    assert position_error_per_noise(LAB_LANDMARKS, on) > 1e3 * a
    four = np.vstack((LAB_LANDMARKS, [[9.0, 7.0]]))
    assert np.isfinite(position_error_per_noise(four, on))  # a 4th landmark resolves it
    assert not np.isfinite(position_error_per_noise(LAB_LANDMARKS, LAB_LANDMARKS[0]))


def test_fourth_landmark_reaches_the_circle() -> None:
    """Sec. VI: with a 4th landmark the hybrid reaches goals on the L1L2L3 circle too."""
    centre, radius = circumcircle(LAB_LANDMARKS)
    angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    on_circle = centre + radius * np.stack((np.cos(angles), np.sin(angles)), 1)
    on_circle = on_circle[np.linalg.norm(on_circle[:, None] - LAB_LANDMARKS[None], axis=2)
                          .min(1) > 0.2]
    three = simulate(LAB_LANDMARKS, LAB_START, on_circle, "hybrid")
    four = simulate(np.vstack((LAB_LANDMARKS, [[9.0, 6.5]])), LAB_START, on_circle, "hybrid")
    assert three.reached.mean() < 0.5  # the ambiguity: the robot stops elsewhere on it
    assert four.reached.mean() == 1.0


def test_bench_runs_and_writes_json(tmp_path: Path) -> None:
    from anglenav_ros.benchmarks.reachability import main

    out = tmp_path / "bench.json"
    assert main(["--grid", "6", "--budget", "60", "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    for key in ("adaptive_goals_per_second", "baseline_goals_per_second", "speedup",
                "reached_goals_per_second_ratio", "map_agreement", "budget"):
        assert key in figures
    assert figures["goals"] == 36 and figures["speedup"] > 0


def test_noisy_study_keeps_choosing_the_right_law() -> None:
    """0.1 deg bearing noise: the filter/hysteresis keep the hybrid's law choices right."""
    goals = goal_grid(LAB_EXTENT, 16)
    cfg = SimConfig(bearing_noise=float(np.deg2rad(0.1)), seed=3)
    result = simulate(LAB_LANDMARKS, LAB_START, goals, "hybrid", cfg)
    summary = region_summary(result, LAB_LANDMARKS)
    assert summary["right_law_fraction_outside_band"] >= 0.97
    clean = region_summary(simulate(LAB_LANDMARKS, LAB_START, goals, "hybrid"), LAB_LANDMARKS)
    assert clean["right_law_fraction_outside_band"] >= 0.99


def test_study_defaults_are_the_lab_scene_file() -> None:
    # The study's built-in lab constants must be the scene the simulator renders.
    from anglenav_ros.cli.reachability import lab_goals
    from anglenav_ros.nav.reachability import LAB_EXTENT, LAB_LANDMARKS
    from anglenav_ros.sim.world import load_lab_world

    world = load_lab_world()
    np.testing.assert_allclose(LAB_LANDMARKS, world.landmark_xy())
    room = world.room
    assert LAB_EXTENT == (room.x_min, room.x_max, room.y_min, room.y_max)
    assert lab_goals() == world.goals and set(lab_goals()) == set("ABCDEF")
