"""Compiled (numba) twin of :class:`hydro_dynamics.parallel.Platform3`, no rclpy.

The same model and the same equations as parallel.py (seed 001, thesis ch. 2): W_R_P = R_y(β)·R_x(α)
(eq. 2.8), leg kinematics (eq. 2.9–2.21, with the exact ω = α̇·R_y(β)x̂ + β̇·ŷ), the Newton–Euler
inverse dynamics of legs, platform and payload (eq. 2.22–2.41), M(q) column by column (eq. 2.52) and
the forward dynamics q̈ = M⁻¹(F − F') (eq. 2.47–2.51), plus the energy bookkeeping. parallel.py stays
the readable reference; tests/test_platform_fast.py keeps the two equal (≤ 1e-10 relative).

Written for one pose and one motion at a time (no batch axis) with scalar 3-tuples, so a call costs
about a microsecond instead of the numpy model's ~100 µs of small-array overhead — for the platform
plant (hydro_sim.platform_kernels), whose RK4 stage calls the forward dynamics. Platform3's interface
on these kernels is :class:`hydro_dynamics.compiled_platform.CompiledPlatform3`.

Parameters are packed once from a Platform3 by :func:`pack`: ``geo`` (the scalars, columns G_*),
``p_a`` (3, 3) platform joints ᴾa_i, ``b`` (3, 3) base joints ᵂb_i and ``bodies`` (k, 13) the rigid
bodies moving with the platform (platform, then the payload if any): mass, com in P (3), inertia about
the com in P (9, row-major). The payload is resolved at packing time (Platform3._payload semantics).

Functions return a status: 0 = fine, 1–3 = leg 1–3 outside its length range (only where ``check``),
4 = singular pose (|det J⁻¹| < 1e-9), as the numpy model raises PlatformError for the same cases.
numba is a project dependency (requirements.txt); python3-numba is not a rosdep key, so package.xml
does not list it (as for hydro_sim, whose kernels use it too).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .parallel import Platform3
from .vec3 import add, cross, dot, row, scale, sub

# geo columns
G_MIN, G_MAX, G_MCYL, G_ECYL, G_ICYL, G_MPIS, G_EPIS, G_IPIS, G_GX, G_GY, G_GZ = range(11)
N_GEO = 11
N_BODY = 13           # mass, com (3), inertia (9)
OK, SINGULAR = 0, 4
LENGTH_TOL = 1e-12    # as Platform3._check_lengths
DET_MIN = 1e-9        # as Platform3.inverse_dynamics / jacobian


class PlatformParams(NamedTuple):
    geo: np.ndarray
    p_a: np.ndarray
    b: np.ndarray
    bodies: np.ndarray


def pack(platform: Platform3, payload=None) -> PlatformParams:
    """The kernels' parameter arrays of a Platform3 and a payload (None = the YAML payload, 0 = none,
    a mass, or (m, com, I) — as Platform3.inverse_dynamics takes it)."""
    p = platform
    geo = np.array([p.min_length, p.max_length, p.m_cyl, p.e_cyl, p.i_cyl, p.m_pis, p.e_pis, p.i_pis,
                    *np.asarray(p.gravity, dtype=float)], dtype=float)
    assert geo.shape == (N_GEO,)
    bodies = p.bodies + p._payload(payload)
    rows = np.zeros((len(bodies), N_BODY))
    for k, (m, com, inertia) in enumerate(bodies):
        rows[k, 0] = m
        rows[k, 1:4] = np.asarray(com, dtype=float)
        rows[k, 4:] = np.asarray(inertia, dtype=float).reshape(9)
    return PlatformParams(geo, np.ascontiguousarray(p.p_a, dtype=float), np.ascontiguousarray(p.b, dtype=float),
                          rows)


# -- the work buffer -----------------------------------------------------------------------------
# One (rows, 3) float array W per call chain, addressed by row (numba array views and reshapes cost
# ~50 ns each, more than the arithmetic here): R, r_i = R·ᴾa_i, n_i, lengths, J⁻¹, (J⁻¹)⁻¹, M,
# bias, elimination matrix and vector, (cos β, sin β, 0), then per body ρ_k = R·com_k, and after
# those the bodies' R·I_k·Rᵀ (3 rows each).
W_R, W_r, W_n, W_LEN, W_JINV, W_JINVINV, W_M, W_BIAS, W_LU, W_LUV, W_TRIG, W_BODIES = (
    0, 3, 6, 9, 10, 13, 16, 19, 20, 23, 24, 25)


def work_rows(n_bodies: int) -> int:
    """Rows of the (rows, 3) work buffer W the *_work kernels take."""
    return W_BODIES + 4 * n_bodies


@njit(cache=True)
def new_work(n_bodies):
    return np.empty((W_BODIES + 4 * n_bodies, 3))


# -- geometry of a pose ----------------------------------------------------------------------------
@njit(cache=True)
def geometry(q, p_a, b, geo, check, W):
    """R = W_R_P = R_y(β)·R_x(α) (eq. 2.8), r_i = R·ᴾa_i, unit leg vectors n_i and lengths
    l_i = ‖x_p + r_i − b_i‖ (eq. 2.9–2.12) into W; returns 1 + i if leg i is out of range (when
    check), else 0."""
    ca, sa, cb, sb = math.cos(q[1]), math.sin(q[1]), math.cos(q[2]), math.sin(q[2])
    W[W_R, 0], W[W_R, 1], W[W_R, 2] = cb, sb * sa, sb * ca
    W[W_R + 1, 0], W[W_R + 1, 1], W[W_R + 1, 2] = 0.0, ca, -sa
    W[W_R + 2, 0], W[W_R + 2, 1], W[W_R + 2, 2] = -sb, cb * sa, cb * ca
    W[W_TRIG, 0], W[W_TRIG, 1], W[W_TRIG, 2] = cb, sb, 0.0
    status = OK
    for i in range(3):
        pa = row(p_a, i)
        ri = (dot(row(W, W_R), pa), dot(row(W, W_R + 1), pa), dot(row(W, W_R + 2), pa))
        vec = (ri[0] - b[i, 0], ri[1] - b[i, 1], q[0] + ri[2] - b[i, 2])
        ln = math.sqrt(dot(vec, vec))
        for k in range(3):
            W[W_r + i, k] = ri[k]
            W[W_n + i, k] = vec[k] / ln
        W[W_LEN, i] = ln
        if check and status == OK and (ln < geo[G_MIN] - LENGTH_TOL or ln > geo[G_MAX] + LENGTH_TOL):
            status = 1 + i
    return status


@njit(cache=True, inline="always")
def _omegas(cb, sb, qd, qdd):
    """ω = e_α α̇ + ŷ β̇ and ω̇ = e_α α̈ + ŷ β̈ + α̇β̇ (ŷ × e_α), e_α = R_y(β)·x̂ = (cos β, 0, −sin β)
    (Platform3._angular)."""
    w12 = qd[1] * qd[2]
    return ((qd[1] * cb, qd[2], -qd[1] * sb),
            (qdd[1] * cb - w12 * sb, qdd[2], -qdd[1] * sb - w12 * cb))


@njit(cache=True, inline="always")
def _leg_motion(qd0, qdd0, omega, omega_dot, ri, ni, ln):
    """ȧ_i (2.14), ä_i (2.18), l̇_i (2.15), l̈_i (d/dt of 2.15), ω_i (2.20), ω̇_i (2.21)."""
    a_dot = cross(omega, ri)
    a_dot = (a_dot[0], a_dot[1], a_dot[2] + qd0)
    a_ddot = add(cross(omega_dot, ri), cross(omega, cross(omega, ri)))
    a_ddot = (a_ddot[0], a_ddot[1], a_ddot[2] + qdd0)
    rate = dot(a_dot, ni)
    acc = dot(a_ddot, ni) + (dot(a_dot, a_dot) - rate * rate) / ln
    w = scale(1.0 / ln, cross(ni, a_dot))
    wd = scale(1.0 / ln, sub(cross(ni, a_ddot), scale(2.0 * rate, w)))
    return a_dot, a_ddot, rate, acc, w, wd


@njit(cache=True)
def _inverse_jacobian(W):
    """J⁻¹ rows [n_i,z, (r_i × n_i)·e_α, (r_i × n_i)·e_β] (eq. 2.16–2.17) into W's J⁻¹ rows, at the
    geometry in W; returns det J⁻¹."""
    e_a = (W[W_TRIG, 0], 0.0, -W[W_TRIG, 1])
    j = W_JINV
    for i in range(3):
        rxn = cross(row(W, W_r + i), row(W, W_n + i))
        W[j + i, 0] = W[W_n + i, 2]
        W[j + i, 1] = dot(rxn, e_a)
        W[j + i, 2] = rxn[1]
    return (W[j, 0] * (W[j + 1, 1] * W[j + 2, 2] - W[j + 1, 2] * W[j + 2, 1])
            - W[j, 1] * (W[j + 1, 0] * W[j + 2, 2] - W[j + 1, 2] * W[j + 2, 0])
            + W[j, 2] * (W[j + 1, 0] * W[j + 2, 1] - W[j + 1, 1] * W[j + 2, 0]))


@njit(cache=True)
def _invert_jinv(W, det):
    """(J⁻¹)⁻¹ = J by the adjugate, into W's (J⁻¹)⁻¹ rows."""
    m, o = W_JINV, W_JINVINV
    W[o, 0] = (W[m + 1, 1] * W[m + 2, 2] - W[m + 1, 2] * W[m + 2, 1]) / det
    W[o, 1] = (W[m, 2] * W[m + 2, 1] - W[m, 1] * W[m + 2, 2]) / det
    W[o, 2] = (W[m, 1] * W[m + 1, 2] - W[m, 2] * W[m + 1, 1]) / det
    W[o + 1, 0] = (W[m + 1, 2] * W[m + 2, 0] - W[m + 1, 0] * W[m + 2, 2]) / det
    W[o + 1, 1] = (W[m, 0] * W[m + 2, 2] - W[m, 2] * W[m + 2, 0]) / det
    W[o + 1, 2] = (W[m, 2] * W[m + 1, 0] - W[m, 0] * W[m + 1, 2]) / det
    W[o + 2, 0] = (W[m + 1, 0] * W[m + 2, 1] - W[m + 1, 1] * W[m + 2, 0]) / det
    W[o + 2, 1] = (W[m, 1] * W[m + 2, 0] - W[m, 0] * W[m + 2, 1]) / det
    W[o + 2, 2] = (W[m, 0] * W[m + 1, 1] - W[m, 1] * W[m + 1, 0]) / det


