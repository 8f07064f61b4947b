"""Basic law (Eq. 1-2), NLP, complementary law (Algorithm 1), dot product (Sec. II-C-3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from anglenav_ros.common.errors import SnapshotError
from anglenav_ros.nav.angles import cyclic_separations
from anglenav_ros.nav.laws import (
    basic_law,
    basic_motion,
    bisectors,
    complementary_law,
    component_vectors,
    eq1_magnitude,
    goal_reached,
    nearest_landmark_pair,
    pi_difference,
)
from anglenav_ros.nav.snapshot import Snapshot, bearings_at, snapshot_at

LAB = np.array([[4.5, 5.0], [7.5, 5.0], [6.0, 3.0]])


# ----------------------------------------------------------------- independent Eq. 1-2


def independent_basic(landmarks: np.ndarray, a: tuple, t: tuple) -> np.ndarray:
    """Eq. 1-2 written again from the geometry (unit vectors, atan2 of cross/dot)."""
    n = len(landmarks)

    def units(p: tuple) -> list[tuple[float, float]]:
        out = []
        for x, y in landmarks:
            dx, dy = x - p[0], y - p[1]
            r = math.hypot(dx, dy)
            out.append((dx / r, dy / r))
        return out

    def ccw(u: tuple, v: tuple) -> float:
        return math.atan2(u[0] * v[1] - u[1] * v[0], u[0] * v[0] + u[1] * v[1]) % (2 * math.pi)

    ua, ut = units(a), units(t)
    mx = my = 0.0
    for i in range(n):
        j = (i + 1) % n
        theta, theta_goal = ccw(ua[i], ua[j]), ccw(ut[i], ut[j])
        sx, sy = ua[i][0] + ua[j][0], ua[i][1] + ua[j][1]
        norm = math.hypot(sx, sy)
        if norm < 1e-12:  # opposite landmarks: bisector is the CCW normal of u_i
            bx, by = -ua[i][1], ua[i][0]
        else:
            sign = 1.0 if theta < math.pi else -1.0
            bx, by = sign * sx / norm, sign * sy / norm
        d = theta_goal - theta
        if d > math.pi:
            k = 2 * math.pi - d
        elif d < -math.pi:
            k = -2 * math.pi - d
        else:
            k = d
        mx += k * bx
        my += k * by
    return np.array([mx, my])


@pytest.mark.parametrize(("delta", "expected"), [
    (0.0, 0.0), (1.0, 1.0), (-1.0, -1.0), (np.pi, np.pi), (-np.pi, -np.pi),  # case 1
    (1.5 * np.pi, 0.5 * np.pi), (np.pi + 1e-9, np.pi - 1e-9),  # case 2: 2*pi - delta
    (-1.5 * np.pi, -0.5 * np.pi), (-np.pi - 1e-9, -np.pi + 1e-9),  # case 3: -2*pi - delta
])
def test_eq1_each_case(delta: float, expected: float) -> None:
    assert float(eq1_magnitude(delta)) == pytest.approx(expected, abs=1e-12)


def test_eq1_is_continuous_and_vanishes_at_full_turn() -> None:
    d = np.linspace(-2 * np.pi + 1e-6, 2 * np.pi - 1e-6, 20001)
    m = eq1_magnitude(d)
    assert np.max(np.abs(np.diff(m))) < 1e-3
    assert abs(float(eq1_magnitude(2 * np.pi - 1e-9))) < 1e-8


def test_bisector_directions() -> None:
    b = bisectors([0.0, np.pi / 2, np.pi])  # separations pi/2, pi/2, pi
    assert_allclose(b[0], [np.cos(np.pi / 4), np.sin(np.pi / 4)], atol=1e-12)
    assert_allclose(b[1], [np.cos(3 * np.pi / 4), np.sin(3 * np.pi / 4)], atol=1e-12)
    # theta_20 = pi: bisector from L3 (bearing pi) CCW by pi/2 -> bearing -pi/2
    assert_allclose(b[2], [0.0, -1.0], atol=1e-12)
    # theta > pi: the bisector points away from both landmarks
    far = bisectors([0.1, -0.1, np.pi])  # theta_01 = 2*pi - 0.2
    assert far[0][0] < -0.99


def test_component_signs_follow_delta() -> None:
    cur = np.array([0.0, 1.0, 3.0])
    goal = cyclic_separations(np.array([0.0, 1.5, 3.0]))  # theta_01 grows, theta_12 shrinks
    comps = component_vectors(cur, goal)
    bis = bisectors(cur)
    assert np.dot(comps[0], bis[0]) > 0 and np.dot(comps[1], bis[1]) < 0
    assert_allclose(np.linalg.norm(comps[2]), 0.0, atol=1e-12)


def test_basic_law_matches_independent_implementation() -> None:
    rng = np.random.default_rng(7)
    for _ in range(300):
        lm = rng.uniform(-5, 5, (3, 2))
        a, t = rng.uniform(-8, 8, 2), rng.uniform(-8, 8, 2)
        cur, goal = snapshot_at(lm, a), snapshot_at(lm, t)
        assert_allclose(basic_law(cur, goal), independent_basic(lm, tuple(a), tuple(t)),
                        atol=1e-9)


def test_basic_law_is_in_the_robot_frame() -> None:
    a, t = (2.0, 2.0), (6.0, 4.3)
    world = basic_law(snapshot_at(LAB, a), snapshot_at(LAB, t))
    yaw = 0.7
    robot = basic_law(snapshot_at(LAB, a, heading=yaw), snapshot_at(LAB, t, heading=-1.2))
    rot = np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
    assert_allclose(robot, rot @ world, atol=1e-12)


def test_zero_motion_and_goal_test_at_goal() -> None:
    goal = snapshot_at(LAB, (6.0, 4.3))
    assert_allclose(basic_law(goal.rotated(1.0), goal), [0.0, 0.0], atol=1e-12)
    assert goal_reached(goal.rotated(1.0), goal, 1e-9)
    assert not goal_reached(snapshot_at(LAB, (6.0, 4.35)), goal, 1e-3)


def test_mismatched_snapshots_raise() -> None:
    goal = snapshot_at(LAB, (6.0, 4.3))
    other = Snapshot(("L1", "L2", "X"), goal.bearings)
    with pytest.raises(SnapshotError, match="differ"):
        basic_law(other, goal)


# ----------------------------------------------------------------- NLP, complementary


def test_pi_difference_and_nlp() -> None:
    assert_allclose(pi_difference([0.0, np.pi, 1.5 * np.pi]), [np.pi, 0.0, 0.5 * np.pi])
    # F (6, 5.8) is just across L1L2 from the triangle: NLP is (L1, L2), index 0.
    assert nearest_landmark_pair(snapshot_at(LAB, (6.0, 5.8))) == 0
    # B (10, 2) is nearest the line through L2 and L3: pair (L2, L3), index 1.
    assert nearest_landmark_pair(snapshot_at(LAB, (10.0, 2.0))) == 1
    # E (2, 2) is nearest the line L3-L1: index 2.
    assert nearest_landmark_pair(snapshot_at(LAB, (2.0, 2.0))) == 2


def test_complementary_is_nlp_minus_others() -> None:
    cur, goal = snapshot_at(LAB, (1.0, 7.0)), snapshot_at(LAB, (10.0, 2.0))
    comps = component_vectors(cur.bearings, goal.separations())
    k = nearest_landmark_pair(goal)
    expected = comps[k] - sum(comps[j] for j in range(3) if j != k)
    assert_allclose(complementary_law(cur, goal), expected, atol=1e-12)
    assert_allclose(complementary_law(cur, goal, k), expected, atol=1e-12)
    with pytest.raises(ValueError, match="out of range"):
        complementary_law(cur, goal, 3)


def test_sink_types_at_goals() -> None:
    """Basic law has a sink in the circle, a saddle at B; the complementary law a sink at B."""

    def jac(law: str, t: tuple) -> np.ndarray:
        gs = cyclic_separations(bearings_at(LAB, t))
        k = int(np.argmin(pi_difference(gs)))

        def f(p: np.ndarray) -> np.ndarray:
            b = bearings_at(LAB, p)
            if law == "basic":
                return basic_motion(b, gs)
            from anglenav_ros.nav.laws import complementary_motion
            return complementary_motion(b, gs, k)

        h = 1e-6
        t_arr = np.array(t, dtype=float)
        return np.stack([(f(t_arr + h * e) - f(t_arr - h * e)) / (2 * h) for e in np.eye(2)], 1)

    assert np.all(np.linalg.eigvals(jac("basic", (6.0, 5.8))).real < 0)
    assert np.any(np.linalg.eigvals(jac("basic", (10.0, 2.0))).real > 0)
    assert np.all(np.linalg.eigvals(jac("complementary", (10.0, 2.0))).real < 0)


# ----------------------------------------------------------------- dot product, Sec. II-C-3


def paper_condition(landmarks: np.ndarray, a: np.ndarray) -> bool:
    """theta_jk/2 <= theta_ij <= 2 theta_jk for consecutive separations in A's order."""
    b = np.sort(np.mod(bearings_at(landmarks, a), 2 * np.pi))
    gaps = np.diff(np.append(b, b[0] + 2 * np.pi))
    return bool(gaps.max() <= 2.0 * gaps.min())


