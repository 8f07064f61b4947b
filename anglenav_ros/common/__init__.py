"""Leaf utilities every layer may use: errors, share paths, YAML files, progress lines."""

from __future__ import annotations

from anglenav_ros.common.config_files import (
    read_yaml,
)
from anglenav_ros.common.errors import (
    AnglenavError,
    BagError,
    ConfigError,
    ImageError,
    RouteError,
    RouteFileError,
    SnapshotError,
    SnapshotFileError,
    TrackerError,
)
from anglenav_ros.common.progress import (
    Progress,
)
from anglenav_ros.common.share_paths import (
    PACKAGE_NAME,
    ros_home,
    share_dir,
    share_path,
)

__all__ = [
    "AnglenavError",
    "BagError",
    "ConfigError",
    "ImageError",
    "PACKAGE_NAME",
    "Progress",
    "RouteError",
    "RouteFileError",
    "SnapshotError",
    "SnapshotFileError",
    "TrackerError",
    "read_yaml",
    "ros_home",
    "share_dir",
    "share_path",
]
