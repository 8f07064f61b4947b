"""Reachability study (paper, Sec. II-C-2, Fig. 1 and 5): the goals a law reaches.

For a landmark configuration, a start and a grid of goals, a point robot follows
the law (through the same :class:`~anglenav_ros.nav.automaton.BatchAutomaton` the
robot uses) for every goal at once: bearings are computed from the simulated
positions, the automaton sees bearings only.

Integration.  Only the direction of M matters for the path: ``dp/dt = M`` and
``dp/ds = M / |M|`` have the same integral curves.  Each iteration moves a goal's
robot by ``h * r`` along M, ``r`` being the distance to the nearest landmark
(bearings change at a rate ~ 1/r) and ``h`` a per-goal step that grows while M
keeps its direction and shrinks when M turns (overshoot or a bend), capped at
``max_step``: long steps along the slow directions of the flow (the
complementary law's sink is very weakly attracting along one direction), short
steps near landmarks, and a bisection-like approach of the goal.
Goals whose robot has finished (goal test passed, hit a landmark, escaped) are
dropped from the arrays.  "Reached" is judged by the final position (within
``position_tolerance * circumradius`` of the goal), never by the angles alone:
on the circle every point has the goal's separations.

Body mode (``SimConfig.body``, :mod:`anglenav_ros.nav.body`): the robot is a disc of
radius R among cylinders of radius r.  Contact (centre distance under R + r) ends the
run as a collision, nothing is carried through a landmark, and the law sees what the
body's camera would (apparent widths, a hidden landmark bridged at its occluder's
bearing, the keep-out bending M around near landmarks: the homing node's
solid-landmark mode).  A robot whose hidden landmark cannot be bridged stops (lost).
Step lengths then scale with the gap to the nearest landmark's surface.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import cyclic_separations, wrap_pi_array
from anglenav_ros.nav.automaton import (
    BASIC_UNCERTAIN,
    REACHED,
    RULE_NAMES,
    AutomatonConfig,
    BatchAutomaton,
    BatchTripleAutomaton,
)
from anglenav_ros.nav.body import BodyConfig, BodyView
from anglenav_ros.nav.geometry import circumcircle
from anglenav_ros.nav.snapshot import bearings_at
from anglenav_ros.nav.solid_landmarks import (
    bridge_hidden,
    cut_sides,
    hidden_occluders,
    ignored_goal_landmarks,
    silhouettes,
    whole_edge_bearings,
)

__all__ = [
    "LAB_EXTENT",
    "LAB_LANDMARKS",
    "LAB_START",
    "REGIONS",
    "PathRecord",
    "ReachabilityResult",
    "SimConfig",
    "circumcircle",
    "classify_regions",
    "goal_grid",
    "region_summary",
    "simulate",
    "simulate_fixed_step",
    "simulate_paths",
]

FloatArray = NDArray[np.float64]

LAB_LANDMARKS = np.array([[4.5, 5.0], [7.5, 5.0], [6.0, 3.0]])
LAB_START = np.array([2.0, 2.0])
LAB_EXTENT = (0.0, 12.0, 0.0, 8.0)
REGIONS = ("triangle", "circle_minus_triangle", "h", "rest")

EXIT_NAMES = ("running", "goal_test", "hit_landmark", "escaped", "budget", "collision", "lost")
COLLISION, LOST_VIEW = 5, 6


@dataclass
class SimConfig:
    """Integration settings of the study (lengths relative to the circumradius R).

    goal_tolerance: angular goal test (rad), tight on purpose (see module doc).
    position_tolerance: reached when the final position is within this * R.
    max_iterations: iteration budget per goal.
    max_step: longest step, as a fraction of the distance r to the nearest landmark.
    error_gain: the step is also at most error_gain * max|Delta theta| * r.
    pass_landmarks, max_transits: landmarks are points; a path that runs into one
        is carried through it (the law then decides where it goes), at most
        max_transits times per automaton state, after which the robot counts
        as stuck on it.  With
        pass_landmarks False any contact ends the run (a solid landmark).
    hit_radius: a robot this close (* R) to a landmark has met it.
    escape_radius: a robot this far (* R) from the circle centre has escaped.
    automaton: rule thresholds (goal_tolerance and reached_count are overridden).
    bearing_noise, seed: Gaussian noise (rad) on every bearing the automaton sees.
    body: None for the paper's point robot; a :class:`~anglenav_ros.nav.body.BodyConfig`
        for a robot of real size among solid landmarks (no carry-through).
    """

    goal_tolerance: float = 1e-6
    position_tolerance: float = 0.01
    max_iterations: int = 10000
    max_step: float = 0.2
    error_gain: float = 1.0
    pass_landmarks: bool = True
    max_transits: int = 5
    hit_radius: float = 1e-3
    escape_radius: float = 200.0
    automaton: AutomatonConfig = field(default_factory=AutomatonConfig)
    bearing_noise: float = 0.0
    seed: int = 0
    body: BodyConfig | None = None
    _rng: np.random.Generator | None = field(default=None, init=False, repr=False,
                                             compare=False)

    def automaton_config(self) -> AutomatonConfig:
        """Automaton settings with the study's goal test.

        Noise-free: the tight ``goal_tolerance`` on one observation.  With bearing
        noise: the larger of ``goal_tolerance`` and ``4 * bearing_noise``, held for the
        automaton's own ``reached_count`` observations (as on the robot).
        """
        cfg = self.automaton if self.body is None else self.body.automaton_config(self.automaton)
        if self.bearing_noise > 0:
            tol = max(self.goal_tolerance, 4.0 * self.bearing_noise)
            return AutomatonConfig(**{**cfg.__dict__, "goal_tolerance": tol})
        return AutomatonConfig(**{**cfg.__dict__, "goal_tolerance": self.goal_tolerance,
                                  "reached_count": 1})

    def observe(self, landmarks: FloatArray, positions: FloatArray) -> FloatArray:
        """Bearings seen from ``positions`` (heading 0), with the configured noise."""
        b = bearings_at(landmarks, positions)
        if self.bearing_noise > 0:
            if self._rng is None:
                self._rng = np.random.default_rng(self.seed)
            b = b + self._rng.normal(0.0, self.bearing_noise, b.shape)
        return b


@dataclass
class ReachabilityResult:
    """Outcome per goal (flattened grid order) of one study run."""

    goals: FloatArray
    reached: NDArray[np.bool_]
    final: FloatArray
    exit_code: NDArray[np.int8]
    decided_by: NDArray[np.int8]
    final_state: NDArray[np.int8]
    iterations: NDArray[np.int32]
    excluded: NDArray[np.bool_]
    seconds: float
    total_iterations: int
    final_law: NDArray[np.int8] | None = None
    contact: float = 0.0  # body mode: robot + landmark radius (m); 0 for a point robot

    def exit_counts(self) -> dict[str, int]:
        """How many goals ended for each reason."""
        return {name: int(np.sum(self.exit_code == k)) for k, name in enumerate(EXIT_NAMES)
                if name != "running"}

    def rule_counts(self) -> dict[str, int]:
        """How many goals each rule decided (hybrid), '' = undecided."""
        names = [name or "undecided" for name in RULE_NAMES]
        return {names[k]: int(np.sum(self.decided_by == k)) for k in range(len(RULE_NAMES))}


def _cross(o: FloatArray, a: FloatArray, p: FloatArray) -> FloatArray:
    """Z of (a - o) x (p - o) for points p (..., 2)."""
    return (a[0] - o[0]) * (p[..., 1] - o[1]) - (a[1] - o[1]) * (p[..., 0] - o[0])


def classify_regions(points: ArrayLike, landmarks: ArrayLike) -> NDArray[np.int8]:
    """Region index (into REGIONS) of points (..., 2) for the first three landmarks.

    triangle: interior of L1L2L3; circle_minus_triangle: rest of the circumcircle's
    interior; h: union of H_j (Sec. II-C-2: beyond vertex L_j, across both lines
    through L_j) outside the circle; rest: everything else.
    """
    p = np.asarray(points, dtype=float)
    lm = np.asarray(landmarks, dtype=float)[:3]
    centre, radius = circumcircle(lm)
    side = []
    for i in range(3):
        a, b, c = lm[i], lm[(i + 1) % 3], lm[(i + 2) % 3]
        s_c = np.sign(_cross(a, b, c))
        side.append(np.sign(_cross(a, b, p)) == s_c)  # same side of line (a,b) as c
    in_triangle = side[0] & side[1] & side[2]
    in_circle = np.hypot(p[..., 0] - centre[0], p[..., 1] - centre[1]) < radius
    # H_j: vertex j = lm[(i+1)%3] between lines (i, j) and (j, k): opposite both others.
    in_h = np.zeros(p.shape[:-1], dtype=bool)
    for j in range(3):
        i, k = (j - 1) % 3, (j + 1) % 3
        # line (i, j) is side[i]; line (j, k) is side[j]
        in_h |= ~side[i] & ~side[j]
        del i, k
    region = np.full(p.shape[:-1], 3, dtype=np.int8)
    region[in_h & ~in_circle] = 2
    region[in_circle] = 1
    region[in_triangle] = 0
    return region


def goal_grid(extent: tuple[float, float, float, float], n: int) -> FloatArray:
    """Goals (n*n, 2) at cell centres; row r at y index r (row 0 at ymin), column at x."""
    if n < 1:
        raise ConfigError(f"grid must be >= 1, got {n}")
    xmin, xmax, ymin, ymax = extent
    if not (xmax > xmin and ymax > ymin):
        raise ConfigError(f"extent {extent} must have xmin < xmax and ymin < ymax")
    xs = xmin + (np.arange(n) + 0.5) * (xmax - xmin) / n
    ys = ymin + (np.arange(n) + 0.5) * (ymax - ymin) / n
    gx, gy = np.meshgrid(xs, ys)
    return np.stack((gx.ravel(), gy.ravel()), axis=-1)


def _validate(landmarks: FloatArray, start: FloatArray, law: str,
              cfg: SimConfig | None = None) -> float:
    if landmarks.ndim != 2 or landmarks.shape[1] != 2 or landmarks.shape[0] < 3:
        raise ConfigError(f"need at least three (x, y) landmarks, got {landmarks.tolist()}")
    if not np.all(np.isfinite(landmarks)) or not np.all(np.isfinite(start)):
        raise ConfigError("landmarks and start must be finite")
    if law not in ("basic", "complementary", "hybrid"):
        raise ConfigError(f"law must be basic, complementary or hybrid, got {law!r}")
    _, radius = circumcircle(landmarks)
    d = np.linalg.norm(landmarks - start, axis=1)
    if np.any(d < 1e-9):
        raise ConfigError(f"start {start.tolist()} is on a landmark")
    if cfg is not None and cfg.body is not None and np.any(d < cfg.body.contact):
        raise ConfigError(f"start {start.tolist()} is closer to a landmark than contact "
                          f"({cfg.body.contact:g} m)")
    return radius


BODY_MIN_GAP = 0.02  # m: body mode's shortest step reference (see _Stepper.step)
BODY_MIN_H = 0.02  # body mode's smallest step, as a fraction of the gap to a landmark


class _Stepper:
    """Per-goal adaptive step along M (curvature control on the direction of M).

    The step length is ``h * r`` (r: distance to the nearest landmark).  ``h``
    grows by ``grow`` while the direction of M turns by less than ``turn_small``
    between steps and shrinks by ``shrink`` when it turns by more than
    ``turn_large`` (overshoot, sharp bend); ``h`` stays in [h_min, max_step].
    """

    grow, shrink = 1.6, 0.35
    cos_small, cos_large = float(np.cos(np.deg2rad(4.0))), float(np.cos(np.deg2rad(25.0)))
    h_min, h_start = 1e-9, 0.02

    def __init__(self, count: int, cfg: SimConfig, hit: float) -> None:
        self.cfg = cfg
        self.hit = hit
        self.h = np.full(count, self.h_start)
        self.prev = np.zeros((count, 2))
        self.transits = np.zeros(count, dtype=np.int32)

    def select(self, keep: NDArray[np.bool_]) -> None:
        self.h = self.h[keep]
        self.prev = self.prev[keep]
        self.transits = self.transits[keep]

    def step(self, positions: FloatArray, motion: FloatArray, landmarks: FloatArray,
             error: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Return new positions and which robots are stuck on a landmark.

        ``error`` (max |Delta theta|, rad) caps the step at ``error_gain * error * r``:
        a displacement d changes the bearings by about d / r, so the robot does not
        jump far past the goal (as a real base slows near it).  A robot closer than
        ``hit`` to a landmark is carried through it (mirrored to the far side) when
        ``pass_landmarks`` allows, at most ``max_transits`` times; otherwise stuck.
        """
        d = landmarks[None, :, :] - positions[:, None, :]
        dist = np.sqrt((d * d).sum(axis=-1))
        nearest = dist.argmin(axis=-1)
        r = dist[np.arange(dist.shape[0]), nearest]
        norm = np.sqrt((motion * motion).sum(axis=-1))
        direction = motion / np.where(norm > 0, norm, 1.0)[:, None]
        cos = (direction * self.prev).sum(axis=-1)
        h = np.where(cos > self.cos_small, self.h * self.grow,
                     np.where(cos < self.cos_large, self.h * self.shrink, self.h))
        # Body mode: M may chatter along a shadow's edge (bridged and seen bearings
        # alternate) while the robot slides on; a real base keeps its speed, so the
        # step does not shrink to nothing there (the error cap still slows at the goal).
        h = np.clip(h, self.h_min if self.cfg.body is None else BODY_MIN_H, self.cfg.max_step)
        h = np.where(norm > 0, h, self.h)
        if self.cfg.bearing_noise > 0:
            # noisy bearings turn M at random near the goal: no curvature control,
            # the error cap alone sets the step (as a base slowing near the goal)
            h = np.full_like(h, 0.5 * self.cfg.max_step)
        self.h = h
        self.prev = direction
        body = self.cfg.body
        if body is not None:
            # Steps scale with the gap to the nearest surface (at least BODY_MIN_GAP, so
            # a robot heading into a landmark meets it); contact ends the run.
            gap = np.maximum(r - body.contact, BODY_MIN_GAP)
            length = np.minimum(h * gap, self.cfg.error_gain * error * r)
            new = positions + length[:, None] * direction
            d = landmarks[None, :, :] - new[:, None, :]
            return new, np.sqrt((d * d).sum(axis=-1)).min(axis=-1) < body.contact
        length = np.minimum(h, self.cfg.error_gain * error) * r
        new = positions + length[:, None] * direction
        close = r < self.hit
        if not close.any():
            return new, close
        if not self.cfg.pass_landmarks:
            return new, close
        self.transits[close] += 1
        lm_close = landmarks[nearest[close]]
        away = lm_close - positions[close]
        away /= np.maximum(np.linalg.norm(away, axis=1), 1e-300)[:, None]
        new[close] = lm_close + 2.0 * self.hit * away  # just past the landmark
        self.h[close] = self.h_start
        self.prev[close] = 0.0
        return new, close & (self.transits > self.cfg.max_transits)


