"""PBVS planning of seed 003 (§3.2–3.4, §5.3): velocity-limited interpolation (eq. 23–24), the
well-constrained IK (eq. 25–26), the online B-spline (eq. 27–29), the eq.-48 baseline and the
pipeline (hydro_vision.interpolation, .ik, .bspline, .baseline, .pbvs)."""
import math
import time

import numpy as np
import pinocchio as pin
import pytest
import yaml
from scipy.interpolate import BSpline

from hydro_common.paths import config_directory
from hydro_dynamics.robot import load_robot
from hydro_vision import baseline as B
from hydro_vision.bspline import OnlineBSpline, basis_matrix
from hydro_vision.ik import Arm5, pitch_toward
from hydro_vision.interpolation import (VelocityLimitedInterpolator, goal_from_target, interpolation_step,
                                        step_length)
from hydro_vision.pbvs import BaselinePlanner, PbvsPlanner

RNG = np.random.default_rng(2003)
ROBOT = load_robot("pbvs_arm5")
ARM = Arm5.from_robot(ROBOT)
CONFIG = yaml.safe_load((config_directory() / "vision" / "pbvs_arm5.yaml").read_text())
PLANNER = CONFIG["planner"]
LOWER, UPPER = ROBOT.model.lowerPositionLimit, ROBOT.model.upperPositionLimit
A1, A2, A3, A4 = 0.12, 0.65, 0.55, 0.20      # the header comment of config/robots/pbvs_arm5.yaml


def fk(q4):
    """Gripper-tip position by Pinocchio (the ee frame), q5 = 0."""
    return ROBOT.ee_pose(np.r_[np.asarray(q4, float)[:4], 0.0])[:3, 3]


def eq25(q):
    """Seed eq. 25, vectorised, written out independently of hydro_vision: (..., 3)."""
    q = np.asarray(q, float)
    s2, s23, s234 = q[..., 1], q[..., 1] + q[..., 2], q[..., 1] + q[..., 2] + q[..., 3]
    r = A1 + A2 * np.cos(s2) + A3 * np.cos(s23) + A4 * np.cos(s234)
    return np.stack([r * np.sin(q[..., 0]), r * np.cos(q[..., 0]),
                     A2 * np.sin(s2) + A3 * np.sin(s23) + A4 * np.sin(s234)], axis=-1)


def pin_jacobian(q4):
    """3×4 position Jacobian of the ee frame by Pinocchio (world-aligned), q5 = 0.3."""
    q5 = np.r_[np.asarray(q4, float)[:4], 0.3]
    frame = ROBOT.model.getFrameId(ROBOT.ee_frame)
    pin.computeJointJacobians(ROBOT.model, ROBOT.data, q5)
    pin.framesForwardKinematics(ROBOT.model, ROBOT.data, q5)
    return pin.getFrameJacobian(ROBOT.model, ROBOT.data, frame, pin.LOCAL_WORLD_ALIGNED)[:3, :4]


def random_q(n):
    return RNG.uniform(LOWER[:4], UPPER[:4], size=(n, 4))


