"""Kinematics: B21R speed and acceleration limits, exact arcs, slip, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.command_shaping import BaseLimits
from anglenav_ros.sim.kinematics import Pose2D, UnicycleBase, integrate


def test_speed_limits_of_the_b21r() -> None:
    base = UnicycleBase(BaseLimits(), seed=0)
    for _ in range(200):
        base.step(5.0, -3.0, 0.05)
        assert abs(base.velocity.vx) <= 0.30 + 1e-12
        assert abs(base.velocity.wz) <= 0.1 + 1e-12
    assert base.velocity.vx == pytest.approx(0.30)
    assert base.velocity.wz == pytest.approx(-0.1)


def test_acceleration_limits() -> None:
    limits = BaseLimits(max_linear=0.3, max_angular=0.1, max_linear_accel=0.2,
                        max_angular_accel=0.05)
    base = UnicycleBase(limits)
    speeds, turns = [], []
    for _ in range(40):
        base.step(0.3, 0.1, 0.1)
        speeds.append(base.velocity.vx)
        turns.append(base.velocity.wz)
    assert np.all(np.diff([0.0, *speeds]) <= 0.2 * 0.1 + 1e-12)
    assert np.all(np.diff([0.0, *turns]) <= 0.05 * 0.1 + 1e-12)
    assert speeds[0] == pytest.approx(0.02) and speeds[-1] == pytest.approx(0.3)
    base.step(-0.3, 0.0, 0.1)  # reversing is rate limited too
    assert base.velocity.vx == pytest.approx(0.28)


def test_unicycle_cannot_move_sideways_but_holonomic_can() -> None:
    base = UnicycleBase(x=1.0, y=1.0)
    for _ in range(50):
        base.step(0.0, 0.0, 0.1, vy=0.3)
    assert base.pose.y == pytest.approx(1.0)
    holo = UnicycleBase(x=1.0, y=1.0, holonomic=True)
    for _ in range(50):
        holo.step(0.3, 0.0, 0.1, vy=0.3)
    assert math.hypot(holo.velocity.vx, holo.velocity.vy) <= 0.3 + 1e-12
    assert holo.pose.y > 1.5 and holo.pose.x > 1.5


def test_exact_arc_closes_a_circle() -> None:
    pose = Pose2D(0.0, 0.0, 0.0)
    for _ in range(100):
        pose = integrate(pose, 0.3, 0.0, 0.1, 2 * math.pi / 0.1 / 100)
    assert (pose.x, pose.y) == pytest.approx((0.0, 0.0), abs=1e-9)
    half = integrate(Pose2D(0.0, 0.0, 0.0), 0.3, 0.0, 0.1, math.pi / 0.1)
    assert (half.x, half.y) == pytest.approx((0.0, 6.0), abs=1e-9)  # radius v / w = 3 m
    assert abs(half.yaw) == pytest.approx(math.pi)


def test_non_finite_command_is_a_ramped_stop() -> None:
    base = UnicycleBase()
    for _ in range(30):
        base.step(0.3, 0.0, 0.1)
    base.step(float("nan"), 0.0, 0.1)
    assert 0.0 < base.velocity.vx < 0.3 and math.isfinite(base.pose.x)
    with pytest.raises(ValueError, match="dt"):
        base.step(0.1, 0.0, 0.0)


def test_slip_makes_odometry_drift_deterministically() -> None:
    def run(seed: int) -> tuple[Pose2D, Pose2D]:
        base = UnicycleBase(seed=seed, slip=0.05, odom_noise=0.01)
        for _ in range(300):
            base.step(0.3, 0.05, 0.1)
        return base.pose, base.odom_pose

    a, b, c = run(1), run(1), run(2)
    assert a == b and a != c
    true, odom = a
    assert math.hypot(true.x - odom.x, true.y - odom.y) > 1e-3
    clean = UnicycleBase()
    for _ in range(300):
        clean.step(0.3, 0.05, 0.1)
    assert clean.pose == clean.odom_pose


def test_teleport_and_bad_settings() -> None:
    base = UnicycleBase()
    base.step(0.3, 0.1, 0.5)
    base.teleport(3.0, 4.0, 7.0)
    assert base.pose.x == 3.0 and base.velocity.vx == 0.0
    assert -math.pi < base.pose.yaw <= math.pi
    assert base.distance == 0.0
    with pytest.raises(ConfigError, match="slip"):
        UnicycleBase(slip=-0.1)
    with pytest.raises(ValueError, match="x"):
        base.teleport(float("inf"), 0.0, 0.0)