@njit(cache=True)
def _solve_m(W, out):
    """out = M⁻¹·bias with W's M and bias rows, by Gaussian elimination with partial pivoting (on
    copies in W's elimination rows)."""
    m, v = W_LU, W_LUV
    for i in range(3):
        W[v, i] = W[W_BIAS, i]
        for k in range(3):
            W[m + i, k] = W[W_M + i, k]
    for c in range(3):
        p = c
        for i in range(c + 1, 3):
            if abs(W[m + i, c]) > abs(W[m + p, c]):
                p = i
        if p != c:
            for k in range(3):
                W[m + c, k], W[m + p, k] = W[m + p, k], W[m + c, k]
            W[v, c], W[v, p] = W[v, p], W[v, c]
        for i in range(c + 1, 3):
            f = W[m + i, c] / W[m + c, c]
            for k in range(c, 3):
                W[m + i, k] -= f * W[m + c, k]
            W[v, i] -= f * W[v, c]
    for i in range(2, -1, -1):
        s = W[v, i]
        for k in range(i + 1, 3):
            s -= W[m + i, k] * out[k]
        out[i] = s / W[m + i, i]


@njit(cache=True)
def prepare(q, p_a, b, geo, bodies, check, W):
    """Everything of the inverse dynamics that depends on the pose only, into W: geometry, J⁻¹ and
    its inverse, the bodies' ρ_k and R·I_k·Rᵀ; returns the status."""
    status = geometry(q, p_a, b, geo, check, W)
    if status != OK:
        return status
    det = _inverse_jacobian(W)
    if abs(det) < DET_MIN:
        return SINGULAR
    _invert_jinv(W, det)
    nb = bodies.shape[0]
    for k in range(nb):
        com = (bodies[k, 1], bodies[k, 2], bodies[k, 3])
        for i in range(3):
            W[W_BODIES + k, i] = dot(row(W, W_R + i), com)
        base = W_BODIES + nb + 3 * k
        for i in range(3):               # R·I·Rᵀ
            for j in range(3):
                s = 0.0
                for u in range(3):
                    for v in range(3):
                        s += W[W_R + i, u] * bodies[k, 4 + 3 * u + v] * W[W_R + j, v]
                W[base + i, j] = s
    return OK


