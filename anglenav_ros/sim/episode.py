"""One homing run in-process: renderer -> tracker -> hybrid automaton -> shaper -> base.

The same core objects the nodes use, stepped in simulated time without DDS (the
paper's protocol, Sec. V): the robot is put at the goal, the goal snapshot T is taken
from a rendered panorama through the tracker, the robot is moved to the start, and every
camera frame is tracked, turned into a snapshot A, fed to the hybrid automaton (Fig. 6)
whose motion vector (Eq. 1-2 or Algorithm 1) the command shaper turns into a limited
(v, w) command for the simulated base.  The run ends when the automaton reports
*reached*, the base touches a wall or an obstacle, or the time limit passes.  With
solid landmarks, a goal where a landmark is wholly hidden behind another is recorded
bridged, as the homing node's capture records it: the robot is walked into the goal
with the occlusion bridge tracking (:meth:`_Loop.capture_in_shadow`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.angles import circular_mean
from anglenav_ros.nav.automaton import AutomatonConfig, Decision, HybridAutomaton, State
from anglenav_ros.nav.clearance import ClearanceConfig, keep_clear_motion
from anglenav_ros.nav.command_shaping import BaseLimits, CommandShaper, ShaperGains, Velocity
from anglenav_ros.nav.snapshot import Snapshot
from anglenav_ros.nav.solid_landmarks import OcclusionBridge, bridged_goal_bearings
from anglenav_ros.sim.kinematics import Pose2D, UnicycleBase
from anglenav_ros.sim.render import Effects, Renderer
from anglenav_ros.sim.world import World

__all__ = [
    "STATE_CODES",
    "EpisodeConfig",
    "EpisodeResult",
    "Sensor",
    "TrackerSensor",
    "TruthSensor",
    "make_tracker",
    "run_episode",
]

#: Frames of the walk into a goal in a landmark's shadow (the capture's bridge sees the
#: landmark go behind its occluder), and the farthest start of that walk from the goal (m).
WALK_IN_FRAMES = 40
WALK_IN_MAX = 2.0

#: Integer code of each automaton state in :attr:`EpisodeResult.path` (column 3).
STATE_CODES: dict[str, int] = {s.value: i for i, s in enumerate(State)}


class Sensor(Protocol):
    """Turns a rendered frame into bearings {id: rad}; unseen landmarks are left out."""

    def __call__(self, image: np.ndarray, truth: Mapping[str, Any]) -> dict[str, float]:
        """Return the bearings seen in one frame."""

    def reset(self) -> None:
        """Forget tracking state (after a teleport)."""


class TrackerSensor:
    """Bearings from the real colour-blob tracker (``tracker.BlobTracker``) on the image."""

    def __init__(self, tracker: Any) -> None:
        self.tracker = tracker
        self.last_widths: dict[str, float] = {}

    def __call__(self, image: np.ndarray, truth: Mapping[str, Any]) -> dict[str, float]:
        """Run the tracker on ``image``; ground truth is ignored."""
        detections = self.tracker.process(image)
        self.last_widths = {ident: float(det.width) for ident, det in detections.items()}
        return {ident: float(det.bearing) for ident, det in detections.items()}

    def reset(self) -> None:
        """Reset the tracker's state."""
        self.tracker.reset()


class TruthSensor:
    """Ideal bearings from the renderer's ground truth (a baseline without the tracker).

    A landmark counts as seen when at least ``min_visible`` of it is visible (the tracker
    finds slivers two pixels wide).
    """

    def __init__(self, min_visible: float = 0.0) -> None:
        self.min_visible = float(min_visible)
        self.last_widths: dict[str, float] = {}

    def __call__(self, image: np.ndarray, truth: Mapping[str, Any]) -> dict[str, float]:
        """Return the true bearing of every sufficiently visible landmark."""
        self.last_widths = {ident: 2.0 * float(t.angular_radius) for ident, t in truth.items()}
        return {ident: float(t.bearing) for ident, t in truth.items()
                if t.visible_fraction >= self.min_visible}

    def reset(self) -> None:
        """Nothing to forget."""


def make_tracker(config_path: str | None = None) -> Any:
    """Return a ``tracker.BlobTracker`` from ``config/tracker.yaml`` (or ``config_path``)."""
    from anglenav_ros.sim.world import scene_path
    from anglenav_ros.vision.tracker import BlobTracker, TrackerConfig

    path = scene_path("tracker") if config_path is None else Path(config_path)
    return BlobTracker(TrackerConfig.from_yaml(path))


