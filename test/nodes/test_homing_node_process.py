"""The ``homing`` executable as a user runs it: its own process, the packaged YAML config.

Checks what an in-process test cannot: ``python -m anglenav_ros homing --ros-args
--params-file config/homing.yaml`` starts, keeps snapshots under ROS home by default, and
on Ctrl-C (SIGINT) or SIGTERM leaves the base with a zero command and exits cleanly.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from homing_harness import GOALS, Harness, bearings_from, is_zero

from anglenav_ros.nodes.homing_node import PARAMETERS
from anglenav_ros.nodes.route_services import ROUTE_PARAMETERS

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).resolve().parents[2] / "config" / "homing.yaml"


def _flatten(params: dict, prefix: str = "") -> dict:
    flat = {}
    for key, value in params.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def test_packaged_config_is_the_code_defaults() -> None:
    """One set of defaults: config/homing.yaml lists exactly what the code holds."""
    doc = yaml.safe_load(CONFIG.read_text())
    params = _flatten(doc["/homing"]["ros__parameters"])
    defaults = {name: spec[0] for name, spec in {**PARAMETERS, **ROUTE_PARAMETERS}.items()}
    assert set(params) == set(defaults)
    for name, value in params.items():
        default = defaults[name]
        if isinstance(default, float):
            assert math.isclose(value, default), name
        else:
            assert value == default, name
    assert params["base_max_linear"] == 0.30 and params["base_max_angular"] == 0.1
    assert math.isclose(params["goal_tolerance"], math.radians(0.03))
    assert params["k_linear"] == 3.0


def _start(ros_env: dict[str, str], tmp_path: Path, *extra: str) -> subprocess.Popen:
    env = dict(ros_env)
    env["ROS_HOME"] = str(tmp_path / "ros_home")
    return subprocess.Popen(
        [sys.executable, "-m", "anglenav_ros", "homing", "--ros-args",
         "--params-file", str(CONFIG),
         "-p", "stamped:=true", *extra],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_process_homes_and_stops_the_base_on_signal(ros_context, ros_env, tmp_path: Path,
                                                    sig: int) -> None:
    process = _start(ros_env, tmp_path)
    h = None
    try:
        h = Harness(ros_context, {"stamped": True}, external=True)
        # Best-effort bearings can be lost while the two processes still discover each
        # other on a loaded machine: keep streaming until the node has had its window.
        for _ in range(10):
            h.stream(bearings_from(*GOALS["C"], 0.0), 0.4)
            captured = h.call("capture_snapshot")
            if captured.success or "no bearings received" not in captured.message:
                break
        assert captured.success, captured.message
        stored = tmp_path / "ros_home" / "anglenav_ros" / "snapshots" / "snapshot.yaml"
        assert stored.is_file() and str(stored) in captured.message
        assert h.call("start_homing").success
        h.stream(bearings_from(9.0, 6.0, 0.0), 1.0)
        assert not is_zero(h.rx.cmd[-1][1]), "the node should be driving"
        t = time.monotonic()
        process.send_signal(sig)
        assert process.wait(timeout=10) == 0
        h.wait_for(lambda: bool(h.cmds_since(t)), 2.0, "a command after the signal")
        assert is_zero(h.rx.cmd[-1][1]), "the last command must be a zero Twist"
    finally:
        if h is not None:
            h.close()
        if process.poll() is None:
            process.kill()
        output = process.communicate(timeout=10)[0]
    assert "homing ready" in output and "Traceback" not in output, output


def test_bad_parameter_file_value_is_refused_at_start(ros_env, tmp_path: Path) -> None:
    process = _start(ros_env, tmp_path, "-p", "snapshot_name:=../escape")
    output = process.communicate(timeout=30)[0]
    assert process.returncode == 2, output
    assert "invalid parameters: snapshot name '../escape'" in output, output
    assert not os.path.exists(tmp_path / "escape.yaml")


LAUNCH_FILES = ("homing.launch.py", "tracker_homing.launch.py", "sim_homing.launch.py")


@pytest.mark.parametrize("name", LAUNCH_FILES)
def test_launch_files_name_real_executables_and_configs(name: str) -> None:
    """Without a ROS install to run them: every executable and config they name exists."""
    import ast

    from anglenav_ros.tools import TOOLS

    root = CONFIG.parent.parent
    tree = ast.parse((root / "launch" / name).read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
    executables = [k.value.value for c in calls for k in c.keywords
                   if k.arg == "executable" and isinstance(k.value, ast.Constant)]
    assert executables and set(executables) <= set(TOOLS)
    assert "homing" in executables
    configs = [c.args[0].elts[-1].value for c in calls
               if getattr(c.func, "id", "") == "PathJoinSubstitution"]
    assert configs and all((root / "config" / c).is_file() for c in configs)
    functions = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert functions == ["generate_launch_description"]


@pytest.mark.parametrize("name", LAUNCH_FILES)
def test_launch_files_build_a_description(name: str) -> None:
    pytest.importorskip("launch_ros", reason="launch_ros is part of a ROS 2 install")
    import runpy

    root = CONFIG.parent.parent
    module = runpy.run_path(str(root / "launch" / name))
    description = module["generate_launch_description"]()
    assert description.entities


def test_help_lists_interfaces_and_parameters(ros_env) -> None:
    result = subprocess.run([sys.executable, "-m", "anglenav_ros", "homing", "--help"],
                            env=ros_env, capture_output=True, text=True, timeout=30)
    assert result.returncode == 0
    for word in ("capture_snapshot", "start_homing", "cancel_homing", "homing_state",
                 "max_linear", "cmd_vel:=/b21/cmd_vel"):
        assert word in result.stdout


def test_hostile_peer_against_the_executable(ros_context, ros_env, tmp_path: Path) -> None:
    """What a careless or hostile peer tries against the running ``homing`` executable."""
    from homing_harness import twist_of

    snapshots = tmp_path / "snapshots"
    snapshots.mkdir()
    os.mkfifo(snapshots / "fifo.yaml")
    (snapshots / "zero.yaml").symlink_to("/dev/zero")
    env = dict(ros_env)
    env["ROS_HOME"] = str(tmp_path / "ros_home")
    process = subprocess.Popen(
        [sys.executable, "-m", "anglenav_ros", "homing", "--ros-args",
         "-p", f"snapshot_dir:={snapshots}"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    h = None
    try:
        h = Harness(ros_context, {}, external=True)
        for _ in range(10):
            h.stream(bearings_from(*GOALS["A"], 0.0), 0.4)
            if h.call("capture_snapshot").success:
                break
        for goal, refusal in (("fifo", "not a regular file"), ("zero", "symbolic link")):
            assert h.set_parameters(goal=goal)[0].successful
            t = time.monotonic()
            response = h.call("start_homing")
            assert time.monotonic() - t < 1.0
            assert not response.success and refusal in response.message
        for values, reason in (({"goal": "/etc/passwd"}, "never a path"),
                               ({"snapshot_dir": "/tmp"}, "read-only"),
                               ({"base_max_linear": 5.0}, "read-only"),
                               ({"use_sim_time": True}, "fixed at start-up")):
            result = h.set_parameters(**values)[0]
            assert not result.successful and reason in result.reason, values
        raised = h.set_parameters(max_linear=5.0, max_angular=3.0, max_linear_accel=50.0,
                                  max_angular_accel=100.0, k_linear=100.0, k_angular=100.0)
        assert all(r.successful for r in raised)
        assert h.set_parameters(goal="snapshot")[0].successful
        assert h.call("start_homing").success
        t = time.monotonic()
        h.stream(bearings_from(9.0, 2.0, 2.3), 3.0)  # roughly facing M: turns and drives
        commands = [twist_of(c) for c in h.cmds_since(t)]
        assert commands and max(abs(c.angular.z) for c in commands) == pytest.approx(0.1)
        assert max(abs(c.linear.x) for c in commands) > 0.05
        assert all(abs(c.linear.x) <= 0.30 and abs(c.angular.z) <= 0.1 for c in commands)
    finally:
        if h is not None:
            h.close()
        process.send_signal(signal.SIGINT)
        output = process.communicate(timeout=10)[0]
    assert process.returncode == 0 and "Traceback" not in output, output
