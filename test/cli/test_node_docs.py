"""docs/nodes.md is generated from the nodes' declared parameters and kept in step."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from anglenav_ros.cli.node_docs import _value, packaged_params

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "nodes.md"


def _run(args: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "anglenav_ros.cli.node_docs", *args],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def generated(ros_domain: int) -> str:
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    result = _run([], env)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_docs_nodes_md_is_what_the_nodes_declare(generated: str) -> None:
    current = DOC.read_text(encoding="utf-8")
    assert current == generated, (
        "docs/nodes.md differs from the nodes' parameters; regenerate with "
        "`python -m anglenav_ros.cli.node_docs > docs/nodes.md`")


def test_every_homing_parameter_has_a_row_with_its_code_default(generated: str) -> None:
    from anglenav_ros.nodes.homing_node import PARAMETERS
    from anglenav_ros.nodes.route_services import ROUTE_PARAMETERS

    section = generated.split("## `homing`", 1)[1].split("\n## ", 1)[0]
    rows = {line.split("|")[1].strip(): line for line in section.splitlines()
            if line.startswith("| `")}
    qos = {r for r in rows if r.startswith("`qos_overrides.")}  # declared by rclpy
    assert {"`qos_overrides./bearings.subscription.depth`",
            "`qos_overrides./cmd_vel.publisher.reliability`"} <= qos
    assert set(rows) - qos == {f"`{name}`" for name in (*PARAMETERS, *ROUTE_PARAMETERS)}
    for name, (default, descriptor) in PARAMETERS.items():
        row = rows[f"`{name}`"]
        assert f"`{_value(default).replace('|', chr(92) + '|')}`" in row, name
        assert ("(read-only)" in row) == bool(descriptor.read_only), name
    for name, (default, _) in ROUTE_PARAMETERS.items():
        assert f"`{_value(default)}`" in rows[f"`{name}`"], name


def test_packaged_value_is_shown_where_it_differs(generated: str) -> None:
    from anglenav_ros.nodes.homing_node import PARAMETERS
    from anglenav_ros.nodes.route_services import ROUTE_PARAMETERS

    packaged = packaged_params("homing", REPO / "config")
    assert packaged is not None and packaged[0] == "homing.yaml"
    for name, value in packaged[1].items():
        row = next(line for line in generated.splitlines()
                   if line.startswith(f"| `{name}` |"))
        cell = [c.strip() for c in row.split("|")[1:-1]][3]
        default = {**PARAMETERS, **ROUTE_PARAMETERS}[name][0]
        same = value == default or (isinstance(value, float) and math.isclose(value, default))
        assert cell == ("" if same else f"`{_value(value)}`"), name


def test_check_reports_a_stale_file_and_how_to_regenerate(tmp_path: Path,
                                                           ros_env: dict[str, str]) -> None:
    stale = tmp_path / "nodes.md"
    stale.write_text(DOC.read_text(encoding="utf-8").replace("`bearings_timeout`",
                                                             "`bearing_timeout`"))
    result = _run(["--check", str(stale)], ros_env)
    assert result.returncode == 1
    assert "-| `bearing_timeout`" in result.stdout
    assert "python -m anglenav_ros.cli.node_docs > docs/nodes.md" in result.stderr


def test_packaged_params_reads_the_node_block_only(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text("/other:\n  ros__parameters:\n    x: 1\n")
    (tmp_path / "b.yaml").write_text(
        "/mine:\n  ros__parameters:\n    rate: 5.0\n    camera:\n      width: 64\n")
    (tmp_path / "scene.yaml").write_text("landmarks: [1, 2]\n")
    assert packaged_params("mine", tmp_path) == ("b.yaml", {"rate": 5.0, "camera.width": 64})
    assert packaged_params("absent", tmp_path) is None


@pytest.mark.parametrize(("value", "text"), [
    (True, "true"), (0.0, "0.0"), (0.30, "0.3"), (1e-6, "1e-06"), ("", '""'),
    (["L1", "L2"], "[L1, L2]"), ([1.0, 2.5], "[1.0, 2.5]"), (24, "24")])
def test_values_are_written_as_in_a_params_file(value: object, text: str) -> None:
    assert _value(value) == text
