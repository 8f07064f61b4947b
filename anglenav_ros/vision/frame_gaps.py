"""Frames that never arrived, counted from the gaps between image time stamps.

sensor_msgs/Image has no sequence number in ROS 2, so a lost frame shows only as a gap
in the stamps: with a camera period ``T``, a gap of about ``k T`` means ``k - 1`` frames
went missing.  ``T`` is the configured rate's, or learnt from the stamps as a low
percentile of the recent intervals, which stays one period while fewer than 90 % of
the intervals span a loss (a median would read two periods when half the frames are
lost).  ROS-free: the tracker node feeds it the stamps of the frames it receives.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

__all__ = ["FrameGaps"]


class FrameGaps:
    """Count frames received and frames missing (stamp gaps) over a stream of stamps.

    ``expected_rate`` (Hz, 0 = learn the period from the stamps); ``history`` intervals
    are kept for the estimate; a gap counts as missing frames when it exceeds
    ``tolerance`` periods.
    """

    def __init__(self, expected_rate: float = 0.0, history: int = 60,
                 tolerance: float = 1.5) -> None:
        if not math.isfinite(expected_rate) or expected_rate < 0:
            raise ValueError(f"expected_rate must be >= 0 Hz, got {expected_rate!r}")
        self.expected_rate = float(expected_rate)
        self.tolerance = float(tolerance)
        self._intervals: deque[float] = deque(maxlen=max(int(history), 5))
        self._last: float | None = None
        self.received = 0
        self.missing = 0
        self.out_of_order = 0

    @property
    def period(self) -> float | None:
        """The camera period (s): configured, else learnt (None before 5 intervals)."""
        if self.expected_rate > 0:
            return 1.0 / self.expected_rate
        if len(self._intervals) < 5:
            return None
        return float(np.percentile(np.fromiter(self._intervals, float), 10))

    def add(self, stamp: float) -> int:
        """Take the next frame's stamp (s); return how many frames went missing before it.

        A stamp at or before the last one (a reordered or repeated frame) counts in
        ``out_of_order`` and never as a gap.
        """
        self.received += 1
        if not math.isfinite(stamp):
            return 0
        last, self._last = self._last, stamp if self._last is None else max(self._last, stamp)
        if last is None:
            return 0
        interval = stamp - last
        if interval <= 0.0:
            self.out_of_order += 1
            return 0
        period = self.period
        self._intervals.append(interval)
        if period is None:  # learning: once the period is known, count what was seen
            period = self.period
            lost = 0 if period is None else sum(self._lost(i, period) for i in self._intervals)
        else:
            lost = self._lost(interval, period)
        self.missing += lost
        return lost

    def _lost(self, interval: float, period: float) -> int:
        if period <= 0.0 or interval <= self.tolerance * period:
            return 0
        return max(int(round(interval / period)) - 1, 1)

    def reset(self) -> None:
        """Forget the stream (after a pause in delivery that is not a loss: deactivation)."""
        self._intervals.clear()
        self._last = None
