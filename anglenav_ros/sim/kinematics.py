"""Simulated base kinematics: a B21R-style unicycle (optionally holonomic) with limits.

The paper's robot (Sec. V) moves at most 0.30 m/s and 0.1 rad/s.  Commands are clipped
to those limits and to the acceleration limits, then integrated exactly along a circular
arc.  Optional wheel slip scales the achieved velocities by a random factor each step,
so the true pose drifts from what the wheels report (:attr:`UnicycleBase.odom_pose`,
which also gets odometry noise).  Seeded: equal seeds give equal runs.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import wrap_to_pi

__all__ = ["BaseVelocity", "LimitsLike", "Pose2D", "UnicycleBase", "integrate"]


class LimitsLike(Protocol):
    """Anything with the fields of :class:`anglenav_ros.nav.command_shaping.BaseLimits`."""

    @property
    def max_linear(self) -> float: ...  # noqa: D102
    @property
    def max_angular(self) -> float: ...  # noqa: D102
    @property
    def max_linear_accel(self) -> float: ...  # noqa: D102
    @property
    def max_angular_accel(self) -> float: ...  # noqa: D102


class Pose2D(NamedTuple):
    """Planar pose: x, y (m) in the world frame, yaw (rad, (-pi, pi]) CCW from +x."""

    x: float
    y: float
    yaw: float


class BaseVelocity(NamedTuple):
    """Velocity in the robot frame: vx forward, vy left (m/s), wz CCW (rad/s)."""

    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0


def integrate(pose: Pose2D, vx: float, vy: float, wz: float, dt: float) -> Pose2D:
    """Return the pose after moving ``dt`` s at constant robot-frame velocity (exact arc)."""
    x, y, yaw = pose
    if abs(wz) < 1e-9:
        c, s = math.cos(yaw), math.sin(yaw)
        return Pose2D(x + (vx * c - vy * s) * dt, y + (vx * s + vy * c) * dt, wrap_to_pi(yaw))
    yaw1 = yaw + wz * dt
    s0, c0, s1, c1 = math.sin(yaw), math.cos(yaw), math.sin(yaw1), math.cos(yaw1)
    # integral of R(yaw(t)) [vx, vy] dt with yaw(t) = yaw + wz t
    dx = (vx * (s1 - s0) + vy * (c1 - c0)) / wz
    dy = (-vx * (c1 - c0) + vy * (s1 - s0)) / wz
    return Pose2D(x + dx, y + dy, wrap_to_pi(yaw1))


def _default_limits() -> LimitsLike:
    from anglenav_ros.nav.command_shaping import BaseLimits

    return BaseLimits()


class UnicycleBase:
    """A differential-drive (unicycle) base with speed and acceleration limits.

    Parameters
    ----------
    limits : speed/acceleration limits (default: ``base.BaseLimits()``, the B21R's).
    x, y, yaw : initial pose (m, m, rad).
    seed : seeds slip and odometry noise.
    slip : relative standard deviation of the achieved speeds (0.02 = 2 % wheel slip).
    odom_noise : relative standard deviation of the speeds the odometry integrates.
    holonomic : accept a lateral velocity ``vy`` (bounded with vx by ``max_linear``).
    """

    def __init__(self, limits: LimitsLike | None = None, x: float = 0.0, y: float = 0.0,
                 yaw: float = 0.0, seed: int | None = None, slip: float = 0.0,
                 odom_noise: float = 0.0, holonomic: bool = False) -> None:
        self.limits = _default_limits() if limits is None else limits
        for name, value in (("slip", slip), ("odom_noise", odom_noise)):
            if not (math.isfinite(value) and 0.0 <= value < 1.0):
                raise ConfigError(f"UnicycleBase.{name}: must be in [0, 1), got {value!r}")
        self.slip = float(slip)
        self.odom_noise = float(odom_noise)
        self.holonomic = bool(holonomic)
        self._rng = np.random.default_rng(seed)
        self.teleport(x, y, yaw)

    def teleport(self, x: float, y: float, yaw: float) -> None:
        """Put the base at (x, y, yaw) at rest; odometry restarts there too."""
        for name, value in (("x", x), ("y", y), ("yaw", yaw)):
            if not math.isfinite(value):
                raise ValueError(f"teleport: {name} must be finite, got {value!r}")
        self.pose = Pose2D(float(x), float(y), wrap_to_pi(float(yaw)))
        self.odom_pose = self.pose
        self.velocity = BaseVelocity()
        self.distance = 0.0

    def limit(self, vx: float, vy: float, wz: float, dt: float) -> BaseVelocity:
        """Return the velocity the base achieves for a command: speed and accel limits.

        A non-finite command is treated as a stop request (ramped down, never passed on).
        """
        lim = self.limits
        if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(wz)):
            vx = vy = wz = 0.0
        if not self.holonomic:
            vy = 0.0
        speed = math.hypot(vx, vy)
        if speed > lim.max_linear:
            vx, vy = vx * lim.max_linear / speed, vy * lim.max_linear / speed
        wz = min(max(wz, -lim.max_angular), lim.max_angular)
        prev = self.velocity
        dv = lim.max_linear_accel * dt
        dw = lim.max_angular_accel * dt
        ax, ay = vx - prev.vx, vy - prev.vy
        change = math.hypot(ax, ay)
        if change > dv:
            ax, ay = ax * dv / change, ay * dv / change
        wz = prev.wz + min(max(wz - prev.wz, -dw), dw)
        return BaseVelocity(prev.vx + ax, prev.vy + ay, wz)

    def step(self, vx: float, wz: float, dt: float, vy: float = 0.0) -> Pose2D:
        """Apply the command (vx, [vy,] wz) for ``dt`` s; return the new true pose."""
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"step: dt must be finite and > 0 s, got {dt!r}")
        achieved = self.limit(float(vx), float(vy), float(wz), dt)
        self.velocity = achieved
        true_v = achieved
        if self.slip > 0.0:
            k = 1.0 + self.slip * self._rng.standard_normal(2)
            true_v = BaseVelocity(achieved.vx * k[0], achieved.vy * k[0], achieved.wz * k[1])
        before = self.pose
        self.pose = integrate(before, true_v.vx, true_v.vy, true_v.wz, dt)
        self.distance += math.hypot(self.pose.x - before.x, self.pose.y - before.y)
        odom_v = achieved
        if self.odom_noise > 0.0:
            k = 1.0 + self.odom_noise * self._rng.standard_normal(2)
            odom_v = BaseVelocity(achieved.vx * k[0], achieved.vy * k[0], achieved.wz * k[1])
        self.odom_pose = integrate(self.odom_pose, odom_v.vx, odom_v.vy, odom_v.wz, dt)
        return self.pose
