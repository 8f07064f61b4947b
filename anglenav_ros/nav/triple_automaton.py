"""n >= 4 landmarks (paper, Sec. VI): the Fig. 6 automaton on one landmark triple at a time."""

from __future__ import annotations

from itertools import combinations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import cyclic_separations, wrap_pi_array
from anglenav_ros.nav.automaton_config import AutomatonConfig
from anglenav_ros.nav.batch_automaton import (
    BASIC_CERTAIN,
    IDLE,
    REACHED,
    BatchAutomaton,
)
from anglenav_ros.nav.laws import basic_motion

__all__ = ["TRIPLE_SWITCH_FACTOR", "BatchTripleAutomaton"]

FloatArray = NDArray[np.float64]

# A triple whose own goal test holds is left for the next one only while the all-pair
# error is above this many goal tolerances (else the robot is nearly there).
TRIPLE_SWITCH_FACTOR = 10.0


class BatchTripleAutomaton:
    """n >= 4 landmarks (paper, Sec. VI): the Fig. 6 automaton on one triple at a time.

    Three landmarks leave one ambiguity, their circle, where every point has the
    goal's separations.  With more landmarks every triple has its own circle, and
    two such circles meet only at landmarks, so a goal is near at most one of
    them.  The automaton runs on the first triple (the first three configured
    landmarks); when that triple's goal test holds but the separations of all n
    cyclic pairs do not (the robot stopped at the wrong point of the triple's
    circle), it switches to the next triple and starts again from IDLE there.
    REACHED needs every |Delta theta| of the n cyclic pairs under the tolerance.
    Same interface as :class:`BatchAutomaton`, but built from goal *bearings*.
    """

    def __init__(self, goal_bearings: ArrayLike, config: AutomatonConfig | None = None,
                 law: str = "hybrid", max_triples: int = 4) -> None:
        b = np.array(goal_bearings, dtype=float, ndmin=2)
        g, n = b.shape
        if n < 4:
            raise ConfigError(f"BatchTripleAutomaton needs >= 4 landmarks, got {n}")
        self.config = config or AutomatonConfig()
        self.triples = [np.array(t) for t in combinations(range(n), 3)][:max_triples]
        self.autos = [BatchAutomaton(cyclic_separations(b[:, t]), self.config, law)
                      for t in self.triples]
        self.goal = cyclic_separations(b)
        self.stage = np.zeros(g, dtype=np.int32)
        self.state = np.full(g, IDLE, dtype=np.int8)
        self.decided_by = np.zeros(g, dtype=np.int8)
        self.error = np.full(g, np.inf)
        self.full_streak = np.zeros(g, dtype=np.int32)
        self.last_law = np.zeros(g, dtype=np.int8)

    def __len__(self) -> int:
        return int(self.state.shape[0])

    def select(self, keep: ArrayLike) -> None:
        """Keep only the rows ``keep``, in place."""
        for auto in self.autos:
            auto.select(keep)
        for name in ("goal", "stage", "state", "decided_by", "error", "full_streak",
                     "last_law"):
            setattr(self, name, getattr(self, name)[keep])

    def mark_stale(self, rows: NDArray[np.intp] | None = None) -> None:
        """Re-seed the filters of every triple at the next observation."""
        for auto in self.autos:
            auto.mark_stale(rows)

    def step(self, bearings: ArrayLike, goal_test: bool | ArrayLike = True,
             extra_error: ArrayLike | None = None) -> FloatArray:
        """Advance every row by one observation; return motion vectors (G, 2).

        ``goal_test`` and ``extra_error`` as in :meth:`BatchAutomaton.step` (False: this
        observation counts for no goal test, the triple's nor the all-pair one).
        """
        cfg = self.config
        b = np.asarray(bearings, dtype=float)
        motion = np.zeros((b.shape[0], 2))
        was_reached = self.state == REACHED
        for s, (t, auto) in enumerate(zip(self.triples, self.autos)):
            rows = self.stage == s
            if not rows.any():
                continue
            m = auto.step(b[:, t], goal_test, extra_error)
            motion[rows] = m[rows]
            self.state[rows] = auto.state[rows]
            self.decided_by[rows] = auto.decided_by[rows]
            self.last_law[rows] = auto.last_law[rows]
        raw = self.goal - cyclic_separations(b)
        self.error = np.abs(wrap_pi_array(raw)).max(axis=-1)
        if extra_error is not None:
            self.error = np.maximum(self.error, np.asarray(extra_error, dtype=float))
        under = (self.error < cfg.goal_tolerance) & np.asarray(goal_test, dtype=bool)
        self.full_streak = np.where(under, self.full_streak + 1, 0)
        sub_done = self.state == REACHED
        full_ok = self.full_streak >= cfg.reached_count
        # Close to the goal a triple's (filtered) goal test can pass on bearing noise
        # before the all-pair one: that is no reason to give up the triple.
        near = self.error < TRIPLE_SWITCH_FACTOR * cfg.goal_tolerance
        switch = sub_done & ~full_ok & ~near & (self.stage < len(self.autos) - 1)
        if switch.any():
            rows = np.flatnonzero(switch)
            self.stage[rows] += 1
            for s, auto in enumerate(self.autos):
                auto.reset_rows(rows[self.stage[rows] == s])
            self.state[rows] = IDLE
        # A triple's REACHED is never the robot's: only the all-pair goal test is.
        # Rows whose triple is done but not all pairs finish on the n-landmark basic
        # law (Eq. 1-2 over the n cyclic pairs), whose sink is the goal nearby.
        finishing = sub_done & ~full_ok & ~switch
        if finishing.any():
            rows = np.flatnonzero(finishing)
            motion[rows] = basic_motion(b[rows], self.goal[rows])
            self.state[rows] = BASIC_CERTAIN
        self.state[full_ok | was_reached] = REACHED
        motion[self.state == REACHED] = 0.0
        return motion
