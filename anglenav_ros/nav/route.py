"""Teach-and-repeat routes: homing milestone by milestone across several landmark sets.

The paper's laws need the same landmarks in view from start to goal (Sec. II-A).  A
route strings single-goal homing together (after Argyros, Bekris, Orphanoudakis and
Kavraki, "Robot homing by exploiting panoramic vision", Autonomous Robots 2005, and
visual teach and repeat): an ordered list of *milestones*, each a snapshot of every
landmark seen there (three or more), and between consecutive milestones a *leg*: three
landmarks that both milestones saw and that stayed in view along the taught path
between them, so the hybrid automaton (Fig. 6) can home from one milestone to the next
on them.  A milestone where the leg's landmarks change is a *view change*.

* :class:`RouteTeacher` turns the observations of a taught drive into milestones:
  automatically when the landmarks that stayed in view would fall under three (a
  landmark about to be lost: the milestone is put ``backoff_frames`` back, inside the
  region where they were all seen), when a new set of three comes into view, when the
  bearings have turned by more than ``max_bearing_change`` since the last milestone,
  where the precision factor (:mod:`anglenav_ros.nav.precision`) of the landmarks in
  view grows past ``max_precision``, or where the robot leaves the last triangle of
  landmarks that also holds the last milestone (legs whose ends are inside their
  triangle are homed on by the basic law, rule 1, on direct paths); or by hand
  (:meth:`RouteTeacher.add_milestone`).  Each leg takes, of the landmarks kept in view,
  three within ``max_range`` of its ends, then those whose triangle holds most of its
  ends, then the most precise ones (:func:`best_triple`).
* :func:`localise` finds the milestone whose landmarks are seen and whose bearings match
  the current view best, so a repeat can start anywhere along the route.
* :class:`RouteFollower` repeats it, ``reverse`` (back to where teaching started) or
  ``forward``: one :class:`~anglenav_ros.nav.automaton.HybridAutomaton` per milestone,
  intermediate ones passed on a looser goal test without stopping, the last one on the
  full test.

Everything here is ROS-free; files are in :mod:`anglenav_ros.nav.route_store`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from itertools import combinations

import numpy as np

from anglenav_ros.common.errors import ConfigError, RouteError
from anglenav_ros.nav.angles import wrap_angle
from anglenav_ros.nav.automaton import AutomatonConfig, Decision, HybridAutomaton, State
from anglenav_ros.nav.precision import position_error_per_noise
from anglenav_ros.nav.snapshot import MIN_LANDMARKS, Snapshot

__all__ = [
    "DIRECTIONS",
    "Localisation",
    "Milestone",
    "Route",
    "RouteAutomaton",
    "RouteDecision",
    "RouteFollower",
    "RouteTeacher",
    "TeachConfig",
    "best_triple",
    "in_triangle",
    "localise",
    "view_precision",
]

DIRECTIONS = ("reverse", "forward")
#: A precision milestone needs the precision factor at the last milestone under this share
#: of ``max_precision``: where no landmarks do better, milestones are not piled up.
PRECISION_HYSTERESIS = 0.5


@dataclass(frozen=True, eq=False)
class Milestone:
    """One place on a route: every landmark seen there and, if known, their widths (rad)."""

    snapshot: Snapshot
    widths: Mapping[str, float] = field(default_factory=dict)

    @property
    def ids(self) -> tuple[str, ...]:
        """Landmark ids seen at the milestone."""
        return self.snapshot.ids


@dataclass(frozen=True, eq=False)
class Route:
    """Milestones in taught order and the landmark triple of each leg between them.

    ``legs[k]`` joins ``milestones[k]`` and ``milestones[k + 1]``; its landmarks (at
    least three, unique) must be in both milestones' snapshots.  Raises RouteError
    naming the fault otherwise.
    """

    name: str
    milestones: tuple[Milestone, ...]
    legs: tuple[tuple[str, ...], ...]

    def __post_init__(self) -> None:
        milestones = tuple(self.milestones)
        legs = tuple(tuple(leg) for leg in self.legs)
        if not milestones:
            raise RouteError(f"route {self.name!r} has no milestone")
        if len(legs) != len(milestones) - 1:
            raise RouteError(f"route {self.name!r}: {len(milestones)} milestones need "
                             f"{len(milestones) - 1} legs, got {len(legs)}")
        for k, leg in enumerate(legs):
            if len(leg) < MIN_LANDMARKS or len(set(leg)) != len(leg):
                raise RouteError(f"route {self.name!r}: leg {k} needs at least "
                                 f"{MIN_LANDMARKS} distinct landmarks, got {list(leg)}")
            for end in (k, k + 1):
                absent = [i for i in leg if i not in milestones[end].ids]
                if absent:
                    raise RouteError(f"route {self.name!r}: leg {k} landmarks {absent} are "
                                     f"not in milestone {end} ({list(milestones[end].ids)})")
        object.__setattr__(self, "milestones", milestones)
        object.__setattr__(self, "legs", legs)

    def __len__(self) -> int:
        return len(self.milestones)

    @property
    def landmark_sets(self) -> list[tuple[str, ...]]:
        """The distinct leg landmark sets, in route order (one set per stretch of view)."""
        out: list[tuple[str, ...]] = []
        for leg in self.legs:
            if not out or set(out[-1]) != set(leg):
                out.append(leg)
        return out

    def view_changes(self) -> list[int]:
        """Indices of the milestones where the leg's landmarks change."""
        return [k for k in range(1, len(self.legs)) if set(self.legs[k - 1]) != set(self.legs[k])]


