"""The recorded route run (bags/routes/route_run, ``demo --route``) read back, replayed.

The bag holds a teach-and-repeat run of the real nodes over DDS in the building scene:
the robot stands, is driven along the teach path (teaching), stands, and repeats the
route in reverse.  Replayed offline through the core: teaching its recorded bearings
gives a route across the rooms, the view at the start of the repeat localises on the
far end of it and the view at the end on its start; the recorded commands keep the
safety rules (zero while lost, within the B21R's limits) and the robot ended where
teaching started.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from anglenav_ros.nav.route import RouteTeacher, localise

BAG = Path(__file__).resolve().parents[2] / "bags" / "routes" / "route_run"

pytestmark = pytest.mark.skipif(not BAG.exists(), reason="bags/routes/route_run not recorded")


@pytest.fixture(scope="module")
def recorded() -> dict:
    from anglenav_ros.bagio import bag

    out: dict = {"bearings": [], "odom": [], "state": [], "cmd": []}
    for topic, msg, t in bag.read_bag(BAG, ["/bearings", "/odom", "/homing_state",
                                             "/cmd_vel"]):
        if topic == "/bearings":
            out["bearings"].append((t, dict(zip(msg.name, msg.position, strict=True)),
                                    dict(zip(msg.name, msg.velocity, strict=False))))
        elif topic == "/odom":
            p = msg.pose.pose.position
            out["odom"].append((t, p.x, p.y))
        elif topic == "/homing_state":
            out["state"].append((t, msg.data))
        else:
            out["cmd"].append((t, msg.linear.x, msg.angular.z))
    started = next(t for t, s in out["state"] if s not in ("idle",))
    out["repeat_start"] = started
    return out


def test_teaching_the_recorded_bearings_gives_a_route_across_the_rooms(recorded) -> None:
    teacher = RouteTeacher("replayed")
    for t, bearings, widths in recorded["bearings"]:
        if t >= recorded["repeat_start"]:
            break
        teacher.observe(bearings, widths)
    route = teacher.finish()
    assert len(route) >= 10 and len(route.landmark_sets) >= 3
    used = {int(i[1:]) for leg in route.legs for i in leg}  # L1-L4 A, L5-L8 B, L9-L11 C
    assert min(used) <= 4 and any(5 <= k <= 8 for k in used) and max(used) >= 9
    repeat = [b for t, b, _ in recorded["bearings"] if t >= recorded["repeat_start"]]
    assert localise(route, repeat[0]).index >= len(route) - 2  # the far end
    assert localise(route, repeat[-1]).index == 0  # where teaching started


def test_the_repeat_ended_where_teaching_started_and_kept_the_rules(recorded) -> None:
    odom = recorded["odom"]
    _, x0, y0 = odom[0]
    _, x1, y1 = odom[-1]
    assert math.hypot(x1 - x0, y1 - y0) < 0.01
    assert recorded["state"][-1][1] == "reached"
    for _, v, w in recorded["cmd"]:
        assert abs(v) <= 0.30 + 1e-9 and abs(w) <= 0.1 + 1e-9
    # every command received while the node said lost (after 0.2 s for those in flight)
    # is zero
    lost_from = None
    spans = []
    for t, s in recorded["state"]:
        if s == "lost" and lost_from is None:
            lost_from = t
        elif s != "lost" and lost_from is not None:
            spans.append((lost_from, t))
            lost_from = None
    assert spans, "the recorded run has lost spells to check"
    for a, b in spans:
        inside = [(v, w) for t, v, w in recorded["cmd"] if a + 200_000_000 <= t < b]
        assert all(v == 0.0 and w == 0.0 for v, w in inside), (a, b)
