"""Exposure normalisation: each frame brought to the calibration frame's brightness.

A camera's auto exposure and the room's light change how bright a landmark looks from
frame to frame (the same goal 1.5-2 times darker), while the colour models' brightness
floors are learned on one frame.  With ``detection.reference_brightness`` set (by
``calibrate``: the median brightest-channel value of the calibration frame's panorama),
each panorama is scaled by one gain, ``reference / median`` of its own pixels, before
it is classified: a common factor on B, G and R leaves the rg-chromaticity alone, so
the colour lookup table stays valid, and the scaling is one 256-entry ``cv2.LUT`` pass
over the panorama.  ROS-free.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["MAX_GAIN", "exposure_gain", "median_brightness", "normalise_exposure"]

#: Largest gain either way (a frame much darker or brighter is left at this).
MAX_GAIN = 4.0
#: Gains this close to 1 are not applied.
_SAME = 0.01


def median_brightness(panorama: np.ndarray, step: int = 4) -> float:
    """Median brightest channel (0-255) over every ``step``-th row and column (uint8 BGR)."""
    sample = panorama[::step, ::step]
    brightest = np.maximum(np.maximum(sample[..., 0], sample[..., 1]), sample[..., 2])
    counts = np.cumsum(np.bincount(brightest.ravel(), minlength=256))
    return float(np.searchsorted(counts, (int(counts[-1]) + 1) // 2))


def exposure_gain(panorama: np.ndarray, reference: float) -> float:
    """The gain bringing the panorama's median brightness to ``reference`` (clipped)."""
    median = max(median_brightness(panorama), 1.0)
    return float(min(MAX_GAIN, max(1.0 / MAX_GAIN, reference / median)))


def normalise_exposure(panorama: np.ndarray, reference: float) -> np.ndarray:
    """The panorama scaled to ``reference`` median brightness; itself when 0 or near."""
    if reference <= 0.0:
        return panorama
    gain = exposure_gain(panorama, reference)
    if abs(gain - 1.0) < _SAME:
        return panorama
    table = np.clip(np.arange(256, dtype=float) * gain + 0.5, 0, 255).astype(np.uint8)
    return cv2.LUT(panorama, table)