def goal_view(landmarks: FloatArray, goals: FloatArray, cfg: SimConfig
              ) -> tuple[FloatArray, FloatArray | None, NDArray[np.bool_], NDArray[np.intp]]:
    """Goal snapshots (G, n) as recorded at the goals, their widths, recordable, occluders.

    Point robot: the landmarks' bearings (no widths, no occluders).  Body mode: what the
    camera sees of the cylinders (a partly hidden landmark at the centre of its visible
    part, with that part's width); a landmark wholly hidden at the goal is recorded
    bridged, at the bearing of the landmark hiding it (the occluder, (G, n), -1 = seen),
    as the robot's occlusion bridge carries it there, on the side of the occluder's
    centre where its own centre is (the side the robot last saw it go behind,
    :func:`~anglenav_ros.nav.solid_landmarks.bridge_hidden`).  A goal is not recordable
    (NaN) only where a hidden landmark has no visible occluder.
    """
    b = bearings_at(landmarks, goals)
    body = cfg.body
    none = np.full(b.shape, -1, dtype=np.intp)
    if body is None or body.landmark_radius <= 0 or goals.shape[0] == 0:
        return b, None, np.ones(goals.shape[0], dtype=bool), none
    d = np.linalg.norm(goals[:, None, :] - landmarks[None], axis=-1)
    seen, widths = silhouettes(b, d, body.landmark_radius, body.min_visible_width)
    occluders = hidden_occluders(b, d, seen, body.landmark_radius)
    at = np.take_along_axis(seen, np.maximum(occluders, 0), axis=-1)
    sides = np.where(wrap_pi_array(b - np.nan_to_num(at)) < 0.0, -1.0, 1.0)
    recorded = bridge_hidden(seen, occluders, sides)
    tolerance = cfg.automaton_config().cut_touch_tolerance
    recorded = whole_edge_bearings(recorded, widths, cut_sides(seen, widths, tolerance))
    return recorded, widths, np.all(np.isfinite(recorded), axis=-1), occluders


