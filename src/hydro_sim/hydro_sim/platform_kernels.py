"""The parallel platform plant's right-hand side as one compiled (numba) call (no rclpy).

One RK4 stage of :class:`hydro_sim.platform_plant.PlatformPlant`: leg kinematics → actuator positions
x_i = l_i − retracted length and velocities ẋ_i = l̇_i (thesis eq. 2.9–2.15), the actuator bank
(:func:`hydro_sim.kernels.actuator_bank`), the power unit (:func:`hydro_sim.plant_kernels.supply_rhs`) and
the platform's forward dynamics q̈ = M⁻¹(F − F') (eq. 2.47–2.52, the kernels of
:mod:`hydro_dynamics.parallel_kernels`, the compiled twin of ``Platform3``) — the same operations as
the numpy path of PlatformPlant, in the same order, so the two agree to round-off
(tests/test_platform_fast.py).
"""
from __future__ import annotations

from numba import njit

from hydro_dynamics import parallel_kernels as PK

from . import kernels as K
from .actuator import chamber_pressure
from .plant_kernels import rk4_finish, rk4_stage, stops_touched, supply_rhs


@njit(cache=True)
def platform_rhs(y, dy, p_a, b, geo, bodies, retracted, cmd, fluid, P, pump, sp, p_const,
                 x, xd, force, hyd_force, W, ext, total):
    """dy/dt of the platform plant, y = [q (z, α, β), q̇, actuator states (3 × N_STATES), supply
    states]; also fills x, ẋ, the actuator forces and the hydraulic forces. W is a
    parallel_kernels work buffer (work_rows(len(bodies)) × 3); ``ext`` an external load as
    equivalent axial leg forces (hydro_dynamics.milling.platform_load), added to the actuator
    forces in the forward dynamics (``total``: a buffer of 3). Returns the forward dynamics' status
    (0, or 4 singular; dy[3:6] is not set then)."""
    q, qd = y[:3], y[3:6]
    PK.leg_rates_work(q, qd, p_a, b, geo, False, x, xd, W)
    for i in range(3):
        x[i] -= retracted[i]
    m = 3 * K.N_STATES
    S = y[6:6 + m].reshape(3, K.N_STATES)
    dS = dy[6:6 + m].reshape(3, K.N_STATES)
    if pump:
        p_s = chamber_pressure(y[6 + m], sp[1], fluid[0])
    else:
        p_s = p_const
    q_draw = K.actuator_bank(x, xd, S, cmd, p_s, fluid, P, force, hyd_force, dS)
    if pump:
        supply_rhs(y[6 + m:], q_draw, sp, fluid, dy[6 + m:])
    for i in range(3):
        dy[i] = qd[i]
        total[i] = force[i] + ext[i]
    # no leg-range check: an RK stage may reach past an end stop by O(ẋ·h) before the plant
    # enforces it after the sub-step; the geometry is valid there (only a singular pose is an error)
    return PK.forward_dynamics_work(q, qd, total, p_a, b, geo, bodies, dy[3:6], W, False)



@njit(cache=True)
def platform_substeps(y, count, h, k1, k2, k3, k4, tmp, p_a, b, geo, bodies, retracted, cmd, fluid, P,
                      pump, sp, p_const, x, xd, force, hyd_force, W, stops, stroke, ext, total):
    """Up to ``count`` classical RK4 sub-steps of h on y (the stages and updates of
    HydraulicPlant.step), stopping early after a sub-step that leaves an end stop touched (so the
    plant can enforce it). Returns (sub-steps done, stop touched, forward-dynamics status)."""
    for k in range(count):
        s = platform_rhs(y, k1, p_a, b, geo, bodies, retracted, cmd, fluid, P, pump, sp, p_const,
                         x, xd, force, hyd_force, W, ext, total)
        if s:
            return k, False, s
        rk4_stage(tmp, y, 0.5 * h, k1)
        s = platform_rhs(tmp, k2, p_a, b, geo, bodies, retracted, cmd, fluid, P, pump, sp, p_const,
                         x, xd, force, hyd_force, W, ext, total)
        if s:
            return k, False, s
        rk4_stage(tmp, y, 0.5 * h, k2)
        s = platform_rhs(tmp, k3, p_a, b, geo, bodies, retracted, cmd, fluid, P, pump, sp, p_const,
                         x, xd, force, hyd_force, W, ext, total)
        if s:
            return k, False, s
        rk4_stage(tmp, y, h, k3)
        s = platform_rhs(tmp, k4, p_a, b, geo, bodies, retracted, cmd, fluid, P, pump, sp, p_const,
                         x, xd, force, hyd_force, W, ext, total)
        if s:
            return k, False, s
        rk4_finish(y, h, k1, k2, k3, k4)
        PK.leg_rates_work(y[:3], y[3:6], p_a, b, geo, False, x, xd, W)
        for i in range(3):
            x[i] -= retracted[i]
        if stops_touched(x, xd, stops, stroke):
            return k + 1, True, 0
    return count, False, 0
