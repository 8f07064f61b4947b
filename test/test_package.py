"""The package as a ROS 2 user meets it: package.xml, colcon build, ros2-run resolution."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from anglenav_ros.tools import TOOLS

REPO = Path(__file__).resolve().parent.parent
CONFIG_FILES = ("config/tracker.yaml", "config/homing.yaml", "config/lab.yaml")


def test_package_xml_parses_without_warnings() -> None:
    from catkin_pkg.package import parse_package

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        package = parse_package(str(REPO / "package.xml"))
    package.validate()
    assert package.name == "anglenav_ros"
    assert package.package_format == 3
    assert package.get_build_type() == "ament_python"
    exec_deps = {dep.name for dep in package.exec_depends}
    for needed in ("rclpy", "sensor_msgs", "geometry_msgs", "std_msgs", "std_srvs",
                   "nav_msgs", "visualization_msgs", "python3-numpy", "python3-opencv",
                   "python3-yaml"):
        assert needed in exec_deps, needed
    assert "python3-pytest" in {dep.name for dep in package.test_depends}


def test_colcon_identifies_an_ament_python_package() -> None:
    from colcon_core.package_identification import get_package_identification_extensions, identify

    descriptor = identify(get_package_identification_extensions(), REPO)
    assert descriptor is not None and descriptor is not False
    assert descriptor.type == "ros.ament_python"
    assert descriptor.name == "anglenav_ros"


def test_registry_and_setup_py_agree() -> None:
    expected = {"tracker", "homing", "sim", "demo", "reachability", "track", "calibrate",
                "experiment", "record", "reindex", "play", "bench"}
    assert set(TOOLS) == expected


@pytest.mark.parametrize("name", sorted(TOOLS))
def test_python_dash_m_help(name: str) -> None:
    result = subprocess.run([sys.executable, "-m", "anglenav_ros", name, "--help"],
                            cwd=REPO, capture_output=True, text=True, timeout=120,
                            env=_env_without_ros_network())
    assert result.returncode == 0, result.stderr
    assert "usage" in result.stdout.lower()


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Build the package with colcon into a temporary prefix, as a workspace build would."""
    colcon = shutil.which("colcon") or str(Path(sys.executable).parent / "colcon")
    if not Path(colcon).exists():
        pytest.fail("colcon is not installed: install .ci/requirements.txt")
    base = tmp_path_factory.mktemp("colcon")
    result = subprocess.run(
        [colcon, "--log-base", str(base / "log"), "build", "--base-paths", str(REPO),
         "--build-base", str(base / "build"), "--install-base", str(base / "install"),
         "--event-handlers", "console_direct-"],
        cwd=base, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    return base / "install"


def test_ros2_run_resolves_every_executable(colcon_install: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """Resolve each tool as ros2run does: package prefix + lib/<package>/<name>."""
    from ament_index_python.packages import get_package_prefix

    monkeypatch.setenv("AMENT_PREFIX_PATH", str(colcon_install / "anglenav_ros"))
    prefix = Path(get_package_prefix("anglenav_ros"))
    for name in sorted(TOOLS):
        executable = prefix / "lib" / "anglenav_ros" / name
        assert executable.is_file() and os.access(executable, os.X_OK), executable
        result = subprocess.run([str(executable), "--help"], capture_output=True, text=True,
                                timeout=120, env=_installed_env(colcon_install),
                                cwd=colcon_install)
        assert result.returncode == 0, f"{name}: {result.stderr}"
        assert "usage" in result.stdout.lower(), name


def test_share_directory_holds_config(colcon_install: Path,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    from ament_index_python.packages import get_package_share_directory

    monkeypatch.setenv("AMENT_PREFIX_PATH", str(colcon_install / "anglenav_ros"))
    share = Path(get_package_share_directory("anglenav_ros"))
    assert (share / "package.xml").is_file()
    for relative in CONFIG_FILES:
        assert (share / relative).is_file(), relative
    assert any((share / "launch").glob("*.launch.py"))


def _installed_env(install: Path) -> dict[str, str]:
    """Return the environment sourcing install/setup.bash gives: the installed copy only."""
    prefix = install / "anglenav_ros"
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    env = _env_without_ros_network()
    env["PYTHONPATH"] = os.pathsep.join(
        [str(site / "site-packages")]
        + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
           if p and Path(p).resolve() != REPO])
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(
        p for p in (str(prefix), os.environ.get("AMENT_PREFIX_PATH", "")) if p)
    return env


def _env_without_ros_network() -> dict[str, str]:
    """Environment for --help runs: loopback only, and an unused domain id."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_DOMAIN_ID", "99")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    return env
