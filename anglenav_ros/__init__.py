"""Angle-based homing for panoramic-camera robots (Bekris, Argyros, Kavraki).

Layers, lowest first; each imports only the ones before it:

- :mod:`anglenav_ros.common`: errors, share paths, YAML files, progress lines.
- :mod:`anglenav_ros.nav`: the navigation core (numpy only).
- :mod:`anglenav_ros.vision`: cameras and the landmark tracker (numpy, OpenCV).
- :mod:`anglenav_ros.sim`: the simulated scene, renderer and experiment.
- :mod:`anglenav_ros.bagio`, :mod:`anglenav_ros.nodes`, :mod:`anglenav_ros.cli`,
  :mod:`anglenav_ros.benchmarks`: the only ones that touch rclpy or messages.

Importing the package itself imports nothing heavy.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