@dataclass(frozen=True)
class EpisodeConfig:
    """Timing and sensing of a run.

    camera_rate : Hz; one frame -> tracker -> automaton -> shaper step per frame.
    physics_rate : Hz; base integration steps (a multiple of ``camera_rate`` is best).
    max_time : s of simulated time before the run counts as failed (``timeout``).
    bearing_noise : rad; extra Gaussian noise on every measured bearing (the paper's open
        question on sensing uncertainty, Sec. VI).
    goal_frames : frames averaged (circular mean) into the goal snapshot.
    settle_time : s the base gets to ramp to a stop after *reached* before the error is
        measured.
    check_collisions : a touch of a wall or an obstacle ends the run (``collision``).
    solid_landmarks : pass the sensor's apparent landmark widths and partial bearings to
        the automaton (``HybridAutomaton.step_partial``): keep-out around near landmarks,
        and occlusion bridging when the automaton config enables it.  Off, the loop is the
        homing node's: a missing landmark means LOST and a stopped base.
    range_beams : beams of the simulated range sensor (a B21R's ring of 24 sonars) that
        feeds the range guard (:mod:`anglenav_ros.nav.clearance`); 0 = no sensor, no guard.
    range_max : m, the sensor's reach.
    clearance : where the range guard bends the motion vector.
    """

    camera_rate: float = 10.0
    physics_rate: float = 50.0
    max_time: float = 600.0
    bearing_noise: float = 0.0
    goal_frames: int = 1
    settle_time: float = 2.0
    check_collisions: bool = True
    solid_landmarks: bool = False
    range_beams: int = 24
    range_max: float = 3.0
    clearance: ClearanceConfig = field(default_factory=ClearanceConfig)

    def __post_init__(self) -> None:
        for name in ("camera_rate", "physics_rate", "max_time"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"EpisodeConfig.{name}: must be finite and > 0, "
                                  f"got {value!r}")
        if not (math.isfinite(self.bearing_noise) and self.bearing_noise >= 0):
            raise ConfigError(f"EpisodeConfig.bearing_noise: must be >= 0 rad, got "
                              f"{self.bearing_noise!r}")
        if int(self.range_beams) != self.range_beams or self.range_beams < 0:
            raise ConfigError(f"EpisodeConfig.range_beams: must be an integer >= 0, got "
                              f"{self.range_beams!r}")
        if not (self.range_max > 0):
            raise ConfigError(f"EpisodeConfig.range_max: must be > 0 m, got "
                              f"{self.range_max!r}")
        if int(self.goal_frames) != self.goal_frames or self.goal_frames < 1:
            raise ConfigError(f"EpisodeConfig.goal_frames: must be an integer >= 1, got "
                              f"{self.goal_frames!r}")


