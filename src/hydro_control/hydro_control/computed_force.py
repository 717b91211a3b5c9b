"""Velocity control and computed-force control in cylinder-length space (thesis eq. 2.53–2.63), no rclpy.

The thesis' valve–cylinder model (Merritt, eq. 2.53–2.57, the chamber compressibility neglected)
gives the piston velocity from the spool and the load, ẋ_p = (K_v/A_p)·x_v − (C_l + K_p)/A_p²·F_L,
and with x_v = k_iv·u_v (2.58) the valve voltage that produces a velocity under a load:

    u_v = k1·ẋ_p + k2·F_L                                        (2.59)

Computed-force control (2.60–2.63) feeds the velocity loop with the modified desired velocity

    ẋ_p^d = ẋ_p,d + K_p·(x_p,d − x_p,a)                         (2.61)
    u_v   = k1·ẋ_p^d + k2·F_L                                     (2.60, 2.63: u_2 = k1·ẋ_p^d, u_1 = k2·F_L)

so that, where the model holds, ė + K_p·e = 0 (2.62). F_L is the actuator force the inverse
dynamics asks for along the reference (Platform3.inverse_dynamics(q_d, q̇_d, q̈_d), thesis eq. 4.3),
delivered as the F_ff row of the ``feedforward`` input. The baseline *velocity control* is the same
law without the force term (u_v = k1·ẋ_p^d).

Everything is in cylinder-length space: the desired lengths and rates come from the plant model's
own transmission (``model.actuator_lengths(q_d, q̇_d)``: the leg kinematics of the platform), the
actual ones from ``Measurement.length`` / ``velocity``. Gains (SI):

* ``k1`` — V per m/s (the thesis' V/(mm/s) × 1000), one per actuator or one for all;
* ``k2`` — V per N;
* ``Kp`` — 1/s (thesis: 20).

k1 and k2 are identified by :mod:`hydro_control.calibration` on the controller's nominal model
(the gains file may say ``calibrate``: hydro_control.registry.load_gains resolves it), or on the
machine (``hydro calibrate``), never copied from the thesis.
"""
from __future__ import annotations

import numpy as np

from hydro_dynamics.feedforward import PlatformFeedforward as SharedFeedforward

from .base import Controller, Gain, Measurement


class VelocityControl(Controller):
    """Baseline velocity control: u = k1·ẋ_p^d, ẋ_p^d = ẋ_p,d + K_p·(x_p,d − x_p,a) per cylinder."""

    uses_joint_states = False            # cylinder-length space: lengths and velocities only

    GAINS = {
        "k1": Gain(50.0, 1e-3, 1e4, "V/(m/s)", "valve volts per piston velocity (u = k1·ẋ_p^d); 'calibrate': "
                   "identified on the controller's model (the default 50 is a placeholder)", calibrate=True),
        "Kp": Gain(20.0, 0.0, 1e3, "1/s", "position gain of ẋ_p^d = ẋ_d + Kp·(x_d − x) (thesis §4.2: 20)"),
    }

    def reset(self) -> None:
        self.last_error = np.zeros(self.n)

    def desired(self, reference):
        """(l_d, l̇_d): desired cylinder lengths and rates through the model's transmission."""
        length, rate = self.model.actuator_lengths(reference[0], reference[1])
        return np.array(length, dtype=float), np.array(rate, dtype=float)

    def velocity_command(self, m: Measurement, l_d, ld_d) -> np.ndarray:
        """ẋ_p^d (eq. 2.61); subclasses (MCCPM) add to it."""
        e = l_d - m.length
        self.last_error = e
        return ld_d + self.gains["Kp"] * e

    def force_term(self, feedforward) -> np.ndarray | float:
        return 0.0

    def command(self, m: Measurement, reference, feedforward) -> np.ndarray:
        """Unsaturated valve volts."""
        if reference is None:                       # hold the measured lengths
            l_d, ld_d = np.array(m.length, dtype=float), np.zeros(self.n)
        else:
            l_d, ld_d = self.desired(reference)
        v = self.velocity_command(m, l_d, ld_d)
        return self.gains["k1"] * v + self.force_term(feedforward)

    def update(self, measurement: Measurement, reference=None, feedforward=None) -> np.ndarray:
        u = self.command(measurement, reference, feedforward)
        out = self.saturate(u)
        self.after_saturation(u, out)
        return out

    def after_saturation(self, unsaturated, saturated) -> None:
        """Hook for integrators (anti-windup); nothing to do here."""


class ComputedForceControl(VelocityControl):
    """Computed-force control: u = k1·ẋ_p^d + k2·F_L (eq. 2.60), F_L = the F_ff row of ``feedforward``."""

    GAINS = dict(VelocityControl.GAINS, k2=Gain(0.0, 0.0, 10.0, "V/N", "valve volts per load force (u += k2·F_L); "
                                                  "'calibrate': identified on the controller's model (thesis eq. 4.1)",
                                                  calibrate=True))
    needs_feedforward = True

    def force_term(self, feedforward):
        if feedforward is None:
            raise ValueError(f"{type(self).__name__} needs the feedforward rows (τ_ff, F_ff): "
                             "pass PlatformFeedforward(model) (in-process) or the feedforward topic")
        ff = np.asarray(feedforward, dtype=float)
        if ff.ndim != 2 or ff.shape[0] < 2 or ff.shape[1] != self.n:
            raise ValueError(f"feedforward must be rows (τ_ff, F_ff) × {self.n}, got shape {ff.shape}")
        return self.gains["k2"] * ff[1]


class PlatformFeedforward:
    """The ``feedforward`` rows for the platform, in-process — hydro_dynamics.feedforward's
    PlatformFeedforward (the node's) on the plant model's platform and payload: F_ff the leg forces,
    τ_ff = J⁻ᵀ·F_ff. Call it with the reference rows: → (2, 3)."""

    def __init__(self, model):
        self._shared = SharedFeedforward(model.platform, model.payload, compiled=getattr(model, "fast", True))

    def __call__(self, reference) -> np.ndarray:
        return self._shared.compute(reference)

