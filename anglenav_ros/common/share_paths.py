"""Locate the package's installed data (config/, launch/, bags/) and ROS home."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["PACKAGE_NAME", "ros_home", "share_dir", "share_path"]

PACKAGE_NAME = "anglenav_ros"


def share_dir() -> Path:
    """Return the package's share directory.

    The ament index is asked first (a colcon or Jazzy install); a source checkout
    or plain venv falls back to the repository root next to this package.
    """
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError:  # no ament index at all: source checkout without ROS
        pass
    else:
        try:
            return Path(get_package_share_directory(PACKAGE_NAME))
        except (PackageNotFoundError, LookupError, ValueError, OSError):
            # Not installed, or no AMENT_PREFIX_PATH at all (ament_index raises
            # OSError then): fall back to the checkout.
            pass
    return Path(__file__).resolve().parents[2]


def share_path(relative: str) -> Path:
    """Return ``share_dir() / relative``, e.g. ``share_path("config/lab.yaml")``."""
    return share_dir() / relative


def ros_home() -> Path:
    """Return ``$ROS_HOME``, or ``~/.ros`` as ROS 2 does when it is unset."""
    home = os.environ.get("ROS_HOME")
    return Path(home).expanduser() if home else Path.home() / ".ros"
