"""Command shaping: motion vector M -> speed- and acceleration-limited base commands."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anglenav_ros.common.errors import ConfigError
from anglenav_ros.nav.command_shaping import (
    BaseLimits,
    CommandShaper,
    HardLimitGuard,
    ShaperGains,
    Velocity,
    rate_limit,
)

DT = 0.1


def run(shaper: CommandShaper, motion, steps: int, dt: float = DT) -> Velocity:
    command = Velocity()
    for _ in range(steps):
        command = shaper.step(motion, dt)
    return command


def test_defaults_are_the_papers_b21r() -> None:
    limits = BaseLimits()
    assert limits.max_linear == pytest.approx(0.30)
    assert limits.max_angular == pytest.approx(0.1)
    assert limits.max_linear_accel > 0 and limits.max_angular_accel > 0


@pytest.mark.parametrize("field", ["max_linear", "max_angular", "max_linear_accel",
                                   "max_angular_accel"])
@pytest.mark.parametrize("value", [0.0, -0.1, math.nan, math.inf, "fast"])
def test_bad_limits_are_refused_by_name(field: str, value) -> None:
    with pytest.raises(ConfigError, match=field):
        BaseLimits(**{field: value})


@pytest.mark.parametrize("kwargs, name", [({"k_linear": 0.0}, "k_linear"),
                                          ({"k_angular": math.nan}, "k_angular"),
                                          ({"align_angle": 2.0}, "align_angle"),
                                          ({"min_motion": -1.0}, "min_motion")])
def test_bad_gains_are_refused_by_name(kwargs: dict, name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        ShaperGains(**kwargs)


def test_motion_ahead_drives_forward_at_full_speed_after_ramp() -> None:
    shaper = CommandShaper()
    first = shaper.step([1.0, 0.0], DT)
    assert first.vx == pytest.approx(0.3 * DT)  # acceleration-limited: 0.3 m/s^2
    steady = run(shaper, [1.0, 0.0], 20)
    assert steady == pytest.approx(Velocity(0.30, 0.0, 0.0))


@pytest.mark.parametrize("angle", [math.pi / 2, -math.pi / 2, 2.5, -2.5, math.pi])
def test_motion_beside_or_behind_turns_in_place_toward_it(angle: float) -> None:
    shaper = CommandShaper()
    command = run(shaper, [math.cos(angle), math.sin(angle)], 10)
    assert command.vx == 0.0 and command.vy == 0.0
    assert command.wz == pytest.approx(0.1 * math.copysign(1.0, angle))


def test_forward_speed_grows_as_heading_error_shrinks() -> None:
    shaper = CommandShaper(limits=BaseLimits(max_linear_accel=100, max_angular_accel=100))
    speeds = [shaper.target([math.cos(a), math.sin(a)]).vx
              for a in np.linspace(0.34, 0.0, 10)]
    assert np.all(np.diff(speeds) > 0)
    assert speeds[-1] == pytest.approx(0.30)
    assert shaper.target([math.cos(0.36), math.sin(0.36)]).vx == 0.0


def test_slows_down_as_the_error_falls() -> None:
    shaper = CommandShaper()
    magnitudes = [0.5, 0.2, 0.1, 0.05, 0.01, 0.001]
    speeds = [shaper.target([m, 0.0]).vx for m in magnitudes]
    assert speeds[0] == pytest.approx(0.30)
    assert np.all(np.diff(speeds[1:]) < 0)
    assert speeds[-1] == pytest.approx(0.001)


def test_holonomic_mode_follows_m_without_turning() -> None:
    shaper = CommandShaper(holonomic=True)
    command = run(shaper, [0.0, 2.0], 30)
    assert command == pytest.approx(Velocity(0.0, 0.30, 0.0))
    diagonal = run(CommandShaper(holonomic=True), [1.0, -1.0], 30)
    assert math.hypot(diagonal.vx, diagonal.vy) == pytest.approx(0.30)
    assert diagonal.vx == pytest.approx(-diagonal.vy)


@pytest.mark.parametrize("motion", [[math.nan, 0.0], [math.inf, 1.0], [0.0, 0.0],
                                    [1e-12, 0.0], [1.0, 2.0, 3.0], []])
def test_non_finite_tiny_or_malformed_motion_ramps_to_a_stop(motion) -> None:
    shaper = CommandShaper()
    run(shaper, [1.0, 0.2], 30)
    command = run(shaper, motion, 30)
    assert command.is_zero


def test_stop_ramps_at_the_acceleration_limit_and_reset_is_immediate() -> None:
    shaper = CommandShaper()
    run(shaper, [1.0, 0.0], 30)
    assert shaper.stop(DT).vx == pytest.approx(0.30 - 0.03)
    for _ in range(20):
        shaper.stop(DT)
    assert shaper.last.is_zero
    run(shaper, [1.0, 0.0], 30)
    shaper.reset()
    assert shaper.last.is_zero
    assert shaper.step([1.0, 0.0], DT).vx == pytest.approx(0.03)


def test_lowered_limits_apply_at_once() -> None:
    shaper = CommandShaper()
    run(shaper, [1.0, 0.1], 30)
    shaper.limits = BaseLimits(max_linear=0.1, max_angular=0.05)
    command = shaper.step([1.0, 0.1], DT)
    assert abs(command.vx) <= 0.1 and abs(command.wz) <= 0.05


@pytest.mark.parametrize("dt", [0.0, -0.1, math.nan, math.inf, None])
def test_bad_dt_is_refused(dt) -> None:
    with pytest.raises(ValueError, match="dt"):
        CommandShaper().step([1.0, 0.0], dt)


def test_rate_limit_both_directions() -> None:
    assert rate_limit(1.0, 0.0, 0.25) == 0.25
    assert rate_limit(-1.0, 0.0, 0.25) == -0.25
    assert rate_limit(0.1, 0.0, 0.25) == 0.1


finite = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=300, deadline=None)
@given(motions=st.lists(st.tuples(finite, finite, st.one_of(st.none(), finite)),
                        min_size=1, max_size=40),
       holonomic=st.booleans(),
       dt=st.floats(min_value=1e-3, max_value=1.0),
       max_linear=st.floats(min_value=0.01, max_value=2.0),
       max_angular=st.floats(min_value=0.01, max_value=2.0))
def test_every_command_is_finite_within_limits_and_acceleration_limited(
        motions, holonomic, dt, max_linear, max_angular) -> None:
    limits = BaseLimits(max_linear=max_linear, max_angular=max_angular,
                        max_linear_accel=0.5, max_angular_accel=0.7)
    shaper = CommandShaper(limits, ShaperGains(k_linear=3.0, k_angular=2.0), holonomic)
    previous = Velocity()
    for mx, my, error in motions:
        command = shaper.step((mx, my), dt, error)
        assert all(math.isfinite(c) for c in command)
        assert math.hypot(command.vx, command.vy) <= max_linear
        assert abs(command.wz) <= max_angular
        assert math.hypot(command.vx - previous.vx, command.vy - previous.vy) \
            <= 0.5 * dt * (1 + 1e-9) + 1e-12
        assert abs(command.wz - previous.wz) <= 0.7 * dt * (1 + 1e-9) + 1e-12
        if not holonomic:
            assert command.vy == 0.0
        previous = command


def test_unicycle_following_a_fixed_goal_converges() -> None:
    """Drive a unicycle with M = goal - position (robot frame): it gets there."""
    shaper = CommandShaper()
    x, y, yaw = 0.0, 0.0, 2.0
    goal = np.array([2.0, 1.0])
    for _ in range(1500):
        world = goal - (x, y)
        c, s = math.cos(yaw), math.sin(yaw)
        motion = [c * world[0] + s * world[1], -s * world[0] + c * world[1]]
        command = shaper.step(motion, DT)
        x += command.vx * math.cos(yaw) * DT
        y += command.vx * math.sin(yaw) * DT
        yaw += command.wz * DT
    assert math.hypot(*(goal - (x, y))) < 0.01


def test_speed_follows_the_error_when_given() -> None:
    """The complementary law's components nearly cancel: |M| << error must not crawl."""
    shaper = CommandShaper()
    assert shaper.target([0.01, 0.0], error=0.4).vx == pytest.approx(0.30)
    assert shaper.target([0.01, 0.0], error=0.05).vx == pytest.approx(0.05)
    assert shaper.target([0.01, 0.0]).vx == pytest.approx(0.01)
    slow = [shaper.target([1.0, 0.0], error=e).vx for e in (0.2, 0.1, 0.01, 0.001)]
    assert np.all(np.diff(slow) < 0)
    held = shaper.target([0.0, 0.01], error=0.4)  # direction still from M: turn in place
    assert held.vx == 0.0 and held.wz > 0