# --------------------------------------------------------------------------- geometry


def view_precision(bearings: Mapping[str, float], widths: Mapping[str, float],
                   ids: Sequence[str], landmark_radius: float) -> float:
    """Position error (m) per radian of bearing noise at the robot, from one view.

    Landmark ranges come from their apparent widths (a cylinder of ``landmark_radius``
    seen ``w`` wide is ``r / sin(w / 2)`` away), so :func:`position_error_per_noise` can
    be evaluated without a map.  ``inf`` when a width is unknown or the view degenerate.
    """
    points = []
    for i in ids:
        w = float(widths.get(i, math.nan))
        if not (math.isfinite(w) and 0.0 < w < math.pi) or i not in bearings:
            return math.inf
        d = landmark_radius / math.sin(0.5 * w)
        b = float(bearings[i])
        points.append((d * math.cos(b), d * math.sin(b)))
    return float(position_error_per_noise(np.array(points), np.zeros(2)))


def _spread(bearings: Mapping[str, float], ids: Sequence[str], largest: bool = False
            ) -> float:
    """Smallest (or largest) angular gap between ``ids`` seen around the observer (rad)."""
    b = sorted(float(bearings[i]) % (2.0 * math.pi) for i in ids)
    gaps = [b[k + 1] - b[k] for k in range(len(b) - 1)] + [b[0] + 2.0 * math.pi - b[-1]]
    return max(gaps) if largest else min(gaps)


def in_triangle(bearings: Mapping[str, float], ids: Sequence[str]) -> bool:
    """Whether the observer is inside the landmarks' convex hull: every gap < pi (rule 1)."""
    return _spread(bearings, ids, largest=True) < math.pi


def best_triple(candidates: Sequence[str], ends: Sequence[Milestone],
                landmark_radius: float, max_range: float = math.inf) -> tuple[str, ...]:
    """The three of ``candidates`` best to home on at every milestone in ``ends``.

    First, the fewest landmarks farther than ``max_range`` from an end (by apparent
    width): a far landmark is a few pixels wide and, seen through a doorway, hidden by
    the door frame a step off the taught path.  Then the most ends inside the triple's
    triangle: there the basic law is certain (rule 1) and reaches the goal from anywhere
    on a direct path, where outside it the complementary law's wide detours meet walls.
    Then the worst :func:`view_precision` over the ends; where widths are unknown, the
    widest smallest separation.  Ties keep the configured (candidate) order.
    """
    if len(candidates) < MIN_LANDMARKS:
        raise RouteError(f"need {MIN_LANDMARKS} landmarks for a leg, have {list(candidates)}")
    limit = 2.0 * math.asin(min(landmark_radius / max_range, 1.0)) \
        if math.isfinite(max_range) else 0.0
    best: tuple[int, int, float, float, tuple[str, ...]] | None = None
    for triple in combinations(candidates, MIN_LANDMARKS):
        views = [m.snapshot.as_dict() for m in ends]
        far = sum(any(float(m.widths.get(i, math.inf)) < limit for m in ends) for i in triple)
        outside = sum(not in_triangle(b, triple) for b in views)
        worst = max(view_precision(b, m.widths, triple, landmark_radius)
                    for b, m in zip(views, ends))
        spread = min(_spread(b, triple) for b in views)
        key = (far, outside, worst if math.isfinite(worst) else math.inf, -spread, triple)
        if best is None or key[:4] < best[:4]:
            best = key
    assert best is not None
    return best[4]


