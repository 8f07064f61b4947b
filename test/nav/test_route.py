"""Routes: teaching milestones, localising on a route, repeating it, route files."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from anglenav_ros.common.errors import ConfigError, RouteError, RouteFileError
from anglenav_ros.nav.automaton import AutomatonConfig, State
from anglenav_ros.nav.route import (
    Milestone,
    Route,
    RouteAutomaton,
    RouteFollower,
    RouteTeacher,
    TeachConfig,
    best_triple,
    in_triangle,
    localise,
    view_precision,
)
from anglenav_ros.nav.route_store import load_route, route_path, save_route
from anglenav_ros.nav.snapshot import Snapshot

# Three rooms along x (0-6, 6-12, 12-18 m), four landmarks each; a landmark is seen from
# its own room and from up to 1 m into the next one (through the door).
ROOMS = [(0.0, 6.0), (6.0, 12.0), (12.0, 18.0)]
LANDMARKS = {
    "A1": (1.0, 4.0), "A2": (5.0, 4.5), "A3": (3.0, 0.3), "A4": (4.5, 0.6),
    "B1": (7.0, 4.2), "B2": (11.0, 4.0), "B3": (9.0, 0.4), "B4": (8.0, 0.6),
    "C1": (13.0, 4.0), "C2": (17.0, 4.3), "C3": (15.0, 0.5), "C4": (16.5, 0.7),
}
RADIUS = 0.15
FINE = AutomatonConfig(goal_tolerance=math.radians(0.03))  # the homing node's goal test


def _room(x: float) -> int:
    return min(int(x // 6.0), 2)


def visible(p: np.ndarray) -> list[str]:
    """Ids seen from p: own room, and the next/previous room within 1 m of its door."""
    out = []
    for ident, (lx, _) in LANDMARKS.items():
        r, own = _room(lx), _room(p[0])
        lo, hi = ROOMS[r]
        if r == own or lo - 1.0 <= p[0] <= hi + 1.0:
            out.append(ident)
    return out


def view(p: np.ndarray, heading: float = 0.3, ids: list[str] | None = None
         ) -> tuple[dict[str, float], dict[str, float]]:
    bearings, widths = {}, {}
    for ident in (visible(p) if ids is None else ids):
        lx, ly = LANDMARKS[ident]
        d = math.hypot(lx - p[0], ly - p[1])
        bearings[ident] = math.atan2(ly - p[1], lx - p[0]) - heading
        widths[ident] = 2.0 * math.asin(RADIUS / d)
    return bearings, widths


def taught_path(step: float = 0.03) -> np.ndarray:
    """Along y = 2.2 from x = 1.5 to 16.5, with still frames at both ends."""
    xs = np.arange(1.5, 16.5 + 1e-9, step)
    pts = [np.array([1.5, 2.2])] * 5 + [np.array([x, 2.2]) for x in xs] \
        + [np.array([16.5, 2.2])] * 5
    return np.array(pts)


def teach(config: TeachConfig | None = None) -> tuple[Route, RouteTeacher, list[int]]:
    """Teach along :func:`taught_path`; also return each milestone's path index."""
    teacher = RouteTeacher("corridor", config)
    for p in taught_path():
        teacher.observe(*view(p))
    route = teacher.finish()
    return route, teacher, teacher.milestone_observations


def test_route_checks_its_legs():
    snap = Snapshot(("a", "b", "c"), np.array([0.0, 1.0, 2.0]))
    other = Snapshot(("a", "b", "d"), np.array([0.0, 1.0, 2.0]))
    with pytest.raises(RouteError, match="need 1 legs"):
        Route("r", (Milestone(snap), Milestone(snap)), ())
    with pytest.raises(RouteError, match=r"\['c'\] are not in milestone 1"):
        Route("r", (Milestone(snap), Milestone(other)), (("a", "b", "c"),))
    with pytest.raises(RouteError, match="at least 3 distinct"):
        Route("r", (Milestone(snap), Milestone(snap)), (("a", "b", "b"),))
    with pytest.raises(RouteError, match="no milestone"):
        Route("r", (), ())


def test_teaching_makes_legs_that_stay_in_view_across_three_rooms():
    route, teacher, frames = teach()
    path = taught_path()
    assert len(route) >= 4
    assert teacher.reasons[0] == "start" and teacher.reasons[-1] == "end"
    assert "landmark lost" in teacher.reasons or "new landmarks" in teacher.reasons
    # every leg's three landmarks were seen at every taught pose between its milestones
    ends = frames
    for k in range(1, len(route) - 1):  # each milestone is the view where it was taken
        assert route.milestones[k].snapshot.as_dict() == pytest.approx(view(path[ends[k]])[0])
    for k, leg in enumerate(route.legs):
        for p in path[ends[k]:ends[k + 1] + 1]:
            assert set(leg) <= set(visible(p)), (k, leg, p)
    rooms = {_room(LANDMARKS[i][0]) for leg in route.legs for i in leg}
    assert rooms == {0, 1, 2}
    assert route.view_changes(), "the landmark set must change between rooms"
    assert len(route.landmark_sets) >= 3
    # milestone 0 is the start view (the robot stood still for its frames)
    start, _ = view(path[0])
    assert route.milestones[0].snapshot.as_dict() == pytest.approx(start)