@pytest.mark.parametrize("error", [math.nan, math.inf, -0.1, "big"])
def test_bad_error_commands_zero(error) -> None:
    assert CommandShaper().target([1.0, 0.0], error=error).is_zero


def _home(goal_xy, start, use_error: bool, max_steps: int) -> tuple[int, float]:
    """In-process unicycle homing in the lab scene; return (steps, final distance)."""
    from anglenav_ros.nav.automaton import HybridAutomaton, State
    from anglenav_ros.nav.snapshot import snapshot_at

    landmarks = [(4.5, 5.0), (7.5, 5.0), (6.0, 3.0)]
    automaton = HybridAutomaton(snapshot_at(landmarks, goal_xy, 0.7))
    shaper = CommandShaper()
    x, y, yaw = start
    for step in range(1, max_steps + 1):
        decision = automaton.step(snapshot_at(landmarks, (x, y), yaw))
        if decision.state == State.REACHED:
            return step, math.hypot(x - goal_xy[0], y - goal_xy[1])
        command = shaper.step(decision.motion, DT, decision.error if use_error else None)
        x += command.vx * math.cos(yaw) * DT
        y += command.vx * math.sin(yaw) * DT
        yaw += command.wz * DT
    return max_steps + 1, math.hypot(x - goal_xy[0], y - goal_xy[1])