@njit(cache=True, inline="always")
def _leg_dynamics(i, qd0, qdd0, omega, omega_dot, e_a, g, geo, W):
    """Leg i's force on the platform ⟂ n_i in the generalised directions (f_n,z, f_n·(e_α × r_i),
    f_n·(e_β × r_i)) and the piston's own axial term m_p(a_p − g)·n_i (eq. 2.22–2.31, 2.40–2.41)."""
    m_cyl, e_cyl, i_cyl = geo[G_MCYL], geo[G_ECYL], geo[G_ICYL]
    m_pis, e_pis, i_pis = geo[G_MPIS], geo[G_EPIS], geo[G_IPIS]
    ri, ni, ln = row(W, W_r + i), row(W, W_n + i), W[W_LEN, i]
    _, _, rate, acc, w, wd = _leg_motion(qd0, qdd0, omega, omega_dot, ri, ni, ln)
    s_pis = ln - e_pis
    wxn = cross(w, ni)
    spin = add(cross(wd, ni), cross(w, wxn))
    acc_cyl = scale(e_cyl, spin)                                                       # eq. 2.22
    acc_pis = add(add(scale(acc, ni), scale(2.0 * rate, wxn)), scale(s_pis, spin))   # eq. 2.23
    d_pis = sub(acc_pis, g)
    # moment balance of the leg about its base joint (2.25–2.31)
    big_n = add(add(scale(i_cyl + i_pis, wd),
                      cross(scale(e_cyl, ni), scale(m_cyl, sub(acc_cyl, g)))),
                 cross(scale(s_pis, ni), scale(m_pis, d_pis)))
    fn = scale(1.0 / ln, cross(ni, big_n))           # force of leg i on the platform, ⟂ n_i
    return fn[2], dot(fn, cross(e_a, ri)), dot(fn, cross((0.0, 1.0, 0.0), ri)), m_pis * dot(d_pis, ni)