def goal_cuts(landmarks: FloatArray, goals: FloatArray, cfg: SimConfig) -> FloatArray:
    """Body mode: the side each goal snapshot's partly hidden landmarks are cut on."""
    b = bearings_at(landmarks, goals)
    body = cfg.body
    if body is None or body.landmark_radius <= 0 or goals.shape[0] == 0:
        return np.zeros(b.shape)
    d = np.linalg.norm(goals[:, None, :] - landmarks[None], axis=-1)
    seen, widths = silhouettes(b, d, body.landmark_radius, body.min_visible_width)
    return cut_sides(seen, widths, cfg.automaton_config().cut_touch_tolerance)


class _Robots:
    """The automaton of the goals still running and, in body mode, their bodies' view."""

    def __init__(self, landmarks: FloatArray, goals: FloatArray, cfg: SimConfig,
                 law: str) -> None:
        self.cfg = cfg
        self.landmarks = landmarks
        self.auto = make_automaton(landmarks, goals, cfg, law)
        self.view = None
        if cfg.body is not None:
            _, widths, _, occluders = goal_view(landmarks, goals, cfg)
            self.view = BodyView(cfg.body, landmarks, goals.shape[0], widths,
                                 cfg.automaton_config(), occluders,
                                 goal_cuts(landmarks, goals, cfg),
                                 ignored_goal_landmarks(occluders))

    def select(self, keep: NDArray[np.bool_]) -> None:
        self.auto.select(keep)
        if self.view is not None:
            self.view.select(keep)

    def moved(self, displacement: FloatArray) -> None:
        """Tell the body view how far each robot just moved (bridged frames' cost)."""
        if self.view is not None:
            self.view.moved(np.sqrt((displacement * displacement).sum(axis=-1)))

    def step(self, positions: FloatArray) -> tuple[FloatArray, NDArray[np.bool_] | None]:
        """Motion vectors (G, 2) for the robots at ``positions``; rows lost (body mode)."""
        observed = self.cfg.observe(self.landmarks, positions)
        if self.view is None:
            return self.auto.step(observed), None
        # n >= 4: the per-triple automaton's error jumps as triples change; full shift
        error = self.auto.error if self.landmarks.shape[0] == 3 else None
        bearings, widths, as_goal, lost = self.view.observe(
            observed, self.view.distances(positions), error)
        if isinstance(self.auto, BatchTripleAutomaton):
            # n >= 4: a triple long without one of its landmarks, or stalled, hands over
            self.auto.hand_over(self.view.bridge.occluder < 0, self.view.cost)
        motion = self.auto.step(bearings, goal_test=as_goal,
                                extra_error=self.view.width_error(bearings, widths),
                                estimated=self.view.estimated)
        moving = self.auto.state != REACHED
        motion[moving] = self.view.bridged_goal(motion, bearings, widths, self.auto.goal,
                                                as_goal)[moving]
        uncertain = self.auto.state == BASIC_UNCERTAIN
        bent = self.view.bend(motion, bearings, widths, uncertain)
        return self.view.uncover(bent, bearings), lost


