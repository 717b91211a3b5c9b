"""MCCPM — multi-axis cross-coupled pre-compensation (thesis ch. 3, eq. 3.1–3.9), no rclpy.

In cylinder-length ("link") space, P = the three leg lengths:

    E   = P_d − P_a                                        (3.1)  tracking error vector
    V̂   = (Ṗ_a + Ṗ_d) / ‖Ṗ_a + Ṗ_d‖                       (3.3)  path direction (mean of the two velocities)
    E_r = E − (E·V̂)·V̂ = −(E × V̂) × V̂                      (3.4–3.5) contour error: E without its along-path part
    V   = V_a + K_v·E_r + K_iv·∫E_r dt                     (3.8–3.9) compensated cylinder velocity command

V_a is the velocity command of the controller MCCPM is combined with — ẋ_p^d of eq. 2.61 for
velocity control and for computed-force control (Fig. 2.10 adds the compensation to it); the valve
voltage is then k1·V (+ k2·F_L). Where ‖Ṗ_a + Ṗ_d‖ is below ``v_min`` (standing still, or the path
reverses) the direction is undefined and the whole error is taken as contour error (E_r = E).

Anti-windup on ∫E_r: (1) conditional integration — an actuator whose valve command is saturated
does not integrate contour error that would drive it further into saturation; (2) the integral's
contribution K_iv·∫E_r is clamped to ±``v_int_max`` (m/s) per cylinder.

Gains: ``Kv`` (1/s), ``Kiv`` (1/s²), ``v_int_max`` (m/s), ``v_min`` (m/s), besides those of the
controller it is combined with.
"""
from __future__ import annotations

import numpy as np

from .base import Gain, Measurement
from .computed_force import ComputedForceControl, VelocityControl

MCCPM_GAINS = {
    "Kv": Gain(10.0, 0.0, 1e3, "1/s", "gain on the contour error E_r (adds to Kp across the path)"),
    "Kiv": Gain(20.0, 0.0, 1e5, "1/s²", "gain on the integral of the contour error"),
    "v_int_max": Gain(0.02, 0.0, 1.0, "m/s", "anti-windup clamp of Kiv·∫E_r dt per cylinder"),
    "v_min": Gain(1e-4, 1e-9, 1.0, "m/s", "below ‖Ṗ_a + Ṗ_d‖ the path direction is undefined: E_r = E"),
}


def contour_error(e, v_actual, v_desired, v_min=1e-4):
    """E_r of eq. 3.4 (E = P_d − P_a, velocities Ṗ_a and Ṗ_d in link space)."""
    s = np.asarray(v_actual, dtype=float) + np.asarray(v_desired, dtype=float)
    norm = float(np.sqrt(s @ s))
    e = np.asarray(e, dtype=float)
    if norm < v_min:
        return e.copy()
    v_hat = s / norm
    return e - (e @ v_hat) * v_hat


class MCCPM:
    """Mixin: adds K_v·E_r + K_iv·∫E_r to the base controller's velocity command (GAINS: its own
    gains, the ``mccpm`` family of config/controllers/mccpm.yaml)."""

    GAINS = MCCPM_GAINS

    def reset(self) -> None:
        super().reset()
        self.integral = np.zeros(self.n)
        self.last_contour = np.zeros(self.n)
        self._v_int = np.zeros(self.n)

    def start(self, measurement, last_command, reference=None, feedforward=None, previous=None) -> None:
        """At a controller switch: ∫E_r taken over from an MCCPM ``previous`` (the same legs), else 0
        — the integral of a law that had run all along is not in one measurement; its term differs
        from it by at most k1·v_int_max per cylinder (the anti-windup clamp)."""
        super().start(measurement, last_command, reference, feedforward, previous)
        if isinstance(previous, MCCPM) and previous.n == self.n:
            self.integral = previous.integral.copy()

    def velocity_command(self, m: Measurement, l_d, ld_d) -> np.ndarray:
        v_a = super().velocity_command(m, l_d, ld_d)
        g = self.gains
        e_r = contour_error(l_d - m.length, m.velocity, ld_d, g["v_min"])
        self.last_contour = e_r
        return v_a + g["Kv"] * e_r + g["Kiv"] * self.integral

    def after_saturation(self, unsaturated, saturated) -> None:
        super().after_saturation(unsaturated, saturated)
        g = self.gains
        e_r = self.last_contour
        # conditional integration: not where the valve is saturated and E_r pushes the same way
        pushing = (np.abs(unsaturated) >= self.limit) & (np.sign(e_r) == np.sign(unsaturated))
        integral = self.integral + np.where(pushing, 0.0, e_r) * self.dt
        kiv = np.asarray(g["Kiv"], dtype=float)
        if np.all(kiv > 0):
            bound = np.asarray(g["v_int_max"], dtype=float) / kiv
            integral = np.clip(integral, -bound, bound)
        self.integral = integral


class VelocityMCCPM(MCCPM, VelocityControl):
    """velocity+mccpm: u = k1·(ẋ_p^d + K_v·E_r + K_iv·∫E_r)."""
    GAINS = dict(VelocityControl.GAINS, **MCCPM_GAINS)


class ComputedForceMCCPM(MCCPM, ComputedForceControl):
    """computed_force+mccpm: u = k1·(ẋ_p^d + K_v·E_r + K_iv·∫E_r) + k2·F_L."""
    GAINS = dict(ComputedForceControl.GAINS, **MCCPM_GAINS)

