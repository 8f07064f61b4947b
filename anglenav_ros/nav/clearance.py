"""Range guard: keep the base off walls and obstacles that bearings alone cannot see.

The laws of Sec. II-III steer by landmark bearings only; their paths are the ones of
point robots in an empty plane, and some of them run along or into the room's walls
(the basic law's path from near L2 to goal D follows the north wall).  The paper leaves
obstacle avoidance to be combined with the laws (Sec. I).  This module does that with
any range sensor (a B21R's sonar ring, a laser scan): the range readings are reduced
to the nearest return per angular sector, and the motion vector M is rotated away from
each return nearer than ``start_range`` (:func:`anglenav_ros.nav.laws.bend_away`), keeping
its length, until at ``full_range`` no component toward the return is left.  M then
runs along the obstacle, and the automaton's law takes over again once it is passed.
Ranges are from the robot's centre, bearings in the robot frame (x ahead, CCW).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import wrap_to_pi
from anglenav_ros.nav.laws import bend_away

__all__ = ["ClearanceConfig", "keep_clear_motion", "nearest_per_sector"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ClearanceConfig:
    """Where the guard acts (m from the robot's centre) and how finely it looks.

    start_range : returns nearer than this start bending M (0.26 m B21R radius + 0.5 m).
    full_range : at this range M keeps no component toward the return (radius + 0.12 m).
    sectors : the scan is reduced to the nearest return in each of this many sectors.
    """

    start_range: float = 0.76
    full_range: float = 0.38
    sectors: int = 24

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start_range) and math.isfinite(self.full_range)
                and 0.0 < self.full_range < self.start_range):
            raise ConfigError(f"clearance: need 0 < full_range < start_range, got "
                              f"{self.full_range!r}, {self.start_range!r}")
        if int(self.sectors) != self.sectors or not 1 <= self.sectors <= 3600:
            raise ConfigError(f"clearance: sectors must be an integer in [1, 3600], got "
                              f"{self.sectors!r}")


def nearest_per_sector(angles: ArrayLike, ranges: ArrayLike, sectors: int,
                       range_min: float = 0.0, range_max: float = math.inf
                       ) -> tuple[FloatArray, FloatArray]:
    """Nearest valid return in each of ``sectors`` equal sectors: (bearings, ranges).

    Readings that are not finite or lie outside [range_min, range_max] (LaserScan's
    "no return" conventions) are ignored; sectors without a valid reading are left out.
    """
    a = np.asarray(angles, dtype=float).ravel()
    r = np.asarray(ranges, dtype=float).ravel()
    if a.shape != r.shape:
        raise ValueError(f"{a.size} angles but {r.size} ranges")
    valid = np.isfinite(a) & np.isfinite(r) & (r >= range_min) & (r <= range_max)
    a, r = np.asarray(wrap_to_pi(a[valid])), r[valid]
    if a.size == 0:
        return np.zeros(0), np.zeros(0)
    index = np.minimum(((a + math.pi) / (2.0 * math.pi) * sectors).astype(int), sectors - 1)
    order = np.lexsort((r, index))  # by sector, nearest first
    first = np.ones(order.size, dtype=bool)
    first[1:] = index[order][1:] != index[order][:-1]
    keep = order[first]
    return a[keep], r[keep]


def keep_clear_motion(motion: ArrayLike, bearings: ArrayLike, ranges: ArrayLike,
                      config: ClearanceConfig | None = None) -> FloatArray:
    """Rotate M (2,) away from returns nearer than ``config.start_range``; length kept.

    The share of M's approach component removed for a return at range d is
    (start - d) / (start - full), clipped to [0, 1].  With no return in range, M is
    returned unchanged.
    """
    cfg = config or ClearanceConfig()
    m = np.asarray(motion, dtype=float)
    b = np.asarray(bearings, dtype=float).ravel()
    d = np.asarray(ranges, dtype=float).ravel()
    if b.shape != d.shape:
        raise ValueError(f"{b.size} bearings but {d.size} ranges")
    near = np.isfinite(b) & np.isfinite(d) & (d < cfg.start_range)
    if not near.any():
        return m.copy()
    shares = (cfg.start_range - d[near]) / (cfg.start_range - cfg.full_range)
    return np.asarray(bend_away(m, b[near], shares), dtype=float)