def _excluded(cfg: SimConfig, landmarks: FloatArray, goals: FloatArray,
              radius: float) -> NDArray[np.bool_]:
    """Goals on a landmark; in body mode also nearer one than contact, or unrecordable.

    Unrecordable: a landmark wholly hidden at the goal with no visible occluder
    (:func:`goal_view`).
    """
    gd = np.sqrt(((landmarks[None] - goals[:, None]) ** 2).sum(-1)).min(-1)
    if cfg.body is None:
        return np.asarray(gd < cfg.hit_radius * radius)
    near = gd < max(cfg.body.contact, cfg.hit_radius * radius)
    return np.asarray(near | ~goal_view(landmarks, goals, cfg)[2])


def make_automaton(landmarks: FloatArray, goals: FloatArray, cfg: SimConfig, law: str
                   ) -> BatchAutomaton | BatchTripleAutomaton:
    """The robot's automaton for these goals: Fig. 6 for 3 landmarks, per triple for more.

    The goal snapshots are what the robot records at the goals (:func:`goal_view`).
    """
    goal_bearings, _, _, occluders = goal_view(landmarks, goals, cfg)
    if landmarks.shape[0] == 3:
        return BatchAutomaton(cyclic_separations(goal_bearings), cfg.automaton_config(), law)
    return BatchTripleAutomaton(goal_bearings, cfg.automaton_config(), law,
                                ignore=ignored_goal_landmarks(occluders))


