"""Base command shaping: the robot-frame motion vector M of Sec. II-IV -> (v, w) commands.

The control laws (Eq. 1-2, Algorithm 1) give a direction and a magnitude to follow "for
an infinitesimally small interval".  A B21R-style base is a unicycle with the speed limits
of Sec. V (0.30 m/s, 0.1 rad/s), so the shaper turns toward M, drives forward only when
roughly aligned with it, scales the speed with |M| (which is proportional to the
differences in angular separation, so the robot slows down as the error falls) and limits
speed and acceleration.  An optional holonomic mode follows M directly (linear x and y).
Pure Python: no ROS import, used by the homing node and the in-process simulator alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from anglenav_ros.common.errors import ConfigError

__all__ = ["BaseLimits", "CommandShaper", "HardLimitGuard", "ShaperGains", "Velocity",
           "rate_limit"]


def _check_positive(owner: str, name: str, value: float, allow_zero: bool = False) -> float:
    """Return ``value`` as a float, or raise ConfigError naming ``owner.name``."""
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{owner}.{name} must be a number, got {value!r}") from exc
    if not math.isfinite(number) or number < 0.0 or (number == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{owner}.{name} must be finite and {bound}, got {value!r}")
    return number


@dataclass(frozen=True)
class BaseLimits:
    """Speed and acceleration limits of the base (defaults: the paper's B21R, Sec. V).

    Attributes
    ----------
    max_linear : float
        Largest translational speed, m/s (B21R: 0.30).  In holonomic mode it bounds
        the norm of (vx, vy).
    max_angular : float
        Largest rotational speed, rad/s (B21R: 0.1).
    max_linear_accel : float
        Largest change of translational speed per second, m/s^2.
    max_angular_accel : float
        Largest change of rotational speed per second, rad/s^2.
    """

    max_linear: float = 0.30
    max_angular: float = 0.1
    max_linear_accel: float = 0.3
    max_angular_accel: float = 0.3

    def __post_init__(self) -> None:
        for field in fields(self):
            object.__setattr__(self, field.name,
                               _check_positive("BaseLimits", field.name,
                                               getattr(self, field.name)))

    def within(self, hard: BaseLimits) -> BaseLimits:
        """These limits, each lowered to ``hard``'s where it is higher (the limits in force)."""
        return BaseLimits(*(min(getattr(self, f.name), getattr(hard, f.name))
                            for f in fields(self)))


@dataclass(frozen=True)
class ShaperGains:
    """Gains of the command shaper.

    Attributes
    ----------
    k_linear : float
        Forward speed per radian of error, m/s: of the largest |Delta theta| when the
        caller gives it, else of |M| (in radians: a sum of Delta theta, Eq. 1-2).
    k_angular : float
        Rotational speed per radian of heading error between the robot's +x and M, 1/s.
    align_angle : float
        Heading error (rad, in (0, pi/2]) beyond which the base only turns in place;
        under it the forward speed grows smoothly to full as the error reaches zero.
    min_motion : float
        |M| under which the shaper commands zero (no heading is defined), rad.
    """

    k_linear: float = 1.0
    k_angular: float = 1.0
    align_angle: float = 0.35
    min_motion: float = 1e-6

    def __post_init__(self) -> None:
        for name in ("k_linear", "k_angular", "align_angle"):
            object.__setattr__(self, name,
                               _check_positive("ShaperGains", name, getattr(self, name)))
        object.__setattr__(self, "min_motion",
                           _check_positive("ShaperGains", "min_motion", self.min_motion,
                                           allow_zero=True))
        if self.align_angle > math.pi / 2:
            raise ConfigError(
                f"ShaperGains.align_angle must be <= pi/2 rad, got {self.align_angle!r}")


class Velocity(NamedTuple):
    """A base command in the robot frame: vx forward, vy left (m/s), wz CCW (rad/s)."""

    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0

    @property
    def is_zero(self) -> bool:
        """True when every component is exactly zero."""
        return self.vx == 0.0 and self.vy == 0.0 and self.wz == 0.0


ZERO = Velocity(0.0, 0.0, 0.0)


def rate_limit(target: float, previous: float, max_step: float) -> float:
    """Move from ``previous`` toward ``target`` by at most ``max_step`` (>= 0)."""
    return previous + min(max(target - previous, -max_step), max_step)


def _check_dt(dt: float) -> float:
    try:
        value = float(dt)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"dt must be a number of seconds, got {dt!r}") from exc
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"dt must be finite and > 0 s, got {dt!r}")
    return value