def wrapped(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


# == eq. 23–24: velocity-limited interpolation =================================================
V, T = PLANNER["v_max"], PLANNER["period"]


def test_goal_is_the_target_plus_the_configured_offset():
    target = np.array(CONFIG["target"]["static_position"])
    goal = goal_from_target(target, PLANNER["goal_offset"])
    assert np.array_equal(goal, target + [0.0, 0.0, 0.5])        # §5.2: 0.5 m above the target


def test_step_is_bounded_and_points_at_the_goal():
    for _ in range(200):
        p_prev = RNG.normal(size=3)
        goal = p_prev + RNG.normal(size=3) * 10.0 ** RNG.uniform(-6, 1)
        gripper = p_prev + RNG.normal(size=3) * 0.05
        for origin, given in ((p_prev, None), (gripper, gripper)):
            p_n = interpolation_step(p_prev, goal, V, T, p_gripper=given)
            step = p_n - p_prev
            assert np.linalg.norm(step) <= V * T + 1e-14           # ‖p_n − p_(n−1)‖ ≤ v_max·T (+ rounding)
            dist = np.linalg.norm(goal - origin)
            e = (goal - origin) / dist
            # d·e towards the goal (to the rounding of p_prev ≈ 1 m: 2e-16 m)
            assert np.allclose(step, V * T * math.tanh(dist / (V * T)) * e, rtol=0, atol=2e-15)
    p = np.array([0.3, 0.2, 0.1])
    assert np.array_equal(interpolation_step(p, p, V, T), p)     # d = 0 at the goal


def test_step_length_has_the_tanh_shape():
    scale = V * T
    small = scale * np.logspace(-6, -1, 20)
    d = step_length(small, V, T)
    x = small / scale
    # tanh x = x − x³/3 + 2x⁵/15 − …: d ≈ distance, the deficit is distance·x²/3 to O(x⁴)
    assert np.allclose((small - d) / small, x**2 / 3, rtol=0.01, atol=1e-15)
    assert np.all(d < small)                                      # never past the goal
    far = step_length(np.array([10 * scale, 100 * scale]), V, T)
    assert np.all(far <= scale) and np.allclose(far, scale, rtol=1e-8)   # saturates: 1 − tanh 10 = 4e-9
    assert step_length(0.0, V, T) == 0.0


def test_static_goal_is_reached_monotonically_as_the_closed_form_recursion():
    start, goal = np.array([0.0, 1.2, 0.3]), np.array([0.1, 0.7, -0.2])
    interp = VelocityLimitedInterpolator(start, V, T)
    x = np.linalg.norm(goal - start) / (V * T)                   # distance in units of v_max·T
    direction = (goal - start) / np.linalg.norm(goal - start)
    steps = 0
    while np.linalg.norm(goal - interp.point) > 1e-12 and steps < 1000:
        p = interp.step(goal)
        x = x - math.tanh(x)                                      # x_n = x_(n−1) − tanh x_(n−1)
        steps += 1
        assert np.linalg.norm(goal - p) == pytest.approx(x * V * T, abs=2e-14)   # observed 2e-15
        assert np.allclose(np.cross(p - start, direction), 0.0, atol=2e-14)      # on the straight line; observed 1.3e-15
    # about one v_max·T per step while far, then 3–4 steps to machine precision
    assert steps <= math.ceil(np.linalg.norm(goal - start) / (V * T)) + 4


def test_literal_reading_with_a_lagging_gripper_overshoots():
    """Why PbvsPlanner measures from the plan: direction and length taken from a gripper that lags
    two periods behind the points carry the points past a static goal."""
    goal = np.array([0.5, 0.0, 0.0])
    points = [np.zeros(3)] * 3
    for _ in range(100):
        points.append(interpolation_step(points[-1], goal, V, T, p_gripper=points[-3]))
    overshoot = max(p[0] for p in points) - goal[0]
    assert overshoot > 0.5 * V * T                                # observed 1.7·v_max·T
    own = [np.zeros(3)]
    for _ in range(100):
        own.append(interpolation_step(own[-1], goal, V, T))
    assert max(p[0] for p in own) <= goal[0]                      # the default never passes it


# == eq. 25–26: well-constrained IK ===========================================================
def test_arm5_lengths_and_limits_come_from_the_robot_yaml():
    dh = ROBOT.description["kinematics"]["dh"]
    assert (ARM.a1, ARM.a2, ARM.a3, ARM.a4) == (dh["a"][0], dh["a"][1], dh["a"][2], dh["d"][4])
    assert (ARM.a1, ARM.a2, ARM.a3, ARM.a4) == (A1, A2, A3, A4)
    assert np.array_equal(ARM.lower, LOWER[:4]) and np.array_equal(ARM.upper, UPPER[:4])
    q = random_q(50)
    assert np.allclose(ARM.position(q), np.array([fk(x) for x in q]), rtol=0, atol=1e-14)   # observed 4e-16


def test_ik_round_trip_against_pinocchio():
    worst_p = worst_phi = 0.0
    for q in random_q(1000):
        p, phi = fk(q), q[1] + q[2] + q[3]
        res = ARM.solve(p, pitch=phi)
        assert res.reachable and res.clamp_distance == 0.0
        assert np.all(res.q >= LOWER[:4]) and np.all(res.q <= UPPER[:4])
        pose = ROBOT.ee_pose(np.r_[res.q, 0.0])
        worst_p = max(worst_p, np.linalg.norm(pose[:3, 3] - p))
        worst_phi = max(worst_phi, abs(wrapped(res.q[1] + res.q[2] + res.q[3] - phi)))
        # the pitch constraint seen by Pinocchio: the approach axis has elevation φ
        assert math.asin(np.clip(pose[2, 2], -1, 1)) == pytest.approx(math.asin(math.sin(phi)), abs=1e-7)
    assert worst_p < 1e-9, worst_p                               # observed 8.7e-16
    assert worst_phi < 1e-9, worst_phi                           # observed 8.9e-16


def test_gripper_points_at_the_target():
    target = np.array(CONFIG["target"]["static_position"])
    goal = goal_from_target(target, PLANNER["goal_offset"])
    res = ARM.solve(goal, direction=target - goal)
    assert res.reachable and res.pitch == -math.pi / 2
    pose = ROBOT.ee_pose(np.r_[res.q, 0.0])
    assert np.allclose(pose[:3, 2], [0.0, 0.0, -1.0], atol=4e-15)   # straight down; observed 4e-16
    assert np.allclose(pose[:3, 3], goal, atol=4e-15)                # observed 2e-16
    # a direction inside the arm's vertical plane is followed exactly: the approach axis along it
    for q in random_q(50):
        p = fk(q)
        u = np.array([math.sin(q[0]), math.cos(q[0]), 0.0]) * RNG.normal() + [0, 0, RNG.normal()]
        res = ARM.solve(p, direction=u, q_ref=q)
        if res.reachable:
            axis = ROBOT.ee_pose(np.r_[res.q, 0.0])[:3, 2]
            assert np.allclose(axis, u / np.linalg.norm(u), atol=1e-13)  # observed 8e-15
    # across the plane only the projection can be followed
    assert pitch_toward([1.0, 0.0, -1.0], 0.0) == pytest.approx(-math.pi / 2)


def elbow_solutions(p, phi):
    """Every closed-form branch (law of cosines, written here): q1 = atan2(x, y) with the arm in
    front (radial +ρ) or q1 ∓ π with the arm bent back over the base (−ρ); elbow ±."""
    out = []
    theta = math.atan2(p[0], p[1])
    for q1, radial in ((theta, math.hypot(p[0], p[1])), (wrapped(theta + math.pi), -math.hypot(p[0], p[1]))):
        wr = radial - A1 - A4 * math.cos(phi)
        wz = p[2] - A4 * math.sin(phi)
        c3 = (wr**2 + wz**2 - A2**2 - A3**2) / (2 * A2 * A3)
        if abs(c3) > 1:
            continue
        for q3 in (math.acos(c3), -math.acos(c3)):
            q2 = math.atan2(wz, wr) - math.atan2(A3 * math.sin(q3), A2 + A3 * math.cos(q3))
            out.append(np.array([q1, wrapped(q2), q3, wrapped(phi - q2 - q3)]))
    return out


def inside(q):
    return bool(np.all(q >= LOWER[:4] - 1e-12) and np.all(q <= UPPER[:4] + 1e-12))


def test_branch_is_chosen_by_the_joint_limits():
    only_one = back = 0
    for q in random_q(400):
        p, phi = fk(q), q[1] + q[2] + q[3]
        ok = [s for s in elbow_solutions(p, phi) if inside(s)]
        res = ARM.solve(p, pitch=phi)
        assert any(np.allclose(res.q, s, atol=1e-9) for s in ok)
        only_one += len(ok) == 1                                   # the other branches break a limit
        back += abs(wrapped(res.q[0] - math.atan2(p[0], p[1]))) > 1   # reaching back over the base
    assert only_one > 300 and back > 0                             # observed 398 and 7 of 400
    # within 0.1 rad of the stretched arm both branches are inside: q_ref picks, default q3 ≤ 0
    q_up, q_down = np.array([0.3, 0.2, -0.06, -0.4]), None
    p, phi = fk(q_up), q_up[1:].sum()
    sols = [s for s in elbow_solutions(p, phi) if inside(s)]
    assert len(sols) == 2
    q_down = sols[0] if sols[0][2] > 0 else sols[1]
    assert ARM.solve(p, pitch=phi).q[2] < 0
    assert np.allclose(ARM.solve(p, pitch=phi, q_ref=q_down).q, q_down, atol=1e-9)
    assert np.allclose(ARM.solve(p, pitch=phi, q_ref=q_up).q, q_up, atol=1e-9)


def brute_distance(p, phi, n1=721, n23=600):
    """Distance from p to a dense sample of the reachable set at pitch φ (every joint inside its
    limits), by eq. 25: the arm-plane coordinates (r, z) of a (q2, q3) grid, q4 = φ − q2 − q3, swept
    over a q1 grid (a point's distance to the plane of q1 = its in-plane and across-plane parts)."""
    q2, q3 = np.meshgrid(np.linspace(LOWER[1], UPPER[1], n23), np.linspace(LOWER[2], UPPER[2], n23))
    q4 = wrapped(phi - q2 - q3)
    keep = (q4 >= LOWER[3]) & (q4 <= UPPER[3])
    q = np.stack([np.zeros(keep.sum()), q2[keep], q3[keep], q4[keep]], axis=-1)
    r, z = eq25(q)[:, 1], eq25(q)[:, 2]                          # q1 = 0: y is the radial coordinate
    best = np.inf
    for a in np.linspace(LOWER[0], UPPER[0], n1):
        radial = p[0] * math.sin(a) + p[1] * math.cos(a)
        across = p[0] * math.cos(a) - p[1] * math.sin(a)
        best = min(best, float(np.min((radial - r) ** 2 + (p[2] - z) ** 2)) + across**2)
    return math.sqrt(best)


@pytest.mark.parametrize("p, phi", [
    ([0.1, 2.5, 0.0], -math.pi / 2),       # beyond the reach
    ([0.0, 0.15, 0.0], -math.pi / 2),      # too close to the base
    ([0.4, 0.3, 1.6], 0.0),                # above the reach
    ([0.0, -1.0, 0.2], -math.pi / 2),      # behind the base, outside the q1 range
    ([0.2, 0.4, -1.4], -math.pi / 2),      # below
])
def test_unreachable_points_are_clamped_to_the_nearest_reachable_point(p, phi):
    p = np.array(p)
    res = ARM.solve(p, pitch=phi)
    assert not res.reachable
    assert inside(res.q)
    assert np.allclose(res.point, fk(res.q), atol=1e-12)
    assert res.clamp_distance == pytest.approx(np.linalg.norm(p - res.point), abs=1e-12)
    assert abs(wrapped(res.q[1:].sum() - phi)) < 1e-9
    brute = brute_distance(p, phi)
    # no sampled reachable point is nearer, and the sample (4.5 mrad in q2, q3; 7 mrad in q1) comes close
    assert brute >= res.clamp_distance - 1e-9
    assert brute <= res.clamp_distance + 2e-4                    # observed ≤ 1.9e-5 m
    again = ARM.solve(res.point, pitch=phi, q_ref=res.q)          # the clamped point is reachable
    assert again.clamp_distance < 1e-9


def test_clamp_distance_grows_with_the_distance_outside():
    q = np.array([0.2, 0.3, -0.02, -1.0])                         # nearly stretched, reachable
    p, phi = fk(q), q[1:].sum()
    centre = np.array([0.0, 0.0, 0.0])
    shoulder_to_p = p - centre
    for eps in (1e-4, 1e-2, 0.1):
        res = ARM.solve(p + eps * shoulder_to_p / np.linalg.norm(shoulder_to_p) * 3, pitch=phi)
        assert not res.reachable and 0 < res.clamp_distance <= 3 * eps + 1e-12


def test_position_jacobian_against_pinocchio_and_finite_differences():
    for q in random_q(50):
        J = ARM.jacobian(q)
        assert np.allclose(J, pin_jacobian(q), atol=4e-15)         # observed 4.4e-16
        h = 1e-6
        fd = np.array([(fk(q + h * e) - fk(q - h * e)) / (2 * h) for e in np.eye(4)]).T
        assert np.allclose(J, fd, atol=3e-9)                      # observed 3.1e-10


# == eq. 27–29: the online B-spline ===========================================================
def test_basis_matrices():
    seed = np.array([[-1, 3, -3, 1], [3, -6, 3, 0], [-3, 0, 3, 0], [1, 4, 1, 0]]) / 6   # eq. 29
    assert np.array_equal(basis_matrix(3), seed)
    for p in (3, 5):
        m = basis_matrix(p)
        assert np.allclose(m.sum(axis=1), np.r_[np.zeros(p), 1.0], atol=1e-15)   # partition of unity
        # against scipy's B-spline basis on uniform knots: N_j(u) of a segment
        for j in range(p + 1):
            c = np.zeros(2 * p + 1)
            c[j] = 1.0
            spline = BSpline(np.arange(3 * p + 2.0), c, p)
            u = np.linspace(0, 1, 11)
            mine = (u[:, None] ** np.arange(p, -1, -1)) @ m[:, j]
            assert np.allclose(mine, spline(p + u), atol=2e-15)   # observed 2.2e-16


def feed(spline, points):
    for q in points:
        spline.push(q)


@pytest.mark.parametrize("degree", [3, 5])
def test_online_spline_is_eq29_against_scipy(degree):
    n_pts, n = 30, 3
    pts = RNG.normal(size=(n_pts, n))
    q0 = RNG.normal(size=n)
    s = OnlineBSpline(T, degree, max_pending=1000)
    t0 = 0.37
    s.start(t0, q0)
    feed(s, pts)
    # slots −p … 0 hold q0, slot k ≥ 1 the k-th pushed point: coefficient c_m is slot m − p
    coefs = np.vstack([np.tile(q0, (degree + 1, 1)), pts])
    knots = t0 + (np.arange(coefs.shape[0] + degree + 1) - degree) * T
    ref = BSpline(knots, coefs, degree)
    ts = np.linspace(t0, t0 + (n_pts - 1) * T, 2001)
    got = s.sample_many(ts)
    for k in range(4):
        expect = ref(ts, nu=k)
        scale = np.abs(expect).max()
        assert np.allclose(got[:, k], expect, rtol=0, atol=1e-13 * scale), k   # observed 1.1e-14·scale
    one = np.array([s.sample(t) for t in ts[::97]])
    assert np.allclose(one, got[::97], rtol=0, atol=1e-12)


def hull_bounds(slots, degree):
    """max|Δ^kP|/T^k, k = 1 … p: the bound of the k-th derivative (convex hull of a B-spline)."""
    return {k: np.abs(np.diff(slots, k, axis=0)).max(axis=0) / T**k for k in range(1, degree + 1)}


@pytest.mark.parametrize("degree", [3, 5])
def test_requirement_I_continuous_output_from_discrete_points(degree):
    s = OnlineBSpline(T, degree, max_pending=1000)
    s.start(0.0, np.zeros(2))
    pts = np.cumsum(RNG.normal(size=(40, 2)) * 0.01, axis=0)
    feed(s, pts)
    bound = hull_bounds(np.vstack([np.zeros((degree + 1, 2)), pts]), degree)
    delta = 1e-9
    for t in np.arange(1, 38) * T:                                # across every knot: |q(t) − q(t − δ)| ≤ |q̇|max·δ
        assert np.all(np.abs(s.sample(t)[0] - s.sample(t - delta)[0]) <= bound[1] * delta + 1e-15)


def test_requirement_II_causal():
    """Segment i uses only the points of slots ≤ i: two plans with the same first points agree
    on every segment those points cover, whatever comes later (even pushed early)."""
    common = RNG.normal(size=(10, 4))
    a, b = OnlineBSpline(T, 3, max_pending=100), OnlineBSpline(T, 3, max_pending=100)
    for s in (a, b):
        s.start(0.0, np.zeros(4))
        feed(s, common)
    feed(a, RNG.normal(size=(5, 4)))
    feed(b, 100 + RNG.normal(size=(3, 4)))
    # slot k = the k-th point: segments 0 … 10 (t < 11T) depend on slots ≤ 10
    ts = np.linspace(0, 11 * T - 1e-6, 500)
    assert np.array_equal(a.sample_many(ts), b.sample_many(ts))
    assert not np.allclose(a.sample(11 * T), b.sample(11 * T))


@pytest.mark.parametrize("degree", [3, 5])
def test_requirement_III_smoothness_and_the_jerk_bound(degree):
    s = OnlineBSpline(T, degree, max_pending=1000)
    s.start(0.0, np.zeros(3))
    pts = np.cumsum(RNG.uniform(-1, 1, size=(60, 3)) * V * T, axis=0)   # steps ≤ v_max·T, as planned
    feed(s, pts)
    slots = np.vstack([np.zeros((degree + 1, 3)), pts])
    ts = np.arange(0, 58 * T, 1e-4)
    rows = s.sample_many(ts)
    d = [np.diff(slots, k, axis=0) for k in range(1, 4)]
    # the k-th derivative is a degree-(p − k) B-spline on Δ^kP/T^k: inside their convex hull
    for k in range(1, 4):
        bound = np.abs(d[k - 1]).max(axis=0) / T**k
        assert np.all(np.abs(rows[:, k]) <= bound * (1 + 1e-9) + 1e-12), k
    assert np.all(np.abs(rows[:, 3]) <= 4 * np.abs(d[0]).max(axis=0) / T**3 * (1 + 1e-9))
    knots = np.arange(degree + 1, 56) * T
    delta = 1e-7
    left = np.array([s.sample(t - delta) for t in knots])
    right = np.array([s.sample(t) for t in knots])
    hull = hull_bounds(slots, degree)
    if degree == 3:
        # C²: q, q̇, q̈ continuous (within the next derivative's bound × δ of the left-hand value);
        # the jerk jumps by the fourth difference of the points over T³
        for k in range(3):
            assert np.all(np.abs(left[:, k] - right[:, k]) <= hull[k + 1] * delta * (1 + 1e-6) + 1e-12), k
        slot = np.round(knots / T).astype(int) + degree              # row of slot i in `slots`
        jump = np.array([np.diff(slots[i - 4:i + 1], 4, axis=0)[0] for i in slot]) / T**3
        assert np.allclose(right[:, 3] - left[:, 3], jump, rtol=1e-9, atol=1e-6)   # observed 1e-11
        assert np.abs(jump).max() > 1.0                              # a real discontinuity
    else:
        # C⁴: the jerk is continuous too (and its slope, the fourth derivative)
        for k in range(4):
            assert np.all(np.abs(left[:, k] - right[:, k]) <= hull[k + 1] * delta * (1 + 1e-6) + 1e-9), k
        h = 1e-5
        slope_l = np.array([(s.sample(t - 2 * h)[3] - s.sample(t - 3 * h)[3]) / h for t in knots])
        slope_r = np.array([(s.sample(t + 2 * h)[3] - s.sample(t + h)[3]) / h for t in knots])
        assert np.allclose(slope_l, slope_r, rtol=0, atol=2e-3 * np.abs(slope_r).max())   # O(h) differences


@pytest.mark.parametrize("degree", [3, 5])
def test_requirement_IV_exactly_constant_p_periods_after_a_constant_input(degree):
    s = OnlineBSpline(T, degree, max_pending=1000)
    s.start(0.0, np.zeros(4))
    feed(s, RNG.normal(size=(7, 4)))
    c = RNG.normal(size=4) * 0.7
    feed(s, [c] * 12)                                             # slots 8 … 19 hold c
    before = s.sample((7.5 + degree) * T)
    assert not np.array_equal(before[0], c)
    for t in np.linspace((8 + degree) * T, 19 * T, 200):
        rows = s.sample(t)
        assert np.array_equal(rows[0], c) and not np.any(rows[1:])   # exact, bit for bit


@pytest.mark.parametrize("degree", [3, 5])
def test_derivatives_against_finite_differences(degree):
    s = OnlineBSpline(T, degree, max_pending=1000)
    s.start(0.0, np.zeros(2))
    feed(s, np.cumsum(RNG.normal(size=(20, 2)) * 0.02, axis=0))
    h = 1e-5
    for t in RNG.uniform(6 * T, 17 * T, 40):
        if abs(t / T - round(t / T)) < 1e-3:
            continue                                              # keep the stencil inside a segment
        rows = s.sample(t)
        fd1 = (s.sample(t + h)[0] - s.sample(t - h)[0]) / (2 * h)
        fd2 = (s.sample(t + h)[0] - 2 * rows[0] + s.sample(t - h)[0]) / h**2
        fd3 = (s.sample(t + 2 * h)[0] - 2 * s.sample(t + h)[0] + 2 * s.sample(t - h)[0]
               - s.sample(t - 2 * h)[0]) / (2 * h**3)
        assert np.allclose(rows[1], fd1, rtol=0, atol=2e-7)        # observed 1.5e-8
        assert np.allclose(rows[2], fd2, rtol=0, atol=1e-5)        # observed 1.1e-6
        assert np.allclose(rows[3], fd3, rtol=0, atol=2.0)         # observed 0.16 of |q⃛| ≈ 400–900 (h³ cancellation)
        # and the jerk against differences of the acceleration, much cleaner
        fd3a = (s.sample(t + h)[2] - s.sample(t - h)[2]) / (2 * h)
        assert np.allclose(rows[3], fd3a, rtol=0, atol=2e-4)       # observed 1.6e-5


def test_start_at_rest_and_the_hold_of_a_late_point():
    q0 = np.array([0.1, -0.2, 0.3])
    s = OnlineBSpline(T, 3)
    s.start(1.0, q0)
    for t in (0.0, 1.0, 1.0 + 0.99 * T):
        rows = s.sample(t)
        assert np.array_equal(rows[0], q0) and not np.any(rows[1:])
    a = q0 + 0.01
    s.push(a)
    s.sample(1.0 + 1.5 * T)                                       # slot 1 = a
    assert s.holds == 0
    s.sample(1.0 + 2.5 * T)                                       # slot 2 missing: a held
    assert s.holds == 1
    late = q0 + 0.02
    s.push(late)                                                  # takes slot 3, not slot 2
    rows = s.sample(1.0 + 3.5 * T)
    # segment 3 = slots 0 … 3 = q0, a, a, late at u = 0.5
    expect = np.array([0.5**3, 0.5**2, 0.5, 1]) @ basis_matrix(3) @ np.array([q0, a, a, late])
    assert np.allclose(rows[0], expect, atol=1e-15)
    # a missing point only decelerates the plan towards the last one: it comes to rest there
    rows = s.sample(1.0 + 7 * T)
    assert np.array_equal(rows[0], late) and not np.any(rows[1:])


def test_too_many_waiting_points_drop_the_oldest():
    s = OnlineBSpline(T, 3, max_pending=2)
    s.start(0.0, np.zeros(1))
    feed(s, [[1.0], [2.0], [3.0]])
    assert s.dropped == 1 and s.pending == 2
    assert s.sample(2.0 * T)[0] == pytest.approx(2.0 / 6)      # slots −1 … 2 = 0, 0, 2, 3: (0 + 4·0 + 2)/6


# == eq. 48: the interaction-matrix baseline ==================================================
def test_baseline_law_against_its_definition():
    goal = np.array([0.1, 0.7, -0.2])
    for q in random_q(30):
        e = fk(q) - goal
        h = 1e-6
        J = np.array([(fk(q + h * v) - fk(q - h * v)) / (2 * h) for v in np.eye(4)]).T   # finite differences
        L = B.interaction_matrix(ARM, q, goal)
        assert np.allclose(L, np.linalg.norm(e) * J, atol=4e-9)   # observed 4e-10 (the differences)
        v = B.baseline_rate(ARM, q, goal, 0.1, "as_written")
        assert np.allclose(v, -0.1 * np.linalg.pinv(np.linalg.norm(e) * J) @ e, atol=4e-9)
        # as written the gripper moves at the constant speed λ towards the goal (L⁺ = J⁺/‖e‖)
        assert np.allclose(J @ v, -0.1 * e / np.linalg.norm(e), atol=1e-9)   # observed 6e-11
        null = np.linalg.svd(pin_jacobian(q))[2][-1]
        assert abs(null @ v) < 1e-13 * max(1, np.linalg.norm(v))  # minimum norm: no null-space part; observed 9e-15
        vq = B.baseline_rate(ARM, q, goal, 0.1, "quadratic")
        assert np.allclose(J @ vq, -0.1 * np.linalg.norm(e) * e, atol=2e-9)  # observed 1.4e-10
    assert not np.any(B.baseline_rate(ARM, np.zeros(4), ARM.point(np.zeros(4)), 0.1))   # exactly at it
    # 4e-16 m off (Pinocchio's rounding of the same point), as written it still asks for speed λ
    v = B.baseline_rate(ARM, np.zeros(4), fk(np.zeros(4)), 0.1)
    assert np.linalg.norm(ARM.jacobian(np.zeros(4)) @ v) == pytest.approx(0.1, rel=1e-6)


@pytest.mark.parametrize("law", ["as_written", "quadratic"])
def test_baseline_converges_on_a_static_target_as_its_closed_form(law):
    q0 = np.array([0.0, 0.3, -1.0, -0.8, 0.0])
    goal = fk(q0) + np.array([0.05, -0.1, -0.1])
    e0 = np.linalg.norm(fk(q0) - goal)
    dt = 1e-3
    base = B.EulerBaseline(ARM, q0, 0.0, 0.1, law)
    ts = np.arange(1, 20001) * dt
    dist = np.array([np.linalg.norm(ARM.point(base.advance(t, goal)[0]) - goal) for t in ts])
    if law == "as_written":
        # ‖e(t)‖ = ‖e0‖ − λt until the goal, then chatter of about λ·dt
        arrive = e0 / 0.1
        on_way = ts < arrive - 0.1
        assert np.allclose(dist[on_way], e0 - 0.1 * ts[on_way], atol=1e-3)   # observed 1.0e-4 (≈ λ·dt)
        assert dist[ts > arrive + 0.2].max() < 3 * 0.1 * dt                  # observed 9.8e-5
    else:
        expect = e0 / (1 + 0.1 * e0 * ts)                       # ė = −λ‖e‖e
        assert np.allclose(dist, expect, rtol=2e-4)             # observed 1.5e-5 (Euler)
        assert np.all(np.diff(dist) <= 1e-15)


def test_baseline_differences():
    base = B.EulerBaseline(ARM, np.array([0.0, 0.3, -1.0, -0.8, 0.2]), 0.0, 0.1)
    goal = np.array([0.1, 0.7, -0.2])
    rows = [base.advance(t, goal) for t in np.arange(1, 6) * 1e-3]
    for k in range(1, 5):
        prev, cur = rows[k - 1], rows[k]
        assert np.allclose(cur[0], prev[0] + 1e-3 * prev[1], atol=1e-15)       # explicit Euler
        assert np.allclose(cur[2], (cur[1] - prev[1]) / 1e-3, atol=1e-9)
        assert np.allclose(cur[3], (cur[2] - prev[2]) / 1e-3, atol=1e-6)
        assert cur[0][4] == 0.2 and cur[1][4] == 0.0                            # the roll stays


# == the pipeline ==============================================================================
def run(planner, target_of_t, t_end, dt=1e-3, t_start=0.0):
    """Frames every T (target_of_t → position or None), references every dt; (ts, rows, steps)."""
    ts = t_start + np.arange(int(round((t_end - t_start) / dt)) + 1) * dt
    rows, steps = [], []
    every = int(round(T / dt))
    for k, t in enumerate(ts):
        if k % every == 0:
            steps.append(planner.update_target(t, target_of_t(t)))
        rows.append(planner.reference(t))
    return ts, np.array(rows), steps


START = np.array([0.3, 0.6, -0.9, -1.0, 0.4])                   # a pose in front of the target


@pytest.mark.parametrize("degree", [3, 5])
def test_static_target_converges_within_1mm_and_comes_to_rest(degree):
    target = np.array(CONFIG["target"]["static_position"])
    planner = PbvsPlanner(ROBOT, PLANNER, START, 0.0, degree=degree)
    first = planner.reference(0.0)
    assert np.array_equal(first[0], START) and not np.any(first[1:])   # the start pose, at rest
    ts, rows, steps = run(planner, lambda t: target, 8.0)
    goal = goal_from_target(target, PLANNER["goal_offset"])
    dist = np.linalg.norm(np.array([fk(q) for q in rows[::10, 0]]) - goal, axis=1)
    t_1mm = ts[::10][np.argmax(dist < 1e-3)]
    assert dist[-1] < 1e-9 and np.all(dist[ts[::10] >= t_1mm] < 1e-3)
    # the approach runs at most at v_max (eq. 24), and not much slower: the joint-speed limit while the
    # pitch turns to −π/2, one period of margin and the spline's delay
    d0 = np.linalg.norm(fk(START) - goal)
    assert (d0 - 1e-3) / V <= t_1mm < d0 / V + 1.5                 # observed d0/V + 0.70 s (cubic), + 0.76 s (quintic)
    assert np.array_equal(rows[-1, 0], rows[-200, 0]) and not np.any(rows[-200:, 1:])
    assert np.all(rows[:, 0, 4] == START[4])                         # q5 held
    pose = ROBOT.ee_pose(rows[-1, 0])
    assert np.allclose(pose[:3, 2], [0, 0, -1], atol=1e-9)          # looking straight down at it
    assert all(s.ik.reachable for s in steps)


def test_joint_speed_limit_and_the_camera_aimed_from_the_interpolated_point():
    """Every 20 Hz joint step is within joint_speed_fraction × the velocity limit × T; with
    ``aim: interp`` the gripper points at the target from every planned point (the camera keeps it
    in view during the approach, §5.2) and ends straight above it, as with ``aim: goal``."""
    target = np.array(CONFIG["target"]["static_position"])
    planner = PbvsPlanner.from_config(dict(CONFIG, planner=dict(PLANNER, aim="interp")), START, 0.0)
    ts, rows, steps = run(planner, lambda t: target, 8.0)
    limit = PLANNER["joint_speed_fraction"] * np.array(ROBOT.description["kinematics"]["limits"]["velocity"][:4]) * T
    qs = np.array([START] + [s.q for s in steps])
    assert np.all(np.abs(np.diff(qs[:, :4], axis=0)) <= limit * (1 + 1e-12))
    assert any(s.speed_scale < 1 for s in steps) and steps[-1].speed_scale == 1.0
    aimed = 0
    for s in steps:
        if s.speed_scale == 1.0 and s.ik.reachable and np.linalg.norm(target - s.point) > 1e-6:
            pose = ROBOT.ee_pose(s.q)
            assert np.allclose(pose[:3, 3], s.point, atol=4e-15)     # observed 3e-16
            radial = np.array([math.sin(s.q[0]), math.cos(s.q[0]), 0.0])
            u = target - s.point
            u_plane = (u @ radial) * radial + [0.0, 0.0, u[2]]       # its projection on the arm plane
            assert np.allclose(pose[:3, 2], u_plane / np.linalg.norm(u_plane), atol=4e-15)  # observed 4e-16
            aimed += 1
    assert aimed > 30                                              # observed 49 of 161 frames
    assert np.allclose(ROBOT.ee_pose(rows[-1, 0])[:3, 2], [0, 0, -1], atol=4e-15)   # observed 4e-16


def planned_bounds(planner_steps, start, degree):
    """The B-spline's own bounds on q̇, q̈, q⃛ from the pushed points (convex hull of Δ^kP/T^k)."""
    pts = np.vstack([np.tile(start, (degree + 1, 1)), [s.q for s in planner_steps]])
    return [np.abs(np.diff(pts, k, axis=0)).max(axis=0) / T**k for k in (1, 2, 3)]


def test_lost_marker_keeps_the_reference_continuous_and_comes_to_rest():
    centre = np.array([0.10, 0.65, -0.70])

    def target(t):                                                # working condition I's circle, lost 3–6 s
        if 3.0 <= t < 6.0:
            return None
        return centre + 0.05 * np.array([math.cos(0.2 * math.pi * t), math.sin(0.2 * math.pi * t), 0.0])

    planner = PbvsPlanner(ROBOT, PLANNER, START, 0.0)
    ts, rows, steps = run(planner, target, 9.0)
    dt = ts[1] - ts[0]
    b1, b2, b3 = planned_bounds(steps, START, 3)
    # no jump: per control step q_d moves ≤ |q̇|max·dt, q̇_d ≤ |q̈|max·dt, q̈_d ≤ |q⃛|max·dt
    assert np.all(np.abs(np.diff(rows[:, 0], axis=0)) <= b1 * dt * (1 + 1e-9) + 1e-15)
    assert np.all(np.abs(np.diff(rows[:, 1], axis=0)) <= b2 * dt * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(np.diff(rows[:, 2], axis=0)) <= b3 * dt * (1 + 1e-9) + 1e-9)
    assert np.all(np.abs(rows[:, 1]) <= b1 * (1 + 1e-9)) and np.all(np.abs(rows[:, 3]) <= b3 * (1 + 1e-9))
    status = {round(s.t, 3): s.status for s in steps}
    assert status[3.0] == status[3.45] == "lost-hold" and status[3.5] == status[5.95] == "lost-rest"
    # at rest from lost_hold + one period of margin + 3 periods of spline, until the marker is back
    rest = (ts >= 3.0 + PLANNER["lost_hold"] + 4 * T) & (ts < 6.0 + T)
    assert np.all(rows[rest, 0] == rows[rest][0, 0]) and not np.any(rows[rest, 1:])
    assert np.any(rows[ts > 6.5, 1])                              # and moves again once it is seen


def test_unreachable_target_is_clamped_reported_and_does_not_wind_up():
    far = np.array([0.2, 2.8, -0.7])                              # 2.8 m away: beyond the 1.5 m reach
    near = np.array(CONFIG["target"]["static_position"])
    planner = PbvsPlanner(ROBOT, PLANNER, START, 0.0)
    ts, rows, steps = run(planner, lambda t: far if t < 6.0 else near, 12.0)
    before = [s for s in steps if 3.0 <= s.t < 6.0]
    # each interpolated point lies one step beyond the boundary and is clamped back onto it
    assert all(not s.ik.reachable and 0 < s.ik.clamp_distance <= V * T + 1e-12 for s in before)
    assert all(inside(r) for r in rows[:, 0, :4])
    goal_far = goal_from_target(far, PLANNER["goal_offset"])
    best = ARM.solve(goal_far, pitch=-math.pi / 2).clamp_distance   # the nearest reachable point
    gap = np.linalg.norm(fk(rows[ts < 6.0][-1, 0]) - goal_far)
    assert best <= gap < best + 0.02                              # on the boundary, sliding to it; observed +8 mm
    # no wind-up: the plan heads for the new goal as soon as its point has been used (one period of
    # margin, then the spline's delay)
    goal = goal_from_target(near, PLANNER["goal_offset"])
    dist = np.linalg.norm(np.array([fk(q) for q in rows[:, 0]]) - goal, axis=1)
    k6 = np.searchsorted(ts, 6.0 + 3 * T)
    assert np.all(np.diff(dist[k6:k6 + 500]) < 0)
    assert dist[-1] < 1e-3


def test_baseline_planner_has_the_same_interface():
    target = np.array(CONFIG["target"]["static_position"])
    baseline = BaselinePlanner(ROBOT, PLANNER, START, 0.0)
    first = baseline.reference(0.0)
    assert first.shape == (4, 5) and np.array_equal(first[0], START) and not np.any(first[1:])
    ts, rows, steps = run(baseline, lambda t: None if t >= 7.0 else target, 8.0)
    goal = goal_from_target(target, PLANNER["goal_offset"])
    dist = np.linalg.norm(ARM.position(rows[:, 0]) - goal, axis=1)
    # as written: constant speed λ, so within 1 mm at ‖e0‖/λ (5.9 s here)
    arrive = np.linalg.norm(fk(START) - goal) / PLANNER["baseline_gain"]
    assert ts[np.argmax(dist < 1e-3)] == pytest.approx(arrive, abs=0.05)   # observed 0.01 s early
    # lost at 7 s: the goal is kept for lost_hold (the law chatters about it), then q̇_d = 0
    assert np.any(rows[(ts > 7.0) & (ts < 7.0 + PLANNER["lost_hold"]), 1])
    assert not np.any(rows[ts > 7.0 + PLANNER["lost_hold"] + T, 1])
    assert [s.status for s in steps if s.t >= 7.0][:2] == ["lost-hold"] * 2


def test_reference_cost_at_the_control_rate():
    target = np.array(CONFIG["target"]["static_position"])
    planner = PbvsPlanner(ROBOT, PLANNER, START, 0.0)
    for k in range(40):
        planner.update_target(k * T, target)
    ts = np.linspace(0.5, 1.9, 1400)                              # fresh segments every 50 samples
    cost = []
    for t in ts:
        t0 = time.perf_counter()
        planner.reference(t)
        cost.append(time.perf_counter() - t0)
    median = float(np.median(cost)) * 1e6
    t0 = time.perf_counter()
    for k in range(40, 240):
        planner.update_target(k * T, target)
    frame = (time.perf_counter() - t0) / 200 * 1e6
    print(f"reference(t): median {median:.1f} µs; update_target: {frame:.1f} µs")
    assert median < 100.0                                         # observed ≈ 4 µs
