"""FrameGaps: frames that never arrived, from the gaps between image stamps."""

from __future__ import annotations

import numpy as np
import pytest

from anglenav_ros.vision.frame_gaps import FrameGaps


def _feed(gaps: FrameGaps, stamps: np.ndarray) -> int:
    return sum(gaps.add(float(t)) for t in stamps)


def test_no_gaps_in_a_steady_stream_with_jitter() -> None:
    rng = np.random.default_rng(0)
    stamps = np.arange(200) / 30.0 + rng.normal(0, 0.002, 200)
    gaps = FrameGaps()
    assert _feed(gaps, np.sort(stamps)) == 0
    assert gaps.received == 200 and gaps.missing == 0
    assert gaps.period == pytest.approx(1 / 30, rel=0.2)


@pytest.mark.parametrize("kept", [0.9, 0.5, 0.3])
def test_lost_frames_counted_even_when_most_are_lost(kept: float) -> None:
    """The learnt period stays one frame while fewer than 90 % of intervals span a loss."""
    rng = np.random.default_rng(1)
    sent = np.arange(600) / 30.0
    arrived = sent[rng.random(600) < kept]
    gaps = FrameGaps()
    _feed(gaps, arrived)
    lost_after_first = int(np.argmax(sent >= arrived[0]))  # before the first: unknowable
    expected = 600 - len(arrived) - lost_after_first - (599 - int(round(arrived[-1] * 30)))
    assert gaps.missing == pytest.approx(expected, abs=3 + 0.02 * expected)


def test_configured_rate_and_out_of_order_stamps() -> None:
    gaps = FrameGaps(expected_rate=10.0)
    assert gaps.add(1.0) == 0
    assert gaps.add(1.4) == 3  # 0.4 s at 10 Hz: three frames in between
    assert gaps.add(1.3) == 0 and gaps.out_of_order == 1  # reordered: never a gap
    assert gaps.add(1.5) == 0
    gaps.reset()
    assert gaps.add(9.0) == 0  # a pause after reset is not a loss
    with pytest.raises(ValueError):
        FrameGaps(expected_rate=-1.0)
