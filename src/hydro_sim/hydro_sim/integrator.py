"""A plant's state, its RK4 integrator with end stops, and its outputs (no rclpy).

:class:`HydraulicPlant` holds the state y = [mechanical q, q̇, actuator states (kernels.N_STATES
each), supply states], the valve command and the scratch arrays of one plant; the plants of
:mod:`hydro_sim.serial_plant`, :mod:`hydro_sim.platform_plant` and :mod:`hydro_sim.bench_plant`
give its mechanics.


The integration shared by every plant: classical RK4 with fixed sub-steps. The sub-step h is chosen once, from the
highest natural frequency the model can reach: ω_max² = λ_max(M⁻¹ K) with the hydraulic
stiffness K_h = β(A_A²/V_A + A_B²/V_B) taken at the worst piston position (one chamber at its dead
volume), LuGre bristles and the mechanics' springs, reflected through the transmission; the
damping poles λ_max(M⁻¹ C) of every linear damper (viscous friction, LuGre, a bench damper); the
valve's ω_n, 1/τ; and the flow–pressure pole (β/V_min)·k/√p_tr of the laminar region of the
orifices. The end stops add no stiffness: they are rigid unilateral constraints enforced after
every sub-step (:meth:`HydraulicPlant._enforce_stops`: projection back onto the stroke and a
perfectly inelastic impact, so a stop never bounces and never pulls). h = c/ω_max with
ω_max·h ≤ 1.5 for oscillatory modes and λ_max·h ≤ 2.5 for real poles keeps RK4 inside its stability region (|ωh| < 2.83 on the imaginary axis, −2.78
on the real axis); the worst-case estimate is rarely reached (a chamber at its dead volume, the
valve fully open at Δp ≈ 0), and accuracy on the motion is checked against scipy's Radau
(tests/test_plant.py). An explicit method is
enough because the stiffness is bounded by construction (laminar orifice region, finite dead
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hydro_common.errors import ModelError

from . import kernels as K
from .actuator import MOTOR, chamber_pressure, hydraulic_stiffness
from .model import Model
from .plant_kernels import limits_touched, rk4_finish, rk4_stage, stops_touched, supply_rhs

# largest ω·h (oscillatory modes) and λ·h (real poles) per RK4 sub-step; RK4's stability limits
# are 2.83 on the imaginary axis and 2.78 on the negative real axis
OMEGA_H = 1.5
LAMBDA_H = 2.5


def _solve(g, rhs):
    """The least-squares solution of g·x = rhs: a cylinder stop and a joint stop that coincide make
    g singular or nearly so (np.linalg.solve then returns huge impulses — seen: a joint stuck).
    One contact (the usual case, e.g. an arm held against one stop) is a division."""
    if g.shape[0] == 1:
        return rhs / g[0, 0] if g[0, 0] > 0.0 else np.zeros(1)
    return np.linalg.lstsq(g, rhs, rcond=None)[0]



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


class HydraulicPlant:
    """State handling, supply and RK4 shared by the plants; subclasses give the mechanics.

    A plant is its read-only ``model`` (hydro_sim.model: description, hydraulics records, kinematics)
    plus what it owns: the state ``y``, the valve command, the time, the contact impulses and the
    scratch arrays its integration writes. ``dt``: the period of :meth:`step` (default the model's)."""

    def __init__(self, model: Model, dt: float | None = None):
        dt = model.dt if dt is None else dt
        if not dt > 0:
            raise ModelError(f"plant time step must be positive, got {dt}")
        hydraulics = model.hyd
        n_mech = model.n_mech
        self.model = model
        self.description = model.description
        self.joint_names = list(model.joint_names)
        self.hyd = hydraulics
        self.n_act = model.n_act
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
        """(length, velocity) of every actuator at (q, q̇): its model's (:meth:`Model.actuator_lengths`;
        the plant's state and scratch are not touched)."""
        return self.model.actuator_lengths(q, qd)

    @property
    def q0(self):
        """The default initial pose of the plant's model (what a reference without a start holds)."""
        return self.model.q0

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