@njit(cache=True)
def dynamics(qd, qdd, g, geo, bodies, W):
    """Axial leg forces F at the pose prepared in W for one (q̇, q̈, g), as a 3-tuple:
    Platform3.inverse_dynamics (eq. 2.22–2.41)."""
    cb, sb = W[W_TRIG, 0], W[W_TRIG, 1]
    e_a = (cb, 0.0, -sb)
    e_b = (0.0, 1.0, 0.0)
    omega, omega_dot = _omegas(cb, sb, qd, qdd)
    # legs (the loop unrolled: no arrays)
    z0, a0, b0, x0 = _leg_dynamics(0, qd[0], qdd[0], omega, omega_dot, e_a, g, geo, W)
    z1, a1, b1, x1 = _leg_dynamics(1, qd[0], qdd[0], omega, omega_dot, e_a, g, geo, W)
    z2, a2, b2, x2 = _leg_dynamics(2, qd[0], qdd[0], omega, omega_dot, e_a, g, geo, W)
    fn_z, fn_a, fn_b = z0 + z1 + z2, a0 + a1 + a2, b0 + b1 + b2
    # platform and payload: generalised inertia/gravity forces on (z, α, β);
    # ∂v/∂q̇ columns ẑ, e_α × ρ, e_β × ρ; ∂ω/∂q̇ columns 0, e_α, e_β
    gz, ga, gb = 0.0, 0.0, 0.0
    nb = bodies.shape[0]
    for k in range(nb):
        m = bodies[k, 0]
        rk = row(W, W_BODIES + k)
        base = W_BODIES + nb + 3 * k
        i0, i1, i2 = row(W, base), row(W, base + 1), row(W, base + 2)      # R·I·Rᵀ
        iw_wd = (dot(i0, omega_dot), dot(i1, omega_dot), dot(i2, omega_dot))
        iw_w = (dot(i0, omega), dot(i1, omega), dot(i2, omega))
        acc = add(cross(omega_dot, rk), cross(omega, cross(omega, rk)))
        acc = (acc[0], acc[1], acc[2] + qdd[0])
        force = scale(m, sub(acc, g))
        moment = add(iw_wd, cross(omega, iw_w))
        gz += force[2]
        ga += dot(force, cross(e_a, rk)) + dot(moment, e_a)
        gb += dot(force, cross(e_b, rk)) + moment[1]
    gz, ga, gb = gz - fn_z, ga - fn_a, gb - fn_b
    # f^a = Jᵀ C (eq. 2.36–2.39): F_k = Σ_j gen_j (J⁻¹)⁻¹[j, k], plus the pistons' axial terms
    j = W_JINVINV
    return (gz * W[j, 0] + ga * W[j + 1, 0] + gb * W[j + 2, 0] + x0,
            gz * W[j, 1] + ga * W[j + 1, 1] + gb * W[j + 2, 1] + x1,
            gz * W[j, 2] + ga * W[j + 1, 2] + gb * W[j + 2, 2] + x2)


