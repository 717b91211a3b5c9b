"""Hydraulic plants: valve-controlled actuators on rigid-body dynamics (no rclpy).

* :class:`SerialPlant` — a serial robot of ``hydro_dynamics`` (Pinocchio ABA) driven through each
  joint's transmission (triangle linkage, reducer or direct) by the actuators of the robot YAML's
  ``hydraulics`` section. State y = [q, q̇, actuator states (kernels.N_STATES each), supply states].
* :class:`PlatformPlant` — the 3-DOF parallel platform (forward dynamics of thesis eq. 2.47–2.52).
* :class:`ActuatorBench` — one cylinder or motor on a test bench (seed 002's servo cylinder: mass,
  damper c, load spring K, force measured through the spring) with boundary components for
  component tests: a velocity source, ports held at a pressure, any initial spool and pressures.

Integration: classical RK4 with fixed sub-steps. The sub-step h is chosen once, from the
highest natural frequency the model can reach: ω_max² = λ_max(M⁻¹ K) with the hydraulic
stiffness K_h = β(A_A²/V_A + A_B²/V_B) taken at the worst piston position (one chamber at its dead
volume), LuGre bristles and the mechanics' springs, reflected through the transmission; the
damping poles λ_max(M⁻¹ C) of every linear damper (viscous friction, LuGre, a bench damper); the
valve's ω_n, 1/τ; and the flow–pressure pole (β/V_min)·k/√p_tr of the laminar region of the
orifices. The end stops add no stiffness: they are rigid unilateral constraints enforced after
every sub-step (:meth:`_HydraulicPlant._enforce_stops`: projection back onto the stroke and a
perfectly inelastic impact, so a stop never bounces and never pulls). h = c/ω_max with
ω_max·h ≤ 1.5 for oscillatory modes and λ_max·h ≤ 2.5 for real poles keeps RK4 inside its stability region (|ωh| < 2.83 on the imaginary axis, −2.78
on the real axis); the worst-case estimate is rarely reached (a chamber at its dead volume, the
valve fully open at Δp ≈ 0), and accuracy on the motion is checked against scipy's Radau
(tests/test_plant.py). An explicit method is
enough because the stiffness is bounded by construction (laminar orifice region, finite dead
volumes); a clamped pressure state is not needed because cavitation is part of the fluid law.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numba import njit

from hydro_common.descriptions import Bench
from hydro_common.errors import ModelError
from hydro_common.schema import validate

from . import kernels as K
from .actuator import (MOTOR, chamber_pressure, chamber_volumes, content_for_pressure, hydraulic_stiffness,
                       orifice, port_flows)
from .hydraulics import HydraulicSystem
from hydro_common.paths import read_description

# largest ω·h (oscillatory modes) and λ·h (real poles) per RK4 sub-step; RK4's stability limits
# are 2.83 on the imaginary axis and 2.78 on the negative real axis
OMEGA_H = 1.5
LAMBDA_H = 2.5
# transmission columns
T_KIND, T_RATIO, T_OFFSET, T_A, T_B, T_PHI0 = range(6)
DIRECT, REDUCER, LINKAGE = 0.0, 1.0, 2.0


@njit(cache=True)
def transmission(q, qd, T, x, xd, ratio):
    """Actuator position/velocity and the joint-effort ratio (τ = ratio·F) — the compiled twin of
    hydro_dynamics.actuation / linkage (l = √(a²+b²−2ab cos φ), dl/dθ = ab sin φ / l), which a test
    keeps equal."""
    for i in range(q.shape[0]):
        if T[i, T_KIND] == LINKAGE:
            phi = q[i] + T[i, T_PHI0]
            a, b = T[i, T_A], T[i, T_B]
            length = math.sqrt(a * a + b * b - 2.0 * a * b * math.cos(phi))
            r = a * b * math.sin(phi) / length
            x[i] = length - T[i, T_OFFSET]
        else:
            r = T[i, T_RATIO]
            x[i] = r * q[i] + T[i, T_OFFSET]
        ratio[i] = r
        xd[i] = r * qd[i]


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


def _solve(g, rhs):
    """The least-squares solution of g·x = rhs: a cylinder stop and a joint stop that coincide make
    g singular or nearly so (np.linalg.solve then returns huge impulses — seen: a joint stuck).
    One contact (the usual case, e.g. an arm held against one stop) is a division."""
    if g.shape[0] == 1:
        return rhs / g[0, 0] if g[0, 0] > 0.0 else np.zeros(1)
    return np.linalg.lstsq(g, rhs, rcond=None)[0]


@njit(cache=True)
def rk4_stage(out, y, h, k):
    for i in range(y.shape[0]):
        out[i] = y[i] + h * k[i]


@njit(cache=True)
def rk4_finish(y, h, k1, k2, k3, k4):
    for i in range(y.shape[0]):
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


class PlantOutputs(NamedTuple):
    """A plant's outputs, the same for every plant (serial robot, platform, bench)."""
    q: np.ndarray          # mechanical coordinates: joints; platform (z, α, β); bench piston position
    qd: np.ndarray
    effort: np.ndarray     # hydraulic effort in those coordinates: joint τ = ratio·F; platform J⁻ᵀF; bench F
    p_a: np.ndarray        # per actuator: chamber pressures (Pa abs)
    p_b: np.ndarray
    spool: np.ndarray      # normalised spool position (−1 … 1)
    position: np.ndarray   # piston position x from retracted (m) or motor angle (rad)
    velocity: np.ndarray   # ẋ
    length: np.ndarray     # cylinder length x + retracted length (m); motor angle


