"""Exceptions raised by anglenav_ros; every message names the value or file at fault."""

from __future__ import annotations

__all__ = [
    "AnglenavError",
    "BagError",
    "ConfigError",
    "ImageError",
    "RouteError",
    "RouteFileError",
    "SnapshotError",
    "SnapshotFileError",
    "TrackerError",
]


class AnglenavError(Exception):
    """Base class of every error this package raises on purpose."""


class SnapshotError(AnglenavError, ValueError):
    """A snapshot (landmark ids + bearings) is invalid or incompatible with another."""


class SnapshotFileError(AnglenavError, OSError):
    """A stored snapshot file is missing, corrupt, truncated or of another version."""


class ConfigError(AnglenavError, ValueError):
    """A configuration file or parameter value is invalid."""


class TrackerError(AnglenavError, ValueError):
    """The tracker cannot process its input (beyond a single bad frame)."""


class ImageError(AnglenavError, ValueError):
    """An image is malformed: wrong shape, encoding, size or corrupt compression."""


class BagError(AnglenavError, OSError):
    """A rosbag2 directory or MCAP file is missing, corrupt or truncated."""


class RouteError(AnglenavError, ValueError):
    """A route (milestones and legs) is invalid, or teaching/repeating it cannot go on."""


class RouteFileError(AnglenavError, OSError):
    """A stored route file is missing, corrupt, truncated or of another version."""