@njit(cache=True)
def mass_and_bias(qd, geo, bodies, W):
    """M(q) (eq. 2.52: inverse dynamics with q̇ = 0, q̈ = e_j, G = 0, column j) and the bias
    F' = Dynamics(q, q̇, 0) with gravity (eq. 2.47–2.51) into W's M and bias rows, at the pose
    prepared in W."""
    zero = (0.0, 0.0, 0.0)
    g = (geo[G_GX], geo[G_GY], geo[G_GZ])
    W[W_BIAS, 0], W[W_BIAS, 1], W[W_BIAS, 2] = dynamics(qd, zero, g, geo, bodies, W)
    for j in range(3):
        e = (1.0 if j == 0 else 0.0, 1.0 if j == 1 else 0.0, 1.0 if j == 2 else 0.0)
        W[W_M, j], W[W_M + 1, j], W[W_M + 2, j] = dynamics(zero, e, zero, geo, bodies, W)


# -- public kernels ------------------------------------------------------------------------------
@njit(cache=True)
def leg_states(q, qd, qdd, p_a, b, geo, check, a, r, n, length, a_dot, a_ddot, rate, acc, w, wd):
    """Platform3.legs for one motion: fills the (3, 3)/(3,) arrays; returns the status."""
    W = new_work(0)
    status = geometry(q, p_a, b, geo, check, W)
    omega, omega_dot = _omegas(W[W_TRIG, 0], W[W_TRIG, 1], qd, qdd)
    for i in range(3):
        ad, add, rt, ac, wi, wdi = _leg_motion(qd[0], qdd[0], omega, omega_dot, row(W, W_r + i),
                                               row(W, W_n + i), W[W_LEN, i])
        for k in range(3):
            r[i, k], n[i, k] = W[W_r + i, k], W[W_n + i, k]
            a[i, k] = r[i, k]
            a_dot[i, k], a_ddot[i, k], w[i, k], wd[i, k] = ad[k], add[k], wi[k], wdi[k]
        a[i, 2] += q[0]
        length[i], rate[i], acc[i] = W[W_LEN, i], rt, ac
    return status


@njit(cache=True)
def leg_rates_work(q, qd, p_a, b, geo, check, length, rate, W):
    """Leg lengths l_i and rates l̇_i (eq. 2.9–2.15) — what the actuators see — with the geometry
    left in W; returns the status."""
    status = geometry(q, p_a, b, geo, check, W)
    omega = (qd[1] * W[W_TRIG, 0], qd[2], -qd[1] * W[W_TRIG, 1])
    for i in range(3):
        a_dot = cross(omega, row(W, W_r + i))
        a_dot = (a_dot[0], a_dot[1], a_dot[2] + qd[0])
        length[i] = W[W_LEN, i]
        rate[i] = dot(a_dot, row(W, W_n + i))
    return status


@njit(cache=True)
def inverse_jacobian(q, p_a, b, geo, jinv):
    """J⁻¹(q) (eq. 2.16–2.17) into jinv; returns det J⁻¹."""
    W = new_work(0)
    geometry(q, p_a, b, geo, False, W)
    det = _inverse_jacobian(W)
    for i in range(3):
        for k in range(3):
            jinv[i, k] = W[W_JINV + i, k]
    return det


@njit(cache=True)
def inverse_dynamics(q, qd, qdd, g, p_a, b, geo, bodies, out):
    """Axial actuator forces F (N, push positive) into out (eq. 2.22–2.41); returns the status."""
    W = new_work(bodies.shape[0])
    status = prepare(q, p_a, b, geo, bodies, True, W)
    if status != OK:
        return status
    out[0], out[1], out[2] = dynamics(qd, qdd, g, geo, bodies, W)
    return OK


