"""Route teach-and-repeat services for the homing node (std_srvs/Trigger).

The homing node composes one :class:`RouteServices`; it adds to the node:

* services ``start_teaching``, ``add_milestone`` and ``stop_teaching`` (teaching: drive
  the robot by hand or teleop; milestones are made automatically from the bearings,
  :class:`~anglenav_ros.nav.route.RouteTeacher`, and by hand; stop saves the route) and
  ``start_route`` (repeat it: localise on the route from the current view and home
  milestone by milestone, :class:`~anglenav_ros.nav.route.RouteFollower`).  The node's
  own ``cancel_homing`` stops a repeat at once, as it stops single-goal homing;
* parameters ``route_name`` (a file name, confined to ``<snapshot_dir>/routes`` like
  snapshot names), ``route_direction`` (``reverse``: back to where teaching started,
  ``forward``) and ``route_pass_tolerance`` (rad, the looser test of intermediate
  milestones);
* topic ``route_progress`` (std_msgs/String, JSON, latched): ``mode`` (teaching,
  repeating, done), the route, milestone ``k`` of ``n``, the milestone index and the
  current landmark set.

A repeat runs through the node's single-goal machinery (the callback ``start`` hands it
a :class:`~anglenav_ros.nav.route.RouteAutomaton`), so every safety rule holds: stale or
missing bearings stop the base, a missing leg landmark stops it, cancel stops at once.
Teaching never commands the base.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from anglenav_ros.common.errors import AnglenavError
from anglenav_ros.nav.automaton import AutomatonConfig
from anglenav_ros.nav.route import (
    DIRECTIONS,
    RouteAutomaton,
    RouteDecision,
    RouteFollower,
    RouteTeacher,
)
from anglenav_ros.nav.route_store import load_route, route_path, save_route
from anglenav_ros.nav.snapshot_store import validate_snapshot_name

__all__ = ["ROUTE_PARAMETERS", "RouteServices", "route_descriptor",
           "route_parameter_problem"]

ROUTE_SUBDIR = "routes"

#: name -> (default, description) of the route parameters the homing node declares.
ROUTE_PARAMETERS: dict[str, tuple[Any, str]] = {
    "route_name": ("route", "route file name under <snapshot_dir>/routes (no path)"),
    "route_direction": ("reverse", "start_route direction: reverse (back to where teaching "
                                   "started) or forward"),
    "route_pass_tolerance": (math.radians(3.0), "rad: goal test of intermediate milestones "
                                                "(passed without stopping)"),
}


def route_descriptor(name: str) -> ParameterDescriptor:
    """The descriptor of route parameter ``name`` (type from its default)."""
    default, text = ROUTE_PARAMETERS[name]
    kind = ParameterType.PARAMETER_DOUBLE if isinstance(default, float) \
        else ParameterType.PARAMETER_STRING
    return ParameterDescriptor(description=text, type=kind)


def route_parameter_problem(name: str, value: Any) -> str:
    """Why ``value`` is unusable for route parameter ``name`` ('' when it is fine)."""
    if name == "route_name":
        try:
            validate_snapshot_name(str(value))
        except AnglenavError as exc:
            return f"route_name: {exc}"
    elif name == "route_direction" and value not in DIRECTIONS:
        return f"route_direction must be one of {list(DIRECTIONS)}, got {value!r}"
    elif name == "route_pass_tolerance" and not (
            isinstance(value, float) and math.isfinite(value) and 0.0 < value < 0.5):
        return f"route_pass_tolerance must be in (0, 0.5) rad, got {value!r}"
    return ""


class RouteServices:
    """Teach and repeat routes on a node (see the module docstring).

    The owner declares :data:`ROUTE_PARAMETERS` (:func:`route_descriptor`) and checks
    changes with :func:`route_parameter_problem`; :meth:`create` makes the services,
    the ``route_progress`` publisher and a ``bearings`` subscription on ``host`` (the
    homing node's goal node: route files are read and written beside the control path,
    never in front of it) and returns them for the owner to destroy; :meth:`reset`
    forgets a teaching in progress.

    Parameters
    ----------
    host : the node the services, publisher and subscription are created on.
    name : the homing node's fully qualified name (for the route file's source).
    log : ``log(level, text)`` with level info, warning or error.
    param : returns the current value of a parameter of the homing node.
    start : callback that starts driving with an automaton-like object (the node's
        start_homing path, under its lock); returns '' or why it refused.
    busy : returns True while the node is homing (teaching is refused then).
    fresh : returns (bearings fresh enough to use, why not).
    parse : turns (names, positions, efforts, widths) into an object with ``bearings``,
        ``widths`` and ``problem`` (the node's JointState parser and confidence rule).
    automaton_config : the node's goal test and bridging, read when a repeat starts.
    snapshot_dir : the node's snapshot directory; routes go to its ``routes`` folder.
    landmark_order : the node's landmark_ids (``['*']``: any landmark, sorted by id).
    overwrite : whether stop_teaching may replace an existing route file.
    """

    def __init__(self, host: Node, *, name: str, log: Callable[[str, str], None],
                 param: Callable[[str], Any], start: Callable[[Any], str],
                 busy: Callable[[], bool], fresh: Callable[[], tuple[bool, str]],
                 parse: Callable[[Sequence[str], Sequence[float], Sequence[float],
                                  Sequence[float]], Any],
                 automaton_config: Callable[[], AutomatonConfig],
                 snapshot_dir: Callable[[], Path],
                 landmark_order: Callable[[], Sequence[str]],
                 overwrite: Callable[[], bool]) -> None:
        self.host, self._name, self._log, self._param = host, name, log, param
        self._start, self._busy, self._fresh, self._parse = start, busy, fresh, parse
        self._automaton_config, self._snapshot_dir = automaton_config, snapshot_dir
        self._landmark_order, self._overwrite = landmark_order, overwrite
        self._progress_pub: Any = None
        self._progress_lock = threading.Lock()  # progress comes from both threads
        self.reset()

    def create(self) -> list[tuple[str, Any]]:
        """Create the publisher, subscription and services on ``host``; return them."""
        latched = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        sensor = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
        host = self.host
        self._progress_pub = host.create_publisher(String, "route_progress", latched)
        entities: list[tuple[str, Any]] = [
            ("publisher", self._progress_pub),
            ("subscription", host.create_subscription(JointState, "bearings",
                                                      self._on_bearings, sensor))]
        for service, callback in (("start_teaching", self._on_start_teaching),
                                  ("add_milestone", self._on_add_milestone),
                                  ("stop_teaching", self._on_stop_teaching),
                                  ("start_route", self._on_start_route)):
            entities.append(("service", host.create_service(Trigger, service, callback)))
        return entities

    def reset(self) -> None:
        """Forget any teaching in progress and the last bearings (lifecycle cleanup)."""
        self.teacher: RouteTeacher | None = None
        self.repeating: RouteAutomaton | None = None
        self._latest: tuple[dict[str, float], dict[str, float]] | None = None
        self._last_progress = ""

    @property
    def route_dir(self) -> Path:
        """Where routes are stored: ``<snapshot_dir>/routes``."""
        return self._snapshot_dir() / ROUTE_SUBDIR

    # ------------------------------------------------------------------ bearings

    def _on_bearings(self, msg: JointState) -> None:
        obs = self._parse(msg.name, msg.position, msg.effort, msg.velocity)
        if obs.problem:
            return  # the node's own subscription reports it (and stops the base)
        self._latest = (dict(obs.bearings), dict(obs.widths))
        if self.teacher is None:
            return
        try:
            made = self.teacher.observe(obs.bearings, obs.widths)
        except AnglenavError as exc:
            self._log("error", f"route teaching stopped: {exc}")
            self.teacher = None
            self._publish({"mode": "failed", "reason": str(exc)})
            return
        if made is not None:
            self._log(
                "info", f"route milestone {len(self.teacher.milestones) - 1} "
                f"({self.teacher.reasons[-1]}): {list(made.ids)}")
            self._publish_teaching()

    # ------------------------------------------------------------------ progress

    def _publish(self, content: Mapping[str, Any]) -> None:
        text = json.dumps(content, sort_keys=True)
        with self._progress_lock:
            if text == self._last_progress or self._progress_pub is None:
                return
            self._last_progress = text
            self._progress_pub.publish(String(data=text))

    def _publish_teaching(self) -> None:
        t = self.teacher
        if t is None:
            return
        last = t.milestones[-1].ids if t.milestones else []
        self._publish({"mode": "teaching", "route": t.name, "k": len(t.milestones),
                       "n": len(t.milestones), "landmarks": list(last),
                       "reason": t.reasons[-1] if t.reasons else ""})

    def _on_progress(self, step: RouteDecision) -> None:
        follower = self.repeating.follower if self.repeating else None
        self._publish({"mode": "done" if step.done else "repeating",
                       "route": follower.route.name if follower else "",
                       "direction": follower.direction if follower else "",
                       "k": step.step, "n": step.steps, "milestone": step.target,
                       "landmarks": list(step.landmarks)})

    # ------------------------------------------------------------------ services

    def _answer(self, service: str, response: Trigger.Response, ok: bool, message: str
                ) -> Trigger.Response:
        response.success = ok
        response.message = message
        self._log("info" if ok else "warning", f"{service}: {message}")
        return response

    def _on_start_teaching(self, request: Trigger.Request, response: Trigger.Response
                           ) -> Trigger.Response:
        name = str(self._param("route_name"))
        if self._busy():
            return self._answer("start_teaching", response, False,
                                "refused: homing or repeating a route; cancel_homing first")
        try:
            path = route_path(self.route_dir, name)
        except AnglenavError as exc:
            return self._answer("start_teaching", response, False, f"refused: {exc}")
        if path.exists() and not self._overwrite():
            return self._answer("start_teaching", response, False,
                                f"refused: route {path} exists (overwrite_snapshots false)")
        order = list(self._landmark_order())
        restarted = self.teacher is not None
        self.teacher = RouteTeacher(path.stem, landmark_order=None if order == ["*"]
                                    else order)
        self._publish({"mode": "teaching", "route": path.stem, "k": 0, "n": 0,
                       "landmarks": [], "reason": ""})
        fresh, why = self._fresh()
        return self._answer(
            "start_teaching", response, True,
            f"{'restarted' if restarted else 'started'} teaching route '{path.stem}': "
            f"stand still {self.teacher.config.still_frames} bearings messages, then drive"
            + ("" if fresh else f" (waiting for bearings: {why})"))

    def _on_add_milestone(self, request: Trigger.Request, response: Trigger.Response
                          ) -> Trigger.Response:
        if self.teacher is None:
            return self._answer("add_milestone", response, False, "refused: not teaching")
        fresh, why = self._fresh()
        if not fresh:
            return self._answer("add_milestone", response, False, f"refused: {why}")
        try:
            made = self.teacher.add_milestone()
        except AnglenavError as exc:
            return self._answer("add_milestone", response, False, f"refused: {exc}")
        self._publish_teaching()
        return self._answer("add_milestone", response, True,
                            f"milestone {len(self.teacher.milestones) - 1}: {list(made.ids)}")

    def _on_stop_teaching(self, request: Trigger.Request, response: Trigger.Response
                          ) -> Trigger.Response:
        teacher = self.teacher
        if teacher is None:
            return self._answer("stop_teaching", response, False, "refused: not teaching")
        fresh, why = self._fresh()
        if not fresh:
            return self._answer("stop_teaching", response, False,
                                f"refused: {why} (the last milestone needs current bearings; "
                                "still teaching)")
        try:
            route = teacher.finish()
            path = save_route(route_path(self.route_dir, teacher.name), route,
                              source=f"stop_teaching service of {self._name}",
                              stamp=time.time(), overwrite=self._overwrite())
        except (AnglenavError, OSError) as exc:
            self.teacher = None
            self._publish({"mode": "failed", "route": teacher.name, "reason": str(exc)})
            return self._answer("stop_teaching", response, False,
                                f"route not saved: {exc}")
        self.teacher = None
        self._publish({"mode": "taught", "route": route.name, "k": len(route),
                       "n": len(route), "landmarks": list(route.milestones[-1].ids)})
        return self._answer("stop_teaching", response, True,
                            f"saved route '{route.name}' to {path}: {len(route)} milestones, "
                            f"{len(route.landmark_sets)} landmark sets")

    def _on_start_route(self, request: Trigger.Request, response: Trigger.Response
                        ) -> Trigger.Response:
        if self.teacher is not None:
            return self._answer("start_route", response, False,
                                "refused: teaching; stop_teaching first")
        fresh, why = self._fresh()
        if not fresh or self._latest is None:
            return self._answer("start_route", response, False,
                                f"refused: {why or 'no bearings'} (the robot finds where it "
                                "is on the route from the current view)")
        name = str(self._param("route_name"))
        direction = str(self._param("route_direction"))
        try:
            path = route_path(self.route_dir, name)
            route = load_route(path)
            follower = RouteFollower(route, direction, config=self._automaton_config(),
                                     pass_tolerance=float(self._param("route_pass_tolerance")))
            follower.begin(self._latest[0])
            automaton = RouteAutomaton(follower, self._on_progress)
        except (AnglenavError, OSError, MemoryError) as exc:
            return self._answer("start_route", response, False, f"refused: {exc}")
        self.repeating = automaton
        problem = self._start(automaton)
        if problem:
            self.repeating = None
            return self._answer("start_route", response, False, f"refused: {problem}")
        first, leg = follower.plan[0]
        self._publish({"mode": "repeating", "route": route.name, "direction": direction,
                       "k": 1, "n": len(follower.plan), "milestone": first,
                       "landmarks": list(leg)})
        return self._answer("start_route", response, True,
                            f"repeating route '{route.name}' {direction} from milestone "
                            f"{first} ({len(follower.plan)} milestones to go, landmarks "
                            f"{list(leg)})")
