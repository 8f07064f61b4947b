"""Angle intervals and separations (Sec. II-A): both interval ends, wrap-around."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from anglenav_ros.nav.angles import (
    TWO_PI,
    ccw_separation,
    cyclic_separations,
    largest_gap,
    smallest_angle,
    wrap_to_2pi,
    wrap_to_pi,
)


@pytest.mark.parametrize(("angle", "expected"), [
    (np.pi, np.pi), (-np.pi, np.pi), (0.0, 0.0), (3 * np.pi, np.pi), (-3 * np.pi, np.pi),
    (np.pi + 1e-9, -np.pi + 1e-9), (-np.pi + 1e-9, -np.pi + 1e-9), (-1e-300, -1e-300),
])
def test_wrap_to_pi_interval_ends(angle: float, expected: float) -> None:
    out = wrap_to_pi(angle)
    assert isinstance(out, float)
    assert -np.pi < out <= np.pi
    assert out == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(("angle", "expected"), [
    (0.0, 0.0), (TWO_PI, 0.0), (-1e-300, 0.0), (-1e-12, TWO_PI - 1e-12), (7.0, 7.0 - TWO_PI),
    (-np.pi, np.pi),
])
def test_wrap_to_2pi_interval_ends(angle: float, expected: float) -> None:
    out = wrap_to_2pi(angle)
    assert 0.0 <= out < TWO_PI
    assert out == pytest.approx(expected, abs=1e-12)


def test_wrap_arrays_keep_shape_and_interval() -> None:
    rng = np.random.default_rng(3)
    a = rng.uniform(-50, 50, (7, 5))
    p = wrap_to_pi(a)
    q = wrap_to_2pi(a)
    assert p.shape == q.shape == a.shape
    assert np.all((p > -np.pi) & (p <= np.pi)) and np.all((q >= 0) & (q < TWO_PI))
    assert_allclose(np.cos(p), np.cos(a), atol=1e-9)
    assert_allclose(np.sin(q), np.sin(a), atol=1e-9)


def test_separation_wraps_around_pi_boundary() -> None:
    # L_i just left of behind (+pi - 0.1), L_j just right of behind (-pi + 0.1): CCW 0.2 rad.
    assert ccw_separation(np.pi - 0.1, -np.pi + 0.1) == pytest.approx(0.2)
    # ... and the other way round is the long way: 2*pi - 0.2.
    assert ccw_separation(-np.pi + 0.1, np.pi - 0.1) == pytest.approx(TWO_PI - 0.2)
    assert ccw_separation(1.0, 1.0) == 0.0


def test_cyclic_separations_sum_to_winding() -> None:
    ccw = cyclic_separations([0.0, 2.0, 4.0])
    assert_allclose(ccw, [2.0, 2.0, TWO_PI - 4.0])
    assert ccw.sum() == pytest.approx(TWO_PI)
    cw = cyclic_separations([0.0, -2.0, -4.0])
    assert cw.sum() == pytest.approx(2 * TWO_PI)


def test_smallest_angle_and_largest_gap() -> None:
    assert smallest_angle(3 * np.pi / 2) == pytest.approx(np.pi / 2)
    assert smallest_angle(0.3) == pytest.approx(0.3)
    assert largest_gap([0.0, 2.0, 4.0]) == pytest.approx(TWO_PI - 4.0)
    assert largest_gap([0.0, 0.1, 0.2]) == pytest.approx(TWO_PI - 0.2)
    assert largest_gap(np.array([[0.0, 2.0, 4.0], [0.0, 0.1, 0.2]])).shape == (2,)


def test_scalar_wrap_agrees_with_the_array_wrap() -> None:
    """wrap_angle (the per-value fast path) and wrap_to_pi give the same (-pi, pi] angle."""
    from anglenav_ros.nav.angles import wrap_angle

    rng = np.random.default_rng(7)
    for a in [-np.pi, np.pi, 3 * np.pi, -3 * np.pi, 0.0, 1e-300, *rng.uniform(-50, 50, 200)]:
        w = wrap_angle(float(a))
        assert -np.pi < w <= np.pi
        assert abs(w - wrap_to_pi(float(a))) < 1e-12
