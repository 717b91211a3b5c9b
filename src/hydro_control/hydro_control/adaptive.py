"""Adaptive computed-force control (thesis ch. 6, which the thesis did not implement), no rclpy.

Computed-force control (:mod:`hydro_control.computed_force`, eq. 2.59–2.63) in cylinder-length
space, the actuator force feedforward extended by a friction model linear in unknown parameters,
adapted on line:

    ẋ_i^d = ẋ_d,i − K_p·E_i,   E_i = x_i − x_d,i                               (2.61)
    F_L,i = F_ff,i + Y(v_i)·θ̂_i          F_ff: rigid body (the ``feedforward`` F_ff row)
    u_i   = valve⁻¹(ẋ_i^d, F_L,i)                                              (2.60 / 2.59)

Valve model (``valve_model``): 1 (default) — the steady state of the plant's own orifice law
(records model.hyd.params: areas, edge gains k_pa…k_bt; supply, tank, atmospheric pressure) for a
critically lapped valve with turbulent edges, solved for the spool:

    extending  F = F_ext − (v/u)²·C_ext   →  u = v·√(C_ext/(F_ext − F))
    retracting F = F_ret + (v/u)²·C_ret   →  u = v·√(C_ret/(F − F_ret))

(F_ext = (p_s − p_atm)A_A − (p_t − p_atm)A_B the stall push, F_ret the stall pull, C = A_A³/k_A² +
A_B³/k_B² of the two metering edges in use); 0 — the thesis' linearisation u = k1·v + k2·F (2.59).
Why the exact form is the default: on this plant's critically lapped valves a load does not shift
the velocity additively (at v = 0 any load is held at u ≈ 0, calibration.py), so 2.59's k2·F_ff
alone gives a constant ≈ 0.4 mm lead on every leg on the experiment's trajectory that has nothing to
do with friction, and an adaptation driven by it winds the friction estimates into their lower
bound (observed). With the orifice form the error that is left is the friction's.

Friction regressor (one row per cylinder; the plant's Coulomb + Stribeck + viscous law of
:func:`hydro_sim.actuator.friction_force`, equal to the steady-state LuGre force of thesis
eq. 6.1–6.3, σ0·z_ss = g(v)·sgn v, g(v) = F_c + (F_s − F_c)·e^(−(v/v_s)²), with σ2 = F_v):

    Y(v) = [ tanh(v/v_t),  v,  e^(−(v/v_s)²)·tanh(v/v_t) ]          θ_i = [F_c, F_v, F_s − F_c]

v_t (``v_tanh``) regularises sgn, v_s (``v_stribeck``) is the Stribeck velocity: known shape
constants (the part nonlinear in the parameters); the three amplitudes are the unknowns. v is the
*desired* piston velocity ẋ_d by default (Sadegh–Horowitz desired compensation: noise-free, known
ahead, not driven by the tracking error); ``measured_velocity: 1`` uses the measured ẋ.

Adaptation law (thesis ch. 6, θ̂̇ = −Γ·Yᵀ·E, with the valve's sensitivity):

    θ̂̇_i = −Γ·b_i·Y_iᵀ·E_i,      b_i = −∂v/∂F ≥ 0 at the commanded spool

(orifice: b = |v|/(2·stall margin); linear: b = k2/k1). Why this E and this sign: neglecting the
spool and oil-compliance dynamics the valve realises v = ẋ^d − b·(F_true − F_L) to first order, with
F_true − F_L = −Y·θ̃ (θ̃ = θ̂ − θ), so

    Ė = v − ẋ_d = −K_p·E + b·Y·θ̃.

The loop is first order in cylinder space, so the tracking error is itself the sliding variable
(s = E; an s = Ė + λE would need an acceleration level the velocity-controlled valve does not
have). With V = ½E² + ½θ̃ᵀΓ⁻¹θ̃ (Γ diagonal, positive):

    V̇ = −K_p·E² + θ̃ᵀ·(b·YᵀE + Γ⁻¹θ̂̇) = −K_p·E²  ≤ 0,

so E → 0 and θ̂ stays bounded; θ̃ → 0 if b·Y is persistently exciting (a velocity that changes sign
with varying amplitude separates tanh(v/v_t), v and the Stribeck bump). Sign check: a leg extending
(Y₁ > 0) that lags (x < x_d, E < 0) meets more friction than assumed → θ̂ grows.

Projection: each component is kept in [θ_min, θ_max] (gains ``*_min``/``*_max``). With a diagonal
Γ, the Euler step followed by clipping is the discrete projection in the Γ⁻¹ metric, which does not
increase the θ̃ part of V when the true θ is inside the box, so the estimates stay bounded whatever
Γ and the initial guess. Adaptation is frozen on a leg whose valve saturates
(``freeze_on_saturation``: there the error says nothing about friction) and inside an optional dead
zone |E| ≤ ``deadzone`` (robustness to unmodelled dynamics).

The steady orifice inversion ignores the spool lag, the laminar region of the orifice law and the
oil compliance, so θ̂ converges to the friction *as the loop sees it*: on experiment ``adaptive``
F_v to ≤ 5 %, F_c 12–22 % high after 10 s (tests/test_adaptive.py).

Gains (SI; scalar or one per actuator): Kp (1/s); k1, k2 only for valve_model 0 (``calibrate``
allowed); ``gamma_coulomb``, ``gamma_viscous``, ``gamma_stribeck`` (θ̂̇ = Γ·b·Y·E with b in
m/(s·N), E in m; gamma_stribeck 0: not adapted); ``coulomb0``, ``viscous0``, ``stribeck0`` (initial
θ̂); ``coulomb_min``/``_max``, ``viscous_min``/``_max``, ``stribeck_min``/``_max``; ``v_tanh``,
``v_stribeck`` (m/s); ``force_margin`` (N, least distance kept from a stall force);
``measured_velocity``, ``freeze_on_saturation``, ``valve_model`` (0/1); ``deadzone`` (m).
"""
from __future__ import annotations

