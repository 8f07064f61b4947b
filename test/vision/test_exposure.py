"""Exposure normalisation: a frame brought to the calibration frame's median brightness."""

from __future__ import annotations

import numpy as np

from anglenav_ros.vision.colour import chromaticity
from anglenav_ros.vision.exposure import (
    MAX_GAIN,
    exposure_gain,
    median_brightness,
    normalise_exposure,
)


def _panorama(scale: float, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    base = rng.integers(20, 120, size=(64, 256, 3)).astype(float)
    return np.clip(base * scale, 0, 255).astype(np.uint8)


def test_median_brightness_is_the_brightest_channels_median() -> None:
    panorama = _panorama(1.0)
    exact = float(np.median(panorama[::4, ::4].max(axis=-1)))
    assert abs(median_brightness(panorama) - exact) <= 0.5


def test_a_darker_frame_is_brought_to_the_reference_and_keeps_its_colours() -> None:
    bright, dark = _panorama(1.0), _panorama(0.5)
    reference = median_brightness(bright)
    out = normalise_exposure(dark, reference)
    assert abs(median_brightness(out) - reference) <= 2.0
    lit = dark.max(axis=-1) > 30  # quantisation aside, chromaticity is unchanged
    assert np.abs(chromaticity(out[lit]) - chromaticity(dark[lit])).max() < 0.02


def test_off_and_unchanged_frames_are_passed_through() -> None:
    panorama = _panorama(1.0)
    assert normalise_exposure(panorama, 0.0) is panorama
    assert normalise_exposure(panorama, median_brightness(panorama)) is panorama


def test_the_gain_is_bounded() -> None:
    black = np.zeros((8, 8, 3), np.uint8)
    assert exposure_gain(black, 200.0) == MAX_GAIN
    assert exposure_gain(np.full((8, 8, 3), 250, np.uint8), 10.0) == 1.0 / MAX_GAIN