def simulate(landmarks: ArrayLike, start: ArrayLike, goals: ArrayLike, law: str = "hybrid",
             config: SimConfig | None = None,
             progress: Callable[[int], None] | None = None) -> ReachabilityResult:
    """Run the study for every goal at once (adaptive steps, finished goals dropped).

    ``progress`` is called with the number of goals finished so far.
    """
    cfg = config or SimConfig()
    lm = np.asarray(landmarks, dtype=float)
    p0 = np.asarray(start, dtype=float).reshape(2)
    radius = _validate(lm, p0, law, cfg)
    centre, _ = circumcircle(lm)
    all_goals = np.asarray(goals, dtype=float).reshape(-1, 2)
    g = all_goals.shape[0]
    excluded = _excluded(cfg, lm, all_goals, radius)
    t0 = time.perf_counter()

    final = np.repeat(p0[None], g, axis=0)
    exit_code = np.zeros(g, dtype=np.int8)
    decided = np.zeros(g, dtype=np.int8)
    final_state = np.zeros(g, dtype=np.int8)
    final_law = np.zeros(g, dtype=np.int8)
    iterations = np.zeros(g, dtype=np.int32)
    exit_code[excluded] = 2

    idx = np.flatnonzero(~excluded)
    robots = _Robots(lm, all_goals[idx], cfg, law)
    auto = robots.auto
    pos = np.repeat(p0[None], idx.size, axis=0)
    hit = cfg.hit_radius * radius
    stepper = _Stepper(idx.size, cfg, hit)
    escape2 = (cfg.escape_radius * radius) ** 2
    total_iter = 0
    finished = int(excluded.sum())
    for it in range(cfg.max_iterations):
        if idx.size == 0:
            break
        total_iter += 1
        before = auto.state.copy()
        motion, lost = robots.step(pos)
        stepper.transits[auto.state != before] = 0  # a new law gets its own transits
        new_pos, stuck = stepper.step(pos, motion, lm, auto.error)
        robots.moved(new_pos - pos)
        code = np.zeros(idx.size, dtype=np.int8)
        code[auto.state == REACHED] = 1
        if lost is not None:
            code[(code == 0) & lost] = LOST_VIEW
        code[(code == 0) & stuck] = 2 if cfg.body is None else COLLISION
        off = new_pos - centre
        code[(code == 0) & ((off * off).sum(-1) > escape2)] = 3
        pos = np.where((code == 0)[:, None], new_pos, pos)
        done = code > 0
        if it == cfg.max_iterations - 1:
            code[~done] = 4
            done[:] = True
        if done.any():
            rows = idx[done]
            final[rows] = pos[done]
            exit_code[rows] = code[done]
            decided[rows] = auto.decided_by[done]
            final_state[rows] = auto.state[done]
            final_law[rows] = auto.last_law[done]
            iterations[rows] = it + 1
            keep = ~done
            idx = idx[keep]
            pos = pos[keep]
            robots.select(keep)
            stepper.select(keep)
            finished += int(done.sum())
            if progress is not None:
                progress(finished)
    err = np.linalg.norm(final - all_goals, axis=1)
    reached = (err < cfg.position_tolerance * radius) & ~excluded
    return ReachabilityResult(all_goals, reached, final, exit_code, decided, final_state,
                              iterations, excluded, time.perf_counter() - t0, total_iter,
                              final_law, 0.0 if cfg.body is None else cfg.body.contact)


