"""Angle-based homing for panoramic-camera robots (Bekris, Argyros, Kavraki).

The package is split into a ROS-free core (snapshots, control laws, the hybrid
automaton, tracking, simulation, reachability) and thin rclpy nodes in
:mod:`anglenav_ros.nodes`.  Importing the package imports nothing heavy.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
