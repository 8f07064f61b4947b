"""``homing`` node: landmark bearings in, base commands out, plus the goal-snapshot services.

Thin by design, and the same core loop as the in-process experiment
(:func:`anglenav_ros.sim.episode.run_episode`): each JointState on ``bearings`` (name =
landmark id, position = bearing, effort = confidence, velocity = apparent angular width
or empty; checked by :mod:`anglenav_ros.nav.bearing_input`) goes to the hybrid automaton
of Sec. IV (:class:`anglenav_ros.nav.automaton.HybridAutomaton`), which turns it into a
motion vector M.  With ``solid_landmarks`` (default) M is bent around near landmarks and
a single landmark hidden behind a nearer, wider one is bridged.  The range guard
(:mod:`anglenav_ros.nav.clearance`) bends M away from near returns of the latest fresh
``scan`` (in ``base_frame``), the command shaper turns M into a limited (v, w), the
:class:`~anglenav_ros.nav.command_shaping.HardLimitGuard` holds it to the base's hard
limits, and it goes out on ``cmd_vel`` as soon as the bearings arrive (``rate`` is the
ceiling).  ``capture_snapshot`` stores the current bearings as a goal
(:mod:`anglenav_ros.nav.snapshot_store`); ``start_homing`` / ``cancel_homing`` run it.
With ``solid_landmarks`` a landmark the node saw go behind a nearer one is recorded
bridged (a goal in its shadow, with ``occluders`` in the file) and homed to as such.

Safety structure (docs/safety.md):

- a managed (lifecycle) node: no command unless active, a bounded burst of zeros on
  deactivation; after a stop (reached, cancelled, lost) zeros for ``stop_hold``, then
  silence;
- the control path (bearings, scan, command timer, watchdog), cancel_homing, parameter
  and lifecycle services run on one executor that never touches a file or waits on the
  log's output; the services that read or write files (capture_snapshot, start_homing,
  the route services of :mod:`anglenav_ros.nodes.route_services`) belong to a helper
  node, ``<name>_goals``, spun by an executor and thread of its own
  (:class:`NodeRunner`), so a blocked goal file cannot delay a command or a stop.  (A
  multi-threaded executor would give the same isolation, but in rclpy it adds tens of
  milliseconds to the 99th percentile of bearings -> cmd_vel on a loaded machine.)
- files live in one directory fixed at start-up; goals are names, never paths;
- hard speed and acceleration limits are read-only; every command is clamped to them.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
import rclpy.utilities
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState, LaserScan
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from anglenav_ros.common.errors import AnglenavError, ConfigError, SnapshotError
from anglenav_ros.nav.automaton import Decision, HybridAutomaton, State
from anglenav_ros.nav.bearing_input import (
    Observation,
    frame_problem,
    parse_joint_state,
    scan_problem,
)
from anglenav_ros.nav.clearance import keep_clear_motion, nearest_per_sector
from anglenav_ros.nav.command_shaping import CommandShaper, HardLimitGuard, Velocity
from anglenav_ros.nav.snapshot import Snapshot
from anglenav_ros.nav.snapshot_store import (
    circular_mean,
    latest_snapshot,
    read_snapshot_file,
    save_snapshot,
    snapshot_path,
)
from anglenav_ros.nav.solid_landmarks import OcclusionBridge, bridged_goal_bearings
from anglenav_ros.nodes.homing_params import (
    ANY_LANDMARKS,
    PARAMETERS,
    automaton_config,
    check,
    clearance_config,
    gains,
    goal_directory,
    hard_limits,
    snapshot_directory,
    tuned_limits,
)
from anglenav_ros.nodes.node_threads import AsyncLog, NodeRunner
from anglenav_ros.nodes.route_services import (
    ROUTE_PARAMETERS,
    RouteServices,
    route_descriptor,
    route_parameter_problem,
)

__all__ = ["PARAMETERS", "HomingNode", "NodeRunner", "Observation", "main",
           "parse_joint_state", "scan_problem"]

WATCHDOG_PERIOD = 0.02  # s: how often staleness is checked, independent of the command rate
SHUTDOWN_ZEROS = 3  # zero commands on deactivation and shutdown
CAPTURE_BRIDGE_FRAMES = 1 << 40  # the capture's bridge only records, never drives: no budget
CAPTURE_BRIDGE_MAX_IDS = 32  # landmarks the capture's bridge tracks at most (its cost is n^2)
REPEAT_PERIODS = 1.5  # without fresh bearings the last command is repeated this late
TOKEN_CAPACITY = 1.5  # commands: bursts allowed by the rate ceiling (average <= rate)
INACTIVE = "inactive"  # homing_state when the lifecycle state is not active


class HomingNode(LifecycleNode):
    """The ``homing`` node (see the module docstring and docs/ros_integration.md)."""

    def __init__(self, node_name: str = "homing", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        for name, (default, _) in ROUTE_PARAMETERS.items():
            self.declare_parameter(name, default, route_descriptor(name))
        self._p: dict[str, Any] = {name: self.get_parameter(name).value
                                   for name in (*PARAMETERS, *ROUTE_PARAMETERS)}
        problem = check(self._p) or next(
            (why for name in ROUTE_PARAMETERS
             if (why := route_parameter_problem(name, self._p[name]))), "")
        if problem:
            raise ConfigError(f"invalid parameters: {problem}")
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._lock = threading.RLock()  # control state, shared with the goal services
        self._log = AsyncLog(self.get_logger(), "homing-log")
        # The services that do file work live on a node of their own, spun apart.
        self.goal_node = Node(f"{node_name}_goals", context=kwargs.get("context"),
                              namespace=kwargs.get("namespace"),
                              start_parameter_services=False)
        self.routes = self._route_services()

        self._hard = hard_limits(self._p)
        self._guard = HardLimitGuard(self._hard)
        self.shaper = CommandShaper(tuned_limits(self._p), gains(self._p),
                                    holonomic=bool(self._p["holonomic"]))
        self._clearance = clearance_config(self._p)
        self._stamped = bool(self._p["stamped"])
        self._base_frame = str(self._p["base_frame"])
        self._entities: list[tuple[str, Any]] = []
        self._cmd_pub: Any = None
        self._command_timer: Any = None
        self._diagnostics_timer: Any = None
        self._active = False
        self.finalized = False
        self._reset_run_state()
        self._last_captured: Path | None = None
        self._last_refusal = ""
        self._counts = {"bearings": 0, "commands": 0}
        self._diag_mark: tuple[int, dict[str, int]] = (self._now_ns(), dict(self._counts))

        if self._p["autostart"]:
            for step, trigger in (("configure", self.trigger_configure),
                                  ("activate", self.trigger_activate)):
                if trigger() != TransitionCallbackReturn.SUCCESS:
                    raise ConfigError(f"autostart: {step} failed (see the log)")

    # ------------------------------------------------------------------ run state

    def _reset_run_state(self) -> None:
        self._samples: deque[tuple[int, dict[str, float]]] = deque()
        self._width_samples: deque[dict[str, float]] = deque()  # widths of each sample
        # {hidden: (occluder, side)} of each sample, from the capture's occlusion bridge
        self._hidden_samples: deque[dict[str, tuple[str, float]]] = deque()
        self._capture_bridge: OcclusionBridge | None = None
        self._last_good_ns: int | None = None  # arrival (node clock) of the last valid msg
        self._last_stamp_ns = 0  # header stamp of that message (0 = none)
        self._bad_messages = 0
        self._automaton: HybridAutomaton | None = None
        self._solid = True  # solid_landmarks of the current homing run
        # Last valid scan: arrival (node clock), header stamp, beam angles, ranges, limits.
        self._scan: tuple[int, int, np.ndarray, np.ndarray, float, float] | None = None
        self._bad_scans = 0
        self._goal_path: Path | None = None
        self._decision: Decision | None = None
        self._pending = False  # a decision not yet sent
        self._lost_reason = ""
        self._state = INACTIVE
        self._stop_until_ns = 0
        self._homing_started_ns = 0
        self._last_command_ns: int | None = None
        self._tokens = TOKEN_CAPACITY
        self._tokens_ns: int | None = None

    # ------------------------------------------------------------------ lifecycle

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Create topics, services and timers (nothing is published until activated)."""
        try:
            self._create_interfaces()
        except Exception as exc:  # noqa: BLE001 - the lifecycle would swallow it unlogged
            self._log("error", f"configure failed: {exc}")
            self._destroy_interfaces()
            return TransitionCallbackReturn.FAILURE
        self._log(
            "info", f"homing configured: cmd_vel {'TwistStamped' if self._stamped else 'Twist'} "
            f"(frame {self._base_frame}) at most {self._p['rate']:g} Hz, hard limits "
            f"{self._hard.max_linear:g} m/s {self._hard.max_angular:g} rad/s, snapshots in "
            f"{self.snapshot_dir}")
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start accepting start_homing and publishing commands."""
        result = super().on_activate(state)  # enables the cmd_vel lifecycle publisher
        with self._lock:
            self._active = True
            self._set_state(State.IDLE.value)
        self._log("info", "homing ready (active)")
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop homing: a bounded burst of zero commands, then none while inactive."""
        with self._lock:
            self._automaton = None
            self._decision = None
            self._lost_reason = ""
            self._stop_until_ns = 0
            self.send_shutdown_zeros()
            self._active = False
            self._set_state(INACTIVE)
        self._log("info", f"homing deactivated: {SHUTDOWN_ZEROS} zero commands sent")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Destroy topics, services and timers; forget the bearings."""
        self._destroy_interfaces()
        with self._lock:
            self._reset_run_state()
        self.routes.reset()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Zero commands if active, then release everything."""
        with self._lock:
            if self._active:
                self.send_shutdown_zeros()
            self._active = False
        self._destroy_interfaces()
        self.finalized = True
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Leave the base stopped and return to unconfigured."""
        try:
            with self._lock:
                if self._active:
                    self.send_shutdown_zeros()
                self._active = False
        finally:
            self._destroy_interfaces()
        return TransitionCallbackReturn.SUCCESS

    def _create_interfaces(self) -> None:
        msg_type = TwistStamped if self._stamped else Twist
        # Depth 1 like Nav2's controller: only the newest command matters.
        command_qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                                 reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.VOLATILE)
        self._cmd_pub = self.create_lifecycle_publisher(
            msg_type, "cmd_vel", command_qos,
            qos_overriding_options=QoSOverridingOptions.with_default_policies())
        self._entities.append(("lifecycle_publisher", self._cmd_pub))
        # Transient local: a late subscriber gets the current state at once.  Depth 10
        # so that quick transitions (basic_uncertain -> basic_certain -> ...) all arrive.
        latched = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._state_pub = self.create_publisher(String, "homing_state", latched)
        self._error_pub = self.create_publisher(Float64, "homing_error", 10)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._entities += [("publisher", self._state_pub), ("publisher", self._error_pub),
                           ("publisher", self._diagnostics_pub)]
        sensor = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
        # The scan first: when both are waiting, the executor takes them in this order,
        # so the command computed on the bearings' arrival has the freshest scan.
        self._entities += [
            ("subscription", self.create_subscription(LaserScan, "scan", self._on_scan,
                                                      sensor)),
            ("subscription", self.create_subscription(
                JointState, "bearings", self._on_bearings, sensor,
                qos_overriding_options=QoSOverridingOptions.with_default_policies())),
        ]
        self._create_services()
        self._command_timer = self.create_timer(1.0 / float(self._p["rate"]), self._on_tick)
        self._entities.append(("timer", self._command_timer))
        self._entities.append(("timer", self.create_timer(WATCHDOG_PERIOD,
                                                          self._on_watchdog)))
        self._diagnostics_timer = self.create_timer(
            float(self._p["diagnostic_updater.period"]), self._publish_diagnostics)
        self._entities.append(("timer", self._diagnostics_timer))
        self._publish_state()

    def _create_services(self) -> None:
        """Services: those doing file work on the goal node, cancel on the control path.

        More file-backed services (e.g. route teach / repeat) belong on ``goal_node``
        too: they then run beside the control path, never in front of it; they change
        control state only under ``self._lock``, briefly, as ``_on_start`` does.
        """
        for name, callback in (("capture_snapshot", self._on_capture),
                               ("start_homing", self._on_start)):
            self._entities.append(("goal_service", self.goal_node.create_service(
                Trigger, name, callback)))
        self._entities += [(f"goal_{kind}", entity) for kind, entity in self.routes.create()]
        self._entities.append(("service", self.create_service(
            Trigger, "cancel_homing", self._on_cancel)))

    def _route_services(self) -> RouteServices:
        """Route teach / repeat (docs/routes.md), hosted on the goal node like start_homing."""
        def fresh() -> tuple[bool, str]:
            with self._lock:
                return self._fresh(self._now_ns())

        def busy() -> bool:
            with self._lock:
                return self._automaton is not None

        return RouteServices(
            self.goal_node, name=self.get_fully_qualified_name(), log=self._log,
            param=lambda name: self._p[name], start=self._start_route, busy=busy,
            fresh=fresh,
            parse=lambda n, p, e, w: parse_joint_state(n, p, e, float(self._p["min_confidence"]),
                                                       w),
            automaton_config=lambda: automaton_config(self._p),
            snapshot_dir=lambda: self.snapshot_dir,
            landmark_order=lambda: list(self._p["landmark_ids"]),
            overwrite=lambda: bool(self._p["overwrite_snapshots"]))

    def _destroy_interfaces(self) -> None:
        entities, self._entities = self._entities, []
        for kind, entity in reversed(entities):
            try:
                if kind == "timer":
                    entity.cancel()
                    self.destroy_timer(entity)
                elif kind == "lifecycle_publisher":
                    self.destroy_lifecycle_publisher(entity)
                elif kind == "publisher":
                    self.destroy_publisher(entity)
                elif kind == "subscription":
                    self.destroy_subscription(entity)
                elif kind == "service":
                    self.destroy_service(entity)
                elif kind == "goal_service":
                    self.goal_node.destroy_service(entity)
                elif kind == "goal_publisher":
                    self.goal_node.destroy_publisher(entity)
                elif kind == "goal_subscription":
                    self.goal_node.destroy_subscription(entity)
            except Exception:  # noqa: BLE001 - best effort while tearing down
                pass
        self._cmd_pub = self._command_timer = self._diagnostics_timer = None

    def destroy_node(self) -> None:
        """Stop the log thread, then destroy the goal node and this one."""
        self._log.close()
        self.goal_node.destroy_node()
        super().destroy_node()

    # ------------------------------------------------------------------ parameters

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Accept or refuse a change (no side effects: applied after, if accepted)."""
        proposed = dict(self._p)
        for param in params:
            if param.name == "use_sim_time" and bool(param.value) != self._sim_time:
                return self._refuse_parameters(
                    "use_sim_time is fixed at start-up (a stopped /clock would freeze the "
                    "watchdog)")
            if param.name in PARAMETERS or param.name in ROUTE_PARAMETERS:
                proposed[param.name] = param.value
        problem = check(proposed) or next(
            (why for p in params if p.name in ROUTE_PARAMETERS
             and (why := route_parameter_problem(p.name, p.value))), "")
        if problem:
            return self._refuse_parameters(problem)
        return SetParametersResult(successful=True)

    def _refuse_parameters(self, problem: str) -> SetParametersResult:
        self._last_refusal = f"parameters: {problem}"
        self._log("warning", f"parameter change refused: {problem}")
        return SetParametersResult(successful=False, reason=problem)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        """Apply an accepted change (post-set callback)."""
        changed = {p.name: p.value for p in params
                   if p.name in PARAMETERS or p.name in ROUTE_PARAMETERS}
        if not changed:
            return
        with self._lock:
            old = self._p
            self._p = {**old, **changed}
            self.shaper.limits = tuned_limits(self._p)
            self.shaper.gains = gains(self._p)
            self._clearance = clearance_config(self._p)
            capped = [n for n in ("max_linear", "max_angular", "max_linear_accel",
                                  "max_angular_accel")
                      if n in changed and float(changed[n]) > float(self._p[f"base_{n}"])]
        if capped:
            self._log("warning", f"{', '.join(capped)} above the base's hard limits: capped "
                      "at " + ", ".join(f"base_{n} {self._p['base_' + n]:g}" for n in capped))
        if "rate" in changed and changed["rate"] != old["rate"] and \
                self._command_timer is not None:
            self._replace_timer("_command_timer", 1.0 / float(changed["rate"]), self._on_tick)
        period = "diagnostic_updater.period"
        if period in changed and changed[period] != old[period] and \
                self._diagnostics_timer is not None:
            self._replace_timer("_diagnostics_timer", float(changed[period]),
                                self._publish_diagnostics)

    def _replace_timer(self, attribute: str, period: float, callback: Any) -> None:
        old = getattr(self, attribute)
        new = self.create_timer(period, callback)
        setattr(self, attribute, new)
        self._entities = [(k, new if e is old else e) for k, e in self._entities]
        old.cancel()
        self.destroy_timer(old)

    @property
    def snapshot_dir(self) -> Path:
        """Directory of captured snapshots (read-only parameter ``snapshot_dir``)."""
        return snapshot_directory(self._p)

    @property
    def goal_dir(self) -> Path:
        """Directory goals are read from (read-only ``goal_dir``, default snapshot_dir)."""
        return goal_directory(self._p)

    @property
    def state(self) -> str:
        """The published homing state."""
        return self._state

    @property
    def limits_in_force(self) -> tuple[Any, Any]:
        """(tuned limits capped by the hard ones, the hard limits)."""
        return self.shaper.limits, self._hard

    # ------------------------------------------------------------------ bearings

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _period_ns(self) -> int:
        return int(1e9 / float(self._p["rate"]))

    def _fresh(self, now_ns: int) -> tuple[bool, str]:
        """Whether the last valid bearings are recent enough to drive on, and why not."""
        if self._last_good_ns is None:
            return False, "no bearings received"
        timeout_ns = int(float(self._p["bearings_timeout"]) * 1e9)
        age = now_ns - self._last_good_ns
        if age < -timeout_ns:  # simulated time restarted, a bag looped
            return False, f"the clock jumped back {-age / 1e9:.2f} s"
        if self._p["use_header_stamp"] and self._last_stamp_ns:
            age = max(age, now_ns - self._last_stamp_ns)
        if age > timeout_ns:
            return False, f"bearings are stale ({age / 1e9:.2f} s old)"
        return True, ""

    def _on_bearings(self, msg: JointState) -> None:
        obs = parse_joint_state(msg.name, msg.position, msg.effort,
                                float(self._p["min_confidence"]), msg.velocity)
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        with self._lock:
            now = self._now_ns()
            self._counts["bearings"] += 1
            timeout_ns = int(float(self._p["bearings_timeout"]) * 1e9)
            if not obs.problem and self._p["use_header_stamp"] and stamp:
                hint = "; if the clocks differ, set use_header_stamp false"
                if stamp > now + timeout_ns:
                    obs = Observation({}, f"header stamp {stamp / 1e9:.3f} s is in the "
                                          f"future (now {now / 1e9:.3f} s){hint}")
                elif now - stamp > timeout_ns:
                    obs = Observation({}, f"header stamp is {(now - stamp) / 1e9:.2f} s old"
                                          f"{hint}")
            if obs.problem:
                self._bad_messages += 1
                self._last_refusal = f"bearings: {obs.problem}"
                self._log("warning", f"bearings refused: {obs.problem}", every=1.0,
                          key="bearings")
                if self._automaton is not None:
                    self._go_lost(f"bad bearings: {obs.problem}", now)
                return
            self._last_good_ns = now
            self._last_stamp_ns = stamp
            self._samples.append((now, obs.bearings))
            self._width_samples.append(obs.widths)
            self._hidden_samples.append(self._track_hidden(obs))
            horizon = now - int(float(self._p["capture_window"]) * 1e9)
            while len(self._samples) > 1 and self._samples[0][0] < horizon:
                self._samples.popleft()
                self._width_samples.popleft()
                self._hidden_samples.popleft()
            if self._automaton is not None and self._active:
                self._step(obs, now)

    def _track_hidden(self, obs: Observation) -> dict[str, tuple[str, float]]:
        """Run the capture's occlusion bridge on a good observation (solid landmarks on).

        Returns ``{hidden: (occluder, side)}`` of the landmarks wholly hidden behind a
        nearer one in this observation, as far as the bridge can tell (the landmark went
        behind it while tracked), so that a capture in a landmark's shadow can record
        the goal bridged.  The landmarks tracked are ``landmark_ids`` (with ``*``, every
        id seen so far; a new one restarts the tracking, and past
        ``CAPTURE_BRIDGE_MAX_IDS`` only the ids of this message are kept: a stream of
        ever new names cannot slow the control path).
        """
        if not self._p["solid_landmarks"]:
            self._capture_bridge = None
            return {}
        ids = tuple(self._p["landmark_ids"])
        bridge = self._capture_bridge
        if ids == (ANY_LANDMARKS,):
            known = bridge.ids if bridge is not None else ()
            ids = known + tuple(k for k in obs.bearings if k not in known)
            if len(ids) > CAPTURE_BRIDGE_MAX_IDS:
                ids = tuple(obs.bearings)
        if len(ids) > CAPTURE_BRIDGE_MAX_IDS:
            self._capture_bridge = None
            return {}
        if bridge is None or bridge.ids != ids:
            bridge = self._capture_bridge = OcclusionBridge(ids, CAPTURE_BRIDGE_FRAMES,
                                                            CAPTURE_BRIDGE_FRAMES)
        if len(ids) < 3 or not any(k in obs.bearings for k in ids):
            return {}
        if bridge.fill(obs.bearings, obs.widths) is None:
            return {}
        return bridge.hidden()

    def _step(self, obs: Observation, now: int) -> None:
        """Feed one good observation to the automaton; send the command it gives."""
        assert self._automaton is not None
        goal = self._automaton.goal
        missing = [k for k in goal.ids if k not in obs.bearings]
        if missing and not self._solid:
            self._go_lost(f"goal landmark(s) {missing} not in the bearings", now)
            return
        try:
            if self._solid:
                # Keep-out around near landmarks; hidden landmarks are bridged.
                decision = self._automaton.step_partial(obs.bearings, obs.widths)
            else:
                current = Snapshot.from_mapping({k: obs.bearings[k] for k in goal.ids},
                                                goal.ids)
                decision = self._automaton.step(current)
        except (AnglenavError, ValueError) as exc:  # never expected: validated above
            self._go_lost(f"bearings unusable: {exc}", now)
            return
        if decision.state == State.LOST:
            self._go_lost(f"goal landmark(s) {missing} not in the bearings" if missing
                          else "the automaton is lost", now)
            return
        if decision.extras.get("occluded"):
            self._log("info", f"goal landmark(s) {missing} hidden behind a nearer landmark: "
                      "carried at its bearing", every=2.0, key="occluded")
        if decision.extras.get("uncover"):
            self._log("info", "every other goal landmark is behind one: backing away from it",
                      every=2.0, key="uncover")
        if decision.extras.get("triple_handover"):
            why = "the triple got no nearer the goal for long" \
                if decision.extras.get("triple_stall") else \
                "a landmark of the triple stayed hidden"
            self._log("info", f"{why}: homing on {', '.join(self._automaton.triple)} "
                      "from here", every=2.0, key="triple_handover")
        no_scan = self._scan_problem(now)
        if no_scan and decision.state != State.REACHED:
            self._go_lost(no_scan, now)
            return
        if not (np.all(np.isfinite(decision.motion)) and decision.motion.shape == (2,)):
            self._go_lost(f"automaton gave a non-finite motion {decision.motion}", now)
            return
        if self._lost_reason:
            self._log("info", f"bearings usable again (was: {self._lost_reason}); resuming")
            self._lost_reason = ""
        self._decision = decision
        if decision.state == State.REACHED:
            self._finish_reached(decision, now)
        else:
            self._set_state(decision.state.value)
            self._pending = True
            self._send_if_allowed(now)  # the command first: the error is for people
        if math.isfinite(decision.error):
            self._error_pub.publish(Float64(data=float(decision.error)))

    # ------------------------------------------------------------------ scan

    def _on_scan(self, msg: LaserScan) -> None:
        """Keep the latest valid scan in the base frame; others are dropped with a warning."""
        problem = frame_problem(msg.header.frame_id, self._base_frame) or scan_problem(msg)
        with self._lock:
            now = self._now_ns()
            if problem:
                self._bad_scans += 1
                self._last_refusal = f"scan: {problem}"
                self._log("warning", f"scan refused: {problem}", every=2.0, key="scan")
                return
            ranges = np.asarray(msg.ranges, dtype=float)
            angles = float(msg.angle_min) + np.arange(ranges.size) * float(msg.angle_increment)
            stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            self._scan = (now, stamp, angles, ranges, float(msg.range_min),
                          float(msg.range_max))

    def _scan_age_problem(self, now_ns: int) -> str:
        """Why the last scan cannot guard the base now ('' when it can)."""
        if self._scan is None:
            return "no scan received"
        arrival, stamp = self._scan[0], self._scan[1]
        timeout_ns = int(float(self._p["scan_timeout"]) * 1e9)
        age = now_ns - arrival
        if self._p["use_header_stamp"] and stamp:
            if stamp > now_ns + timeout_ns:
                return f"scan stamp {stamp / 1e9:.3f} s is in the future"
            age = max(age, now_ns - stamp)
        if abs(age) > timeout_ns:
            return f"last scan {age / 1e9:.2f} s old"
        return ""

    def _scan_problem(self, now_ns: int) -> str:
        """With ``require_scan``: why homing must stop for want of a scan ('' = fine)."""
        if not self._p["require_scan"]:
            return ""
        why = self._scan_age_problem(now_ns)
        return f"no fresh scan ({why})" if why else ""

    def _guard_motion(self, motion: np.ndarray, now_ns: int) -> np.ndarray:
        """Range guard: bend M away from near returns of a fresh scan (else M as is)."""
        if self._scan is None or self._scan_age_problem(now_ns):
            return motion
        _, _, angles, ranges, range_min, range_max = self._scan
        cfg = self._clearance
        bearings, nearest = nearest_per_sector(angles, ranges, cfg.sectors, range_min,
                                               range_max)
        guarded = keep_clear_motion(motion, bearings, nearest, cfg)
        if not np.all(np.isfinite(guarded)):  # never expected: keep the base still
            self._log("error", f"range guard gave {guarded}; sending zero", every=1.0)
            return np.zeros(2)
        return guarded

    # ------------------------------------------------------------------ stops

    def _go_lost(self, reason: str, now: int) -> None:
        """Stop at once and wait for good bearings (the automaton keeps its state)."""
        if self._automaton is None:
            return
        if self._lost_reason:  # already stopped: keep the first stop's zero stream
            self._lost_reason = reason
            return
        self._log("warning", f"lost: {reason}; base stopped until bearings return")
        self._lost_reason = reason
        self._automaton.step(None)
        self._decision = None
        self._pending = False
        self.shaper.reset()
        self._stop_until_ns = now + int(float(self._p["stop_hold"]) * 1e9)
        self._publish_velocity(Velocity(), now)
        self._set_state(State.LOST.value)

    def _finish_reached(self, decision: Decision, now: int) -> None:
        elapsed = (now - self._homing_started_ns) / 1e9
        history = [s.value for s in self._automaton.history] if self._automaton else []
        self._log("info", f"goal reached: final error {decision.error:.6f} rad "
                  f"({math.degrees(decision.error):.4f} deg) after {elapsed:.1f} s, states "
                  f"{history}")
        self._stop(State.REACHED.value, now)

    def _stop(self, state: str, now: int) -> None:
        self._automaton = None
        self._decision = None
        self._pending = False
        self._lost_reason = ""
        self.shaper.reset()
        self._stop_until_ns = now + int(float(self._p["stop_hold"]) * 1e9)
        self._publish_velocity(Velocity(), now)
        self._set_state(state)

    # ------------------------------------------------------------------ commands

    def _refill(self, now: int) -> None:
        """Rate ceiling: a token per period, at most TOKEN_CAPACITY banked."""
        if self._tokens_ns is not None:
            gained = max(now - self._tokens_ns, 0) / self._period_ns()
            self._tokens = min(TOKEN_CAPACITY, self._tokens + gained)
        self._tokens_ns = now

    def _send_if_allowed(self, now: int) -> None:
        self._refill(now)
        if self._pending and self._tokens >= 1.0:
            self._send_decision(now)

    def _send_decision(self, now: int) -> None:
        """Shape the current decision into a command and publish it."""
        decision = self._decision
        if decision is None:
            return
        period = self._period_ns()
        since = period if self._last_command_ns is None else now - self._last_command_ns
        dt = min(max(since, 1_000_000), period) / 1e9
        motion = self._guard_motion(decision.motion, now)
        self._tokens -= 1.0
        self._pending = False
        self._publish_velocity(self.shaper.step(motion, dt, decision.error), now)

    def _on_watchdog(self) -> None:
        with self._lock:
            if not self._active or self._automaton is None or self._lost_reason:
                return
            now = self._now_ns()
            fresh, why = self._fresh(now)
            why = why or self._scan_problem(now)
            if why:
                self._go_lost(why, now)
            elif self._pending:
                self._send_if_allowed(now)

    def _on_tick(self) -> None:
        with self._lock:
            if not self._active:
                return
            now = self._now_ns()
            if self._automaton is not None:
                fresh, why = self._fresh(now)
                why = why or self._scan_problem(now)
                if why and not self._lost_reason:
                    self._go_lost(why, now)
                if self._lost_reason:
                    if now < self._stop_until_ns:
                        self._publish_velocity(Velocity(), now)
                elif self._pending:
                    self._send_if_allowed(now)
                elif self._decision is not None:
                    # No fresh bearings for a while: repeat the last decision's command.
                    last = self._last_command_ns
                    if last is None or now - last >= REPEAT_PERIODS * self._period_ns():
                        self._refill(now)
                        if self._tokens >= 1.0:
                            self._send_decision(now)
            elif now < self._stop_until_ns:
                self._publish_velocity(Velocity(), now)
            self._publish_state()

    def _publish_velocity(self, command: Velocity, now: int | None = None,
                          force: bool = False) -> None:
        """Clamp to the hard limits and publish (only while active, unless ``force``)."""
        if self._cmd_pub is None or not (self._active or force):
            return
        now = self._now_ns() if now is None else now
        safe = self._guard.clamp(command, now / 1e9, self._period_ns() / 1e9)
        twist = Twist()
        twist.linear.x = float(safe.vx)
        twist.linear.y = float(safe.vy)
        twist.angular.z = float(safe.wz)
        if self._stamped:
            msg = TwistStamped()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = self._base_frame
            msg.twist = twist
            self._cmd_pub.publish(msg)
        else:
            self._cmd_pub.publish(twist)
        self._last_command_ns = now
        self._counts["commands"] += 1

    def _set_state(self, state: str) -> None:
        if state != self._state:
            self._log("info", f"state {self._state} -> {state}")
            self._state = state
            self._publish_state()

    def _publish_state(self) -> None:
        if self._entities:
            self._state_pub.publish(String(data=self._state))

    # ------------------------------------------------------------------ diagnostics

    def _publish_diagnostics(self) -> None:
        """diagnostic_updater style: one status '<node name>: homing', node-clock rates."""
        with self._lock:
            now = self._now_ns()
            then, counts = self._diag_mark
            span = (now - then) / 1e9
            rates = {k: (self._counts[k] - counts[k]) / span if span > 0 else 0.0
                     for k in counts}
            self._diag_mark = (now, dict(self._counts))
            tuned, hard = self.limits_in_force
            age = "none" if self._last_good_ns is None else \
                f"{(now - self._last_good_ns) / 1e9:.3f}"
            values = {
                "lifecycle": "active" if self._active else "inactive",
                "state": self._state,
                "lost_reason": self._lost_reason,
                "bearings_age_s": age,
                "bearings_rate_hz": f"{rates['bearings']:.2f}",
                "commands_rate_hz": f"{rates['commands']:.2f}",
                "bad_bearings": str(self._bad_messages),
                "bad_scans": str(self._bad_scans),
                "last_refusal": self._last_refusal,
                "goal": str(self._goal_path or ""),
                "max_linear_in_force": f"{tuned.max_linear:g}",
                "max_angular_in_force": f"{tuned.max_angular:g}",
                "max_linear_accel_in_force": f"{tuned.max_linear_accel:g}",
                "max_angular_accel_in_force": f"{tuned.max_angular_accel:g}",
                "hard_limits": f"{hard.max_linear:g} m/s, {hard.max_angular:g} rad/s, "
                               f"{hard.max_linear_accel:g} m/s^2, "
                               f"{hard.max_angular_accel:g} rad/s^2",
                "log_lines_dropped": str(self._log.dropped),
            }
            if not self._active:
                level, message = DiagnosticStatus.OK, "inactive: no commands"
            elif self._lost_reason:
                level, message = DiagnosticStatus.WARN, f"lost: {self._lost_reason}"
            elif self._automaton is not None:
                level, message = DiagnosticStatus.OK, f"homing ({self._state})"
            else:
                level, message = DiagnosticStatus.OK, self._state
            stamp = self.get_clock().now().to_msg()
        status = DiagnosticStatus(level=level, name=f"{self.get_name()}: homing",
                                  message=message, hardware_id=self._base_frame,
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = stamp
        if self._entities:
            self._diagnostics_pub.publish(array)

    # ------------------------------------------------------------------ services

    def _capture_ids(self, latest: dict[str, float],
                     samples: list[tuple[int, dict[str, float]]],
                     hidden: dict[str, tuple[str, float]]) -> list[str]:
        ids = list(self._p["landmark_ids"])
        if ids != [ANY_LANDMARKS]:
            return ids
        seen: list[str] = list(latest)
        for _, sample in samples:
            seen += [k for k in sample if k not in seen]
        return seen + [k for k in hidden if k not in seen]

    def _on_capture(self, request: Trigger.Request, response: Trigger.Response
                    ) -> Trigger.Response:
        response.success = False
        with self._lock:  # copy what is needed; the file is written outside the lock
            now = self._now_ns()
            fresh, why = self._fresh(now)
            samples = list(self._samples)
            width_samples = list(self._width_samples)
            hidden_samples = list(self._hidden_samples)
            p = dict(self._p)
        if not fresh:
            return self._refuse(response, "capture_snapshot",
                                f"capture refused: {why} on {self._topic('bearings')}")
        latest = samples[-1][1]
        ids = self._capture_ids(latest, samples, hidden_samples[-1])
        missing = [k for k in ids if k not in latest]
        hidden = {k: hidden_samples[-1][k] for k in missing if k in hidden_samples[-1]}
        unbridged = [k for k in missing if k not in hidden]
        if unbridged:
            why = ("" if not p["solid_landmarks"] else
                   " and not known to be hidden behind a landmark in view (the occlusion "
                   "bridge did not see it go behind one)")
            return self._refuse(response, "capture_snapshot",
                                f"capture refused: landmark(s) {unbridged} missing from the "
                                f"current bearings{why} (seen: {sorted(latest)})")
        if len(ids) < 3:
            return self._refuse(response, "capture_snapshot",
                                f"capture refused: a snapshot needs at least 3 landmarks, "
                                f"seen only {ids}")
        horizon = now - int(float(p["capture_window"]) * 1e9)
        visible = [k for k in ids if k not in hidden]
        # the samples of the window that saw what the latest saw: the same landmarks in
        # view, the hidden ones behind the same occluders
        used = [k for k, (t, s) in enumerate(samples)
                if t >= horizon and all(i in s for i in visible)
                and all(i not in s and hidden_samples[k].get(i, ("",))[0] == o
                        for i, (o, _) in hidden.items())] or [len(samples) - 1]
        window = [samples[k] for k in used]
        widths = mean_widths([width_samples[k] for k in used], ids)
        try:
            mean = circular_mean([s for _, s in window], visible)
            worst = max(mean.spread, key=lambda k: mean.spread[k])
            if mean.spread[worst] > float(p["capture_max_spread"]):
                raise SnapshotError(
                    f"bearing of {worst} varied by {mean.spread[worst]:.3f} rad over the "
                    f"window (capture_max_spread {p['capture_max_spread']:g})")
            try:  # hidden landmarks recorded bridged, as the automaton's goal expects
                bearings = bridged_goal_bearings(mean.bearings, ids, hidden)
            except ValueError as exc:
                raise SnapshotError(str(exc)) from None
            snap = Snapshot.from_mapping(bearings, ids)
            path = snapshot_path(self.snapshot_dir, str(p["snapshot_name"]))
            span = (window[-1][0] - window[0][0]) / 1e9
            save_snapshot(path, snap, source=f"capture_snapshot service of "
                          f"{self.get_fully_qualified_name()} from "
                          f"{self._topic('bearings')}",
                          stamp=time.time(), overwrite=bool(p["overwrite_snapshots"]),
                          widths=widths,
                          occluders={k: o for k, (o, _) in hidden.items()} or None,
                          extra={"samples": mean.samples, "window_s": round(span, 3),
                                 "max_spread_rad": round(mean.spread[worst], 6),
                                 "ros_time_ns": now})
        except (AnglenavError, OSError, MemoryError) as exc:
            return self._refuse(response, "capture_snapshot", f"capture refused: {exc}")
        with self._lock:
            self._last_captured = path
        response.success = True
        bridged = "".join(f"; {k} hidden behind {o}, recorded at its bearing"
                          for k, (o, _) in hidden.items())
        response.message = (f"saved snapshot '{path.stem}' to {path} ({', '.join(ids)}; "
                            f"{mean.samples} samples over {span:.2f} s{bridged})")
        return self._answer("capture_snapshot", response)

    def _resolve_goal(self, goal: str) -> Path:
        """The goal file: a name in goal_dir, else the last captured, else the newest."""
        if goal:
            return snapshot_path(self.goal_dir, goal)
        with self._lock:
            captured = self._last_captured
        if captured is not None and captured.parent == self.goal_dir:
            return captured
        newest = latest_snapshot(self.goal_dir)
        if newest is None:
            raise ConfigError(f"no goal: capture a snapshot first or set parameter goal "
                              f"(no snapshot in {self.goal_dir})")
        return newest

    def _on_start(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        response.success = False
        if not self._active:
            return self._refuse(response, "start_homing",
                                "start refused: the node is inactive (activate it through "
                                f"{self.get_fully_qualified_name()}/change_state)")
        p = dict(self._p)
        ids = list(p["landmark_ids"])
        try:  # file work: outside the lock, on the goal node's own thread
            path = self._resolve_goal(str(p["goal"]))
            stored = read_snapshot_file(path, None if ids == [ANY_LANDMARKS] else ids)
            if stored.occluders and not p["solid_landmarks"]:
                raise ConfigError(
                    f"goal '{stored.name}' was recorded with landmark(s) "
                    f"{sorted(stored.occluders)} hidden behind a nearer one; homing to it "
                    "needs solid_landmarks true")
            # The goal's own widths let the keep-out admit a goal near a landmark; a
            # goal in a landmark's shadow is reached on a view bridged as it was.
            automaton = HybridAutomaton(stored.snapshot, automaton_config(p),
                                        goal_widths=stored.widths,
                                        goal_occluders=stored.occluders)
        except (AnglenavError, OSError, MemoryError, ValueError) as exc:
            return self._refuse(response, "start_homing", f"start refused: {exc}")
        with self._lock:
            if not self._active:
                return self._refuse(response, "start_homing",
                                    "start refused: the node was deactivated meanwhile")
            now = self._now_ns()
            restarted = self._automaton is not None
            self._automaton = automaton
            self._solid = bool(p["solid_landmarks"])
            self._goal_path = path
            self._decision = None
            self._pending = False
            self._lost_reason = ""
            self.shaper.reset()
            self._homing_started_ns = now
            self._set_state(automaton.state.value)
            fresh, why = self._fresh(now)
        response.success = True
        response.message = (f"{'restarted' if restarted else 'started'} homing to "
                            f"'{stored.name}' ({path})"
                            + ("" if fresh else f"; waiting for bearings: {why}"))
        return self._answer("start_homing", response)

    def _start_route(self, automaton: Any) -> str:
        """start_homing's path with a route automaton (the file work is done); '' = started."""
        with self._lock:
            if not self._active:
                return ("the node is inactive (activate it through "
                        f"{self.get_fully_qualified_name()}/change_state)")
            self._automaton = automaton
            self._solid = bool(self._p["solid_landmarks"])
            self._goal_path = None
            self._decision = None
            self._pending = False
            self._lost_reason = ""
            self.shaper.reset()
            self._homing_started_ns = self._now_ns()
            self._set_state(automaton.state.value)
        return ""

    def _on_cancel(self, request: Trigger.Request, response: Trigger.Response
                   ) -> Trigger.Response:
        with self._lock:
            was = self._automaton is not None
            if self._active:
                self._stop(State.IDLE.value, self._now_ns())
        response.success = True
        response.message = "homing cancelled, base stopped" if was else \
            "not homing; zero command sent" if self._active else "not homing (inactive)"
        return self._answer("cancel_homing", response)

    def _refuse(self, response: Trigger.Response, service: str, message: str
                ) -> Trigger.Response:
        response.success = False
        response.message = message
        self._last_refusal = f"{service}: {message}"
        return self._answer(service, response)

    def _answer(self, service: str, response: Trigger.Response) -> Trigger.Response:
        self._log("info" if response.success else "warning",
                  f"{service}: {response.message}")
        return response

    def _topic(self, name: str) -> str:
        return self.resolve_topic_name(name)

    # ------------------------------------------------------------------ shutdown

    def send_shutdown_zeros(self) -> None:
        """Publish a few zero commands (deactivation, shutdown), even mid-transition."""
        with self._lock:
            now = self._now_ns()
            for _ in range(SHUTDOWN_ZEROS):
                self._publish_velocity(Velocity(), now, force=True)
            self._automaton = None


def mean_widths(samples: list[dict[str, float]], ids: list[str]) -> dict[str, float]:
    """Mean apparent width of each landmark over the samples that report a finite one."""
    out: dict[str, float] = {}
    for k in ids:
        values = [w[k] for w in samples if math.isfinite(w.get(k, math.nan))]
        if values:
            out[k] = float(np.mean(values))
    return out


def _raise_keyboard_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _parser() -> argparse.ArgumentParser:
    lines = [f"  {name} (default {default!r}{', read-only' if d.read_only else ''}): "
             f"{d.description}" for name, (default, d) in PARAMETERS.items()]
    lines += [f"  {name} (default {default!r}): {text}"
              for name, (default, text) in ROUTE_PARAMETERS.items()]
    return argparse.ArgumentParser(
        prog="homing",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Angle-based homing (Bekris, Argyros, Kavraki), a managed (lifecycle) "
                    "node: bearings (sensor_msgs/JointState; velocity = apparent landmark "
                    "widths) and optionally scan (sensor_msgs/LaserScan, base frame) in, "
                    "cmd_vel (Twist/TwistStamped) out.\n"
                    "Services (std_srvs/Trigger): capture_snapshot, start_homing, "
                    "cancel_homing, start_teaching, add_milestone, stop_teaching, "
                    "start_route; lifecycle_msgs services under <node>/.\nTopics out: "
                    "homing_state (String), homing_error (Float64), route_progress "
                    "(String), /diagnostics.",
        epilog="parameters (--ros-args -p name:=value, or --params-file "
               "config/homing.yaml):\n" + "\n".join(lines)
               + "\n\nexample: ros2 run anglenav_ros homing --ros-args -r "
                 "cmd_vel:=/b21/cmd_vel")


def main(args: list[str] | None = None) -> int:
    """Run the homing node until Ctrl-C / SIGTERM / lifecycle shutdown; zeros are the last word."""
    argv = list(sys.argv if args is None else args)
    _parser().parse_args(rclpy.utilities.remove_ros_args(argv)[1:])  # --help, typos
    # Our own signal handling keeps the context alive long enough to stop the base.
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _raise_keyboard_interrupt)
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    node: HomingNode | None = None
    runner: NodeRunner | None = None
    status = 0
    try:
        node = HomingNode()
        runner = NodeRunner(node).start()
        # spin_once with a timeout, not spin(): under use_sim_time with /clock stopped
        # the wait would block in C forever and SIGINT/SIGTERM would never be handled.
        while rclpy.ok() and not node.finalized:
            runner.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f"homing: {exc}", flush=True)
        status = 2
    except _rclpy.RCLError as exc:  # e.g. security enabled on a DDS built without it
        print(f"homing: cannot create the node: {exc}", flush=True)
        status = 2
    finally:
        if node is not None:
            try:
                if rclpy.ok() and node._active:
                    node.send_shutdown_zeros()
                    time.sleep(0.05)  # let DDS deliver them before the writer goes away
            except Exception:  # noqa: BLE001 - best effort while shutting down
                pass
        if runner is not None:
            runner.stop()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    raise SystemExit(main())
