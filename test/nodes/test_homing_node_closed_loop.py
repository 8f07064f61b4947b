"""Closed loop over DDS: the homing node drives a point robot of the test's own to goals A-F.

Faster than real time with simulated time, at the paper's B21R limits (0.30 m/s,
0.1 rad/s).  The node runs with ``use_sim_time`` and TwistStamped output; the test owns
``/clock`` and steps in lock-step with the node, one 10 Hz command period at a time:

1. publish the exact bearings of the lab landmarks seen from the robot's pose, stamped
   with the current simulated time t, and wait until the node has processed them (its
   ``homing_error`` message);
2. take the TwistStamped command the node computed from them at once (stamped t);
3. advance ``/clock`` to t + 0.1 s and integrate the unicycle (x, y, yaw) with that
   command over the period.

The node runs on its code defaults (nothing but the snapshot directory set), which are
the packaged config's.  A goal counts as reached when the node reports ``reached`` and
the robot stands within a centimetre of the goal (the goal test is 0.03 deg on every
separation).
With ``ANGLENAV_PLOT_DIR`` set, each run's path is also drawn to
``<dir>/homing_closed_loop_<goal>.png``.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import pytest
from homing_harness import GOALS, bearings_from, command_ok, harness

pytestmark = pytest.mark.ros

PERIOD_NS = 100_000_000  # the node's default 10 Hz command period
MAX_STEPS = 2500  # 250 s of simulated time per goal
#: One start per goal, from all around the room, facing anywhere.
STARTS = {"A": (10.0, 6.5, math.pi), "B": (2.0, 7.0, 0.0), "C": (9.0, 7.0, -math.pi / 2),
          "D": (9.5, 1.0, math.pi / 2), "E": (10.0, 6.0, math.pi), "F": (2.0, 1.5, 0.5)}
#: Position error allowed at the end, m (the packaged config's 0.8 cm on exact bearings).
TOLERANCE = 0.01
CONFIG = Path(__file__).resolve().parents[2] / "config" / "homing.yaml"


class LockStep:
    """Simulated time and a unicycle, stepped together with the node."""

    def __init__(self, h) -> None:
        from rosgraph_msgs.msg import Clock

        self.h = h
        self.Clock = Clock
        self.t_ns = 1_000_000_000

    def set_clock(self, t_ns: int) -> None:
        self.t_ns = t_ns
        msg = self.Clock()
        msg.clock.sec = t_ns // 1_000_000_000
        msg.clock.nanosec = t_ns % 1_000_000_000
        self.h.clock_pub.publish(msg)
        self.h.wait_for(lambda: self.h.node.get_clock().now().nanoseconds >= t_ns, 5.0,
                        f"node clock at {t_ns} ns")

    def observe(self, pose: tuple[float, float, float]) -> None:
        """Publish bearings from ``pose`` at the current time; wait until processed."""
        rx = self.h.rx
        with rx.lock:
            seen = len(rx.error), len(rx.state)
        self.h.publish(bearings_from(*pose), stamp_ns=self.t_ns)
        self.h.wait_for(lambda: len(rx.error) > seen[0] or (
            len(rx.state) > seen[1] and rx.state[-1][1] == "reached"), 5.0,
            "homing_error after bearings")

    def command(self) -> object:
        """Return the command computed from the bearings just observed (stamped now).

        Then advance the clock one period, over which the caller applies it.
        """
        rx = self.h.rx
        target = self.t_ns

        def stamped_at_target() -> bool:
            return any(_stamp(m) == target for _, m in rx.cmd[-5:])

        self.h.wait_for(stamped_at_target, 5.0, f"cmd_vel stamped {target} ns")
        with rx.lock:
            msg = next(m for _, m in reversed(rx.cmd) if _stamp(m) == target)
        self.set_clock(target + PERIOD_NS)
        return msg


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _home(ros_context, tmp_path: Path, goal: str, parameters: dict
          ) -> tuple[int, float, list[str], list[tuple[float, float]]]:
    """Capture ``goal``, home from its start in lock-step; (steps, miss, states, path)."""
    gx, gy = GOALS[goal]
    params = {**parameters, "use_sim_time": True, "snapshot_name": f"goal_{goal}"}
    with harness(ros_context, tmp_path, stamped=True, clock=True, parameters=params) as h:
        loop = LockStep(h)
        loop.set_clock(loop.t_ns)
        for _ in range(50):  # capture the goal once the node has seen it
            h.publish(bearings_from(gx, gy, 0.7), stamp_ns=loop.t_ns)
            time.sleep(0.02)
            captured = h.call("capture_snapshot")
            if captured.success:
                break
        assert captured.success, captured.message
        assert h.call("start_homing").success

        x, y, yaw = STARTS[goal]
        path = [(x, y)]
        wall = time.monotonic()
        steps = 0
        while steps < MAX_STEPS:
            steps += 1
            loop.observe((x, y, yaw))
            if h.node.state == "reached":  # set before homing_error goes out
                break
            msg = loop.command()
            assert command_ok(msg), msg
            dt = PERIOD_NS / 1e9
            v, w = msg.twist.linear.x, msg.twist.angular.z
            x += v * math.cos(yaw) * dt
            y += v * math.sin(yaw) * dt
            yaw += w * dt
            path.append((x, y))
        miss = math.hypot(x - gx, y - gy)
        states = [s for _, s in h.rx.state]
        print(f"goal {goal}: {steps} steps ({steps * PERIOD_NS / 1e9:.1f} s simulated, "
              f"{time.monotonic() - wall:.1f} s wall), final distance {100 * miss:.2f} cm, "
              f"states {list(dict.fromkeys(states))}")
        assert h.last_state() == "reached", f"goal {goal} not reached in {steps} steps"
        return steps, miss, states, path


@pytest.mark.parametrize("goal", list(GOALS))
def test_reaches_every_region_of_the_lab_scene(ros_context, tmp_path: Path, goal: str) -> None:
    steps, miss, states, path = _home(ros_context, tmp_path, goal, {})
    if os.environ.get("ANGLENAV_PLOT_DIR"):
        _plot(Path(os.environ["ANGLENAV_PLOT_DIR"]), goal, path, states)
    assert miss < TOLERANCE, f"goal {goal}: {100 * miss:.2f} cm off"
    # B and E lie outside C and H: only the complementary law reaches them (Sec. III).
    assert ("complementary" in states) == (goal in ("B", "E")), states


@pytest.mark.parametrize("goal", ["F", "E"])
def test_plain_defaults_home_as_the_packaged_config(ros_context, tmp_path: Path,
                                                    goal: str) -> None:
    """`homing` with no parameters file takes the same path as with config/homing.yaml."""
    import yaml

    packaged = yaml.safe_load(CONFIG.read_text())["/homing"]["ros__parameters"]
    packaged.pop("diagnostic_updater")
    for name in ("snapshot_dir", "stamped"):  # the test's directory, TwistStamped
        packaged.pop(name)
    plain = _home(ros_context, tmp_path / "plain", goal, {})
    configured = _home(ros_context, tmp_path / "config", goal, packaged)
    assert plain[0] == configured[0]  # the same number of steps...
    assert plain[1] == pytest.approx(configured[1], abs=1e-9)  # ...to the same spot
    assert plain[1] < TOLERANCE


def _plot(directory: Path, goal: str, path: list[tuple[float, float]],
          states: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from homing_harness import LANDMARKS

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.add_patch(plt.Circle((6.0, 4.5625), 1.5625, fill=False, ls="--", color="grey"))
    for name, (lx, ly) in LANDMARKS.items():
        ax.plot(lx, ly, "o", color={"L1": "red", "L2": "green", "L3": "blue"}[name])
        ax.annotate(name, (lx, ly), textcoords="offset points", xytext=(4, 4))
    xs, ys = zip(*path)
    ax.plot(xs, ys, "-", color="black", lw=1)
    ax.plot(xs[0], ys[0], "s", color="black", label="start")
    ax.plot(*GOALS[goal], "*", color="orange", ms=12, label=f"goal {goal}")
    ax.set(xlim=(0, 12), ylim=(0, 8), aspect="equal", xlabel="x (m)", ylabel="y (m)",
           title=f"homing node over DDS, goal {goal}: {' > '.join(dict.fromkeys(states))}")
    ax.title.set_fontsize(8)
    ax.legend(loc="upper right", fontsize=7)
    directory.mkdir(parents=True, exist_ok=True)
    fig.savefig(directory / f"homing_closed_loop_{goal}.png", dpi=100, bbox_inches="tight")
    plt.close(fig)


@pytest.mark.slow
def test_real_time_robot_with_raised_limits(ros_context, tmp_path: Path) -> None:
    """As a robot would: wall clock, bearings at 20 Hz, the latest Twist applied at 50 Hz.

    The hard limits are raised at start-up and the run-time limits through parameters
    (3 m/s, 2 rad/s) so that it takes seconds.
    """
    gx, gy = GOALS["C"]
    hard = {"base_max_linear": 3.0, "base_max_angular": 2.0, "base_max_linear_accel": 6.0,
            "base_max_angular_accel": 8.0}
    with harness(ros_context, tmp_path, parameters=hard) as h:
        h.stream(bearings_from(gx, gy, 0.0), 0.35)
        assert h.call("capture_snapshot").success
        results = h.set_parameters(max_linear=3.0, max_angular=2.0, max_linear_accel=6.0,
                                   max_angular_accel=8.0, k_linear=4.0, k_angular=3.0,
                                   rate=20.0)
        assert all(r.successful for r in results), [r.reason for r in results]
        assert h.call("start_homing").success
        x, y, yaw = 9.0, 6.5, math.pi
        start = last = next_obs = time.monotonic()
        while time.monotonic() - start < 30.0 and h.last_state() != "reached":
            now = time.monotonic()
            with h.rx.lock:
                msg = h.rx.cmd[-1][1] if h.rx.cmd else None
            if msg is not None:
                assert command_ok(msg, 3.0, 2.0)
                dt = now - last
                x += msg.linear.x * math.cos(yaw) * dt
                y += msg.linear.x * math.sin(yaw) * dt
                yaw += msg.angular.z * dt
            last = now
            if now >= next_obs:
                h.publish(bearings_from(x, y, yaw))
                next_obs += 0.05
            time.sleep(0.02)
        miss = math.hypot(x - gx, y - gy)
        print(f"real time, goal C: {time.monotonic() - start:.1f} s, {100 * miss:.2f} cm")
        assert h.last_state() == "reached"
        assert miss < 0.10
