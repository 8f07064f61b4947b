"""Shared helpers of the tracker tests: configs and synthetic bar scenes with ground truth."""

from __future__ import annotations

import math

import numpy as np

from anglenav_ros.vision.camera import CylindricalCamera
from anglenav_ros.vision.colour import learn_colour_model
from anglenav_ros.vision.synthetic_panorama import (
    LAB_BGR,
    Bar,
    Effects,
    bar_for_cylinder,
    render_bars,
)
from anglenav_ros.vision.tracker import TrackerConfig

CAMERA = CylindricalCamera(1024, 256)


def lab_config(camera: object = CAMERA) -> TrackerConfig:
    """Tracker config with colour models learned from the lab colours' pure pixels."""
    rng = np.random.default_rng(5)
    models = []
    for ident, bgr in LAB_BGR.items():
        shade = rng.uniform(0.6, 1.0, (200, 1))
        pixels = np.clip(np.asarray(bgr, float) * shade + rng.normal(0, 2, (200, 3)), 0, 255)
        models.append(learn_colour_model(ident, pixels))
    return TrackerConfig(tuple(LAB_BGR), tuple(models), camera)  # type: ignore[arg-type]


def landmark_bars(bearings: dict[str, float], distances: dict[str, float],
                  camera: CylindricalCamera = CAMERA) -> list[Bar]:
    """The lab cylinders as bars at the given bearings (rad) and distances (m)."""
    return [bar_for_cylinder(i, LAB_BGR[i], distances[i], bearings[i], 0.15, 1.5, 1.0, camera)
            for i in bearings]


def approach_frames(frames: int, start: float, end: float, sweep: float | None = None,
                    rate: float = 0.004) -> list[list[Bar]]:
    """Bars of a robot driving at L2 (``start`` to ``end`` m), turning ``rate`` rad/frame.

    L2's apparent width changes by ``start / end``.  With ``sweep`` (rad/frame, either
    sign), a person nearer than L2 walks across it, over it at mid-sequence.
    """
    out = []
    for k in range(frames):
        distance = start + (end - start) * k / (frames - 1)
        b2 = -0.4 + rate * k
        bars = landmark_bars({"L1": 0.8 + rate * k, "L2": b2, "L3": 2.5},
                             {"L1": 4.0, "L2": distance, "L3": 3.0})
        if sweep is not None:
            bars.append(Bar("person", b2 + (k - frames // 2) * sweep, 0.12, 0, CAMERA.height,
                            (60, 80, 110), depth=1.5, shading=0.2))
        out.append(bars)
    return out


def angle_error(a: float, b: float) -> float:
    """Absolute angular difference (rad)."""
    return abs(math.remainder(a - b, 2 * math.pi))


__all__ = ["CAMERA", "Bar", "Effects", "angle_error", "approach_frames", "landmark_bars",
           "lab_config", "render_bars"]