import numpy as np

from .base import Gain, GainError, Measurement
from .computed_force import ComputedForceControl

PARAMETERS = ("coulomb", "viscous", "stribeck")


def friction_regressor(v, v_tanh, v_stribeck) -> np.ndarray:
    """Y(v): (n, 3) rows [tanh(v/v_t), v, e^(−(v/v_s)²)·tanh(v/v_t)] per cylinder."""
    v = np.asarray(v, dtype=float)
    sgn = np.tanh(v / v_tanh)
    return np.stack([sgn, v, np.exp(-(v / v_stribeck) ** 2) * sgn], axis=-1)


def plant_friction_parameters(model) -> np.ndarray:
    """The plant's own friction as θ = [F_c, F_v, F_s − F_c] per actuator (n, 3) — for comparison in
    experiments and tests only; the controller never reads it."""
    p = model.hyd.params
    viscous = np.where(p.lugre > 0, p.sigma2, p.viscous)
    return np.stack([p.coulomb, viscous, p.static - p.coulomb], axis=-1).astype(float)


class AdaptiveComputedForce(ComputedForceControl):
    """u = valve⁻¹(ẋ_p^d, F_ff + Y(ẋ_d)·θ̂), θ̂̇ = −Γ·b·Yᵀ·(x − x_d) with projection onto bounds."""

    GAINS = dict(
        ComputedForceControl.GAINS,
        valve_model=Gain(1.0, 0.0, 1.0, "—", "1: the plant's steady orifice law (k1, k2 unused); 0: u = k1·v + k2·F"),
        gamma_coulomb=Gain(2.0e9, 0.0, 1e15, "N²·s/m²", "adaptation gain Γ of the Coulomb level F_c"),
        gamma_viscous=Gain(5.0e11, 0.0, 1e17, "N²·s/m⁴", "adaptation gain Γ of the viscous coefficient F_v"),
        gamma_stribeck=Gain(0.0, 0.0, 1e15, "N²·s/m²", "adaptation gain Γ of the Stribeck amplitude (0: not adapted)"),
        coulomb0=Gain(0.0, -1e4, 1e4, "N", "initial estimate of F_c"),
        viscous0=Gain(0.0, -1e6, 1e6, "N·s/m", "initial estimate of F_v"),
        stribeck0=Gain(0.0, -1e4, 1e4, "N", "initial estimate of F_s − F_c"),
        coulomb_min=Gain(0.0, -1e4, 1e4, "N", "projection: lower bound of F_c"),
        coulomb_max=Gain(500.0, -1e4, 1e4, "N", "projection: upper bound of F_c"),
        viscous_min=Gain(0.0, -1e6, 1e6, "N·s/m", "projection: lower bound of F_v"),
        viscous_max=Gain(1.0e4, -1e6, 1e6, "N·s/m", "projection: upper bound of F_v"),
        stribeck_min=Gain(0.0, -1e4, 1e4, "N", "projection: lower bound of F_s − F_c"),
        stribeck_max=Gain(300.0, -1e4, 1e4, "N", "projection: upper bound of F_s − F_c"),
        v_tanh=Gain(1.0e-3, 1e-6, 1.0, "m/s", "v_t of the regressor's tanh(v/v_t)"),
        v_stribeck=Gain(0.01, 1e-5, 10.0, "m/s", "Stribeck velocity v_s of the regressor"),
        measured_velocity=Gain(0.0, 0.0, 1.0, "—", "1: the regressor on the measured velocity, 0: on ẋ_d"),
        freeze_on_saturation=Gain(1.0, 0.0, 1.0, "—", "1: no adaptation on a leg whose valve saturates"),
        deadzone=Gain(0.0, 0.0, 0.1, "m", "no adaptation while |E| ≤ deadzone"),
        force_margin=Gain(20.0, 1e-3, 1e4, "N", "least distance kept from the valve's stall force"),
    )

    def __init__(self, model, gains: dict | None = None, dt: float = 1e-3):
        a, fluid = model.hyd.params, model.hyd.fluid
        p_s, p_t, p_atm = float(model.hyd.supply.pressure), float(fluid.tank_pressure), float(fluid.atmospheric_pressure)
        area_a, area_b = np.asarray(a.area_a, float), np.asarray(a.area_b, float)
        # steady-state orifice law of the plant's valve (critically lapped, turbulent edges):
        # extend  F = F_ext − (v/u)²·C_ext,  retract  F = F_ret + (v/u)²·C_ret   (u normalised)
        self._f_ext = (p_s - p_atm) * area_a - (p_t - p_atm) * area_b
        self._f_ret = (p_t - p_atm) * area_a - (p_s - p_atm) * area_b
        self._c_ext = area_a ** 3 / np.asarray(a.k_pa, float) ** 2 + area_b ** 3 / np.asarray(a.k_bt, float) ** 2
        self._c_ret = area_a ** 3 / np.asarray(a.k_at, float) ** 2 + area_b ** 3 / np.asarray(a.k_pb, float) ** 2
        super().__init__(model, gains, dt)

    def set_gains(self, gains: dict) -> None:
        old = self.gains
        super().set_gains(gains)
        try:
            lo, hi = self._bounds()
            if np.any(lo > hi):
                bad = [PARAMETERS[j] for j in range(3) if np.any(lo[:, j] > hi[:, j])][0]
                raise GainError(f"gains.{bad}_min: above {bad}_max")
            for key in ("measured_velocity", "freeze_on_saturation", "valve_model"):
                if np.any((np.asarray(self.gains[key]) != 0) & (np.asarray(self.gains[key]) != 1)):
                    raise GainError(f"gains.{key}: must be 0 or 1, got {np.asarray(self.gains[key]).tolist()}")
            if (self.gains["valve_model"] == 0 and np.any(np.asarray(self.gains["k2"]) <= 0)
                    and np.any(self._gamma() > 0)):
                raise GainError("gains.k2: must be > 0 for the adaptation with valve_model 0 "
                                "(b = k2/k1 is the law's sign)")
        except GainError:
            self.gains = old
            raise
        if hasattr(self, "theta"):                          # run-time change: keep θ̂ inside the new box
            self.theta = np.clip(self.theta, lo, hi)

    def _per(self, key) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.gains[key], dtype=float), (self.n,)).copy()

    def _bounds(self):
        lo = np.stack([self._per(f"{p}_min") for p in PARAMETERS], axis=-1)
        hi = np.stack([self._per(f"{p}_max") for p in PARAMETERS], axis=-1)
        return lo, hi

    def _gamma(self) -> np.ndarray:
        return np.stack([self._per(f"gamma_{p}") for p in PARAMETERS], axis=-1)

    def reset(self) -> None:
        super().reset()
        lo, hi = self._bounds()
        theta0 = np.stack([self._per(f"{p}0") for p in PARAMETERS], axis=-1)
        self.theta = np.clip(theta0, lo, hi)                # θ̂ (n, 3): [F_c, F_v, F_s − F_c] per leg
        self._Y = np.zeros((self.n, 3))
        self._E = np.zeros(self.n)
        self._b = np.zeros(self.n)

    def start(self, measurement, last_command, reference=None, feedforward=None, previous=None) -> None:
        """At a controller switch: θ̂ taken over from an adaptive ``previous`` (clipped to this box),
        else the initial θ̂ (coulomb0, …): friction estimates are learnt over a run, not measured."""
        super().start(measurement, last_command, reference, feedforward, previous)
        if isinstance(previous, AdaptiveComputedForce) and previous.n == self.n:
            lo, hi = self._bounds()
            self.theta = np.clip(previous.theta, lo, hi)

    def friction_estimate(self, v) -> np.ndarray:
        """Y(v)·θ̂ per cylinder (N)."""
        Y = friction_regressor(v, self._per("v_tanh"), self._per("v_stribeck"))
        return np.einsum("ij,ij->i", Y, self.theta)

    def valve_inverse(self, v, force):
        """(volts, b): the valve volts that move the piston at v against the load ``force`` in the
        steady state, and b = −∂v/∂F ≥ 0 at those volts (the sensitivity the law is scaled by).

        valve_model 1: the plant's orifice law (records model.hyd.params): extending,
        u = v·√(C_ext/(F_ext − F)), b = v/(2(F_ext − F)); retracting, u = v·√(C_ret/(F − F_ret)),
        b = |v|/(2(F − F_ret)); the force margins are kept ≥ ``force_margin`` (beyond the stall
        force the valve saturates). valve_model 0: the thesis' linearisation 2.59, u = k1·v + k2·F,
        b = k2/k1."""
        if self.gains["valve_model"] == 0:
            k1, k2 = self._per("k1"), self._per("k2")
            return k1 * v + k2 * force, k2 / k1
        margin = np.maximum(np.where(v >= 0, self._f_ext - force, force - self._f_ret), self._per("force_margin"))
        c = np.where(v >= 0, self._c_ext, self._c_ret)
        u = v * np.sqrt(c / margin)
        return u * self.limit, np.abs(v) / (2.0 * margin)

    def command(self, m: Measurement, reference, feedforward) -> np.ndarray:
        if reference is None:
            l_d, ld_d = np.array(m.length, dtype=float), np.zeros(self.n)
        else:
            l_d, ld_d = self.desired(reference)
        v_cmd = self.velocity_command(m, l_d, ld_d)                 # ẋ_p^d = ẋ_d − K_p·E (2.61)
        v = np.asarray(m.velocity, dtype=float) if self.gains["measured_velocity"] else ld_d
        self._Y = friction_regressor(v, self._per("v_tanh"), self._per("v_stribeck"))
        self._E = np.asarray(m.length, dtype=float) - l_d          # E = x − x_d
        k2 = self.gains["k2"]
        self.gains["k2"] = 1.0
        try:
            f_ff = ComputedForceControl.force_term(self, feedforward)  # the F_ff row (validated)
        finally:
            self.gains["k2"] = k2
        self.force = f_ff + np.einsum("ij,ij->i", self._Y, self.theta)
        u, self._b = self.valve_inverse(v_cmd, self.force)
        return u

    def after_saturation(self, unsaturated, saturated) -> None:
        """The adaptation step θ̂ ← Proj(θ̂ − dt·Γ·b·Yᵀ·E), after the command used the current θ̂."""
        E = self._E * self._b
        dz = self._per("deadzone")
        E[np.abs(self._E) <= dz] = 0.0
        if self.gains["freeze_on_saturation"]:
            E[np.abs(np.asarray(unsaturated)) >= self.limit] = 0.0
        lo, hi = self._bounds()
        self.theta = np.clip(self.theta - self.dt * self._gamma() * self._Y * E[:, None], lo, hi)