def simulate_fixed_step(landmarks: ArrayLike, start: ArrayLike, goals: ArrayLike,
                        law: str = "hybrid", config: SimConfig | None = None,
                        dt: float = 0.02, iterations: int = 3000) -> ReachabilityResult:
    """Baseline: plain Euler ``p += dt * M`` for every goal, every iteration, no dropping.

    A goal counts as reached by its final position, as in :func:`simulate`.
    """
    cfg = config or SimConfig()
    lm = np.asarray(landmarks, dtype=float)
    p0 = np.asarray(start, dtype=float).reshape(2)
    radius = _validate(lm, p0, law, cfg)
    all_goals = np.asarray(goals, dtype=float).reshape(-1, 2)
    g = all_goals.shape[0]
    excluded = _excluded(cfg, lm, all_goals, radius)
    t0 = time.perf_counter()
    # goals that are none (on a landmark; body mode: a landmark hidden there) stay out
    run = ~excluded
    robots = _Robots(lm, all_goals[run], cfg, law)
    auto = robots.auto
    pos = np.repeat(p0[None], int(run.sum()), axis=0)
    code = np.full(pos.shape[0], 4, dtype=np.int8)  # budget, unless stopped (body mode)
    for _ in range(iterations):
        motion, lost = robots.step(pos)
        new = pos + dt * motion
        robots.moved(new - pos)
        if cfg.body is not None:
            # body mode: a lost view or a collision stops a robot where it is
            moving = code == 4
            if lost is not None:
                code[moving & lost] = LOST_VIEW
            d = lm[None, :, :] - new[:, None, :]
            hit = np.sqrt((d * d).sum(axis=-1)).min(axis=-1) < cfg.body.contact
            code[(code == 4) & hit] = COLLISION
            new = np.where((code == 4)[:, None], new, pos)
        pos = new
    final = np.repeat(p0[None], g, axis=0)
    final[run] = pos
    exit_code = np.full(g, 2, dtype=np.int8)
    exit_code[run] = code
    decided, state = np.zeros(g, dtype=np.int8), np.zeros(g, dtype=np.int8)
    decided[run], state[run] = auto.decided_by, auto.state
    err = np.linalg.norm(final - all_goals, axis=1)
    reached = (err < cfg.position_tolerance * radius) & run
    return ReachabilityResult(all_goals, reached, final, exit_code, decided, state,
                              np.full(g, iterations, dtype=np.int32), excluded,
                              time.perf_counter() - t0, iterations, None,
                              0.0 if cfg.body is None else cfg.body.contact)


