r"""Backstepping adaptive-robust control (ARC) of a serial hydraulic arm — seed 003 §4, eq. 30–47,
re-derived here from the plant's own model (the seed's printed signs do not close: eq. 36 drops
the sign of φθ̃, eq. 42 adds the compressibility term with the wrong sign against eq. 40, and
condition III couples J_jᵀz₂ into the flow equation with units that do not match). No rclpy.

Model (the plant's, used through its objects, never copied)
------------------------------------------------------------
Joints q ∈ ℝⁿ, one actuator per joint with the joint-effort ratio r_j(q) = ∂l_j/∂q_j of its
transmission (linkage, reducer or direct: J_j = diag(r), ``hydro_sim.transmission.transmission``):

    M(q) q̈ + C(q, q̇) q̇ + G(q) = r∘(F − F_f(ẋ)) + d + Δ                                      (1)

F = A_A g_A − A_B g_B the hydraulic thrust (motor: A = D, the displacement) from the MEASURED
gauge pressures, F_f the actuator friction (hydro_sim.actuator.friction_force), d a constant
lumped joint disturbance, Δ the rest (model error, time-varying disturbance). Full M(q): the
controller is NOT decentralised; M, the Coriolis matrix C with Ṁ − 2C skew (Pinocchio's
computeCoriolisMatrix) and G come from the robot model of the plant (``model.robot``, copied at
construction so that a payload added to the plant later is unknown to the controller).

Chambers (content m, volume V, gauge g, β(g) = β₀ + β₁g, r(g) = ρ/ρ₀; hydro_sim.actuator):
ġ = β/V·(ṁ/r − V̇), ṁ_A = Q_A + s_A, ṁ_B = −Q_B + s_B (Q_A into A, Q_B out of B: port_flows;
s the leakage, port-relief and motor swept flows, all computable from the measured state), so

    Ḟ = w_A Q_A + w_B Q_B + f₀,   w_A = β_A A_A/(V_A r_A),  w_B = β_B A_B/(V_B r_B),            (2)
    f₀ = w_A s_A − w_B s_B − β_A A_A V̇_A/V_A + β_B A_B V̇_B/V_B
       (cylinder: V̇_A = A_A ẋ, V̇_B = −A_B ẋ → −β(A_A²/V_A + A_B²/V_B)·ẋ, the seed's eq. 40 term).

u_Q = w_A Q_A + w_B Q_B is the valve's load flow with weights (w_A, w_B) — ``load_flow`` — in
thrust-rate units (N/s). The seed's u_Q = V_i⁻¹A_iQ_i + V_o⁻¹A_oQ_o is the same with β and r
factored out; keeping them per chamber makes (2) exact for the plant's fluid law.

Step 1 (mechanics): z₁ = q − q_d, z₂ = ż₁ + k₁z₁ = q̇ − q̇_r with q̇_r = q̇_d − k₁z₁,
q̈_r = q̈_d − k₁ż₁. With (1):  M ż₂ + C z₂ = r∘F − [M q̈_r + C q̇_r + G + r∘F_f] + d + Δ.
Unknown parameters θ = [m_p, d₁…d_n]: a point payload m_p at the end frame (regressor
φ_p = J_vᵀ(J_v q̈_r + J̇_v q̇_r − g), exact Slotine–Li form: M_p = m J_vᵀJ_v, C_p = m J_vᵀJ̇_v) and
the joint disturbances, Φ = [φ_p, −I], so the dynamics read Y₀ + Φθ with Y₀ the nominal part.
Desired joint effort and thrust (eq. 33–35, 39 with J_jᵀ = diag r):

    τ_d = Y₀ + Φθ̂ − K₂z₂ + τ_s,   F_d = τ_d / r + F_f(r∘q̇_d),   K₂ = k₂·diag(M_jj(q))        (3)

(friction compensated at the desired actuator velocity — smooth in time, no ∂F_f/∂ẋ spike).
Robust term τ_s,j = −h_j tanh(z₂,j/ν₂,j) with h_j ≥ |Φ_jθ̃ + Δ_j| from the parameter bounds,
h_j = |φ_p,j|(m̄ − m̲) + 2d̄_j + δ̄_j, and the boundary layer ν₂,j = h_j/(k_s2·M_jj) (so the term's
slope at z₂ = 0 is k_s2·M_jj, whatever the bound). Then z₂ τ_s ≤ 0 (condition II, eq. 38) and
z₂(τ_s + Φθ̃ + Δ) ≤ |z₂|h(1 − tanh(|z₂|/ν₂)) ≤ 0.2785·h·ν₂ = 0.2785·h²/(k_s2 M_jj) =: ε₂ (cond. I, eq. 37).
With z₃ = F − F_d:  M ż₂ + C z₂ = −K₂z₂ + τ_s + Φθ̃ + Δ + r∘z₃.

Step 2 (thrust): ż₃ = u_Q + f₀ + Δ_Q − Ḟ_d. Ḟ_d = Ḟ_dc + Ḟ_du: the computable part Ḟ_dc is the
directional derivative of F_d(q, q̇, q_d, q̇_d, q̈_d, θ̂) along (q̇, q̈̂, q̇_d, q̈_d, q⃛_d, θ̂̇) —
q⃛_d enters here — evaluated by one forward difference of (3) over ``fd_step`` seconds. q̈ is not
measured; q̈̂ is (gain ``model_acceleration``) either q̈_r = q̈_d − k₁ż₁ (default, DCARC-like) or the
model acceleration M⁻¹(r∘(F − F_f(ẋ)) − Cq̇ − G + d̂) (Pinocchio ABA). The second is the textbook
choice but is useless on the plant's small motors: their tanh-regularised Coulomb friction makes
the plant's velocity chatter inside a step (plant.py: the friction slope is left out of the
sub-step bound), so F_f at the sampled ẋ is far from the mean friction and q̈̂ is off by tens of
rad/s² (pbvs_arm5's wrist drifted 0.6 rad with it). Ḟ_du = ∂F_d/∂q̇·(q̈ − q̈̂) is not computable;
with q̈̂ = q̈_r it is ∂F_d/∂q̇·ż₂ ≈ (k₁ + k₂ + k_s2)(M/r)ż₂, a term in (z₂, z₃, θ̃, Δ) that the
proof below lumps into Δ_3 — so the bound is an ultimate bound for gains with k₃ well above
k₁ + k₂ (a time-scale separation), not a global proof. Flow command (eq. 41–43):

    u_Q = Ḟ_dc − f₀ − k₃z₃ − K_h r∘z₂ + u_Qs,   u_Qs = −k_s3 z₃,   K_h = β(A_A²/V_A + A_B²/V_B)   (4)

The coupling −K_h r z₂ (the thrust rate a velocity error z₂ makes through the oil column)
cancels the r∘z₃ term of step 1 in V̇ below (the seed's J_jᵀz₂ of condition III, with units).

Lyapunov function (energy: kinetic of z₂, elastic of the thrust error in the oil column, K_h of
the measured piston position; Γ diagonal):

    V = ½ z₂ᵀM z₂ + ½ Σᵢ z₃ᵢ²/K_hᵢ + ½ θ̃ᵀΓ⁻¹θ̃

V̇ = z₂ᵀ(−K₂z₂ + τ_s + Φθ̃ + Δ) + Σ z₂ᵢrᵢz₃ᵢ + Σ z₃ᵢ(−k₃z₃ᵢ − K_hᵢrᵢz₂ᵢ + u_Qs,ᵢ + Δ_3ᵢ)/K_hᵢ
    − ½ Σ z₃ᵢ² K̇_hᵢ/K_hᵢ² + θ̃ᵀΓ⁻¹θ̂̇          (Δ_3 = Δ_Q − Ḟ_du; ½z₂ᵀṀz₂ = z₂ᵀCz₂ by skew-symmetry)

The r z₂ z₃ terms cancel. The adaptation θ̂̇ = Proj_[θ̲, θ̄](−ΓΦᵀz₂) (box projection: a rate
pushing out of the bounds is zeroed, θ̃ᵀ(Γ⁻¹Proj(Γτ) − τ) ≤ 0; in discrete time a clip after the
Euler step) removes the θ̃ term. With z₃(u_Qs + Δ_3) ≤ Δ̄_3²/(4k_s3) =: K_h·ε₃ (condition III):

    V̇ ≤ −Σ_j k₂M_jj z₂ⱼ² − Σᵢ (k₃ − ½|K̇_hᵢ|/K_hᵢ)·z₃ᵢ²/K_hᵢ + n·ε₂ + Σ ε₃ᵢ
       ≤ −λ‖(z₂, z₃)‖²_w + ε,   λ = min(k₂·min_j M_jj/‖M‖·2, 2k₃ − max|K̇_h/K_h|)

(|K̇_h/K_h| ≤ A|ẋ|(1/V_min): a few 1/s, far below k₃). So z₂, z₃ are uniformly ultimately bounded
with ‖z₂‖² ≲ ε/(k₂ min M_jj), θ̂ stays in its box (Theorem 1), and with Δ = 0, θ̃ = 0 (ε₂ → 0
as k_s2 → ∞, no disturbance) z₂, z₃ → 0 (Theorem 2). z₁ is z₂ filtered by 1/(s + k₁): |z₁| ≤
sup|z₂|/k₁ asymptotically. The tracking bound the tests state is of this kind.

Flow inversion and spool
------------------------
The flow command u_Q is inverted exactly with ``hydro_sim.actuator.valve_opening_for_flow`` at
the measured p_A, p_B and the NOMINAL supply pressure (the supply is not a published quantity;
a pump's pressure sag is unmodelled), weights (w_A, w_B) of (2): the opening reproduces u_Q
through ``load_flow`` at those pressures unless the valve saturates. Volts = opening ×
input_range, saturated. The spool's own dynamics (second order, ω_n = 250–400 rad/s here) are
NOT inverted: the spool lag is unmodelled dynamics inside Δ_Q. The design keeps the thrust loop
below the spool bandwidth — a gain file with k₃ + k_s3 > ω_n/``spool_margin`` (or 1/τ_v for a
first-order spool) is refused (GainError naming ``k3``).

Cost: two evaluations of (3) (crba, Coriolis matrix, gravity, frame Jacobian and its time
variation) + one ABA + two compiled loops over the actuators (the thrust model (2) and the
inversion); bench/bench_control_backstepping.py measures it.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit

from hydro_sim.actuator import (MOTOR, actuator_force, bulk_modulus, chamber_volumes, density_ratio,
                                effective_areas, friction_force, relief_flow, swept_density,
                                valve_opening_for_flow)
from hydro_sim.transmission import transmission

from .base import Controller, Gain, GainError, Measurement

__all__ = ["BacksteppingController", "thrust_model", "flow_to_opening"]


# -- the actuator side, compiled: one call per update for all actuators -------------------------------
@njit(cache=True)
def thrust_model(P, fluid, x, xd, p_a, p_b, out):
    """Per actuator i, out[i] = (F, w_A, w_B, f₀, K_h) of eq. (2) at the measured state: thrust
    (gauge, as the plant's actuator_force), the load-flow weights, the computable free thrust rate
    (compressibility, leakage, relief, motor swept flow) and the oil-column stiffness."""
    f = fluid[0]
    p_atm, p_t = f.atmospheric_pressure, f.tank_pressure
    for i in range(x.shape[0]):
        a = P[i]
        area_a, area_b = effective_areas(a)
        v_a, v_b = chamber_volumes(a, x[i])
        g_a, g_b = p_a[i] - p_atm, p_b[i] - p_atm
        b_a, b_b = bulk_modulus(g_a, f), bulk_modulus(g_b, f)
        w_a = b_a * area_a / (v_a * density_ratio(g_a, f))
        w_b = b_b * area_b / (v_b * density_ratio(g_b, f))
        q_int = a.leak_internal * (p_a[i] - p_b[i])
        s_a = -q_int - a.leak_external * (p_a[i] - p_t) - relief_flow(a, p_a[i], f)
        s_b = q_int - a.leak_external * (p_b[i] - p_t) - relief_flow(a, p_b[i], f)
        if a.kind == MOTOR:
            swept = a.displacement * xd[i] * swept_density(p_a[i], p_b[i], f)
            s_a -= swept
            s_b += swept
            dv_a, dv_b = 0.0, 0.0
        else:
            dv_a, dv_b = area_a * xd[i], -area_b * xd[i]
        out[i, 0] = actuator_force(a, p_a[i], p_b[i], f)
        out[i, 1] = w_a
        out[i, 2] = w_b
        out[i, 3] = w_a * s_a - w_b * s_b - b_a * area_a * dv_a / v_a + b_b * area_b * dv_b / v_b
        out[i, 4] = b_a * area_a * area_a / v_a + b_b * area_b * area_b / v_b


@njit(cache=True)
def friction_bank(P, v, out):
    """Steady friction (Stribeck/viscous; LuGre at its bristle equilibrium is not modelled) at
    actuator velocities v."""
    for i in range(v.shape[0]):
        out[i] = friction_force(P[i], v[i], 0.0)[0]


@njit(cache=True)
def flow_to_opening(P, fluid, q, p_a, p_b, p_s, w_a, w_b, u, achieved, saturated):
    """valve_opening_for_flow for every actuator: the spool opening whose weighted load flow is
    q[i] at the measured pressures (u ∈ [−1, 1]), the achieved flow and whether it saturated."""
    f = fluid[0]
    for i in range(q.shape[0]):
        ui, qi, si = valve_opening_for_flow(P[i], q[i], p_a[i], p_b[i], p_s, f, w_a[i], w_b[i])
        u[i], achieved[i], saturated[i] = ui, qi, si


class BacksteppingController(Controller):
    """Backstepping ARC for serial hydraulic arms (module docstring: the law and its V̇ bound).

    ``update(measurement, reference)`` with reference rows (q_d, q̇_d, q̈_d, q⃛_d); a 3-row
    reference is taken with q⃛_d = 0, None holds the position measured at that call. Diagnostics of
    the last update: ``z1, z2, z3`` (joint, joint, actuator thrust N or N·m), ``thrust``,
    ``thrust_desired``, ``flow_command`` (N/s), ``flow_achieved``, ``opening``, ``saturated``,
    ``theta`` ([m̂_p, d̂₁…d̂_n]).
    """

    reference_rows = 4
    needs_feedforward = False

    #: the gains (k2 and ks2 multiply M_jj(q); delta and disturbance_max are fractions of the
    #: joint's effort limit)
    GAINS = {
        "k1": Gain(8.0, 1e-3, 1e4, "1/s", "z₂ = ż₁ + k₁z₁"),
        "k2": Gain(30.0, 1e-3, 1e4, "1/s", "K₂ = k₂·M_jj(q)"),
        "k3": Gain(40.0, 1e-3, 1e4, "1/s", "thrust-error decay (k3 + ks3 < spool bandwidth / spool_margin)"),
        "ks3": Gain(0.0, 0.0, 1e4, "1/s", "linear robust term of the thrust loop"),
        "ks2": Gain(20.0, 1e-3, 1e4, "1/s", "slope of the robust term at z₂ = 0 (× M_jj)"),
        "delta": Gain(0.0, 0.0, 1.0, "—", "unmodelled-disturbance bound δ̄ (fraction of the effort limit)"),
        "disturbance_max": Gain(0.05, 0.0, 1.0, "—", "projection bound |d̂_j| (fraction of the effort limit)"),
        "gamma_disturbance": Gain(50.0, 0.0, 1e6, "1/s²", "d̂̇_j = γ·M_jj(q₀)·z₂"),
        "payload_min": Gain(0.0, 0.0, 1e5, "kg", "point payload at the end frame: lower bound"),
        "payload_max": Gain(0.0, 0.0, 1e5, "kg", "upper bound (0: no payload adaptation)"),
        "payload_initial": Gain(0.0, 0.0, 1e5, "kg", "m̂_p at reset"),
        "gamma_payload": Gain(0.0, 0.0, 1e9, "kg²/J", "m̂̇ = −γ φ_pᵀz₂"),
        "friction_compensation": Gain(1.0, 0.0, 1.0, "—", "scale on the friction model"),
        "spool_margin": Gain(3.0, 1.0, 100.0, "—", "k₃ + k_s3 ≤ ω_spool / margin"),
        "model_acceleration": Gain(0.0, 0.0, 1.0, "—", "1: q̈̂ = ABA with the measured thrust, 0: q̈_r"),
        "fd_step": Gain(1e-5, 1e-8, 1e-2, "s", "forward difference of F_d for Ḟ_dc"),
    }
    SCALAR_ONLY = ("payload_min", "payload_max", "payload_initial", "gamma_payload", "spool_margin",
                   "fd_step", "model_acceleration")

    def __init__(self, model, gains: dict | None = None, dt: float = 1e-3):
        if not hasattr(model, "robot") or not hasattr(model, "T"):
            raise ValueError("controller backstepping needs a serial robot (a chain of joints, e.g. hdhsm7 or "
                             "pbvs_arm5), not a parallel platform or an actuator bench")
        robot = model.robot
        self.pin_model = pin.Model(robot.model)           # the model at construction (see module doc)
        self.pin_data = self.pin_model.createData()
        self.nq = self.pin_model.nq
        self.ee_id = self.pin_model.getFrameId(robot.ee_frame)
        self.g_vec = np.array(self.pin_model.gravity.linear)
        self.T = model.T
        hyd = model.hyd
        self.P, self.fluid_array = hyd.P, hyd.fluid_array
        self.retracted = hyd.params.retracted_length.copy()
        self.p_supply = float(hyd.supply.pressure)
        self.effort_limit = np.asarray(self.pin_model.effortLimit, dtype=float).copy()
        self.m_diag0 = np.diag(robot.mass_matrix(pin.neutral(robot.model))).copy()   # M_jj at q = 0 (the models' start)
        self._lower = np.tri(robot.nq, k=-1, dtype=bool)
        self.spool_bandwidth = np.array([a.valve_omega if a.valve_order == 2 else 1.0 / a.valve_tau
                                         for a in hyd.params])
        super().__init__(model, gains, dt)
        if self.n != self.nq:
            raise TypeError("one actuator per joint expected")
        # work arrays
        self._x, self._xd, self._ratio = np.zeros(self.n), np.zeros(self.n), np.zeros(self.n)
        self._hyd = np.zeros((self.n, 5))
        self._fric = np.zeros(self.n)
        self._u, self._ach = np.zeros(self.n), np.zeros(self.n)
        self._sat = np.zeros(self.n, dtype=np.bool_)
        self._eye = np.eye(self.n)

    # -- gains -----------------------------------------------------------------------------------
    def set_gains(self, gains: dict) -> None:
        old = dict(self.gains)
        super().set_gains(gains)
        try:
            g = self.gains
            for key in self.SCALAR_ONLY:
                if np.ndim(g[key]) != 0:
                    raise GainError(f"gains.{key}: one value (not one per actuator), got {np.asarray(g[key]).tolist()}")
            if g["payload_min"] > g["payload_max"]:
                raise GainError(f"gains.payload_min: {g['payload_min']} above payload_max = {g['payload_max']}")
            if not g["payload_min"] <= g["payload_initial"] <= g["payload_max"]:
                raise GainError(f"gains.payload_initial: {g['payload_initial']} outside "
                                f"[payload_min, payload_max] = [{g['payload_min']}, {g['payload_max']}]")
            loop = np.asarray(g["k3"], dtype=float) + np.asarray(g["ks3"], dtype=float)
            limit = self.spool_bandwidth / g["spool_margin"]
            if np.any(loop > limit):
                i = int(np.argmax(loop - limit))
                raise GainError(f"gains.k3: k3 + ks3 = {np.broadcast_to(loop, limit.shape)[i]:.4g} 1/s on actuator "
                                f"{self.model.hyd.names[i]} above its spool bandwidth / spool_margin = "
                                f"{limit[i]:.4g} 1/s (the spool lag is not inverted)")
        except GainError:
            self.gains = old
            raise
        self._arrays()

    def _arrays(self):
        g, n = self.gains, self.n
        vec = lambda key: np.broadcast_to(np.asarray(g[key], dtype=float), (n,)).copy()  # noqa: E731
        self.k1, self.k2, self.k3, self.ks3 = vec("k1"), vec("k2"), vec("k3"), vec("ks3")
        self.d_max = vec("disturbance_max") * self.effort_limit
        self.delta_bar = vec("delta") * self.effort_limit
        self.gamma_d = vec("gamma_disturbance") * self.m_diag0
        self.ks2 = vec("ks2")
        self.fric_scale = vec("friction_compensation")
        self.theta_lo = np.concatenate(([g["payload_min"]], -self.d_max))
        self.theta_hi = np.concatenate(([g["payload_max"]], self.d_max))
        self.adapt_payload = g["payload_max"] > g["payload_min"] and g["gamma_payload"] > 0

    def reset(self) -> None:
        self.theta = np.zeros(self.n + 1)
        self.theta[0] = self.gains["payload_initial"]
        self._hold = None
        self.z1 = self.z2 = np.zeros(self.n)
        self.z3 = np.zeros(self.n)

    def start(self, measurement, last_command, reference=None, feedforward=None, previous=None) -> None:
        """At a controller switch: θ̂ = [m̂_p, d̂] taken over from a backstepping ``previous`` on the
        same joints (clipped to this box), else payload_initial and d̂ = 0. The rest of the law is a
        function of the step's measurement and reference: with the same θ̂ the first command is the
        one a backstepping controller that had run all along gives."""
        super().start(measurement, last_command, reference, feedforward, previous)
        if isinstance(previous, BacksteppingController) and previous.theta.shape == self.theta.shape:
            self.theta = np.clip(previous.theta, self.theta_lo, self.theta_hi)

    # -- the mechanical step (eq. 3) ------------------------------------------------------------
    def _payload_regressor(self, q, qd, qr_d, qr_dd):
        m, d = self.pin_model, self.pin_data
        pin.computeJointJacobiansTimeVariation(m, d, q, qd)   # also forward kinematics
        pin.updateFramePlacements(m, d)
        jac = pin.getFrameJacobian(m, d, self.ee_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        djac = pin.getFrameJacobianTimeVariation(m, d, self.ee_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        return jac.T @ (jac @ qr_dd + djac @ qr_d - self.g_vec)

    def _desired_thrust(self, q, qd, q_d, qd_d, qdd_d, theta):
        """(F_d, z₁, z₂, M, Φ) of eq. (3) at one point of the state/reference/estimate space."""
        m, d = self.pin_model, self.pin_data
        z1 = q - q_d
        z1d = qd - qd_d
        qr_d = qd_d - self.k1 * z1
        qr_dd = qdd_d - self.k1 * z1d
        z2 = qd - qr_d
        mass = pin.crba(m, d, q).copy()
        mass[self._lower] = mass.T[self._lower]          # CRBA fills the upper triangle
        cor = pin.computeCoriolisMatrix(m, d, q, qd)
        grav = pin.computeGeneralizedGravity(m, d, q)
        tau = mass @ qr_dd + cor @ qr_d + grav
        if self.adapt_payload or theta[0] != 0.0:
            phi_p = self._payload_regressor(q, qd, qr_d, qr_dd)
        else:
            phi_p = np.zeros(self.n)
        tau += phi_p * theta[0] - theta[1:]
        h = np.abs(phi_p) * (self.theta_hi[0] - self.theta_lo[0]) + 2.0 * self.d_max + self.delta_bar + 1e-9 * self.effort_limit
        slope = self.ks2 * np.diag(mass)
        tau -= self.k2 * np.diag(mass) * z2 + h * np.tanh(slope * z2 / h)
        transmission(q, qd_d, self.T, self._x, self._xd, self._ratio)
        friction_bank(self.P, self._xd, self._fric)
        f_d = tau / self._ratio + self.fric_scale * self._fric
        return f_d, z1, z2, phi_p

    # -- one control step --------------------------------------------------------------------------
    def update(self, measurement: Measurement, reference=None, feedforward=None) -> np.ndarray:
        meas = measurement
        q, qd = np.asarray(meas.q, dtype=float), np.asarray(meas.qd, dtype=float)
        ref = self._reference(q, reference)
        q_d, qd_d, qdd_d, qddd_d = ref
        p_a, p_b = np.asarray(meas.p_a, dtype=float), np.asarray(meas.p_b, dtype=float)
        x = np.asarray(meas.length, dtype=float) - self.retracted
        xd = np.asarray(meas.velocity, dtype=float)
        hyd = self._hyd
        thrust_model(self.P, self.fluid_array, x, xd, p_a, p_b, hyd)
        force, w_a, w_b, f0, k_h = hyd[:, 0].copy(), hyd[:, 1].copy(), hyd[:, 2].copy(), hyd[:, 3].copy(), hyd[:, 4].copy()

        theta = self.theta
        f_d, z1, z2, phi_p = self._desired_thrust(q, qd, q_d, qd_d, qdd_d, theta)
        ratio = self._ratio.copy()                      # at q (q̇_d only moved the friction velocity)
        transmission(q, qd, self.T, self._x, self._xd, ratio)
        # adaptation rate (box projection applied at the Euler step below)
        theta_rate = np.zeros_like(theta)
        if self.adapt_payload:
            theta_rate[0] = -self.gains["gamma_payload"] * phi_p @ z2
        theta_rate[1:] = self.gamma_d * z2
        # acceleration along which F_d is differentiated
        if self.gains["model_acceleration"] > 0.5:
            friction_bank(self.P, xd, self._fric)
            tau_meas = ratio * (force - self._fric) + theta[1:]
            qdd_hat = pin.aba(self.pin_model, self.pin_data, q, qd, tau_meas)
        else:
            qdd_hat = qdd_d - self.k1 * (qd - qd_d)        # q̈_r
        # Ḟ_dc: directional forward difference of F_d (module docstring, step 2)
        h = self.gains["fd_step"]
        f_d_h = self._desired_thrust(q + h * qd, qd + h * qdd_hat, q_d + h * qd_d, qd_d + h * qdd_d,
                                     qdd_d + h * qddd_d, theta + h * theta_rate)[0]
        fdot_c = (f_d_h - f_d) / h
        z3 = force - f_d
        u_q = fdot_c - f0 - (self.k3 + self.ks3) * z3 - k_h * ratio * z2
        flow_to_opening(self.P, self.fluid_array, u_q, p_a, p_b, self.p_supply, w_a, w_b,
                        self._u, self._ach, self._sat)
        self.theta = np.clip(theta + self.dt * theta_rate, self.theta_lo, self.theta_hi)
        self.z1, self.z2, self.z3 = z1, z2, z3
        self.thrust, self.thrust_desired = force, f_d
        self.flow_command, self.flow_achieved = u_q, self._ach.copy()
        self.weights = (w_a, w_b)
        self.opening, self.saturated = self._u.copy(), self._sat.copy()
        return self.saturate(self._u * self.limit)

    def _reference(self, q, reference):
        if reference is None:
            if self._hold is None:
                self._hold = q.copy()
            z = np.zeros(self.n)
            return self._hold, z, z, z
        self._hold = None
        ref = np.asarray(reference, dtype=float)
        if ref.ndim != 2 or ref.shape[1] != self.n or ref.shape[0] < 3:
            raise ValueError(f"reference needs rows q_d, q̇_d, q̈_d[, q⃛_d] × {self.n}, got shape {ref.shape}")
        jerk = ref[3] if ref.shape[0] >= 4 else np.zeros(self.n)
        return ref[0], ref[1], ref[2], jerk
