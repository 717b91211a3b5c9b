"""The compiled (numba) helpers of the plants' integration (no rclpy): the power unit's right-hand
side, the serial plant's hydraulic right-hand side, the end-stop and joint-limit tests and the RK4
stage updates. Below the integrator (:mod:`hydro_sim.integrator`) and the platform's compiled
right-hand side (:mod:`hydro_sim.platform_kernels`), which both import them.
"""
from __future__ import annotations

from numba import njit

from . import kernels as K
from .actuator import chamber_pressure, orifice
from .transmission import transmission


@njit(cache=True)
def supply_rhs(ys, q_draw, sp, fluid, dys):
    """Power unit: line content ys[0], relief opening ys[1]; returns the supply pressure.
    sp = [pump_flow, line_volume, cracking, full_open, relief_gain, relief_tau, leakage]; the pump
    delivers pump_flow − leakage·(p_s − p_tank) (linear leakage law, hydraulics.Supply)."""
    f = fluid[0]
    p_s = chamber_pressure(ys[0], sp[1], f)
    target = min(max((p_s - sp[2]) / (sp[3] - sp[2]), 0.0), 1.0)
    q_relief = orifice(sp[4], max(ys[1], 0.0), p_s - f.tank_pressure, f.laminar_transition)
    dys[0] = sp[0] - q_draw - q_relief
    if sp[6] > 0.0:
        dys[0] -= sp[6] * (p_s - f.tank_pressure)
    dys[1] = (target - ys[1]) / sp[5]
    return p_s


@njit(cache=True)
def serial_hydraulics(y, dy, n, T, cmd, fluid, P, pump, sp, p_const, x, xd, ratio, force, hyd_force, tau):
    """Everything of dy/dt for a serial plant except q̈ (left to the rigid-body solver): transmission,
    actuator bank, supply; tau = joint efforts of the actuators."""
    q, qd = y[:n], y[n:2 * n]
    transmission(q, qd, T, x, xd, ratio)
    m = x.shape[0]
    S = y[2 * n: 2 * n + m * K.N_STATES].reshape(m, K.N_STATES)
    dS = dy[2 * n: 2 * n + m * K.N_STATES].reshape(m, K.N_STATES)
    if pump:
        ys = y[2 * n + m * K.N_STATES:]
        p_s = chamber_pressure(ys[0], sp[1], fluid[0])
    else:
        p_s = p_const
    q_draw = K.actuator_bank(x, xd, S, cmd, p_s, fluid, P, force, hyd_force, dS)
    if pump:
        supply_rhs(y[2 * n + m * K.N_STATES:], q_draw, sp, fluid, dy[2 * n + m * K.N_STATES:])
    for i in range(n):
        dy[i] = qd[i]
        tau[i] = ratio[i] * force[i]


@njit(cache=True)
def stops_touched(x, xd, stops, stroke):
    """Whether an actuator with end stops is outside its stroke or moving into a stop it sits on."""
    for i in range(x.shape[0]):
        if stops[i] and ((x[i] <= 0.0 and (x[i] < 0.0 or xd[i] < 0.0))
                         or (x[i] >= stroke[i] and (x[i] > stroke[i] or xd[i] > 0.0))):
            return True
    return False


@njit(cache=True)
def limits_touched(q, qd, idx, lo, hi):
    """Whether a limited joint is past its limit or moving into a limit it sits on."""
    for j in idx:
        if q[j] < lo[j] or q[j] > hi[j] or (q[j] <= lo[j] and qd[j] < 0.0) or (q[j] >= hi[j] and qd[j] > 0.0):
            return True
    return False



@njit(cache=True)
def rk4_stage(out, y, h, k):
    for i in range(y.shape[0]):
        out[i] = y[i] + h * k[i]


@njit(cache=True)
def rk4_finish(y, h, k1, k2, k3, k4):
    for i in range(y.shape[0]):
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