@dataclass
class PathRecord:
    """One simulated path: positions (k, 2), automaton state code per position."""

    goal: FloatArray
    positions: FloatArray
    states: NDArray[np.int8]
    decided_by: int
    reached: bool
    collided: bool = False  # body mode: the run ended on contact with a landmark


def simulate_paths(landmarks: ArrayLike, start: ArrayLike, goals: ArrayLike,
                   law: str = "hybrid", config: SimConfig | None = None) -> list[PathRecord]:
    """Paths (for Fig. 4/7-style plots) of a few goals, recorded at every iteration."""
    cfg = config or SimConfig()
    lm = np.asarray(landmarks, dtype=float)
    p0 = np.asarray(start, dtype=float).reshape(2)
    radius = _validate(lm, p0, law, cfg)
    centre, _ = circumcircle(lm)
    gs = np.asarray(goals, dtype=float).reshape(-1, 2)
    robots = _Robots(lm, gs, cfg, law)
    auto = robots.auto
    pos = np.repeat(p0[None], gs.shape[0], axis=0)
    active = np.ones(gs.shape[0], dtype=bool)
    collided = np.zeros(gs.shape[0], dtype=bool)
    stepper = _Stepper(gs.shape[0], cfg, cfg.hit_radius * radius)
    track = [pos.copy()]
    states: list[NDArray[np.int8]] = []  # states[k]: the state that moved track[k] on
    for _ in range(cfg.max_iterations):
        before = auto.state.copy()
        motion, lost = robots.step(pos)
        stepper.transits[auto.state != before] = 0
        states.append(np.where(active, auto.state, states[-1] if states else auto.state))
        new_pos, stuck = stepper.step(pos, motion, lm, auto.error)
        robots.moved(new_pos - pos)
        off = new_pos - centre
        stop = (auto.state == REACHED) | stuck | (
            (off * off).sum(-1) > (cfg.escape_radius * radius) ** 2)
        if lost is not None:
            stop |= lost
        if cfg.body is not None:
            collided |= active & stuck & (auto.state != REACHED)
        active &= ~stop
        pos = np.where(active[:, None], new_pos, pos)
        track.append(pos.copy())
        if not active.any():
            break
    states.append(states[-1])
    tr = np.stack(track, axis=1)
    st = np.stack(states, axis=1)
    out = []
    for k in range(gs.shape[0]):
        err = float(np.linalg.norm(tr[k, -1] - gs[k]))
        out.append(PathRecord(gs[k], tr[k], st[k], int(auto.decided_by[k]),
                              err < cfg.position_tolerance * radius, bool(collided[k])))
    return out


