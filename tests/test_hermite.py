"""Thesis path generation (seed 001 §3.3, eq. 3.12–3.25) and the ch. 6 milling force (eq. 6.5–6.9):
hydro_dynamics.hermite, hydro_dynamics.surface_path, hydro_dynamics.milling, the fifth platform
trajectory ``surface``."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from hydro_dynamics import hermite as H
from hydro_dynamics import surface_path as SP
from hydro_dynamics.milling import mean_slot_force, milling_force, platform_load
from hydro_dynamics.parallel import load_platform, platform_trajectory, rotation

RNG = np.random.default_rng(11)


def random_patch():
    corners = [RNG.normal(size=(2, 2, 3)) for _ in range(4)]
    return H.HermitePatch(*corners), corners


# -- eq. 3.20–3.23 -------------------------------------------------------------------------------
def test_blending_functions_are_the_thesis_closed_forms():
    for u in RNG.uniform(0, 1, 5):
        assert np.allclose(H.blend(u), [1 - 3 * u**2 + 2 * u**3, 3 * u**2 - 2 * u**3,
                                        u - 2 * u**2 + u**3, -u**2 + u**3])               # eq. 3.21
        assert np.allclose(H.blend(u, 1), [-6 * u + 6 * u**2, 6 * u - 6 * u**2,
                                           1 - 4 * u + 3 * u**2, -2 * u + 3 * u**2])      # eq. 3.23
        assert np.allclose(H.blend(u, 2), [-6 + 12 * u, 6 - 12 * u, -4 + 6 * u, -2 + 6 * u])
    assert np.allclose(H.blend(0.3, 4), 0.0)


def test_patch_interpolates_corners_tangents_and_twists():
    patch, (p, su, sv, suv) = random_patch()
    for i in (0, 1):
        for j in (0, 1):
            assert np.allclose(patch.point(i, j), p[i, j], atol=1e-14)
            s_u, s_v = patch.partials(i, j)
            assert np.allclose(s_u, su[i, j], atol=1e-14)
            assert np.allclose(s_v, sv[i, j], atol=1e-14)
            assert np.allclose(patch.derivative(i, j, 1, 1), suv[i, j], atol=1e-14)
    # the centre by hand: F(½) = [½, ½, ⅛, −⅛], S = F·G·Fᵀ with G of eq. 3.20
    f = np.array([0.5, 0.5, 0.125, -0.125])
    g = [[p[0, 0], p[0, 1], sv[0, 0], sv[0, 1]], [p[1, 0], p[1, 1], sv[1, 0], sv[1, 1]],
         [su[0, 0], su[0, 1], suv[0, 0], suv[0, 1]], [su[1, 0], su[1, 1], suv[1, 0], suv[1, 1]]]
    centre = sum(f[a] * f[b] * g[a][b] for a in range(4) for b in range(4))
    assert np.allclose(patch.point(0.5, 0.5), centre, atol=1e-14)


def test_patch_partials_against_finite_differences():
    patch, _ = random_patch()
    h = 1e-6
    for u, v in RNG.uniform(0.1, 0.9, (5, 2)):
        s_u, s_v = patch.partials(u, v)
        assert np.allclose(s_u, (patch.point(u + h, v) - patch.point(u - h, v)) / (2 * h), atol=1e-8)
        assert np.allclose(s_v, (patch.point(u, v + h) - patch.point(u, v - h)) / (2 * h), atol=1e-8)


def test_normal_is_unit_upward_and_orthogonal_to_both_partials():
    patch, _ = random_patch()
    uv = RNG.uniform(0, 1, (50, 2))
    n = patch.normal(uv[:, 0], uv[:, 1])
    s_u, s_v = patch.partials(uv[:, 0], uv[:, 1])
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.max(np.abs(np.sum(n * s_u, axis=1))) < 1e-12
    assert np.max(np.abs(np.sum(n * s_v, axis=1))) < 1e-12
    assert np.all(n[:, 2] >= 0)


# -- eq. 3.24–3.25 -------------------------------------------------------------------------------
def test_natural_spline_is_c2_at_the_knots_with_zero_end_curvature():
    pts = RNG.normal(size=(7, 3))
    curve = H.HermiteCurve(pts)
    k = np.arange(1, 6)
    eps = 1e-12
    for order in (0, 1, 2):
        left, right = curve.derivative(k - eps, order), curve.derivative(k + eps, order)
        assert np.allclose(left, right, atol=1e-9), order
    assert np.allclose(curve.derivative(np.arange(7.0)), pts)
    assert np.allclose(curve.derivative(np.array([0.0, 6.0]), 2), 0.0, atol=1e-12)
    # the third derivative does jump at the knots (a cubic spline is C² only): not a C³ curve
    jumps = np.abs(curve.derivative(k - eps, 3) - curve.derivative(k + eps, 3))
    assert jumps.max() > 1e-3


def test_tangent_solve_matches_the_dense_system_of_eq_3_25():
    pts = RNG.normal(size=(6,))
    n = pts.size
    a = np.diag(np.full(n, 4.0)) + np.diag(np.ones(n - 1), 1) + np.diag(np.ones(n - 1), -1)
    a[0, 0] = a[-1, -1] = 2.0
    rhs = np.r_[3 * (pts[1] - pts[0]), 3 * (pts[2:] - pts[:-2]), 3 * (pts[-1] - pts[-2])]
    assert np.allclose(H.spline_tangents(pts), np.linalg.solve(a, rhs))


def test_clamped_spline_reproduces_a_cubic_and_natural_only_a_line():
    coef = RNG.normal(size=(4, 2))                            # p(U) = Σ c_k U^k, vector valued
    p = lambda U: sum(coef[k] * np.asarray(U)[..., None] ** k for k in range(4))         # noqa: E731
    dp = lambda U: sum(k * coef[k] * np.asarray(U)[..., None] ** (k - 1) for k in range(1, 4))  # noqa: E731
    knots = np.arange(6.0)
    U = RNG.uniform(0, 5, 40)
    clamped = H.HermiteCurve(p(knots), end="clamped", end_tangents=(dp(0.0), dp(5.0)))
    assert np.allclose(clamped(U), p(U), atol=1e-12)
    assert np.allclose(clamped.tangents, dp(knots), atol=1e-12)
    natural = H.HermiteCurve(p(knots))
    assert np.max(np.abs(natural(U) - p(U))) > 1e-3          # end conditions matter for a cubic
    line = lambda U: coef[0] + coef[1] * np.asarray(U)[..., None]                         # noqa: E731
    assert np.allclose(H.HermiteCurve(line(knots))(U), line(U), atol=1e-12)
    with pytest.raises(ValueError):
        H.spline_tangents(p(knots), end="clamped")


def test_surface_isoparametric_line_is_the_spline_through_its_points_and_c2_across_patches():
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 5), np.linspace(0, 1, 4), indexing="ij"), -1)
    grid = np.concatenate([grid, RNG.normal(scale=0.1, size=grid.shape[:2] + (1,))], -1)
    surf = H.HermiteSurface(grid)
    assert np.allclose(surf.point(*np.meshgrid(np.arange(5.0), np.arange(4.0), indexing="ij")), grid)
    v_c = 1.37
    curve = H.HermiteCurve(surf.point(np.arange(5.0), v_c))                 # eq. 3.24 with 3.25
    U = np.linspace(0, 4, 41)
    assert np.allclose(surf.point(U, v_c), curve(U), atol=1e-12)
    eps = 1e-12
    for du, dv in ((1, 0), (0, 1), (2, 0), (0, 2), (1, 1)):
        a, b = surf.derivative(2 - eps, 0.6, du, dv), surf.derivative(2 + eps, 0.6, du, dv)
        assert np.allclose(a, b, atol=1e-9), (du, dv)
        a, b = surf.derivative(1.3, 1 - eps, du, dv), surf.derivative(1.3, 1 + eps, du, dv)
        assert np.allclose(a, b, atol=1e-9), (du, dv)


# -- eq. 3.14–3.16 -------------------------------------------------------------------------------
def test_tool_angles_round_trip_through_the_platform_rotation():
    for alpha, beta in RNG.uniform(-1.2, 1.2, (20, 2)):
        n = rotation(alpha, beta) @ np.array([0.0, 0.0, 1.0])                 # eq. 2.8: R·ẑ
        assert np.allclose(H.platform_normal(alpha, beta), n)
        assert np.allclose(H.tool_angles(n), (alpha, beta), atol=1e-12)
        assert np.allclose(H.tool_angles(3.7 * n), (alpha, beta), atol=1e-12)    # scale-free
    n = RNG.normal(size=(30, 3))
    n[:, 2] = np.abs(n[:, 2]) + 0.1
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    a, b = H.tool_angles(n)
    assert np.allclose(H.platform_normal(a, b), n)
    # the thesis' printed α = atan(n_y/√(n_x²+n_z²)) has the opposite sign under this R (docstring)
    assert np.allclose(a, -np.arctan(n[:, 1] / np.hypot(n[:, 0], n[:, 2])))


# -- the surface trajectory --------------------------------------------------------------------
PATH = SP.default_path()


def test_surface_trajectory_derivatives_against_finite_differences():
    """Central differences, h = 1e-5 s; truncation h²/6·max|next derivative| plus rounding: q̇ to
    1e-9, q̈ to 1e-8, q⃛ to 1e-6, where the stencil does not cross a knot (q̈, q⃛ jump there: the
    next test)."""
    for path in (PATH, SP.SurfacePath(SP.default_surface(), 2.3, feed=0.08, ramp=0.3, z_offset=0.7,
                                     tool_length=0.1, start_time=0.2)):
        t = np.linspace(path.start_time - 0.1, path.start_time + path.duration + 0.1, 301)
        h = 1e-5
        r, rp, rm = path(t), path(t + h), path(t - h)
        fd = [(rp[k] - rm[k]) / (2 * h) for k in range(3)]
        knots = path.knot_times()
        same = np.all(np.abs(t[:, None] - knots[None, :]) > 2 * h, axis=1)
        assert same.sum() > 290
        assert np.max(np.abs(fd[0] - r[1])[same]) < 1e-9
        assert np.max(np.abs(fd[1] - r[2])[same]) < 1e-8
        assert np.max(np.abs(fd[2] - r[3])[same]) < 1e-6
        assert np.max(np.abs(r[3])) > 0.1                       # not trivially zero


def test_surface_trajectory_smoothness_at_the_patch_boundaries():
    """q, q̇ and z̈ continuous at the knots; α̈, β̈ jump (the normal of a C² bicubic is C¹ only),
    by less than 0.05 rad/s² on the default path (module docstring)."""
    knots = PATH.knot_times()
    assert knots.size == 3
    U = PATH.parameter(SP.feed_law(knots, PATH.length, PATH.feed, PATH.ramp)[0][0])
    assert np.allclose(U, [1, 2, 3], atol=1e-9)
    eps = 1e-9
    a, b = PATH(knots - eps), PATH(knots + eps)
    assert np.allclose(a[0], b[0], atol=1e-9) and np.allclose(a[1], b[1], atol=1e-7)
    assert np.allclose(a[2][:, 0], b[2][:, 0], atol=1e-7)
    jump = np.abs(a[2][:, 1:] - b[2][:, 1:])
    assert 1e-4 < jump.max() < 0.05


def test_surface_trajectory_follows_the_surface_at_the_feed_speed():
    surf = PATH.surface
    t = np.linspace(0, PATH.duration, 201)
    q, qd, _, _ = SP.surface_trajectory(t)
    s, sd = SP.feed_law(t, PATH.length, PATH.feed, PATH.ramp)[0][:2]
    U = PATH.parameter(s)
    speed = lambda x: np.linalg.norm(surf.derivative(x, PATH.v_c, 1, 0))      # noqa: E731
    for k in range(0, 201, 20):                                  # arc length by adaptive quadrature
        assert quad(speed, 0, U[k], points=[1, 2, 3], limit=200)[0] == pytest.approx(s[k], abs=1e-10)
    assert np.allclose(q[:, 0], surf.point(U, PATH.v_c)[:, 2] + 0.70, atol=1e-12)            # eq. 3.18
    assert np.allclose(H.platform_normal(q[:, 1], q[:, 2]), surf.normal(U, PATH.v_c), atol=1e-12)
    # the contact point moves at ṡ along the surface; at cruise that is the feed speed
    h = 1e-6
    velocity = (surf.point(PATH.parameter(np.clip(s + sd * h, 0, None)), PATH.v_c)
                - surf.point(PATH.parameter(np.clip(s - sd * h, 0, None)), PATH.v_c)) / (2 * h)
    cruise = (t > PATH.ramp + 0.01) & (t < PATH.duration - PATH.ramp - 0.01)
    assert np.allclose(np.linalg.norm(velocity, axis=1)[cruise], 0.05, rtol=1e-6)
    assert PATH.duration == pytest.approx(PATH.length / 0.05 + 0.5)


def test_surface_trajectory_starts_and_ends_at_rest_and_holds():
    for t in (-1.0, 0.0, PATH.duration, PATH.duration + 2.0):
        _, qd, qdd, qddd = SP.surface_trajectory([t])
        assert np.allclose(np.r_[qd[0], qdd[0], qddd[0]], 0.0, atol=1e-12), t
    q0, q1 = SP.surface_trajectory([0.0, PATH.duration])[0]
    assert np.allclose(SP.surface_trajectory([-5.0])[0][0], q0)
    assert np.allclose(SP.surface_trajectory([PATH.duration + 5])[0][0], q1)
    assert abs(q1[2] + q0[2]) < 1e-9 and abs(q0[2]) > 0.1      # β from the slope: opposite at the two ends
    for tj in (PATH.ramp, PATH.duration - PATH.ramp):            # the ramp joins are C² in time
        a, b = SP.surface_trajectory([tj - 1e-9, tj + 1e-9]), None
        for k in range(4):
            assert np.allclose(a[k][0], a[k][1], atol=1e-6), (tj, k)


def test_surface_trajectory_stays_inside_the_platform_workspace():
    plat = load_platform("platform3")
    t = np.linspace(0, PATH.duration, 400)
    q = SP.surface_trajectory(t)[0]
    zs, xmax = plat.workspace(z_samples=41, directions=36)
    margin = np.interp(q[:, 0], zs, xmax) - np.hypot(q[:, 1], q[:, 2])
    assert margin.min() > 0.05
    for qi in q:
        lengths = plat.leg_lengths(qi)                           # raises PlatformError outside
        assert lengths.min() > plat.min_length + 0.02 and lengths.max() < plat.max_length - 0.02
        assert abs(np.linalg.det(plat.inverse_jacobian(qi))) > 1e-3
    assert np.ptp(q[:, 1]) > 0.05 and np.ptp(q[:, 2]) > 0.2       # both angles do move


def test_surface_is_the_fifth_platform_trajectory_and_t1_is_unchanged():
    t = np.array([0.0, 1.0, 3.3])
    for k, (a, b) in enumerate(zip(platform_trajectory("surface", t), SP.surface_trajectory(t))):
        assert np.array_equal(a, b), k
    q = platform_trajectory("T1", t)[0]
    assert np.allclose(q, np.c_[np.full(3, 0.65), np.pi / 15 * np.cos(1.2 * np.pi * t),
                                np.pi / 15 * np.sin(1.2 * np.pi * t)])
    from hydro_control.trajectories import make_reference

    class Plant:
        n_mech, q0 = 3, np.array([0.7, 0.0, 0.0])
    ref = make_reference(Plant(), "surface")
    assert np.allclose(ref(2.0), np.vstack([r[0] for r in SP.surface_trajectory([2.0])]))


# -- ch. 6 milling force -------------------------------------------------------------------------
def test_milling_force_against_a_hand_computed_element():
    """One tooth, one element, no helix, 6000 rpm, 10 mm/s → c = 0.1 mm/tooth, a = 2 mm, φ = 30°:
    f_t = 8e8·1e-4·sin 30°·0.002 = 80 N, f_r = 24 N, f_x = 80 cos 30° + 24 sin 30° = 81.282 N,
    f_y = 80 sin 30° − 24 cos 30° = 19.215 N, f_z = 8 N."""
    kw = dict(teeth=1, elements=1, helix_deg=0.0, K_t=8e8, K_r=0.3, K_a=0.1)
    t = (math.pi / 6) / (2 * math.pi * 100.0)
    f = milling_force([t], 0.01, 0.002, 6000.0, **kw)[0]
    assert f == pytest.approx([81.2820323, 19.2153903, 8.0], abs=1e-6)
    t_out = (200 / 360) / 100.0                                  # φ = 200°: the tooth is out of the cut
    assert np.allclose(milling_force([t_out], 0.01, 0.002, 6000.0, **kw), 0.0)
    assert np.allclose(milling_force([t], 0.02, 0.002, 6000.0, **kw), 2 * f)     # ∝ feed
    assert np.allclose(milling_force([t / 2], 0.01, 0.002, 12000.0, **kw), f / 2)   # ∝ 1/spindle speed, same φ


def test_milling_mean_slot_force_with_helix_and_teeth():
    t = np.linspace(0, 0.01, 4000, endpoint=False)               # one revolution at 6000 rpm
    f = milling_force(t, 0.02, 0.003, 6000.0, teeth=3, helix_deg=30.0, elements=60)
    expected = mean_slot_force(0.02, 0.003, 6000.0, teeth=3)
    assert np.allclose(f.mean(axis=0), expected, rtol=2e-3)
    assert expected == pytest.approx(3 * 8e8 * (0.02 / 300) * 0.003 * np.array([0.3 / 4, 0.25, 0.1 / np.pi]))
    half = milling_force(t, 0.02, 0.003, 6000.0, teeth=3, entry=0.0, exit=np.pi / 2, elements=60)
    assert np.linalg.norm(half.mean(0) - expected) > 10          # immersion changes the force


def test_platform_load_by_virtual_power():
    plat = load_platform("platform3")
    q = np.array([0.70, 0.12, -0.18])
    tip = np.array([0.03, -0.02, 0.15])
    force = np.array([40.0, -25.0, -120.0])
    gen, legs = platform_load(plat, q, force, tip)
    point = lambda x: np.array([0, 0, x[0]]) + rotation(x[1], x[2]) @ tip        # noqa: E731
    h = 1e-6
    for qd in RNG.normal(size=(5, 3)):
        v = (point(q + h * qd) - point(q - h * qd)) / (2 * h)
        ldot = (plat.leg_lengths(q + h * qd) - plat.leg_lengths(q - h * qd)) / (2 * h)
        assert gen @ qd == pytest.approx(force @ v, rel=1e-7)
        assert legs @ ldot == pytest.approx(force @ v, rel=1e-7)


def test_milling_load_along_the_surface_path():
    """MillingLoad: the world force is eq. 6.5–6.9's force in the cutting frame (x̂ the feed tangent
    projected normal to the tool axis, ẑ the tool axis R·e_z, ŷ = ẑ × x̂) at the path's feed speed;
    no force before the feed starts; the chunked evaluation on the plant's grid equals the direct
    one; the leg forces are platform_load's (virtual power, above) and the plant call sets them."""
    from hydro_dynamics.surface_path import default_path, feed_law
    from hydro_dynamics.milling import MillingLoad
    from hydro_dynamics.parallel import platform_trajectory
    from hydro_sim.plant import load_plant
    plant = load_plant("platform3", initial=platform_trajectory("surface", [0.0])[0][0])
    load, direct = MillingLoad(plant.platform), MillingLoad(plant.platform)
    load.dt = plant.dt
    path = default_path()
    assert np.array_equal(load.world_force(0.0, plant.y[:3]), np.zeros(3))
    for t in (0.2, 2.0017, 5.3333):
        t = round(t / plant.dt) * plant.dt
        q = platform_trajectory("surface", [t])[0][0] + np.array([0.002, 0.01, -0.01])   # off the path
        f = load.world_force(t, q)
        assert np.array_equal(f, direct.world_force(t, q))
        s, _ = feed_law(np.array([t]), path.length, path.feed, path.ramp)
        local = milling_force([t], float(s[1, 0]), 1e-3, 6000.0)[0]
        z = rotation(q[1], q[2]) @ np.array([0.0, 0.0, 1.0])
        tangent = path.line(path.parameter(s[0]), 1)[0]
        x = tangent - (tangent @ z) * z
        x /= np.linalg.norm(x)
        assert f @ x == pytest.approx(local[0], abs=1e-9) and f @ z == pytest.approx(local[2], abs=1e-9)
        assert f @ np.cross(z, x) == pytest.approx(local[1], abs=1e-9)
        assert np.allclose(load.leg_forces(t, q), platform_load(plant.platform, q, f)[1], rtol=0, atol=1e-12)
    plant.t = 2.0
    load(plant)
    assert np.allclose(plant.external_leg_force, load.leg_forces(2.0, plant.y[:3]), rtol=0, atol=1e-12)