def dot(landmarks: np.ndarray, a: np.ndarray, t: np.ndarray) -> float:
    m = basic_motion(bearings_at(landmarks, a), cyclic_separations(bearings_at(landmarks, t)))
    tau = (t - a) / np.linalg.norm(t - a)
    return float(np.dot(m, tau) / np.linalg.norm(m))


# Counterexamples to the paper's under-approximation found by random search (pinned):
# the condition holds at A, yet M . tau < 0 for the goal T.  In all of them a
# landmark is within a few centimetres of A or of T (angles alone cannot bound M . tau).
PAPER_COUNTEREXAMPLES = [
    # (landmarks, A, T)
    ([[0.11148371, 1.35858], [1.25467306, -4.35912489], [4.25653272, 1.01459276]],
     [3.14843197, -0.67607276], [4.29238051, 1.00614807]),
    ([[-1.765, -2.978], [-4.556, -0.384], [4.463, 2.717]], [-1.772, -2.957],
     [-1.772 + 1e-3 * 0.2398614008460226, -2.957 - 1e-3 * 0.9708071427344277]),
    ([[2.288, 2.055], [-0.88, -3.885], [1.605, -1.569]], [1.593, -1.547],
     [1.593 + 1e-3 * 0.5955454192413844, -1.547 - 1e-3 * 0.8033216377146852]),
]