class CommandShaper:
    """Turn motion vectors M (robot frame) into limited base commands, one period at a time.

    Unicycle mode: heading error ``phi = atan2(My, Mx)``; ``wz = k_angular * phi``;
    ``vx = min(k_linear * e, max_linear) * a(phi)`` with ``e`` the largest |Delta theta|
    when the caller gives it (else |M|), where ``a`` falls smoothly from 1 at
    ``phi = 0`` to 0 at ``|phi| = align_angle`` (no forward motion beyond it).  Holonomic
    mode: ``(vx, vy) = min(k_linear * e, max_linear) * M / |M|``, ``wz = 0``.  Every
    output is then acceleration-limited against the previous one and clipped to the
    speed limits, so it is always finite and within limits, even when the limits were
    just lowered.  A non-finite or tiny M commands a (ramped) stop.
    """

    def __init__(self, limits: BaseLimits | None = None, gains: ShaperGains | None = None,
                 holonomic: bool = False) -> None:
        self.limits = limits if limits is not None else BaseLimits()
        self.gains = gains if gains is not None else ShaperGains()
        self.holonomic = bool(holonomic)
        self._last = ZERO

    @property
    def last(self) -> Velocity:
        """The last command returned (zero after construction or reset)."""
        return self._last

    def reset(self) -> None:
        """Forget the previous command: the next step accelerates from rest."""
        self._last = ZERO

    def target(self, motion: ArrayLike, error: float | None = None) -> Velocity:
        """Return the speed-limited (not acceleration-limited) command for ``motion``.

        ``error`` is the largest |Delta theta_ij| (rad).  When given, the speed follows
        it and M only sets the direction: the complementary law's components nearly
        cancel (Algorithm 1), so |M| can be orders of magnitude under the error.
        Without it the speed follows |M| (the basic law's |M| is of the error's order).
        A non-finite or negative ``error`` commands zero.
        """
        m = np.asarray(motion, dtype=float).reshape(-1)
        if m.shape != (2,) or not np.all(np.isfinite(m)):
            return ZERO
        mx, my = float(m[0]), float(m[1])
        norm = math.hypot(mx, my)
        if not math.isfinite(norm) or norm <= self.gains.min_motion:
            return ZERO
        if error is None:
            size = norm
        else:
            try:
                size = float(error)
            except (TypeError, ValueError):
                return ZERO
            if not math.isfinite(size) or size < 0.0:
                return ZERO
        speed = min(self.gains.k_linear * size, self.limits.max_linear)
        if self.holonomic:
            # M / |M| first: speed * M overflows for |M| near the float maximum
            return Velocity(speed * (mx / norm), speed * (my / norm), 0.0)
        heading = math.atan2(my, mx)
        wz = self.gains.k_angular * heading
        align = self.gains.align_angle
        if abs(heading) >= align:
            factor = 0.0
        else:
            factor = (math.cos(heading) - math.cos(align)) / (1.0 - math.cos(align))
        return Velocity(speed * factor, 0.0, wz)

    def step(self, motion: ArrayLike, dt: float, error: float | None = None) -> Velocity:
        """Return the command for one period of ``dt`` seconds toward ``motion`` (robot frame).

        ``error`` (optional): the largest |Delta theta_ij| in rad, which then sets the
        speed (see :meth:`target`).

        Raises
        ------
        ValueError
            If ``dt`` is not a finite positive number of seconds.
        """
        return self._advance(self.target(motion, error), _check_dt(dt))

    def stop(self, dt: float) -> Velocity:
        """Return the next command of a stop ramped down at the acceleration limits."""
        return self._advance(ZERO, _check_dt(dt))

    def _advance(self, target: Velocity, dt: float) -> Velocity:
        lim = self.limits
        last = self._last
        linear_step = lim.max_linear_accel * dt
        if self.holonomic:
            dvx, dvy = target.vx - last.vx, target.vy - last.vy
            change = math.hypot(dvx, dvy)
            scale = 1.0 if change <= linear_step else linear_step / change
            vx, vy = last.vx + dvx * scale, last.vy + dvy * scale
        else:
            vx, vy = rate_limit(target.vx, last.vx, linear_step), 0.0
        wz = rate_limit(target.wz, last.wz, lim.max_angular_accel * dt)
        command = self._clip(Velocity(vx, vy, wz))
        self._last = command
        return command

    def _clip(self, command: Velocity) -> Velocity:
        lim = self.limits
        vx, vy, wz = (c if math.isfinite(c) else 0.0 for c in command)
        speed = math.hypot(vx, vy)
        if speed > lim.max_linear:
            # The factor below 1 keeps rounding from landing one ulp over the limit.
            scale = lim.max_linear / speed * (1.0 - 1e-12)
            vx, vy = vx * scale, vy * scale
        wz = min(max(wz, -lim.max_angular), lim.max_angular)
        return Velocity(float(vx), float(vy), float(wz))