def test_bearing_change_and_hand_milestones():
    config = TeachConfig(max_bearing_change=math.radians(10.0))
    dense, teacher, _ = teach(config)
    assert "bearings changed" in teacher.reasons
    sparse, _, _ = teach(TeachConfig(max_bearing_change=math.radians(170.0)))
    assert len(dense) > len(sparse)
    t = RouteTeacher("byhand")
    for p in taught_path()[:60]:
        t.observe(*view(p))
    before = len(t.milestones)
    t.add_milestone()
    assert len(t.milestones) == before + 1 and t.reasons[-1] == "by hand"
    with pytest.raises(RouteError, match="no observation since"):
        t.add_milestone()


def test_precision_triggers_a_milestone():
    # walking away from a room's landmarks (outside their triangle) makes the position
    # error per unit of bearing noise grow
    ids = ["A1", "A2", "A4"]
    t = RouteTeacher("away", TeachConfig(max_precision=60.0, max_bearing_change=3.0))
    p0 = np.array([3.0, -1.5])

    def at(k: int) -> np.ndarray:
        return p0 + np.array([0.0, -0.02 * k])

    for _ in range(5):
        t.observe(*view(p0, ids=ids))
    made = None
    for k in range(1, 800):
        if t.observe(*view(at(k), ids=ids)) is not None:
            made = k
            break
    assert made is not None and t.reasons[-1] == "precision"
    # the milestone is the last view under the limit (captured before it was exceeded)
    assert view_precision(*view(at(made - 1), ids=ids), ids, RADIUS) <= 60.0
    assert view_precision(*view(at(made), ids=ids), ids, RADIUS) > 60.0
    assert t.milestones[-1].snapshot.as_dict() == pytest.approx(view(at(made - 1), ids=ids)[0])


def test_teaching_refuses_a_view_with_no_landmarks_in_common():
    t = RouteTeacher("jump")
    here = np.array([3.0, 2.2])
    for _ in range(10):
        t.observe(*view(here, ids=["A1", "A2", "A3"]))
    with pytest.raises(RouteError, match="no three landmarks stay in view"):
        for _ in range(10):
            t.observe(*view(np.array([15.0, 2.2]), ids=["C1", "C2", "C3"]))


def test_teaching_needs_a_steady_start():
    t = RouteTeacher("empty")
    for _ in range(10):
        t.observe({"A1": 0.1, "A2": 1.0})
    with pytest.raises(RouteError, match="no milestone"):
        t.finish()


def test_best_triple_prefers_precise_geometry():
    p = np.array([3.0, 2.2])
    b, w = view(p, ids=["A1", "A2", "A3", "A4"])
    m = Milestone(Snapshot(tuple(b), np.array(list(b.values()))), w)
    triple = best_triple(["A1", "A2", "A3", "A4"], [m], RADIUS)
    scores = {t: view_precision(b, w, t, RADIUS) for t in
              [("A1", "A2", "A3"), ("A1", "A2", "A4"), ("A1", "A3", "A4"), ("A2", "A3", "A4")]}
    assert scores[triple] == min(scores.values())


def test_localise_finds_the_milestone_of_the_view():
    route, _, frames = teach()
    path = taught_path()
    ends = frames
    for k, index in enumerate(ends):
        b, _ = view(path[index], heading=2.0)  # any heading
        assert localise(route, b).index == k
    with pytest.raises(RouteError, match="no milestone has three"):
        localise(route, {"A1": 0.0})


def drive(follower: RouteFollower, p: np.ndarray, steps: int = 20000
          ) -> tuple[np.ndarray, list[int], float]:
    """Point robot along the motion vector; returns the end, targets visited, path length."""
    targets, length, heading = [], 0.0, 0.7
    for _ in range(steps):
        d = follower.step(*view(p, heading))
        if not targets:
            targets.append(follower.plan[0][0])
        if targets[-1] != d.target:
            targets.append(d.target)
        if d.done:
            return p, targets, length
        assert d.decision.state != State.LOST, (p, d)
        m = d.decision.motion
        norm = float(np.hypot(*m))
        if norm > 0:
            step = min(0.03, 0.5 * d.decision.error)
            c, s = math.cos(heading), math.sin(heading)
            p = p + step * np.array([c * m[0] - s * m[1], s * m[0] + c * m[1]]) / norm
            length += step
    raise AssertionError(f"not done after {steps} steps at {p}, targets {targets}")


@pytest.mark.parametrize("direction", ["reverse", "forward"])
def test_repeat_reaches_the_end_of_the_route(direction):
    route, _, _ = teach()
    path = taught_path()
    start, goal = (path[-1], path[0]) if direction == "reverse" else (path[0], path[-1])
    follower = RouteFollower(route, direction, config=FINE)
    end, targets, length = drive(follower, start.copy())
    expected = list(range(len(route) - 1, -1, -1)) if direction == "reverse" \
        else list(range(len(route)))
    assert targets == expected
    assert float(np.hypot(*(end - goal))) < 0.005
    assert length < 1.3 * 15.0


