"""Velocity estimation from position measurements, for a machine without velocity sensors (no rclpy).

A controller that needs q̇ or ẋ gets them from its measurement; where the machine has no velocity
sensor (hydro_sim.sensors: the reading is NaN) the controller side estimates them from the measured
positions with the filtered differentiator of PID practice (Åström & Hägglund, *Advanced PID
Control*, 2006, §3.3: the derivative s/(1 + sT_f)), discretised by backward differences at the
control period h:

    D_k = (T_f·D_{k−1} + (x_k − x_{k−1})) / (T_f + h)

i.e. H(z) = (1 − z⁻¹) / ((T_f + h) − T_f·z⁻¹): a ramp of slope v gives D_k → v geometrically,
high frequencies are attenuated to at most 2/(2T_f + h) per unit of input; T_f = 0 is the plain
backward difference. The first sample gives 0 (the machine starts at rest).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

#: s, the default filter time constant T_f of the estimated velocities
DEFAULT_TIME_CONSTANT = 0.01


class FilteredDifferentiator:
    """D(s) = s/(1 + s·T_f) of a vector signal sampled every h (backward differences)."""

    def __init__(self, h: float, time_constant: float = DEFAULT_TIME_CONSTANT):
        if not h > 0 or not time_constant >= 0:
            raise ValueError(f"need h > 0 and T_f ≥ 0, got h = {h}, T_f = {time_constant}")
        self.h, self.tf = float(h), float(time_constant)
        self.reset()

    def reset(self):
        self.last = None
        self.value = None

    def continue_from(self, other: "FilteredDifferentiator") -> None:
        """Take ``other``'s state (last sample and estimate) as this one's, keeping this T_f."""
        self.last = None if other.last is None else other.last.copy()
        self.value = None if other.value is None else other.value.copy()

    def __call__(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self.last is None:
            self.value = np.zeros_like(x)
        else:
            self.value = (self.tf * self.value + (x - self.last)) / (self.tf + self.h)
        self.last = x.copy()
        return self.value.copy()


class VelocityEstimator:
    """Fills the velocities a measurement lacks (NaN: not measured) from its positions — q̇ from q,
    ẋ from the actuator lengths — and passes measured ones through unchanged."""

    def __init__(self, h: float, time_constant: float = DEFAULT_TIME_CONSTANT):
        self.joints = FilteredDifferentiator(h, time_constant)
        self.actuators = FilteredDifferentiator(h, time_constant)

    def reset(self):
        self.joints.reset()
        self.actuators.reset()

    def continue_from(self, other: "VelocityEstimator") -> None:
        """Go on from ``other``'s estimates (a controller switch: hydro_control.base.Controller.take_estimator)."""
        self.joints.continue_from(other.joints)
        self.actuators.continue_from(other.actuators)

    def __call__(self, m):
        changes = {}
        qd, v = np.asarray(m.qd, dtype=float), np.asarray(m.velocity, dtype=float)
        q, length = np.asarray(m.q, dtype=float), np.asarray(m.length, dtype=float)
        if np.any(np.isnan(qd)) and np.all(np.isfinite(q)):
            changes["qd"] = np.where(np.isnan(qd), self.joints(q), qd)
        if np.any(np.isnan(v)) and np.all(np.isfinite(length)):
            changes["velocity"] = np.where(np.isnan(v), self.actuators(length), v)
        return replace(m, **changes) if changes else m
