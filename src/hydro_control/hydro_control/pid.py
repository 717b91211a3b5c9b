"""PID position and force control of valve-controlled actuators (seed 002, HYDROïD), no rclpy.

One discrete PID per actuator, vectorised over the actuators, in two modes that share one output:

* **position** — e = x_d − x per actuator in *actuator space*: the reference rows q_d, q̇_d are mapped
  to cylinder lengths (motor angles) by the plant's own transmission (``model.actuator_lengths``) and
  compared with the measured ``length`` row, so one loop closes around each valve;
* **force** — e = F_d − F: the bench's force sensor (seed 002: the load spring, F = K·(x − x₀) with
  the bench's K and x₀, read off the model, computed from the measured position — the same number as
  ``ActuatorBench.measured_force()``), or, for serial arms and platforms, the actuator force from
  p_A, p_B through the shared actuator model (:func:`hydro_sim.actuator.actuator_force` with
  ``model.hyd.params[i]`` and ``model.hyd.fluid``).

Units of the gains (the seed's, see below): the error is taken in **mm** (cylinders; mrad for
motors) in position mode and in **N** (N·m for motors) in force mode; the output is in **V** of the
valve input (±15 V ≙ ±15 mA in our model, ``input_range`` 15). So K_p is V/mm (V/N), K_i V/(mm·s)
(V/(N·s)), K_d V·s/mm (V·s/N). Seed 002 prints its gains without units; this is the only reading in
which they make sense on its own Table I bench: in SI (V/m) K_p = 0.4 would command 8 mV for the
20 mm step and the piston would not move, while in V/mm the loop gain K_p·K_v (K_v ≈ 2 mm/(s·V) on
the bench) is 0.8 s⁻¹ for the simulation's position gains and 8.8 s⁻¹ for its force gains — a well-
damped loop below the valve's ω_n = 30 rad/s. A mA/mm reading is the same number (1 mA ≙ 1 V).
With the bench's K = 1000 N/m = 1 N/mm, one N of force error is one mm of position error, so in these
units the force loop and the position loop have the same plant.

The law, per actuator, sampled every ``dt``::

    P = K_p·e
    D_k = a·D_{k−1} − K_d·(1 − a)·(y_k − y_{k−1})/dt,  a = T_f/(T_f + dt)
        — the derivative of the *measurement* y (not of the error: a reference step gives no kick),
          through a first-order filter 1/(T_f s + 1) (backward Euler);
    v = P + I + D,  u = sat(v) at ±input_range
    I ← I + K_i·dt·e   unless v is beyond a limit and K_i·e would push it further out
        — anti-windup by **conditional integration** (clamping): the integrator stops while the valve
          saturates in the direction the error drives it, and integrates again as soon as the error
          pulls the output back. (Back-calculation, I ← I + (dt/T_t)(u − v), was tried first and
          dropped: with seed 002's force gains, T_i = K_p/K_i = 220 s, it drives I far negative
          during a saturated step — it cancels the P excess, not only the integrator's — and the
          tiny K_i then needs minutes to unwind it: a 0.5 N steady offset after a 20 N step.)

The integrator I is stored in volts (not as ∫e): a change of K_i keeps the output continuous, and I
is the valve bias the loop has learnt (leakage, load), the same in either mode. A **bumpless mode
switch** (:meth:`PIDController.switch_mode`) keeps I and adds a transfer term
B = u_prev − (P_new + I + D_new) that decays as exp(−t/T_b) (``transfer_time`` T_b): the first
output after the switch equals the last one before it, and the new loop takes over within a few T_b.
(Absorbing B into I, the textbook manual → auto transfer, deadlocks here: seed 002's force loop has
K_i = 0.02 V/(N·s), so a 10 N demand step at the switch, P = 44 V, is cancelled by I = −44 V, the
output stays put and the integrator needs ≈ 200 s to unwind it.) The measurement filters of both
modes run every step, so the new mode's derivative term is already settled at the switch.

Both :class:`PIDPosition` and :class:`PIDForce` carry both gain sets (``position_*`` and ``force_*``,
one GAINS table); they differ in the mode they start in.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from hydro_sim.actuator import MOTOR, actuator_force

from .base import Controller, Gain, Measurement

MODES = ("position", "force")
# error scaling of the gain units: m → mm (rad → mrad) in position mode, N in force mode
POSITION_SCALE = 1e3
FORCE_SCALE = 1.0


@njit(cache=True)
def actuator_forces(P, p_a, p_b, fluid, out):
    """out[i] = actuator_force(P[i], p_a[i], p_b[i], fluid) — the shared actuator model's force of
    every actuator in one compiled call (P, fluid: HydraulicSystem.P, .fluid_array[0])."""
    for i in range(P.shape[0]):
        out[i] = actuator_force(P[i], p_a[i], p_b[i], fluid)
    return out


class PIDController(Controller):
    """PID position/force control of every actuator, with output saturation, conditional-
    integration anti-windup, a filtered derivative on the measurement and a bumpless mode switch.

    ``target`` (force mode): the force demand per actuator — a number, an array (one per actuator),
    or a callable ``target(t) -> array``; when it is None the ``feedforward`` row F_ff (actuator
    forces, docs/topics.md) is the demand. ``force_source``: ``"sensor"`` (the bench's spring force
    sensor; the default on an ActuatorBench) or ``"pressure"`` (A_A·p_A − A_B·p_B from the measured
    pressures; the default elsewhere). ``anti_windup=False`` integrates through saturation (for
    comparison only)."""

    GAINS = {   # units in the module docstring (mm and mrad of motors, N and N·m of motors)
        "position_kp": Gain(0.4, 0.0, 1e3, "V/mm", "position mode: proportional"),
        "position_ki": Gain(0.08, 0.0, 1e4, "V/(mm·s)", "position mode: integral"),
        "position_kd": Gain(1.0, 0.0, 1e2, "V·s/mm", "position mode: derivative (of the measurement, filtered)"),
        "force_kp": Gain(4.4, 0.0, 1e3, "V/N", "force mode: proportional"),
        "force_ki": Gain(0.02, 0.0, 1e4, "V/(N·s)", "force mode: integral"),
        "force_kd": Gain(0.0, 0.0, 1e2, "V·s/N", "force mode: derivative (of the measurement, filtered)"),
        "derivative_filter": Gain(0.01, 1e-4, 1.0, "s", "T_f of the derivative's first-order filter"),
        "transfer_time": Gain(0.05, 0.0, 10.0, "s", "T_b: decay of the bumpless mode-switch term"),
    }
    initial_mode = "position"

    def __init__(self, model, gains: dict | None = None, dt: float = 1e-3, *, mode: str | None = None,
                 target=None, force_source: str | None = None, anti_windup: bool = True):
        self.mode = mode or self.initial_mode
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        self.target = target
        self.anti_windup = bool(anti_windup)
        params = model.hyd.params
        self._motor = np.asarray(params.kind) == MOTOR
        bench = hasattr(model, "spring") and hasattr(model, "spring_zero")      # a bench model: K, x₀
        self.force_source = force_source or ("sensor" if bench else "pressure")
        if self.force_source not in ("sensor", "pressure"):
            raise ValueError(f"force_source must be 'sensor' or 'pressure', got {self.force_source!r}")
        if self.force_source == "sensor" and not bench:
            raise ValueError("force_source 'sensor' needs a bench with a load spring (ActuatorBench)")
        self._P, self._fluid = model.hyd.P, model.hyd.fluid_array[0]
        super().__init__(model, gains, dt)

    # -- state ------------------------------------------------------------------------------
    def reset(self) -> None:
        n = self.n
        self.integral = np.zeros(n)           # I, volts
        self.transfer = np.zeros(n)           # B, volts (bumpless switch term)
        self.d_term = {m: np.zeros(n) for m in MODES}
        self._last_y = {m: None for m in MODES}
        self.last_output = np.zeros(n)        # u of the last step (saturated)
        self.last_unsaturated = np.zeros(n)
        self._hold = None                     # position held when no reference is given
        self._pending_switch = None
        self._take_over = False               # start(): the next update's output is last_output

    def start(self, measurement: Measurement, last_command, reference=None, feedforward=None, previous=None) -> None:
        """Bumpless take-over at a controller switch, as the mode switch: the first output equals
        ``last_command`` through the transfer term B (decaying over ``transfer_time``); I is the
        valve bias ``previous`` learnt if it is a PID (volts, the same in either mode), else 0; each
        mode's derivative filter starts at its steady state for the measured actuator rate (the
        position mode's; the force rate is not measured: 0), so D does not kick."""
        self.reset()
        if isinstance(previous, PIDController) and previous.n == self.n:
            self.integral = previous.integral.copy()
        rate = {"position": POSITION_SCALE * np.nan_to_num(np.asarray(measurement.velocity, dtype=float)),
                "force": np.zeros(self.n)}
        for mode in MODES:
            kd = self._mode_gains[mode][2]
            if mode == self.mode or kd.any():
                y = self.measured_position(measurement) if mode == "position" else self.measured_force(measurement)
                self._last_y[mode] = y - rate[mode] * self.dt
                self.d_term[mode] = -kd * rate[mode]
        self.last_output = self.saturate(last_command)
        self._take_over = True

    # -- the two measurements ------------------------------------------------------------------
    def measured_position(self, m: Measurement) -> np.ndarray:
        """Actuator position in gain units: cylinder length in mm (motor angle in mrad)."""
        return POSITION_SCALE * np.asarray(m.length, dtype=float)

    def measured_force(self, m: Measurement) -> np.ndarray:
        """Actuator force in gain units (N, N·m): the bench's spring sensor or the pressure force."""
        if self.force_source == "sensor":
            model = self.model
            return FORCE_SCALE * model.spring * (np.asarray(m.q, dtype=float) - model.spring_zero)
        out = actuator_forces(self._P, np.asarray(m.p_a, dtype=float), np.asarray(m.p_b, dtype=float),
                              self._fluid, np.empty(self.n))
        return FORCE_SCALE * out

    def desired_position(self, m: Measurement, reference) -> np.ndarray:
        if reference is None:
            if self._hold is None:
                self._hold = self.measured_position(m)
            return self._hold
        ref = np.asarray(reference, dtype=float)
        length, _ = self.model.actuator_lengths(ref[0], ref[1])
        return POSITION_SCALE * length

    def desired_force(self, m: Measurement, feedforward) -> np.ndarray:
        target = self.target
        if callable(target):
            target = target(m.t)
        if target is None:
            if feedforward is None:
                raise ValueError("force mode needs a target (switch_mode('force', target)) or the "
                                 "feedforward row F_ff")
            target = np.asarray(feedforward, dtype=float)[1]
        return FORCE_SCALE * np.broadcast_to(np.asarray(target, dtype=float), (self.n,))

    # -- gains of a mode -------------------------------------------------------------------------
    def set_gains(self, gains: dict) -> None:
        super().set_gains(gains)
        self._mode_gains = {mode: tuple(np.broadcast_to(np.asarray(self.gains[f"{mode}_{k}"], dtype=float),
                                                        (self.n,)).copy() for k in ("kp", "ki", "kd"))
                            for mode in MODES}

    def mode_gains(self, mode: str):
        """(K_p, K_i, K_d) of a mode, one value per actuator."""
        return self._mode_gains[mode]

    # -- mode switch ---------------------------------------------------------------------------
    def switch_mode(self, mode: str, target=None) -> None:
        """Switch to ``mode`` ('position' or 'force') at the next update, bumplessly: that update's
        output equals the last one (a transfer term that decays over ``transfer_time``). In force
        mode ``target`` is the force demand (number, array or callable of t; None keeps the current
        one or falls back to the feedforward row); in position mode the reference rows are used
        (None: the measured position is held)."""
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if mode == "force" and target is not None:
            self.target = target
        if mode != self.mode:
            self._pending_switch = mode
            if mode == "position":
                self._hold = None

    # -- the step ------------------------------------------------------------------------------
    def _filtered_derivative(self, mode, y, kd):
        last = self._last_y[mode]
        self._last_y[mode] = y.copy()
        if last is None:
            return self.d_term[mode]
        tf = float(self.gains["derivative_filter"])
        a = tf / (tf + self.dt)
        self.d_term[mode] = a * self.d_term[mode] - kd * (1.0 - a) * (y - last) / self.dt
        return self.d_term[mode]

    def update(self, measurement: Measurement, reference=None, feedforward=None) -> np.ndarray:
        m = measurement
        # both measurement filters run (the inactive mode's only if it has a K_d), so a switch finds
        # the new mode's derivative term settled
        y = {"position": None, "force": None}
        d = {}
        for mode in MODES:
            kd = self._mode_gains[mode][2]
            if mode == self.mode or mode == self._pending_switch or kd.any():
                y[mode] = self.measured_position(m) if mode == "position" else self.measured_force(m)
                d[mode] = self._filtered_derivative(mode, y[mode], kd)
            else:
                self._last_y[mode] = None
                self.d_term[mode][:] = 0.0
        y_pos, y_force = y["position"], y["force"]
        switched = self._pending_switch is not None
        if switched:
            self.mode, self._pending_switch = self._pending_switch, None
        mode = self.mode
        kp, ki, _ = self.mode_gains(mode)
        e = self._error(mode, m, y_pos, y_force, reference, feedforward)
        if switched or self._take_over:     # bumpless: the new mode's (law's) first output is the last output
            self.transfer = self.last_output - (kp * e + self.integral + d[mode])
            self._take_over = False
        elif self.transfer.any():
            tb = float(self.gains["transfer_time"])
            self.transfer = self.transfer * (math.exp(-self.dt / tb) if tb > 0 else 0.0)
            self.transfer[np.abs(self.transfer) < 1e-12] = 0.0
        v = kp * e + self.integral + d[mode] + self.transfer
        u = self.saturate(v)
        grow = ki * self.dt * e
        if self.anti_windup:        # conditional integration: frozen while pushing into a limit
            grow = np.where(((v > self.limit) & (grow > 0)) | ((v < -self.limit) & (grow < 0)), 0.0, grow)
        self.integral = self.integral + grow
        self.last_output, self.last_unsaturated = u, v
        self.error = e
        return u

    def _error(self, mode, m, y_pos, y_force, reference, feedforward):
        if mode == "position":
            return self.desired_position(m, reference) - y_pos
        return self.desired_force(m, feedforward) - y_force


class PIDPosition(PIDController):
    """PID position control (starts in position mode); seed 002's simulation gains by default."""
    initial_mode = "position"


class PIDForce(PIDController):
    """PID force control (starts in force mode); seed 002's simulation gains by default."""
    initial_mode = "force"