class PowerBalance(NamedTuple):
    """Power bookkeeping of the actuators at one instant (W, and J for ``stored``)."""
    supply: float          # enthalpy flux in from the supply minus out to tank
    losses: float          # throttling at the edges, leakage and relief
    stored: float          # elastic energy in the chambers (plus the void's p_atm·V)
    mechanical: float      # hydraulic force × actuator velocity


class _HydraulicPlant:
    """State handling, supply and RK4 shared by the plants; subclasses give the mechanics."""

    def __init__(self, hydraulics: HydraulicSystem, n_mech: int, dt: float):
        if not dt > 0:
            raise ModelError(f"plant time step must be positive, got {dt}")
        self.hyd = hydraulics
        self.n_act = len(hydraulics.specs)
        self.n_mech = n_mech
        self.dt = float(dt)
        self.t = 0.0
        sup = hydraulics.supply
        self.pump = sup.kind == "pump"
        self.sp = (np.array([sup.pump_flow, sup.line_volume, sup.cracking, sup.full_open, sup.relief_gain,
                             sup.relief_tau, sup.leakage]) if self.pump else np.zeros(7))
        self.n_supply = 2 if self.pump else 0
        self.size = 2 * n_mech + self.n_act * K.N_STATES + self.n_supply
        self.y = np.zeros(self.size)
        self.cmd = np.zeros(self.n_act)           # normalised valve command (−1 … 1)
        self._x = np.zeros(self.n_act)
        self._xd = np.zeros(self.n_act)
        self._ratio = np.zeros(self.n_act)
        self._force = np.zeros(self.n_act)
        self._hyd_force = np.zeros(self.n_act)
        self._dS = np.zeros((self.n_act, K.N_STATES))
        self._dys = np.zeros(2)
        self._tau = np.zeros(n_mech)
        self._work = [np.zeros(self.size) for _ in range(5)]
        self.substeps = 1
        self._time = 0.0                            # time of the stage being evaluated
        params = hydraulics.params
        self._stops = (params.end_stops > 0) & (params.kind != MOTOR)
        self._stop_idx = np.flatnonzero(self._stops)
        self._stroke = params.stroke.copy()
        self.contact_impulse = np.zeros(self.n_act)
        self.contact_force = np.zeros(self.n_act)
        self.joint_contact_impulse = np.zeros(n_mech)
        self.joint_contact_force = np.zeros(n_mech)
        self.set_joint_limits(np.full(n_mech, -np.inf), np.full(n_mech, np.inf))

    # -- views --------------------------------------------------------------------------------
    def _split(self, y):
        n = self.n_mech
        s = y[2 * n: 2 * n + self.n_act * K.N_STATES].reshape(self.n_act, K.N_STATES)
        return y[:n], y[n:2 * n], s, y[2 * n + self.n_act * K.N_STATES:]

    def supply_pressure(self, y=None):
        y = self.y if y is None else y
        if not self.pump:
            return self.hyd.supply.pressure
        return chamber_pressure(self._split(y)[3][0], self.sp[1], self.hyd.fluid)

    def _hydraulics(self, y, dy):
        """Actuator forces and hydraulic derivatives into dy; needs self._x, self._xd set."""
        _, _, S, ys = self._split(y)
        n = self.n_mech
        dS = dy[2 * n: 2 * n + self.n_act * K.N_STATES].reshape(self.n_act, K.N_STATES)
        p_s = self.supply_pressure(y)
        q_draw = K.actuator_bank(self._x, self._xd, S, self.cmd, p_s, self.hyd.fluid_array, self.hyd.P,
                                 self._force, self._hyd_force, dS)
        if self.pump:
            supply_rhs(ys, q_draw, self.sp, self.hyd.fluid_array, self._dys)
            dy[-2:] = self._dys

    def rhs(self, y, cmd=None):
        """dy/dt at state y (valve command ``cmd`` normalised to ±1, default the current one)."""
        if cmd is not None:
            self.cmd[:] = cmd
        y = np.ascontiguousarray(y, dtype=float)
        dy = np.empty_like(y)
        self._rhs(y, dy)
        return dy

    def set_valves(self, volts):
        """Valve command in volts, saturated at each valve's input range."""
        volts = np.asarray(volts, dtype=float)
        if volts.shape != (self.n_act,) or not np.all(np.isfinite(volts)):
            raise ValueError(f"need {self.n_act} finite valve voltages, got {volts.tolist()}")
        self.cmd[:] = np.clip(volts / self.hyd.input_range, -1.0, 1.0)

    def neutral(self):
        self.cmd[:] = 0.0

    def outputs(self) -> "PlantOutputs":
        """What the plant reports at its current state (the published quantities, docs/topics.md)."""
        q, qd, S, _ = self._split(self.y)
        self._actuator_motion(q, qd)
        self._hydraulics(self.y, np.empty_like(self.y))
        pressures = np.empty((self.n_act, 2))
        K.chamber_pressures(self._x, S, self.hyd.fluid_array, self.hyd.P, pressures)
        return PlantOutputs(q.copy(), qd.copy(), self._generalised_effort(q, self._hyd_force),
                            pressures[:, 0].copy(), pressures[:, 1].copy(), S[:, K.SPOOL].copy(),
                            self._x.copy(), self._xd.copy(), self._x + self.hyd.params.retracted_length)

    def actuator_lengths(self, q, qd):
        """(length, velocity) of every actuator at (q, q̇) — the ``length``/``velocity`` rows the plant
        publishes (cylinder length pin to pin, motor angle), from the same transmission or leg model.
        Controllers use it to map a joint reference into actuator space."""
        self._actuator_motion(np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
        return self._x + self.hyd.params.retracted_length, self._xd.copy()

    def power(self) -> "PowerBalance":
        """The actuators' power bookkeeping at the current state (kernels.bank_power)."""
        q, qd, S, _ = self._split(self.y)
        self._actuator_motion(q, qd)
        out = np.empty(4)
        K.bank_power(self._x, self._xd, S, self.supply_pressure(), self.hyd.fluid_array, self.hyd.P, out)
        return PowerBalance(*out)

    def step(self, volts=None):
        """Advance one period dt (``substeps`` RK4 steps) holding the valve command; after every
        sub-step the end stops are enforced (:meth:`_enforce_stops`)."""
        if volts is not None:
            self.set_valves(volts)
        h = self.dt / self.substeps
        y = self.y
        k1, k2, k3, k4, tmp = self._work
        self.contact_impulse[:] = 0.0
        self.joint_contact_impulse[:] = 0.0
        for k in range(self.substeps):
            t0 = self.t + k * h
            self._time = t0
            self._rhs(y, k1)
            rk4_stage(tmp, y, 0.5 * h, k1)
            self._time = t0 + 0.5 * h
            self._rhs(tmp, k2)
            rk4_stage(tmp, y, 0.5 * h, k2)
            self._rhs(tmp, k3)
            rk4_stage(tmp, y, h, k3)
            self._time = t0 + h
            self._rhs(tmp, k4)
            rk4_finish(y, h, k1, k2, k3, k4)
            if self._any_stops:
                self._enforce_stops(y)
        self.t += self.dt
        self._time = self.t
        self.contact_force = self.contact_impulse / self.dt
        self.joint_contact_force = self.joint_contact_impulse / self.dt
        if not np.all(np.isfinite(y)):
            raise FloatingPointError("plant state became non-finite")
        return y

    # -- end stops ------------------------------------------------------------------------------
    def _stop_jacobian(self, q):
        """(A, M⁻¹): ẋ = A·q̇ of the actuators and the inverse of the symmetric mass matrix of q."""
        raise NotImplementedError

    def set_joint_limits(self, lower, upper) -> None:
        """Rigid joint end stops at the model's position limits (the mechanical stops of swing motors
        and rotary actuators; infinite or unset bounds: none), enforced like the cylinders' stops."""
        lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        finite = np.isfinite(lower) & np.isfinite(upper) & (np.abs(lower) < 1e10) & (np.abs(upper) < 1e10)
        self._joint_idx = np.flatnonzero(finite)
        self._joint_lo, self._joint_hi = lower.copy(), upper.copy()
        self._any_stops = bool(self._stops.any()) or self._joint_idx.size > 0

    def _constraints(self, q, qd):
        """(c, ċ, lo, hi) of every stop: the stopped actuators' x ∈ [0, stroke], then the limited joints."""
        self._actuator_motion(q, qd)
        ia, ij = self._stop_idx, self._joint_idx
        return (np.concatenate([self._x[ia], q[ij]]), np.concatenate([self._xd[ia], qd[ij]]),
                np.concatenate([np.zeros(ia.size), self._joint_lo[ij]]),
                np.concatenate([self._stroke[ia], self._joint_hi[ij]]))

    def _constraint_jacobian(self, q):
        """(A, M⁻¹) of the constraints: ẋ = A_act·q̇ rows of the stopped actuators, unit rows of the
        limited joints."""
        a, minv = self._stop_jacobian(q)
        rows = [a[self._stop_idx]]
        if self._joint_idx.size:
            rows.append(np.eye(self.n_mech)[self._joint_idx])
        return np.vstack(rows), minv

    def _enforce_stops(self, y):
        """Rigid, unilateral end stops: cylinders at x = 0 and x = stroke (with ``end_stops``) and every
        joint with finite position limits (:meth:`set_joint_limits`).

        A penetrating coordinate c (an actuator's x or a joint's q) is put back on its stop by the
        mass-weighted projection Δq = M⁻¹Aᵀ(A M⁻¹Aᵀ)⁺Δc (a Newton step on c(q); the chambers keep their
        oil), and an approaching one loses its approach velocity by the impulse p = −(A M⁻¹Aᵀ)⁺ċ,
        Δq̇ = M⁻¹Aᵀp — a perfectly inelastic impact: no bounce, no spring, no stiffness added to the
        step-size bound (the pseudo-inverse: a cylinder stop and a joint stop that coincide are one
        constraint). Impulses that would pull (p of the wrong sign) are dropped from the set, so a
        stop only pushes. The impulses of the last period over dt are ``contact_force`` (actuators,
        N or N·m, + towards +x) and ``joint_contact_force`` (joints, + towards +q)."""
        n = self.n_mech
        q, qd = y[:n], y[n:2 * n]
        self._actuator_motion(q, qd)
        if (not limits_touched(q, qd, self._joint_idx, self._joint_lo, self._joint_hi)
                and not stops_touched(self._x, self._xd, self._stops, self._stroke)):
            return
        c, cd, lo, hi = self._constraints(q, qd)
        at_lo, at_hi = c <= lo, c >= hi                 # the contacts: on or past a stop
        jac = None
        for it in range(8):                             # position: back onto the stops
            idx = np.flatnonzero(at_lo | at_hi)
            err = np.where(at_lo[idx], lo[idx], hi[idx]) - c[idx]
            if np.max(np.abs(err)) < 1e-13:
                break
            if jac is None or it > 0:                   # (A, M⁻¹) at q; a further Newton step re-evaluates
                jac = self._constraint_jacobian(q)
            a, minv = jac
            ac = a[idx]
            q += minv @ ac.T @ _solve(ac @ minv @ ac.T, err)
            c, cd, _, _ = self._constraints(q, qd)
            # a coordinate the projection pushed past its own stop (coupled through M⁻¹) joins the set
            at_lo, at_hi = at_lo | (c < lo), at_hi | (c > hi)
        idx = np.flatnonzero(at_lo | at_hi)
        active = idx[np.where(at_lo[idx], cd[idx] < 0.0, cd[idx] > 0.0)]     # velocity: inelastic impact
        if active.size == 0:
            return
        a, minv = self._constraint_jacobian(q)          # at the projected q (a stale one left the
        while active.size:                              # linkages creeping into their stops)
            ac = a[active]
            p = _solve(ac @ minv @ ac.T, -cd[active])
            pulling = np.where(at_lo[active], p < -1e-12 * np.abs(p).max(), p > 1e-12 * np.abs(p).max())
            if not pulling.any():
                qd += minv @ ac.T @ p
                na = self._stop_idx.size
                for k, pk in zip(active, p):
                    if k < na:
                        self.contact_impulse[self._stop_idx[k]] += pk
                    else:
                        self.joint_contact_impulse[self._joint_idx[k - na]] += pk
                break
            active = active[~pulling]
        self._actuator_motion(q, qd)

    # -- sub-step choice ------------------------------------------------------------------------
    def _choose_substeps(self, inertia_joint, ratio, stiffness=0.0, damping=0.0):
        """Sub-steps per period from the highest frequency of the model (see module docstring):
        every stiffness (oil columns, LuGre bristles, ``stiffness`` of the mechanics such as a bench
        spring) and every linear damping (viscous friction, LuGre σ1 + σ2, ``damping`` of the
        mechanics) reflected to the joints through ``ratio``, against the joint inertia. The end
        stops add nothing: they are constraints (:meth:`_enforce_stops`)."""
        f = self.hyd.fluid
        beta = f.bulk_modulus + max(f.bulk_modulus_slope, 0.0) * max(self.supply_pressure() - f.atmospheric_pressure, 0.0)
        k_joint = np.zeros(self.n_act)
        c_joint = np.zeros(self.n_act)
        real, osc = [1.0], [1.0]          # real poles (1/s) and oscillation frequencies (rad/s)
        for i, a in enumerate(self.hyd.params):
            if a.kind == MOTOR:
                k = hydraulic_stiffness(a, 0.0, beta)
            else:
                k = max(hydraulic_stiffness(a, x, beta) for x in np.linspace(0.0, a.stroke, 41))
            # the tanh-regularised Coulomb term is left out on purpose: it saturates at F_s, so a step
            # beyond its slope F_s/v_tanh only makes v chatter inside ±v_tanh, it cannot grow
            c = a.viscous
            if a.lugre > 0:
                k += a.sigma0
                c = a.sigma1 + a.sigma2
            k_joint[i] = k * ratio[i] ** 2
            c_joint[i] = c * ratio[i] ** 2
            v_min = min(a.volume_a, a.volume_b)
            k_max = max(a.k_pa, a.k_at, a.k_pb, a.k_bt)
            real.append(beta / v_min * (k_max / math.sqrt(f.laminar_transition) + a.leak_internal))
            if a.relief_pressure > 0:          # port relief: dQ/dp ≈ k_r √p / Δp_rise when opening
                real.append(beta / v_min * a.relief_gain * math.sqrt(a.relief_pressure) / a.relief_rise)
            if a.valve_order == 2:
                osc.append(a.valve_omega)
            else:
                real.append(1.0 / a.valve_tau)
            if a.driver_tau > 0:
                real.append(1.0 / a.driver_tau)
            if a.lugre > 0:
                real.append(a.sigma0 / max(a.coulomb, 1e-9))   # bristle pole σ0|v|/g at |v| = 1 m/s
        if self.pump:       # supply line: relief-valve flow gain against the line's compliance
            sp = self.sp
            real.append(beta / sp[1] * sp[4] * math.sqrt(sp[3]) / (sp[3] - sp[2]) + 1.0 / sp[5]
                        + beta / sp[1] * sp[6])       # pump leakage: dQ/dp = C_leak
        minv = np.linalg.inv(inertia_joint)
        k_joint = np.diag(k_joint) + np.atleast_2d(stiffness)
        c_joint = np.diag(c_joint) + np.atleast_2d(damping)
        osc.append(math.sqrt(max(np.linalg.eigvals(minv @ k_joint).real.max(), 0.0)))
        real.append(max(np.linalg.eigvals(minv @ c_joint).real.max(), 0.0))
        self.omega_max = max(osc)
        self.pole_max = max(real)
        self.substeps = max(1, math.ceil(self.dt * max(self.omega_max / OMEGA_H, self.pole_max / LAMBDA_H)))
        return self.substeps


class SerialPlant(_HydraulicPlant):
    """A serial hydraulic robot: ``SerialPlant(robot)`` uses ``robot.description['hydraulics']``."""

    def __init__(self, robot, hydraulics: HydraulicSystem | None = None, dt: float = 1e-3, q0=None):
        names = [a.name for a in robot.actuators]
        hyd = hydraulics or HydraulicSystem(robot.description.get("hydraulics"), names,
                                            f"{robot.name}.hydraulics")
        super().__init__(hyd, robot.nq, dt)
        self.robot = robot
        self.model, self.data = robot.model, robot.model.createData()
        self.T = np.zeros((self.n_act, 6))
        for i, (act, spec) in enumerate(zip(robot.actuators, hyd.specs)):
            tr = act.transmission
            if tr.linkage is not None:
                self.T[i] = [LINKAGE, 0.0, spec.params.retracted_length, tr.linkage.a, tr.linkage.b, tr.linkage.phi0]
            else:
                self.T[i] = [REDUCER if tr.kind == "reducer" else DIRECT, tr.gear_ratio, spec.position_at_zero, 0, 0, 0]
            if (spec.kind == "motor") != (act.kind in ("motor", "swing_motor")):
                raise ModelError(f"{robot.name}.hydraulics.actuators.{act.name}: type {spec.kind} does not "
                                 f"match the robot's actuator type {act.kind}")
        self.set_joint_limits(self.model.lowerPositionLimit, self.model.upperPositionLimit)
        self.reset(np.zeros(robot.nq) if q0 is None else q0)

    def _rhs(self, y, dy):
        n = self.n_mech
        serial_hydraulics(y, dy, n, self.T, self.cmd, self.hyd.fluid_array, self.hyd.P, self.pump, self.sp,
                          self.hyd.supply.pressure, self._x, self._xd, self._ratio, self._force,
                          self._hyd_force, self._tau)
        dy[n:2 * n] = pin.aba(self.model, self.data, y[:n], y[n:2 * n], self._tau)

    def reset(self, q0, qd0=None):
        """Start at rest (or at qd0) with chamber pressures holding gravity and the valves neutral."""
        q0 = np.asarray(q0, dtype=float)
        qd0 = np.zeros(self.n_mech) if qd0 is None else np.asarray(qd0, dtype=float)
        self.t = 0.0
        self.neutral()
        transmission(q0, qd0, self.T, self._x, self._xd, self._ratio)
        effort = self.robot.gravity(q0) / self._ratio
        self.y = np.zeros(self.size)
        self.y[:self.n_mech], self.y[self.n_mech:2 * self.n_mech] = q0, qd0
        p_s = self.hyd.supply.pressure
        if self.pump:
            self.y[-2] = content_for_pressure(p_s, self.sp[1], self.hyd.fluid)
        _, _, S, _ = self._split(self.y)
        S[:] = self.hyd.initial_states(self._x, effort, p_s)
        self._choose_substeps(self.robot.mass_matrix(q0), self._ratio)

    @property
    def joint_names(self):
        return self.robot.joint_names

    def _actuator_motion(self, q, qd):
        transmission(q, qd, self.T, self._x, self._xd, self._ratio)

    def _generalised_effort(self, q, actuator_effort):
        return self._ratio * actuator_effort

    def _stop_jacobian(self, q):
        x, xd, ratio = np.empty(self.n_act), np.empty(self.n_act), np.empty(self.n_act)
        transmission(q, np.zeros(self.n_mech), self.T, x, xd, ratio)
        return np.diag(ratio), self.robot.inverse_mass_matrix(q)


class ActuatorBench(_HydraulicPlant):
    """One actuator on a test bench — seed 002's servo cylinder, or any cylinder or motor of a
    component test. The actuator (the single entry of ``hydraulics.actuators``, under any name) moves
    a mass (a motor: an inertia) against a damper c, a load spring K and a constant load; the
    measured force is K·(x − x₀) (seed 002: Hooke's law through the spring). Boundary components
    (``bench`` keys, docs/CONFIG.md):

    * ``motion: {velocity: [[t0, v0], [t1, v1], …]}`` — a velocity source: the actuator follows
      this piecewise-linear velocity (held after the last point) instead of its own dynamics;
    * ``initial_position``, ``initial_velocity``, ``initial_spool`` (−1 … 1),
      ``initial_pressures: [p_A, p_B]`` (Pa abs; the same as the actuator's own
      ``initial_pressures``, give one; default: holding the load, the other chamber at half supply);
    * a port held at a pressure is an actuator key, ``ports: {a: {pressure: …}}`` (hydraulics.py).
    """

    def __init__(self, desc: dict, dt: float = 1e-3, x0: float | None = None):
        name = desc.get("name", "bench") if isinstance(desc, dict) else "bench"
        model = validate(Bench, desc, name)
        self.description = desc
        bench = model.bench
        where = f"{name}.bench"
        acts = model.hydraulics.actuators
        if len(acts) != 1:
            raise ModelError(f"{name}.hydraulics.actuators: a bench has exactly one actuator, got {len(acts)}")
        hyd = HydraulicSystem(model.hydraulics, list(acts), f"{name}.hydraulics")
        super().__init__(hyd, 1, dt)
        self.joint_names = list(acts)
        self.mass = bench.mass
        self.damping = bench.damping
        self.spring = bench.spring
        self.spring_zero = bench.spring_zero
        self.external_force = bench.load_force      # constant, opposing extension
        v0 = bench.initial_velocity
        spool = bench.initial_spool
        pressures = bench.initial_pressures
        if pressures is not None and hyd.specs[0].initial_pressures is not None:
            raise ModelError(f"{where}.initial_pressures: the actuator gives initial_pressures too; give them once")
        profile = None if bench.motion is None else np.asarray(bench.motion.velocity, dtype=float)
        if profile is not None and np.any(np.diff(profile[:, 0]) <= 0):
            raise ModelError(f"{where}.motion.velocity: need [[t, v], …] with increasing t")
        self.profile = profile
        self._initial = (v0, spool, pressures)
        if profile is not None:
            self._stops[:] = False              # a velocity source is not stopped by the stops
            self._stop_idx = np.flatnonzero(self._stops)
            self._any_stops = False
        self.reset(bench.initial_position if x0 is None else x0, v0)

    def prescribed_velocity(self, t):
        """(v, dv/dt) of the velocity source at time t (piecewise linear, held at the ends)."""
        tt, vv = self.profile[:, 0], self.profile[:, 1]
        if len(tt) == 1 or t <= tt[0] or t >= tt[-1]:
            return float(np.interp(t, tt, vv)), 0.0
        k = int(np.searchsorted(tt, t, side="right")) - 1
        return float(np.interp(t, tt, vv)), float((vv[k + 1] - vv[k]) / (tt[k + 1] - tt[k]))

    def _rhs(self, y, dy):
        if self.profile is not None:
            v, acc = self.prescribed_velocity(self._time)
            self._x[0], self._xd[0] = y[0], v
            self._hydraulics(y, dy)
            dy[0], dy[1] = v, acc
            return
        self._x[0], self._xd[0] = y[0], y[1]
        self._hydraulics(y, dy)
        dy[0] = y[1]
        dy[1] = (self._force[0] - self.damping * y[1] - self.load_force(y[0])) / self.mass

    def step(self, volts=None):
        y = super().step(volts)
        if self.profile is not None:       # the velocity state is the source's, not integrated
            y[1] = self.prescribed_velocity(self.t)[0]
        return y

    def load_force(self, x):
        """Force the load exerts against extension: spring plus the constant load."""
        return self.spring * (x - self.spring_zero) + self.external_force

    def reset(self, x0, v0=None):
        v_init, spool, pressures = self._initial
        v0 = v_init if v0 is None else v0
        if self.profile is not None:
            v0 = self.prescribed_velocity(0.0)[0]
        self.t = self._time = 0.0
        self.neutral()
        self.y = np.zeros(self.size)
        self.y[0], self.y[1] = x0, v0
        self._x[0] = x0
        if self.pump:
            self.y[-2] = content_for_pressure(self.hyd.supply.pressure, self.sp[1], self.hyd.fluid)
        _, _, S, _ = self._split(self.y)
        S[:] = self.hyd.initial_states(np.array([x0]), np.array([self.load_force(x0)]), self.hyd.supply.pressure)
        if pressures is not None:
            v_a, v_b = chamber_volumes(self.hyd.params[0], x0)
            S[0, K.MA] = content_for_pressure(pressures[0], v_a, self.hyd.fluid)
            S[0, K.MB] = content_for_pressure(pressures[1], v_b, self.hyd.fluid)
        S[0, K.SPOOL] = S[0, K.DRIVER] = spool
        self.cmd[0] = spool
        self._choose_substeps(np.array([[self.mass]]), np.ones(1), stiffness=self.spring, damping=self.damping)

    def _actuator_motion(self, q, qd):
        self._x[0], self._xd[0] = q[0], qd[0]

    def _generalised_effort(self, q, actuator_effort):
        return actuator_effort.copy()

    def _stop_jacobian(self, q):
        return np.ones((1, 1)), np.array([[1.0 / self.mass]])

    def measured_force(self) -> float:
        """The bench's force sensor: the load spring's force K·(x − x₀) (seed 002, Hooke's law)."""
        return self.spring * (self.y[0] - self.spring_zero)

    def port_flows(self):
        """(Q_A, Q_B): the valve's flow into port A and out of port B at the current state (m³/s)."""
        o = self.outputs()
        return port_flows(self.hyd.params[0], o.spool[0], o.p_a[0], o.p_b[0], self.supply_pressure(),
                          self.hyd.fluid)


class PlatformPlant(_HydraulicPlant):
    """The 3-DOF parallel platform driven by its three leg cylinders (x_i = l_i − retracted length).

    ``fast`` (default): one RK4 stage is one compiled call (hydro_sim.platform_kernels on
    hydro_dynamics.parallel_kernels, the compiled twin of Platform3); ``fast=False`` runs the numpy
    reference Platform3 instead (tests/test_platform_fast.py keeps the two equal to round-off)."""

    def __init__(self, platform, dt: float = 1e-3, q0=(0.65, 0.0, 0.0), payload=None, fast: bool = True):
        names = ["leg1", "leg2", "leg3"]
        hyd = HydraulicSystem(platform.description.get("hydraulics"), names, f"{platform.name}.hydraulics")
        super().__init__(hyd, 3, dt)
        self.platform = platform
        self.payload = payload
        self.retracted = hyd.params.retracted_length.copy()
        #: an external load on the platform as equivalent axial leg forces (N; f·l̇ = F·v, e.g.
        #: hydro_dynamics.milling.platform_load), held over each step, added to the actuator forces
        #: in the forward dynamics; zero unless a disturbance sets it (experiments, plant_node)
        self.external_leg_force = np.zeros(3)
        self._pk_total = np.zeros(3)
        self.fast = bool(fast)
        if self.fast:
            from hydro_dynamics import parallel_kernels
            from . import platform_kernels       # imports this module (supply_rhs): not at the top
            self._pk = parallel_kernels.pack(platform, payload)
            self._pk_work = np.zeros((parallel_kernels.work_rows(len(self._pk.bodies)), 3))
            self._pk_jinv = np.zeros((3, 3))
            self._pk_leg_rates = parallel_kernels.leg_rates_work
            self._pk_inverse_jacobian = parallel_kernels.inverse_jacobian
            self._platform_rhs = platform_kernels.platform_rhs
            self._platform_substeps = platform_kernels.platform_substeps
        self.reset(q0)

    def _legs(self, q, qd):
        if self.fast:
            pk = self._pk
            self._pk_leg_rates(q, qd, pk.p_a, pk.b, pk.geo, False, self._x, self._xd, self._pk_work)
            self._x -= self.retracted
            return
        st = self.platform.legs(q, qd, check=False)
        self._x[:] = st.length - self.retracted
        self._xd[:] = st.rate

    def _rhs(self, y, dy):
        if self.fast:
            pk = self._pk
            status = self._platform_rhs(y, dy, pk.p_a, pk.b, pk.geo, pk.bodies, self.retracted, self.cmd,
                                        self.hyd.fluid_array, self.hyd.P, self.pump, self.sp,
                                        self.hyd.supply.pressure, self._x, self._xd, self._force,
                                        self._hyd_force, self._pk_work, self.external_leg_force, self._pk_total)
            if status:
                self._dynamics_failed(y, status)
            return
        q, qd = y[:3], y[3:6]
        self._legs(q, qd)
        self._hydraulics(y, dy)
        dy[:3] = qd
        dy[3:6] = self.platform.forward_dynamics(q, qd, self._force + self.external_leg_force, self.payload,
                                                 check=False)     # a stage may reach past an end stop

    def step(self, volts=None):
        """As _HydraulicPlant.step (the same RK4 sub-steps and stop enforcement); on the fast path the
        sub-steps between stop contacts run as one compiled call (platform_kernels.platform_substeps)."""
        self._check_reach()                 # a state out of reach (set from outside) is an error
        if not self.fast:
            super().step(volts)
            self._check_reach()
            return self.y
        if volts is not None:
            self.set_valves(volts)
        pk, (k1, k2, k3, k4, tmp) = self._pk, self._work
        h = self.dt / self.substeps
        self.contact_impulse[:] = 0.0
        done = 0
        while done < self.substeps:
            count, touched, status = self._platform_substeps(
                self.y, self.substeps - done, h, k1, k2, k3, k4, tmp, pk.p_a, pk.b, pk.geo, pk.bodies,
                self.retracted, self.cmd, self.hyd.fluid_array, self.hyd.P, self.pump, self.sp,
                self.hyd.supply.pressure, self._x, self._xd, self._force, self._hyd_force, self._pk_work,
                self._stops, self._stroke, self.external_leg_force, self._pk_total)
            if status:
                self._dynamics_failed(self.y, status)
            done += count
            if touched:
                self._enforce_stops(self.y)
        self.t += self.dt
        self._time = self.t
        self.contact_force = self.contact_impulse / self.dt
        if not np.all(np.isfinite(self.y)):
            raise FloatingPointError("plant state became non-finite")
        self._check_reach()
        return self.y

    REACH_TOL = 1e-6     # m: how far past an end stop a leg may be after a step (stops hold it at 0)

    def _check_reach(self):
        """After a step: every leg within its stroke (the end stops keep it there). The RK stages
        in between may reach past a stop by O(ẋ·h) — their dynamics do not check the range — but a
        state out of the legs' reach (set from outside, or stops that failed) is the reference's
        PlatformError."""
        self._legs(self.y[:3], self.y[3:6])
        if np.any(self._x < -self.REACH_TOL) or np.any(self._x > self._stroke + self.REACH_TOL):
            self.platform.leg_lengths(self.y[:3])          # raises "pose unreachable: leg i length …"

    def _dynamics_failed(self, y, status):
        """A compiled stage met an unreachable or singular pose: raise the reference's PlatformError."""
        from hydro_dynamics.parallel import PlatformError
        self.platform.forward_dynamics(y[:3], y[3:6], self._force, self.payload, check=False)
        raise PlatformError(f"platform forward dynamics failed (status {status}) at q = {y[:3].tolist()}")

    def reset(self, q0, qd0=None):
        q0 = np.asarray(q0, dtype=float)
        qd0 = np.zeros(3) if qd0 is None else np.asarray(qd0, dtype=float)
        self.t = 0.0
        self.neutral()
        self.y = np.zeros(self.size)
        self.y[:3], self.y[3:6] = q0, qd0
        self._legs(q0, qd0)
        if self.pump:
            self.y[-2] = content_for_pressure(self.hyd.supply.pressure, self.sp[1], self.hyd.fluid)
        effort = self.platform.inverse_dynamics(q0, np.zeros(3), np.zeros(3), self.payload)
        _, _, S, _ = self._split(self.y)
        S[:] = self.hyd.initial_states(self._x, effort, self.hyd.supply.pressure)
        jinv = self.platform.inverse_jacobian(q0)
        # mass_matrix maps q̈ → leg forces and l̈ ≈ J⁻¹ q̈, so the leg-space inertia is M·J
        m_leg = self.platform.mass_matrix(q0, self.payload) @ np.linalg.inv(jinv)
        self._choose_substeps(0.5 * (m_leg + m_leg.T), np.ones(3))

    joint_names = ["z", "alpha", "beta"]

    def _actuator_motion(self, q, qd):
        self._legs(q, qd)

    def _generalised_effort(self, q, actuator_effort):
        if self.fast:
            pk = self._pk
            self._pk_inverse_jacobian(q, pk.p_a, pk.b, pk.geo, self._pk_jinv)
            return self._pk_jinv.T @ actuator_effort
        return self.platform.inverse_jacobian(q).T @ actuator_effort    # generalised forces J⁻ᵀ·F

    def _stop_jacobian(self, q):
        """ẋ = J⁻¹q̇ (the leg rates) and the inverse of the symmetric mass matrix J⁻ᵀ·M of (z, α, β)."""
        jinv = self.platform.inverse_jacobian(q)
        m_q = jinv.T @ self.platform.mass_matrix(q, self.payload, check=False)   # at a stop, or just past it
        return jinv, np.linalg.inv(0.5 * (m_q + m_q.T))


def variant_description(name: str, change, new_name: str | None = None) -> tuple:
    """(path, description) of a config/robots description with ``change(actuator_name, spec)``
    applied to a deep copy of every actuator's hydraulics spec — a plant variant for an experiment
    (other valves, friction the controller does not know, …) without editing the YAML."""
    import copy
    path, desc = read_description(name)
    desc = copy.deepcopy(desc)
    actuators = desc.get("hydraulics", {}).get("actuators", {})
    for act in list(actuators):
        actuators[act] = copy.deepcopy(actuators[act])   # YAML anchors share one spec between actuators
        change(act, actuators[act])
    if new_name:
        desc["name"] = new_name
    return path, desc


def load_plant(name, dt: float = 1e-3, initial=None):
    """The plant for a config/robots YAML (a name or path, or a (path, description) pair such as
    :func:`variant_description` returns): serial robot, parallel platform or actuator bench."""
    from hydro_dynamics.parallel import Platform3
    from hydro_dynamics.robot import Robot

    path, desc = name if isinstance(name, tuple) else read_description(name)
    kind = desc.get("type", "serial")
    if kind == "parallel_platform":
        q0 = (0.65, 0.0, 0.0) if initial is None or len(initial) == 0 else initial
        return PlatformPlant(Platform3(desc, desc.get("name", path.stem)), dt=dt, q0=q0)
    if kind == "actuator_bench":
        return ActuatorBench(desc, dt=dt, x0=None if initial is None or len(initial) == 0 else float(initial[0]))
    robot = Robot(desc, path.parent)
    q0 = None if initial is None or len(initial) == 0 else np.asarray(initial, dtype=float)
    if q0 is not None and q0.shape != (robot.nq,):
        raise ModelError(f"initial position needs {robot.nq} values for {robot.name}, got {len(q0)}")
    return SerialPlant(robot, dt=dt, q0=q0)