BODY_CLEARANCE_MARGIN = 0.05  # m beyond contact: goals this clear are "outside the clearance"


def region_summary(result: ReachabilityResult, landmarks: ArrayLike,
                   band: float = 0.03) -> dict[str, object]:
    """Per-region goal counts and reached fractions, plus the outside-band fraction.

    Body mode (``result.contact`` > 0) adds the collision and lost fractions and the
    fractions over goals outside the band and at least ``contact + 0.05`` m from every
    landmark (``*_outside_band_and_clearance``).
    """
    lm = np.asarray(landmarks, dtype=float)
    centre, radius = circumcircle(lm)
    region = classify_regions(result.goals, lm)
    valid = ~result.excluded
    dist = np.abs(np.linalg.norm(result.goals - centre, axis=1) - radius)
    outside_band = valid & (dist > band * radius)

    def frac(mask: NDArray[np.bool_]) -> float | None:
        count = int(mask.sum())
        return float(result.reached[mask].mean()) if count else None

    body = result.contact > 0
    clearance = result.contact + BODY_CLEARANCE_MARGIN
    gd = np.linalg.norm(result.goals[:, None, :] - lm[None], axis=-1).min(axis=-1)
    outside_clear = outside_band & (gd >= clearance)
    per_region: dict[str, dict[str, object]] = {}
    for k, name in enumerate(REGIONS):
        mask = valid & (region == k)
        per_region[name] = {
            "goals": int(mask.sum()),
            "reached_fraction": frac(mask),
            "goals_outside_band": int((mask & outside_band).sum()),
            "reached_fraction_outside_band": frac(mask & outside_band),
        }
        if body:
            per_region[name]["goals_outside_band_and_clearance"] = int(
                (mask & outside_clear).sum())
            per_region[name]["reached_fraction_outside_band_and_clearance"] = frac(
                mask & outside_clear)
    circle = valid & (region <= 1)
    law_choice: dict[str, object] = {}
    if result.final_law is not None:
        # the law each goal ended on vs the law whose reachable set holds it
        # (basic: triangle, circle, H; complementary: the rest), Sec. II-III
        ended_comp = result.final_law == 3
        wants_comp = region == 3
        count = int(outside_band.sum())
        right = outside_band & (ended_comp == wants_comp)
        law_choice = {"right_law_fraction_outside_band":
                      float(right.sum() / count) if count else None}
    return {
        **law_choice,
        "reached_fraction": frac(valid),
        "regions": per_region,
        "circle_reached_fraction": frac(circle),
        "circle_reached_fraction_outside_band": frac(circle & outside_band),
        "outside_circle_band_fraction": frac(outside_band),
        "circle_band": band,
        "excluded_goals_on_landmarks": int(result.excluded.sum()),
        **({"contact_m": result.contact, "clearance_m": clearance,
            "collision_fraction": float(np.mean(result.exit_code[valid] == COLLISION))
            if valid.any() else None,
            "lost_fraction": float(np.mean(result.exit_code[valid] == LOST_VIEW))
            if valid.any() else None,
            "outside_circle_band_and_clearance_fraction": frac(outside_clear)}
           if body else {}),
    }
