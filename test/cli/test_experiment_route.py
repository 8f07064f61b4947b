"""``experiment --route`` refuses what it cannot run, naming why (the run itself: test/sim)."""

from __future__ import annotations

import shutil
from pathlib import Path

from anglenav_ros.cli import experiment

ROOT = Path(__file__).resolve().parents[2]


def test_route_needs_a_tracker_config_for_the_scene(tmp_path: Path, capsys) -> None:
    scene = tmp_path / "my_building.yaml"
    shutil.copy(ROOT / "config" / "building_l.yaml", scene)
    assert experiment.main(["--route", "--scene", str(scene), "--quiet", "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert "tracker_my_building.yaml" in err and "scene_colours" in err


def test_route_needs_a_teach_path(capsys) -> None:
    code = experiment.main(["--route", "--scene", str(ROOT / "config" / "lab.yaml"),
                            "--sensing", "truth", "--quiet", "--jobs", "1"])
    assert code == 2 and "no teach_path" in capsys.readouterr().err