def test_repeat_starts_anywhere_along_the_route():
    route, _, _ = teach()
    follower = RouteFollower(route, "reverse", config=FINE)
    end, targets, _ = drive(follower, np.array([9.3, 2.0]))
    assert targets[-1] == 0 and targets[0] not in (0, len(route) - 1)
    assert float(np.hypot(*(end - taught_path()[0]))) < 0.005


def test_follower_stops_when_a_leg_landmark_is_missing():
    route, _, _ = teach()
    follower = RouteFollower(route, "reverse", start=len(route) - 1)
    b, w = view(taught_path()[-1])
    follower.step(b, w)
    leg = follower.plan[follower.position][1]
    missing = {i: v for i, v in b.items() if i != leg[0]}
    d = follower.step(missing, w)
    assert d.decision.state == State.LOST and not np.any(d.decision.motion)


def test_follower_rejects_bad_arguments():
    route, _, _ = teach()
    with pytest.raises(ConfigError, match="direction"):
        RouteFollower(route, "sideways")
    with pytest.raises(ConfigError, match="start"):
        RouteFollower(route, "reverse", start=len(route))


def test_route_file_round_trip_and_refusals(tmp_path):
    route, _, _ = teach()
    path = route_path(tmp_path, "corridor")
    save_route(path, route, source="test")
    back = load_route(path)
    assert back.name == "corridor" and back.legs == route.legs
    for a, b in zip(route.milestones, back.milestones):
        assert a.snapshot == b.snapshot and dict(a.widths) == pytest.approx(dict(b.widths))
    with pytest.raises(RouteFileError, match="already exists"):
        save_route(path, route)
    save_route(path, route, overwrite=True)
    text = path.read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text[: len(text) // 2])
    with pytest.raises(RouteFileError, match="bad.yaml"):
        load_route(bad)
    doc = yaml.safe_load(text)
    doc["milestones"][1]["bearings"][doc["milestones"][1]["landmarks"][0]] += 0.01
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises(RouteFileError, match="damaged or was edited"):
        load_route(bad)
    doc = yaml.safe_load(text)
    doc["version"] = 99
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises(RouteFileError, match="version 99"):
        load_route(bad)
    bad.write_text("format: [unclosed")
    with pytest.raises(RouteFileError, match="not YAML"):
        load_route(bad)
    with pytest.raises(RouteFileError, match="no such route"):
        load_route(tmp_path / "none.yaml")
    with pytest.raises(ConfigError, match="path separator"):
        route_path(tmp_path, "../escape")


def test_a_milestone_is_not_passed_while_the_next_leg_is_out_of_view():
    route, _, frames = teach()
    path = taught_path()
    ends = frames
    k = next(k for k in range(1, len(route) - 1)
             if set(route.legs[k - 1]) != set(route.legs[k]))  # a view change
    b, w = view(path[ends[k]])
    hidden = next(i for i in route.legs[k - 1] if i not in route.legs[k])
    follower = RouteFollower(route, "reverse", start=k, config=FINE)
    # reverse from k: the leg to k is legs[k], to k - 1 it is legs[k - 1]; hide one of it
    d = follower.step({i: v for i, v in b.items() if i != hidden}, w)
    assert d.target == k and not d.passed
    assert follower.automaton is not None and follower.automaton.config is FINE
    # in view again: the full test holds here after reached_count views, then on to k - 1
    decisions = [follower.step(b, w) for _ in range(FINE.reached_count)]
    turn = next(n for n, d in enumerate(decisions) if d.passed)
    assert [d.target for d in decisions] == [k] * turn + [k - 1] * (len(decisions) - turn)


def test_best_triple_prefers_a_triangle_holding_both_ends():
    ids = ["A1", "A2", "A3", "A4"]
    ends = []
    for p in (np.array([3.0, 2.2]), np.array([3.6, 2.6])):
        b, w = view(p, ids=ids)
        ends.append(Milestone(Snapshot(tuple(b), np.array(list(b.values()))), w))
    triple = best_triple(ids, ends, RADIUS)
    assert all(in_triangle(m.snapshot.as_dict(), triple) for m in ends)


def test_route_automaton_drives_like_a_single_goal_automaton():
    route, _, _ = teach()
    follower = RouteFollower(route, "reverse", config=FINE)
    b, w = view(taught_path()[-1])
    follower.begin(b)
    seen = []
    auto = RouteAutomaton(follower, seen.append)
    assert auto.goal.ids == follower.plan[0][1]
    d = auto.step_partial(b, w)
    assert seen and seen[-1].target == d.extras["milestone"]
    assert auto.state != State.REACHED
    stop = auto.step(None)  # no fresh bearings: stop
    assert stop.state == State.LOST and not np.any(stop.motion)
    assert State.LOST in auto.history
    with pytest.raises(RouteError, match="no plan"):
        RouteAutomaton(RouteFollower(route, "reverse"))