@njit(cache=True)
def mass_matrix(q, p_a, b, geo, bodies, out):
    """M(q) into out (maps q̈ to the leg forces, not symmetric — see Platform3.mass_matrix); returns
    the status."""
    W = new_work(bodies.shape[0])
    status = prepare(q, p_a, b, geo, bodies, True, W)
    if status != OK:
        return status
    mass_and_bias((0.0, 0.0, 0.0), geo, bodies, W)
    for i in range(3):
        for k in range(3):
            out[i, k] = W[W_M + i, k]
    return OK


@njit(cache=True)
def forward_dynamics_work(q, qd, forces, p_a, b, geo, bodies, qdd, W, check=True):
    """q̈ = M⁻¹(q)(F − F'(q, q̇)) (eq. 2.47–2.51) into qdd, with a (work_rows(len(bodies)), 3) work
    buffer W; returns the status (``check``: legs outside their length range are an error)."""
    status = prepare(q, p_a, b, geo, bodies, check, W)
    if status != OK:
        return status
    mass_and_bias(qd, geo, bodies, W)
    for i in range(3):
        W[W_BIAS, i] = forces[i] - W[W_BIAS, i]
    _solve_m(W, qdd)
    return OK


@njit(cache=True)
def forward_dynamics(q, qd, forces, p_a, b, geo, bodies, qdd):
    """q̈ = M⁻¹(q)(F − F'(q, q̇)) (eq. 2.47–2.51) into qdd; returns the status."""
    return forward_dynamics_work(q, qd, forces, p_a, b, geo, bodies, qdd, new_work(bodies.shape[0]))


@njit(cache=True)
def energy(q, qd, p_a, b, geo, bodies):
    """(kinetic, potential) energy of platform, payload and legs (Platform3.energy)."""
    W = new_work(0)
    geometry(q, p_a, b, geo, False, W)
    omega, _ = _omegas(W[W_TRIG, 0], W[W_TRIG, 1], qd, (0.0, 0.0, 0.0))
    g = (geo[G_GX], geo[G_GY], geo[G_GZ])
    R0, R1, R2 = row(W, W_R), row(W, W_R + 1), row(W, W_R + 2)
    kin, pot = 0.0, 0.0
    for k in range(bodies.shape[0]):
        m = bodies[k, 0]
        com = (bodies[k, 1], bodies[k, 2], bodies[k, 3])
        rk = (dot(R0, com), dot(R1, com), dot(R2, com))
        v = cross(omega, rk)
        v = (v[0], v[1], v[2] + qd[0])
        # ω·(R I Rᵀ)·ω = (Rᵀω)·I·(Rᵀω)
        wb = (R0[0] * omega[0] + R1[0] * omega[1] + R2[0] * omega[2],
              R0[1] * omega[0] + R1[1] * omega[1] + R2[1] * omega[2],
              R0[2] * omega[0] + R1[2] * omega[1] + R2[2] * omega[2])
        i_omega = (bodies[k, 4] * wb[0] + bodies[k, 5] * wb[1] + bodies[k, 6] * wb[2],
                   bodies[k, 7] * wb[0] + bodies[k, 8] * wb[1] + bodies[k, 9] * wb[2],
                   bodies[k, 10] * wb[0] + bodies[k, 11] * wb[1] + bodies[k, 12] * wb[2])
        kin += 0.5 * m * dot(v, v) + 0.5 * dot(wb, i_omega)
        pot -= m * (g[0] * rk[0] + g[1] * rk[1] + g[2] * (q[0] + rk[2]))
    for i in range(3):
        ni, ln = row(W, W_n + i), W[W_LEN, i]
        _, _, rate, _, w, _ = _leg_motion(qd[0], 0.0, omega, (0.0, 0.0, 0.0), row(W, W_r + i), ni, ln)
        wxn = cross(w, ni)
        v_cyl = scale(geo[G_ECYL], wxn)
        s = ln - geo[G_EPIS]
        v_pis = add(scale(rate, ni), scale(s, wxn))
        kin += 0.5 * (geo[G_MCYL] * dot(v_cyl, v_cyl) + geo[G_MPIS] * dot(v_pis, v_pis)
                      + (geo[G_ICYL] + geo[G_IPIS]) * dot(w, w))
        bi = row(b, i)
        pos = add(scale(geo[G_MCYL], add(bi, scale(geo[G_ECYL], ni))),
                   scale(geo[G_MPIS], add(bi, scale(s, ni))))
        pot -= dot(g, pos)
    return kin, pot