@dataclass
class EpisodeResult:
    """Outcome of one run (distances in m, times in s of simulated time)."""

    goal: tuple[float, float, float]
    start: tuple[float, float, float]
    final_pose: tuple[float, float, float]
    reached: bool
    final_error_m: float
    sim_time_s: float
    path_length_m: float
    straight_line_m: float
    states: list[str]
    laws: list[str]
    rules: list[str]
    failure: str = ""
    frames: int = 0
    lost_frames: int = 0
    wall_time_s: float = 0.0
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    @property
    def path_ratio(self) -> float:
        """Path length over the straight-line start-goal distance."""
        return self.path_length_m / self.straight_line_m if self.straight_line_m > 0 else 1.0

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary (no path)."""
        return {
            "goal": list(self.goal), "start": list(self.start),
            "final_pose": list(self.final_pose), "reached": self.reached,
            "final_error_m": self.final_error_m, "sim_time_s": self.sim_time_s,
            "path_length_m": self.path_length_m, "straight_line_m": self.straight_line_m,
            "path_ratio": self.path_ratio, "states": self.states, "laws": self.laws,
            "rules": self.rules, "failure": self.failure, "frames": self.frames,
            "lost_frames": self.lost_frames, "wall_time_s": self.wall_time_s,
        }


class _Loop:
    """The simulated robot: world, camera, sensor and base, stepped in sim time."""

    def __init__(self, world: World, renderer: Renderer, sensor: Sensor,
                 base: UnicycleBase, config: EpisodeConfig, rng: np.random.Generator) -> None:
        self.world, self.renderer, self.sensor, self.base = world, renderer, sensor, base
        self.config, self.rng = config, rng
        self.t = 0.0
        self.ids = world.landmark_ids
        self.beam_angles = np.linspace(-math.pi, math.pi, config.range_beams, endpoint=False)

    def observe(self) -> Snapshot | None:
        """Render the current view, run the sensor; None unless every landmark is seen."""
        bearings, _ = self.observe_partial()
        if any(ident not in bearings for ident in self.ids):
            return None
        return Snapshot.from_mapping({i: bearings[i] for i in self.ids}, self.ids)

    def observe_partial(self) -> tuple[dict[str, float], dict[str, float]]:
        """Render and sense: bearings of the landmarks seen (noise added), their widths."""
        x, y, yaw = self.base.pose
        frame = self.renderer.render(x, y, yaw, self.t)
        bearings = self.sensor(frame.image, frame.truth)
        if self.config.bearing_noise > 0:
            noise = self.rng.normal(0.0, self.config.bearing_noise, size=len(self.ids))
            bearings = {ident: bearings[ident] + float(n)
                        for ident, n in zip(self.ids, noise) if ident in bearings}
        widths = dict(getattr(self.sensor, "last_widths", {}))
        return bearings, widths

    def walk_in_start(self, gx: float, gy: float, hidden: Sequence[str]
                      ) -> tuple[float, float] | None:
        """Where to start a walk into a goal in a landmark's shadow; None if nowhere.

        The walk runs straight to the goal across the line from each hidden landmark
        through the landmark nearest the goal's line of sight to it (its occluder),
        from the goal's side of that line, so that the landmark goes behind its
        occluder on the side where the goal sees its centre (the side the study
        records, :func:`anglenav_ros.nav.reachability.goal_view`).  The first start,
        0.25 m apart out to ``WALK_IN_MAX``, from which every landmark is seen is used.
        """
        xy = {i: np.array([self.world.landmark(i).x, self.world.landmark(i).y])
              for i in self.ids}
        goal = np.array([gx, gy])
        h = hidden[0]
        to_h = xy[h] - goal
        def angle_from_h(i: str) -> float:
            d = xy[i] - goal
            return abs(math.atan2(float(to_h[0] * d[1] - to_h[1] * d[0]), float(to_h @ d)))

        occluder = min((i for i in self.ids if i != h), key=angle_from_h)
        axis = xy[h] - xy[occluder]
        normal = np.array([-axis[1], axis[0]]) / max(float(np.linalg.norm(axis)), 1e-12)
        if float(np.dot(normal, goal - xy[occluder])) < 0.0:
            normal = -normal
        yaw = self.base.pose.yaw
        for distance in np.arange(0.25, WALK_IN_MAX + 1e-9, 0.25):
            x, y = goal + distance * normal
            if (not self.world.room.contains(x, y, self.world.robot_radius)
                    or self.world.collides(x, y)):
                continue
            self.base.teleport(x, y, yaw)
            self.sensor.reset()
            bearings, _ = self.observe_partial()
            if all(i in bearings for i in self.ids):
                return float(x), float(y)
        return None

    def capture_in_shadow(self, gx: float, gy: float, frames: int
                          ) -> tuple[Snapshot, dict[str, float], dict[str, str]] | None:
        """A goal snapshot where a landmark is wholly hidden, recorded bridged.

        As a person would: drive the robot into the goal (:meth:`walk_in_start`) with
        the occlusion bridge tracking, then take ``frames`` frames at the goal; the
        hidden landmarks are recorded at their occluders' bearings, to the side they
        went behind (:func:`~anglenav_ros.nav.solid_landmarks.bridged_goal_bearings`,
        as the homing node's capture).  Returns the snapshot, the mean widths and
        ``{hidden: occluder}``; None if the walk or the bridge finds no occluder.
        """
        yaw = self.base.pose.yaw
        first, _ = self.observe_partial()
        hidden_ids = [i for i in self.ids if i not in first]
        start = self.walk_in_start(gx, gy, hidden_ids)
        if start is None:
            return None
        bridge = OcclusionBridge(self.ids, 1 << 40, 1 << 40)
        for k in range(WALK_IN_FRAMES + frames):
            t = min(1.0, k / WALK_IN_FRAMES)
            self.base.teleport(start[0] + t * (gx - start[0]), start[1] + t * (gy - start[1]),
                               yaw)
            bearings, widths = self.observe_partial()
            if bridge.fill(bearings, widths) is None:
                return None
            if k < WALK_IN_FRAMES:
                continue
            hidden = bridge.hidden()
            if k == WALK_IN_FRAMES:
                at_goal = hidden
                samples: list[dict[str, float]] = []
                sample_widths: list[dict[str, float]] = []
            if {i: o for i, (o, _) in hidden.items()} != {i: o for i, (o, _) in
                                                          at_goal.items()}:
                return None
            samples.append(bearings)
            sample_widths.append(widths)
        if not at_goal:
            return None
        seen = [i for i in self.ids if i not in at_goal]
        mean = {i: circular_mean([b[i] for b in samples]) for i in seen}
        try:
            goal = Snapshot.from_mapping(bridged_goal_bearings(mean, self.ids, at_goal),
                                         self.ids)
        except ValueError:
            return None
        widths = {i: float(np.mean([w.get(i, np.nan) for w in sample_widths]))
                  for i in self.ids}
        return goal, widths, {i: o for i, (o, _) in at_goal.items()}

    def guard(self, motion: np.ndarray) -> np.ndarray:
        """Range guard on M: bend it away from what the range sensor sees near."""
        if self.beam_angles.size == 0:
            return motion
        x, y, yaw = self.base.pose
        ranges = self.world.ranges(x, y, yaw, self.beam_angles, self.config.range_max)
        return keep_clear_motion(motion, self.beam_angles, ranges, self.config.clearance)

    def drive(self, command: Velocity, substeps: int, h: float) -> str | None:
        """Apply one control period's command as ``substeps`` physics steps of ``h`` s.

        With collision checks on, stops at the first contact and returns what was
        touched (a landmark id, "wall"); None otherwise.
        """
        for _ in range(substeps):
            self.base.step(command.vx, command.wz, h, vy=command.vy)
            if self.config.check_collisions:
                touched = self.world.collides(self.base.pose.x, self.base.pose.y)
                if touched:
                    return touched
        return None

    def settle(self, shaper: CommandShaper, dt: float, substeps: int) -> None:
        """Ramp the base to a stop, for at most ``settle_time``: errors are taken at rest."""
        waited = 0.0
        while waited < self.config.settle_time and any(self.base.velocity):
            command = shaper.stop(dt)
            for _ in range(substeps):
                self.base.step(command.vx, command.wz, dt / substeps, vy=command.vy)
            waited += dt


def run_episode(world: World, goal: Sequence[float], start: Sequence[float], *,
                renderer: Renderer | None = None, sensor: Sensor | None = None,
                automaton_config: AutomatonConfig | None = None,
                limits: BaseLimits | None = None, gains: ShaperGains | None = None,
                config: EpisodeConfig | None = None, seed: int | None = None,
                slip: float = 0.0, law: str = "hybrid",
                on_step: Callable[[float, Pose2D, Decision], None] | None = None
                ) -> EpisodeResult:
    """Run one homing episode from ``start`` to ``goal`` poses ``(x, y, yaw)``.

    ``sensor`` defaults to the real tracker on ``config/tracker.yaml`` and ``renderer``
    to the default panorama with mild camera effects.  ``seed`` seeds noise and slip.
    Returns an :class:`EpisodeResult`; never raises for a failed run (see ``failure``).
    """
    cfg = config or EpisodeConfig()
    rng = np.random.default_rng(seed)
    renderer = renderer or Renderer(world, effects=Effects(), seed=int(rng.integers(2**31)))
    sensor = sensor or TrackerSensor(make_tracker())
    limits = limits or BaseLimits()
    base = UnicycleBase(limits, float(goal[0]), float(goal[1]), float(goal[2]),
                        seed=int(rng.integers(2**31)), slip=slip)
    loop = _Loop(world, renderer, sensor, base, cfg, rng)
    wall_start = time.perf_counter()
    gx, gy = float(goal[0]), float(goal[1])
    sx, sy = float(start[0]), float(start[1])
    straight = math.hypot(gx - sx, gy - sy)

    def result(reached: bool, failure: str, automaton: HybridAutomaton | None,
               laws: list[str], rules: list[str], path: list[tuple[float, ...]],
               frames: int = 0, lost: int = 0) -> EpisodeResult:
        x, y, yaw = base.pose
        return EpisodeResult(
            goal=(gx, gy, float(goal[2])), start=(sx, sy, float(start[2])),
            final_pose=(x, y, yaw), reached=reached,
            final_error_m=math.hypot(x - gx, y - gy), sim_time_s=loop.t,
            path_length_m=base.distance, straight_line_m=straight,
            states=[s.value for s in automaton.history] if automaton else [],
            laws=laws, rules=rules, failure=failure, frames=frames, lost_frames=lost,
            wall_time_s=time.perf_counter() - wall_start,
            path=np.asarray(path, dtype=float).reshape(-1, 4))

    # 1. goal snapshot, taken through the sensor like the capture_snapshot service
    sensor.reset()  # the robot was just put at the goal: nothing to track from before
    samples: list[Snapshot] = []
    goal_widths: list[dict[str, float]] = []
    for _ in range(cfg.goal_frames):
        snap = loop.observe()
        if snap is not None:
            samples.append(snap)
            goal_widths.append(dict(getattr(sensor, "last_widths", {})))
    goal_occluders: dict[str, str] | None = None
    if len(samples) < cfg.goal_frames and cfg.solid_landmarks:
        # a landmark wholly hidden at the goal: recorded bridged, as the node captures it
        shadow = loop.capture_in_shadow(gx, gy, cfg.goal_frames)
        if shadow is None:
            return result(False, "goal snapshot incomplete (a landmark hidden and no "
                          "occluder found)", None, [], [], [])
        goal_snapshot, bridged_widths, goal_occluders = shadow
        goal_widths = [bridged_widths]
    elif len(samples) < cfg.goal_frames:
        return result(False, "goal snapshot incomplete", None, [], [], [])
    else:
        goal_snapshot = Snapshot(world.landmark_ids, np.array(
            [circular_mean([s.bearings[k] for s in samples])
             for k in range(len(samples[0].ids))]))
    # 2. start: teleport, forget tracking, home
    base.teleport(sx, sy, float(start[2]))
    base.distance = 0.0
    sensor.reset()
    # solid landmarks: the goal's own view of the widths lets the keep-out approach a
    # goal near a landmark (KeepOut's goal_widths)
    widths_at_goal = {i: float(np.mean([w.get(i, np.nan) for w in goal_widths]))
                      for i in world.landmark_ids} if cfg.solid_landmarks else None
    automaton = HybridAutomaton(goal_snapshot, automaton_config, law=law,
                                goal_widths=widths_at_goal, goal_occluders=goal_occluders)
    shaper = CommandShaper(limits, gains)
    dt = 1.0 / cfg.camera_rate
    substeps = max(1, int(round(cfg.physics_rate / cfg.camera_rate)))
    h = dt / substeps
    path: list[tuple[float, ...]] = []
    laws: list[str] = []
    rules: list[str] = []
    frames = lost = 0
    loop.t = 0.0
    failure = "timeout"
    reached = False
    while loop.t < cfg.max_time:
        if cfg.solid_landmarks:
            bearings, widths = loop.observe_partial()
            decision = automaton.step_partial(bearings, widths)
            stopped = decision.state == State.LOST
        else:
            current = loop.observe()
            decision = automaton.step(current)
            stopped = current is None
        frames += 1
        if stopped:
            lost += 1
        if decision.law != "none" and (not laws or laws[-1] != decision.law):
            laws.append(decision.law)
        if decision.rule and decision.rule not in rules:
            rules.append(decision.rule)
        x, y, yaw = base.pose
        path.append((x, y, yaw, STATE_CODES[decision.state.value]))
        if on_step is not None:
            on_step(loop.t, base.pose, decision)
        if decision.state == State.REACHED:
            reached, failure = True, ""
            break
        # Speed follows the largest |Delta theta| as on the robot (the homing node does
        # the same): under the complementary law |M| nearly cancels far from the goal.
        command = (shaper.stop(dt) if stopped
                   else shaper.step(loop.guard(decision.motion), dt, decision.error))
        touched = loop.drive(command, substeps, h)
        loop.t += dt
        if touched:
            failure = f"collision with {touched}"
            break
    if failure == "timeout" and automaton.state == State.LOST:
        failure = "timeout while lost (a landmark unseen)"
    if reached:  # the base ramps to a stop before the error is measured
        loop.settle(shaper, dt, substeps)
        x, y, yaw = base.pose
        path.append((x, y, yaw, STATE_CODES[State.REACHED.value]))
    return result(reached, failure, automaton, laws, rules, path, frames, lost)
