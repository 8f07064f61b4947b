"""The reachability command: map, summary, precision and path figures; bad arguments."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from anglenav_ros.nav.reachability import REGIONS


def test_cli_writes_map_summary_png(tmp_path: Path) -> None:
    from anglenav_ros.cli.reachability import main

    out = tmp_path / "run"
    assert main(["--grid", "12", "--law", "basic", "--out", str(out), "--precision",
                 "--paths", "6,4.3;10,2", "--quiet"]) == 0
    grid = np.load(out / "map.npy")
    assert grid.shape == (12, 12) and grid.dtype == bool
    summary = json.loads((out / "summary.json").read_text())
    for key in ("law", "grid", "extent", "landmarks", "start", "reached_fraction", "regions",
                "outside_circle_band_fraction", "reach_tolerance", "iteration_budget",
                "seconds"):
        assert key in summary
    assert set(summary["regions"]) == set(REGIONS)
    for name in ("map.png", "precision.png", "precision.npy", "paths.png"):
        assert (out / name).stat().st_size > 1000
    assert main(["--grid", "5", "--out", str(out), "--landmarks", "0,0,1,1,2,2",
                 "--quiet"]) == 2
    with pytest.raises(SystemExit):
        main(["--grid", "5", "--out", str(out), "--start", "1,x"])


def test_cli_triple_order_is_chosen_and_recorded(tmp_path: Path) -> None:
    """With n >= 4, --triple-order reaches the automaton and summary.json records it."""
    from anglenav_ros.cli.reachability import main

    four = "4.5,5,7.5,5,6,3,9,6.5"
    maps = {}
    for order in ("spread", "configured"):
        out = tmp_path / order
        assert main(["--grid", "14", "--landmarks", four, "--triple-order", order,
                     "--out", str(out), "--quiet"]) == 0
        assert json.loads((out / "summary.json").read_text())["triple_order"] == order
        maps[order] = np.load(out / "map.npy")
    assert not np.array_equal(maps["spread"], maps["configured"])  # the order matters
    assert main(["--grid", "6", "--out", str(tmp_path / "lab"), "--quiet"]) == 0
    assert "triple_order" not in json.loads((tmp_path / "lab" / "summary.json").read_text())
    with pytest.raises(SystemExit):
        main(["--grid", "6", "--out", str(tmp_path / "x"), "--triple-order", "nearest"])