def test_complementary_goal_needs_the_error_for_speed() -> None:
    """Goal B (complementary law): speed from |M| crawls, speed from the error does not."""
    steps, miss = _home((10.0, 2.0), (2.0, 7.0, 0.0), use_error=True, max_steps=1500)
    assert steps <= 1000 and miss < 0.06
    slow_steps, _ = _home((10.0, 2.0), (2.0, 7.0, 0.0), use_error=False, max_steps=1500)
    assert slow_steps > 1500


def test_a_huge_motion_vector_is_still_acceleration_limited() -> None:
    """|M| near the float maximum (found by the property test above): no overflow."""
    limits = BaseLimits(max_linear=2.0, max_angular=1.0, max_linear_accel=0.5,
                        max_angular_accel=0.7)
    shaper = CommandShaper(limits, ShaperGains(k_linear=3.0, k_angular=2.0), True)
    shaper.step((0.0, 1.0), 1.0)
    assert shaper.step((0.0, 1.0), 1.0).vy == 1.0
    assert shaper.step((0.0, 8.98846567431158e307), 1.0).vy == 1.5


# ---------------------------------------------------------------- hard limits

B21R = BaseLimits(0.30, 0.1, 0.3, 0.3)


def test_limits_in_force_are_the_lower_of_tuned_and_hard() -> None:
    tuned = BaseLimits(5.0, 0.05, 50.0, 0.1)
    assert tuned.within(B21R) == BaseLimits(0.30, 0.05, 0.3, 0.1)


def test_guard_clips_speeds_and_ramps_speed_ups() -> None:
    guard = HardLimitGuard(B21R)
    first = guard.clamp(Velocity(5.0, 0.0, 3.0), 0.0, 0.1)
    assert first == pytest.approx(Velocity(0.03, 0.0, 0.03))  # 0.3 m/s^2, 0.3 rad/s^2 * 0.1 s
    t, out = 0.0, first
    for _ in range(30):
        t += 0.1
        out = guard.clamp(Velocity(5.0, 0.0, 3.0), t, 0.1)
    assert out.vx == pytest.approx(0.30) and out.vx <= 0.30
    assert out.wz == pytest.approx(0.1)
    # A long silence does not license a jump: dt is capped at max_dt.
    guard = HardLimitGuard(B21R)
    guard.clamp(Velocity(), 0.0, 0.1)
    assert guard.clamp(Velocity(0.3, 0.0, 0.1), 100.0, 0.1).vx == pytest.approx(0.03)


def test_guard_never_delays_a_stop_or_a_slow_down() -> None:
    guard = HardLimitGuard(B21R)
    t = 0.0
    for _ in range(20):
        t += 0.1
        guard.clamp(Velocity(0.3, 0.0, -0.1), t, 0.1)
    assert guard.clamp(Velocity(0.1, 0.0, -0.02), t + 0.1, 0.1) == Velocity(0.1, 0.0, -0.02)
    assert guard.clamp(Velocity(), t + 0.2, 0.1) == Velocity()
    # Reversing is a speed-up the other way: ramped.
    guard = HardLimitGuard(B21R)
    guard.clamp(Velocity(0.0, 0.0, 0.1), 0.0, 10.0)
    assert guard.clamp(Velocity(0.0, 0.0, -0.1), 0.1, 0.1).wz == pytest.approx(0.07)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(min_value=0.0, max_value=2.0)), min_size=1, max_size=30))
def test_guard_output_is_always_within_the_hard_limits(commands) -> None:
    guard = HardLimitGuard(B21R)
    t, last = 0.0, Velocity()
    for vx, vy, wz, dt in commands:
        t += dt
        out = guard.clamp(Velocity(vx, vy, wz), t, 0.1)
        assert all(math.isfinite(c) for c in out)
        assert math.hypot(out.vx, out.vy) <= 0.30 and abs(out.wz) <= 0.1
        if abs(out.wz) > abs(last.wz) or out.wz * last.wz < 0.0:
            assert abs(out.wz - last.wz) <= 0.3 * min(dt, 0.1) + 1e-12 or t == dt
        last = out
