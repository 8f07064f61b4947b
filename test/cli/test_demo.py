"""A shortened demo over real DDS: sim + tracker + homing nodes, capture, home, bag, PNG."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_short_demo_reaches_the_goal(ros_env: dict[str, str], tmp_path: Path) -> None:
    out = tmp_path / "demo.json"
    png = tmp_path / "demo.png"
    bag = tmp_path / "demo_bag"
    proc = subprocess.run(
        [sys.executable, "-m", "anglenav_ros", "demo", "--goal", "A", "--start", "5.4,3.9,0.5",
         "--json", str(out), "--png", str(png), "--bag", str(bag), "--quiet",
         "--timeout", "75"],
        env=ros_env, capture_output=True, text=True, timeout=88)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = json.loads(out.read_text())
    assert result["reached"] is True
    assert result["final_error_m"] < 0.02
    assert result["states"][-1] == "reached"
    assert result["path_length_m"] > 0.3 and result["sim_time_s"] > 0
    assert result["ros_domain_id"] == int(ros_env["ROS_DOMAIN_ID"])
    assert "final error" in proc.stdout and png.stat().st_size > 10_000
    from anglenav_ros.bagio.bag import read_bag

    topics: dict[str, int] = {}
    states = []
    for topic, msg, _ in read_bag(bag):
        topics[topic] = topics.get(topic, 0) + 1
        if topic == "/homing_state":
            states.append(msg.data)
    assert topics.get("/odom", 0) > 10 and topics.get("/bearings", 0) > 10
    assert topics.get("/image/compressed", 0) >= 1
    assert "reached" in states