# --------------------------------------------------------------------------- teaching


@dataclass(frozen=True)
class TeachConfig:
    """When :class:`RouteTeacher` captures milestones (angles in rad, precision m/rad).

    lost_frames: consecutive observations without a landmark that mean it is lost
        (shorter gaps, e.g. a person passing, are bridged).
    backoff_frames: a milestone forced by a landmark being lost is put this many
        observations before it was last seen, well inside its view.
    min_spacing_frames: observations between milestones at least (automatic ones).
    max_bearing_change: a milestone when any landmark kept in view has turned by more
        than this relative to the others since the last milestone.
    max_precision: a milestone before the precision factor of the best three landmarks
        kept in view grows past this (0.35 m per degree of bearing noise by default),
        when it was under half of it at the last milestone.
    new_set_size: this many landmarks in view that the last milestone did not see, for
        ``backoff_frames`` observations, are a new set: a milestone, so the next leg can
        use them.
    still_frames: observations averaged into the first and last milestone (the robot
        stands still there; these are the goals of the two repeat directions).
    landmark_radius: m, to turn apparent widths into ranges for the precision factor.
    max_range: m; a leg avoids landmarks farther than this from its milestones (at 12 m
        a 0.3 m cylinder is 5 pixels of a 1024-pixel panorama; seen through a doorway it
        is hidden by the frame a step off the taught path).
    """

    lost_frames: int = 3
    backoff_frames: int = 10
    min_spacing_frames: int = 5
    max_bearing_change: float = math.radians(30.0)
    max_precision: float = 20.0
    new_set_size: int = 3
    still_frames: int = 5
    landmark_radius: float = 0.15
    max_range: float = 12.0

    def __post_init__(self) -> None:
        for name in ("lost_frames", "backoff_frames", "min_spacing_frames", "new_set_size",
                     "still_frames"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ConfigError(f"route teaching {name} must be an integer >= 1, "
                                  f"got {value!r}")
        for name in ("max_bearing_change", "max_precision", "landmark_radius", "max_range"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(f"route teaching {name} must be finite and > 0, "
                                  f"got {value!r}")


@dataclass(frozen=True)
class _Frame:
    bearings: dict[str, float]
    widths: dict[str, float]


def _mean_view(frames: Sequence[_Frame]) -> Milestone:
    """Circular mean of the landmarks seen in every one of ``frames``."""
    ids = [i for i in frames[0].bearings if all(i in f.bearings for f in frames)]
    if len(ids) < MIN_LANDMARKS:
        raise RouteError(f"only {ids} stayed in view while standing still: a milestone "
                         f"needs {MIN_LANDMARKS}")
    bearings = [math.atan2(sum(math.sin(f.bearings[i]) for f in frames),
                           sum(math.cos(f.bearings[i]) for f in frames)) for i in ids]
    widths = {i: float(np.median([f.widths[i] for f in frames if i in f.widths]))
              for i in ids if any(i in f.widths for f in frames)}
    return Milestone(Snapshot(tuple(ids), np.array(bearings)), widths)


def _frame_milestone(frame: _Frame) -> Milestone:
    ids = tuple(frame.bearings)
    if len(ids) < MIN_LANDMARKS:
        raise RouteError(f"a milestone needs {MIN_LANDMARKS} landmarks in view, saw "
                         f"{list(ids)}")
    return Milestone(Snapshot(ids, np.array([frame.bearings[i] for i in ids])),
                     {i: w for i, w in frame.widths.items() if i in frame.bearings})


class RouteTeacher:
    """Builds a :class:`Route` from the observations of a taught drive (see module doc).

    Feed every observation (``{id: bearing}`` of the landmarks seen, optional widths) to
    :meth:`observe`; the first ``still_frames`` ones (robot standing) make milestone 0.
    :meth:`finish` closes the route with the last ``still_frames`` observations (robot
    standing again).  RouteError when the view leaves fewer than three landmarks in
    common between two places that must be joined.
    """

    def __init__(self, name: str, config: TeachConfig | None = None,
                 landmark_order: Sequence[str] | None = None) -> None:
        self.name = str(name)
        self.config = config or TeachConfig()
        self._order = list(landmark_order) if landmark_order is not None else None
        self.milestones: list[Milestone] = []
        self.legs: list[tuple[str, ...]] = []
        self.reasons: list[str] = []
        #: observation number (0-based, in :meth:`observe` order) each milestone was seen at
        self.milestone_observations: list[int] = []
        self._frames: list[_Frame] = []  # since the last milestone, [0] = its frame
        self._inside = False  # a triangle held the last milestone and the last view
        self.observations = 0

    def _ordered(self, bearings: Mapping[str, float]) -> dict[str, float]:
        keys = [i for i in self._order if i in bearings] if self._order is not None \
            else sorted(bearings)
        return {i: float(bearings[i]) for i in keys if math.isfinite(float(bearings[i]))}

    def observe(self, bearings: Mapping[str, float],
                widths: Mapping[str, float] | None = None) -> Milestone | None:
        """Take one observation; return the milestone it made, if any."""
        b = self._ordered(bearings)
        w = {i: float(v) for i, v in (widths or {}).items() if i in b}
        self._frames.append(_Frame(b, w))
        self.observations += 1
        cfg = self.config
        if not self.milestones:
            if len(self._frames) < cfg.still_frames:
                return None
            window = self._frames[-cfg.still_frames:]
            try:
                first = _mean_view(window)
            except RouteError:
                self._frames = self._frames[1:]  # not yet three steady landmarks
                return None
            self.milestones.append(first)
            self.reasons.append("start")
            self.milestone_observations.append(self.observations - 1)
            self._frames = [_Frame(first.snapshot.as_dict(), dict(first.widths))]
            return first
        return self._check()

    def add_milestone(self) -> Milestone:
        """Make a milestone at the latest observation (by hand); RouteError if it cannot."""
        if not self.milestones:
            raise RouteError("no route started: the first milestone is not taken yet")
        if len(self._frames) < 2:
            raise RouteError("no observation since the last milestone")
        return self._close(len(self._frames) - 1, "by hand")

    def finish(self) -> Route:
        """Close the route at the last observations (robot standing); return it."""
        if not self.milestones:
            raise RouteError(f"route {self.name!r}: no milestone (teaching saw fewer than "
                             f"{self.config.still_frames} steady views of three landmarks)")
        if len(self._frames) > 1:
            tail = self._frames[1:][-self.config.still_frames:]
            end = _mean_view(tail)
            self._close_with(end, len(self._frames) - len(tail), "end")
        return Route(self.name, tuple(self.milestones), tuple(self.legs))

    # -- internals ---------------------------------------------------------------------

    def _kept(self, frames: Sequence[_Frame]) -> list[str]:
        """Landmarks seen at both ends of ``frames`` and never lost in between."""
        limit = self.config.lost_frames
        kept = []
        for i in frames[0].bearings:
            if i not in frames[-1].bearings:
                continue
            run = 0
            for f in frames:
                run = 0 if i in f.bearings else run + 1
                if run >= limit:
                    break
            else:
                kept.append(i)
        return kept

    def _lost_start(self, frames: Sequence[_Frame], i: str) -> int:
        """Index of the first miss of the run that lost ``i`` (len(frames) if none)."""
        run = 0
        for k, f in enumerate(frames):
            run = 0 if i in f.bearings else run + 1
            if run >= self.config.lost_frames:
                return k - run + 1
        return len(frames)

    def _check(self) -> Milestone | None:
        cfg = self.config
        frames = self._frames
        now = len(frames) - 1
        start = frames[0]
        # landmarks of the last milestone not (yet) lost for good
        alive = []
        for i in start.bearings:
            if self._lost_start(frames, i) == len(frames):
                alive.append(i)
        if len(alive) < MIN_LANDMARKS:
            lost_at = min(self._lost_start(frames, i) for i in start.bearings
                          if i not in alive)
            end = max(min(cfg.min_spacing_frames, lost_at - 1), lost_at - 1 - cfg.backoff_frames)
            return self._close_lost(max(end, 1), lost_at)
        if now < cfg.min_spacing_frames:
            return None
        current = frames[-1]
        seen = [i for i in alive if i in current.bearings]
        if len(seen) >= MIN_LANDMARKS:
            ref = seen[0]
            turned = max(abs(wrap_angle((current.bearings[i] - current.bearings[ref])
                                   - (start.bearings[i] - start.bearings[ref])))
                         for i in seen[1:])
            if turned > cfg.max_bearing_change:
                return self._close(now, "bearings changed")
            precise_then = min(view_precision(start.bearings, start.widths, t,
                                              cfg.landmark_radius)
                               for t in combinations(seen, MIN_LANDMARKS))
            precise_now = min(view_precision(current.bearings, current.widths, t,
                                             cfg.landmark_radius)
                              for t in combinations(seen, MIN_LANDMARKS))
            if (precise_then <= PRECISION_HYSTERESIS * cfg.max_precision < cfg.max_precision
                    < precise_now and math.isfinite(precise_now)):
                return self._close(now - 1, "precision")
            inside = any(in_triangle(start.bearings, t) and in_triangle(current.bearings, t)
                         for t in combinations(seen, MIN_LANDMARKS))
            if self._inside and not inside:
                return self._close(now - 1, "left the triangle")
            self._inside = inside
        # new landmarks count once seen for backoff_frames: the milestone is then that far
        # inside their view, not on its edge
        recent = frames[-cfg.backoff_frames:]
        new = [i for i in current.bearings if i not in start.bearings
               and len(frames) > cfg.backoff_frames and all(i in f.bearings for f in recent)]
        if len(new) >= cfg.new_set_size and len(self._kept(frames)) >= MIN_LANDMARKS:
            return self._close(now, "new landmarks")
        return None

    def _close_lost(self, end: int, lost_at: int) -> Milestone:
        """Close the leg at ``end`` or later (before ``lost_at``), keeping three for the next."""
        frames = self._frames
        for k in range(end, max(lost_at, end + 1)):
            if (len(frames[k].bearings) >= MIN_LANDMARKS
                    and len(self._kept(frames[:k + 1])) >= MIN_LANDMARKS
                    and len(self._kept(frames[k:])) >= MIN_LANDMARKS):
                return self._close(k, "landmark lost")
        raise RouteError(
            f"route {self.name!r}: after observation {self.observations} no three landmarks "
            f"stay in view between milestone {len(self.milestones) - 1} "
            f"({list(frames[0].bearings)}) and here ({list(frames[-1].bearings)}); teach "
            "a slower path, add a milestone by hand earlier, or add landmarks")

    def _close(self, end: int, reason: str) -> Milestone:
        return self._close_with(_frame_milestone(self._frames[end]), end, reason)

    def _close_with(self, milestone: Milestone, end: int, reason: str) -> Milestone:
        frames = self._frames[:end + 1]
        kept = [i for i in self._kept(frames) if i in milestone.ids]
        if len(kept) < MIN_LANDMARKS:
            raise RouteError(
                f"route {self.name!r}: only {kept} stayed in view since milestone "
                f"{len(self.milestones) - 1}; a leg needs {MIN_LANDMARKS}")
        leg = best_triple(kept, (self.milestones[-1], milestone), self.config.landmark_radius,
                          self.config.max_range)
        self.milestones.append(milestone)
        self.legs.append(leg)
        self.reasons.append(reason)
        self.milestone_observations.append(self.observations - len(self._frames) + end)
        self._frames = [_Frame(milestone.snapshot.as_dict(), dict(milestone.widths)),
                        *self._frames[end + 1:]]
        self._inside = False
        return milestone


# --------------------------------------------------------------------------- localising


@dataclass(frozen=True)
class Localisation:
    """Best milestone for a view: its index, the bearing mismatch (rad), landmarks shared."""

    index: int
    mismatch: float
    common: tuple[str, ...]


def localise(route: Route, bearings: Mapping[str, float],
             absent_penalty: float = math.radians(10.0)) -> Localisation:
    """The milestone whose landmarks are seen and whose bearings best match this view.

    For each milestone with at least three of its landmarks in view, the mismatch is the
    RMS wrapped difference of their bearings relative to the first shared one (the robot's
    heading does not matter), plus ``absent_penalty`` times the share of the milestone's
    landmarks not in view.  RouteError when no milestone shares three landmarks.
    """
    best: Localisation | None = None
    for k, m in enumerate(route.milestones):
        common = tuple(i for i in m.ids if i in bearings)
        if len(common) < MIN_LANDMARKS:
            continue
        ref = common[0]
        stored = m.snapshot.as_dict()
        diffs = [wrap_angle((float(bearings[i]) - float(bearings[ref]))
                            - (stored[i] - stored[ref])) for i in common[1:]]
        mismatch = math.sqrt(sum(d * d for d in diffs) / len(diffs)) \
            + absent_penalty * (1.0 - len(common) / len(m.ids))
        if best is None or mismatch < best.mismatch:
            best = Localisation(k, mismatch, common)
    if best is None:
        raise RouteError(f"route {route.name!r}: no milestone has three of the landmarks in "
                         f"view ({sorted(bearings)})")
    return best


# --------------------------------------------------------------------------- repeating


@dataclass(frozen=True)
class RouteDecision:
    """One step of a repeat: the automaton's decision and where on the route it is.

    ``target`` is the route index of the milestone homed to, ``step`` its place (1-based)
    in this repeat's ``steps`` milestones, ``landmarks`` the leg's ids, ``done`` true once
    the last milestone passed its full goal test.
    """

    decision: Decision
    target: int
    step: int
    steps: int
    landmarks: tuple[str, ...]
    done: bool = False
    passed: bool = False


class RouteFollower:
    """Repeats a route milestone by milestone (``reverse`` or ``forward``).

    ``start``: route index to begin at; None = :func:`localise` on the first
    observation.  ``config`` is the full goal test of the last milestone (the homing
    node's); intermediate milestones use it with ``goal_tolerance = pass_tolerance``
    and ``reached_count = pass_count``, and the next one is taken at once (no stop).
    If the next leg's landmarks are not all in view when a milestone passes that test,
    the robot homes on to the milestone on the full test first (it saw them there).
    """

    def __init__(self, route: Route, direction: str = "reverse", start: int | None = None,
                 config: AutomatonConfig | None = None,
                 pass_tolerance: float = math.radians(3.0), pass_count: int = 1) -> None:
        if direction not in DIRECTIONS:
            raise ConfigError(f"route direction must be one of {DIRECTIONS}, got "
                              f"{direction!r}")
        if start is not None and not 0 <= int(start) < len(route):
            raise ConfigError(f"route {route.name!r} has milestones 0..{len(route) - 1}, "
                              f"got start {start!r}")
        self.route = route
        self.direction = direction
        self.config = config or AutomatonConfig()
        if not (math.isfinite(pass_tolerance) and pass_tolerance >= self.config.goal_tolerance):
            raise ConfigError(f"pass_tolerance must be >= the goal tolerance "
                              f"({self.config.goal_tolerance!r} rad), got {pass_tolerance!r}")
        self.pass_config = replace(self.config, goal_tolerance=float(pass_tolerance),
                                   reached_count=int(pass_count))
        self._start = None if start is None else int(start)
        self.plan: list[tuple[int, tuple[str, ...]]] = []
        self.position = 0
        self.automaton: HybridAutomaton | None = None
        self.done = False
        self._settling = False

    def _make_plan(self, start: int, seen: Mapping[str, float]) -> None:
        route = self.route
        last = len(route) - 1
        if last == 0:
            self.plan = [(0, route.milestones[0].ids)]
            return
        if self.direction == "reverse":
            order = list(range(start, -1, -1))
            legs = {m: route.legs[m] for m in order if m < last}
            first = [route.legs[start]] if start < last else []
            first += [route.legs[start - 1]] if start > 0 else []
        else:
            order = list(range(start, last + 1))
            legs = {m: route.legs[m - 1] for m in order if m > 0}
            first = [route.legs[start - 1]] if start > 0 else []
            first += [route.legs[start]] if start < last else []
        in_view = [leg for leg in first if all(i in seen for i in leg)]
        legs[start] = (in_view or first)[0]
        self.plan = [(m, legs[m]) for m in order]

    def _automaton(self) -> HybridAutomaton:
        target, leg = self.plan[self.position]
        final = self.position == len(self.plan) - 1
        goal = self.route.milestones[target].snapshot.subset(leg)
        return HybridAutomaton(goal, self.config if final else self.pass_config)

    @property
    def target(self) -> int | None:
        """Route index of the milestone being homed to (None before the first step)."""
        return self.plan[self.position][0] if self.plan else None

    def begin(self, bearings: Mapping[str, float]) -> None:
        """Plan the repeat from this view: localise (unless ``start`` was given), choose legs.

        Called by the first :meth:`step` if not before; RouteError when no milestone
        shares three landmarks with the view.
        """
        start = self._start if self._start is not None \
            else localise(self.route, bearings).index
        self._make_plan(start, bearings)
        self.position = 0
        self.automaton = self._automaton()

    def step(self, bearings: Mapping[str, float],
             widths: Mapping[str, float] | None = None) -> RouteDecision:
        """Process one observation ``{id: bearing}`` of the landmarks seen (others absent).

        Uses :meth:`HybridAutomaton.step_partial`, so a leg landmark out of view means
        LOST (zero motion) unless the automaton config bridges occlusions.
        """
        if not self.plan:
            self.begin(bearings)
        assert self.automaton is not None
        passed = False
        decision = self.automaton.step_partial(bearings, widths)
        while (decision.state == State.REACHED and not self.done
               and self.position < len(self.plan) - 1):
            upcoming = self.plan[self.position + 1][1]
            if not self._settling and not all(i in bearings for i in upcoming):
                # Passed on the loose test, but the next leg is not in view from here:
                # home on to the milestone itself (the full test), where it was seen.
                self._settling = True
                target, leg = self.plan[self.position]
                self.automaton = HybridAutomaton(
                    self.route.milestones[target].snapshot.subset(leg), self.config)
                decision = self.automaton.step_partial(bearings, widths)
                continue
            self.position += 1  # intermediate milestone passed: on to the next at once
            self._settling = False
            passed = True
            self.automaton = self._automaton()
            decision = self.automaton.step_partial(bearings, widths)
        if decision.state == State.REACHED and self.position == len(self.plan) - 1:
            self.done = True
        target, leg = self.plan[self.position]
        return RouteDecision(decision, target, self.position + 1, len(self.plan), leg,
                             self.done, passed)


class RouteAutomaton:
    """A :class:`RouteFollower` behind the interface of :class:`HybridAutomaton`.

    What drives one automaton drives a whole route with it: ``goal`` is the leg snapshot
    of the milestone homed to now, ``step(None)`` stops (LOST) like the automaton's,
    ``state`` is REACHED only once the last milestone passed its full test, and
    ``history`` runs over every milestone.  ``on_progress`` is called with each
    :class:`RouteDecision`.  :meth:`RouteFollower.begin` must have planned the repeat.
    """

    def __init__(self, follower: RouteFollower,
                 on_progress: Callable[[RouteDecision], None] | None = None) -> None:
        if follower.automaton is None:
            raise RouteError("RouteAutomaton: the follower has no plan (call begin first)")
        self.follower = follower
        self.on_progress = on_progress
        self.history: list[State] = [State.IDLE]
        self.last: RouteDecision | None = None

    @property
    def goal(self) -> Snapshot:
        """Snapshot (leg landmarks) of the milestone being homed to."""
        assert self.follower.automaton is not None
        return self.follower.automaton.goal

    @property
    def state(self) -> State:
        """REACHED once the route is done, else the current milestone automaton's state."""
        if self.follower.done:
            return State.REACHED
        assert self.follower.automaton is not None
        return self.follower.automaton.state

    def _record(self, step: RouteDecision) -> Decision:
        state = State.REACHED if step.done else step.decision.state
        if self.history[-1] != state:
            self.history.append(state)
        self.last = step
        if self.on_progress is not None:
            self.on_progress(step)
        d = step.decision
        return Decision(state, d.motion, d.error, d.law, d.rule,
                        {**d.extras, "milestone": float(step.target)})

    def step_partial(self, bearings: Mapping[str, float],
                     widths: Mapping[str, float] | None = None) -> Decision:
        """One observation of whatever landmarks were seen (see :meth:`RouteFollower.step`)."""
        return self._record(self.follower.step(bearings, widths))

    def step(self, current: Snapshot | None,
             widths: Mapping[str, float] | None = None) -> Decision:
        """One snapshot (or None: no fresh bearings, stop)."""
        if current is None:
            assert self.follower.automaton is not None
            d = self.follower.automaton.step(None)
            if self.history[-1] != d.state:
                self.history.append(d.state)
            return d
        return self.step_partial(current.as_dict(), widths)