@pytest.mark.parametrize(("landmarks", "a", "t"), PAPER_COUNTEREXAMPLES)
def test_paper_dot_product_condition_counterexamples(landmarks: list, a: list, t: list) -> None:
    lm, pa, pt = np.array(landmarks), np.array(a), np.array(t)
    assert paper_condition(lm, pa)
    assert dot(lm, pa, pt) < 0


def local_gain(landmarks: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Symmetric part of J = sum_ij delta_ij grad(theta_ij)^T at A (M ~ J (T - A))."""
    d = landmarks - a
    r2 = (d * d).sum(1)
    grad_phi = np.stack((d[:, 1] / r2, -d[:, 0] / r2), 1)  # d bearing / d goal position
    bis = bisectors(bearings_at(landmarks, a))
    j = sum(np.outer(bis[i], grad_phi[(i + 1) % 3] - grad_phi[i]) for i in range(3))
    return 0.5 * (j + j.T)


coords = st.floats(-5.0, 5.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(coords, min_size=8, max_size=8), st.floats(0.0, 2 * np.pi),
       st.floats(1e-4, 1e-3))
def test_exact_local_dot_product_condition(values: list, angle: float, eps: float) -> None:
    """The exact statement tested instead of the paper's under-approximation.

    For T = A + eps u (eps small, A off the lines through two landmarks), M . tau > 0
    iff u^T S u > 0 with S the symmetric part of J = sum_ij delta_ij grad theta_ij^T
    (the Jacobian of M with respect to the goal at A): M . tau > 0 for every goal near A
    exactly when S is positive definite.
    """
    lm = np.array(values[:6]).reshape(3, 2)
    a = np.array(values[6:])
    d = np.linalg.norm(lm - a, axis=1)
    e1, e2 = lm[1] - lm[0], lm[2] - lm[0]
    area = abs(e1[0] * e2[1] - e1[1] * e2[0])
    seps = cyclic_separations(bearings_at(lm, a))
    if d.min() < 0.3 or area < 0.5 or np.min(np.minimum(seps, 2 * np.pi - seps)) < 0.05:
        # keep the linearisation valid: eps << distances, and A off the lines through two
        # landmarks outside their segment (theta_ij near 0 = 2 pi, where Eq. 1 jumps).
        return
    u = np.array([np.cos(angle), np.sin(angle)])
    s = local_gain(lm, a)
    quad = float(u @ s @ u)
    if abs(quad) < 1e-2 * np.abs(s).max():
        return  # too close to the zero cone for a finite eps
    assert (dot(lm, a, a + eps * u) > 0) == (quad > 0)


# --------------------------------------------------------------------------- keep-out


def test_keep_out_turns_the_approach_component_to_the_tangent() -> None:
    from anglenav_ros.nav.laws import keep_out_motion

    bearings = np.array([0.0, 2.0, -2.0])
    far = np.array([0.1, 0.1, 0.1])
    near = np.array([0.5, 0.1, 0.1])
    # narrower than the start width: unchanged
    assert_allclose(keep_out_motion([1.0, 0.2], bearings, far, 0.3, 0.5), [1.0, 0.2])
    # at the full width no approach component is left; the tangent keeps M's side
    bent = keep_out_motion([1.0, -0.2], bearings, near, 0.3, 0.5)
    assert_allclose(bent, [0.0, -math.hypot(1.0, 0.2)], atol=1e-12)
    # straight at it: CCW around it, same length
    bent = keep_out_motion([1.0, 0.0], bearings, near, 0.3, 0.5)
    assert_allclose(bent, [0.0, 1.0], atol=1e-12)
    # half-way between the widths: half the approach component is turned
    assert_allclose(keep_out_motion([1.0, 0.0], bearings, np.array([0.4, 0.1, 0.1]),
                                    0.3, 0.5), [0.5, math.sqrt(0.75)], atol=1e-12)
    # moving away, or an unknown width: unchanged
    assert_allclose(keep_out_motion([-1.0, 0.3], bearings, near, 0.3, 0.5), [-1.0, 0.3])
    assert_allclose(keep_out_motion([1.0, 0.0], bearings, np.array([np.nan, 0.1, 0.1]),
                                    0.3, 0.5), [1.0, 0.0])


def test_keep_out_batch_matches_rows_and_rejects_bad_widths() -> None:
    from anglenav_ros.nav.laws import keep_out_motion

    rng = np.random.default_rng(4)
    m = rng.normal(size=(20, 2))
    b = rng.uniform(-np.pi, np.pi, size=(20, 3))
    w = rng.uniform(0.0, 0.7, size=(20, 3))
    batch = keep_out_motion(m, b, w, 0.3, 0.5)
    assert_allclose(np.linalg.norm(batch, axis=-1), np.linalg.norm(m, axis=-1))
    rows = np.array([keep_out_motion(m[k], b[k], w[k], 0.3, 0.5) for k in range(20)])
    assert_allclose(batch, rows)
    # never an approach component toward a landmark at or over the full width
    for k in range(20):
        for j in np.flatnonzero(w[k] >= 0.5):
            toward = batch[k] @ [np.cos(b[k, j]), np.sin(b[k, j])]
            others_full = np.sum(w[k] >= 0.5) > 1
            assert toward <= 1e-9 or others_full
    with pytest.raises(ValueError):
        keep_out_motion([1.0, 0.0], b[0], w[0], 0.5, 0.3)


def test_keep_out_forced_side() -> None:
    from anglenav_ros.nav.laws import keep_out_motion

    bearings = np.array([0.0, 2.0, -2.0])
    near = np.array([0.5, 0.1, 0.1])
    # M slightly left of the landmark, but the caller keeps going round clockwise
    bent = keep_out_motion([1.0, 0.1], bearings, near, 0.3, 0.5, sides=[-1.0, 0.0, 0.0])
    assert_allclose(bent, [0.0, -math.hypot(1.0, 0.1)], atol=1e-12)
    free = keep_out_motion([1.0, 0.1], bearings, near, 0.3, 0.5, sides=[0.0, 0.0, 0.0])
    assert_allclose(free, [0.0, math.hypot(1.0, 0.1)], atol=1e-12)
