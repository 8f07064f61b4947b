"""Shared pytest fixtures: DDS kept on loopback, a ROS domain of the run's own."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def ros_domain() -> Iterator[int]:
    """Reserve a ROS_DOMAIN_ID for this test run, keep discovery on localhost, large images.

    ``domain_coordinator`` holds a local port per domain id, so parallel test
    runs on one machine never share a domain.  The environment is set before any
    test starts rclpy, and restored afterwards.
    """
    import domain_coordinator

    from anglenav_ros.common.dds_profile import PROFILE_VARS, apply_large_image_profile

    saved = {key: os.environ.get(key)
             for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", *PROFILE_VARS)}
    with domain_coordinator.domain_id() as domain:
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        # Raw frames exceed rmw_fastrtps's 512 KB shared-memory segment: the packaged
        # profile for this process (read at its first rclpy.init) and every child.
        apply_large_image_profile()
        try:
            yield domain
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value


@pytest.fixture
def ros_env(ros_domain: int) -> dict[str, str]:
    """Environment for subprocesses that start rclpy: same domain, localhost, DDS profile."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(ros_domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    if "anglenav_ros" not in env.get("PYTHONPATH", "") and not _installed():
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(REPO_ROOT), env.get("PYTHONPATH", "")) if p)
    return env


def _installed() -> bool:
    try:
        from ament_index_python.packages import get_package_prefix

        get_package_prefix("anglenav_ros")
    except Exception:  # noqa: BLE001 - any failure means "not in the ament index"
        return False
    return True


@pytest.fixture
def ros_context(ros_domain: int) -> Iterator[object]:
    """An initialised rclpy Context of the test's own, shut down cleanly afterwards."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "ros: test that talks over DDS (rclpy)")
    config.addinivalue_line("markers", "slow: test that takes more than a few seconds")
    for name in ("linter", "flake8", "pep257"):  # the ament linter tests' markers
        config.addinivalue_line("markers", f"{name}: ament {name} test")