class HardLimitGuard:
    """The last check before a command leaves: the base's hard limits, whatever came before.

    :meth:`clamp` returns the command with its speeds clipped to ``hard`` and every
    change away from rest limited by the hard accelerations over the time since the
    previous command (at most ``max_dt``); slowing down toward zero along the same
    direction, and a zero command, always pass at once, so a stop is never delayed.
    Non-finite components become zero.  It holds no gains and no tunable state: a
    shaper misconfigured at run time, or a bug upstream, still cannot command the base
    past what it was started with.
    """

    def __init__(self, hard: BaseLimits) -> None:
        self.hard = hard
        self._last = ZERO
        self._last_time: float | None = None

    @property
    def last(self) -> Velocity:
        """The last command let through."""
        return self._last

    def clamp(self, command: Velocity, now: float, max_dt: float) -> Velocity:
        """Return ``command`` within the hard limits; ``now`` in seconds, ``max_dt`` > 0."""
        hard = self.hard
        vx, vy, wz = (float(c) if math.isfinite(c) else 0.0 for c in command)
        if self._last_time is None:
            dt = max_dt
        else:
            dt = min(max(now - self._last_time, 0.0), max_dt)
        last = self._last
        if not _slowing(vx, vy, last.vx, last.vy):
            step = hard.max_linear_accel * dt
            dvx, dvy = vx - last.vx, vy - last.vy
            change = math.hypot(dvx, dvy)
            if change > step:
                vx, vy = last.vx + dvx * step / change, last.vy + dvy * step / change
        if not (wz == 0.0 or (wz * last.wz > 0.0 and abs(wz) <= abs(last.wz))):
            wz = rate_limit(wz, last.wz, hard.max_angular_accel * dt)
        speed = math.hypot(vx, vy)
        if speed > hard.max_linear:
            scale = hard.max_linear / speed * (1.0 - 1e-12)
            vx, vy = vx * scale, vy * scale
        wz = min(max(wz, -hard.max_angular), hard.max_angular)
        out = Velocity(float(vx), float(vy), float(wz))
        self._last, self._last_time = out, float(now)
        return out


def _slowing(vx: float, vy: float, last_vx: float, last_vy: float) -> bool:
    """True when (vx, vy) is (last_vx, last_vy) scaled by a factor in [0, 1]."""
    if vx == 0.0 and vy == 0.0:
        return True
    dot = vx * last_vx + vy * last_vy
    cross = vx * last_vy - vy * last_vx
    return dot > 0.0 and abs(cross) <= 1e-9 * max(dot, 1e-300) and \
        math.hypot(vx, vy) <= math.hypot(last_vx, last_vy)
