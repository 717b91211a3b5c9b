"""What every controller of hydro_control shares (no rclpy).

A controller is a plain class: ``Controller(model, gains, dt)``, ``reset()``, and a pure
``update(measurement, reference, feedforward) -> volts`` for one control step. ``model`` is the
*nominal* model of the robot — a plant object of :func:`hydro_sim.plant.load_plant` loaded from the
robot's description, never the machine the plant simulates (which may differ: hydro_sim.mismatch).
The controllers use its robot or platform model, its :class:`~hydro_sim.hydraulics.HydraulicSystem`
(actuator records, fluid, valve input ranges) and its transmissions (:meth:`actuator_lengths`);
they never step it or read its state (tests/test_architecture.py). :meth:`Controller.control` is
the step the node and the runner take: the velocities the machine does not measure (NaN) estimated
from the positions (hydro_control.estimation), then ``update``. Inputs per step (the topic
contract, docs/topics.md):

* :class:`Measurement` — ``joint_states`` (q, q̇) and ``hydraulics/state`` (p_A, p_B, spool, length,
  velocity per actuator) of one step;
* ``reference`` — rows q_d, q̇_d, q̈_d[, q⃛_d] × joints (None: hold the measured position);
* ``feedforward`` — rows τ_ff (joint), F_ff (actuator) × joints (None if the controller needs none).

``update`` returns valve volts per actuator, saturated at each valve's ``input_range``.
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .estimation import DEFAULT_TIME_CONSTANT, VelocityEstimator


@dataclass
class Measurement:
    t: float
    q: np.ndarray
    qd: np.ndarray
    p_a: np.ndarray
    p_b: np.ndarray
    spool: np.ndarray
    length: np.ndarray
    velocity: np.ndarray

    @classmethod
    def from_plant(cls, plant) -> "Measurement":
        """The measurement an in-process run reads off a plant (what the plant node publishes)."""
        return cls.from_outputs(plant.t, plant.outputs())

    @classmethod
    def from_outputs(cls, t: float, o) -> "Measurement":
        """The measurement of a reading (hydro_sim.plant.PlantOutputs, e.g. hydro_sim.sensors.Machine.measure)."""
        return cls(t, o.q, o.qd, o.p_a, o.p_b, o.spool, o.length, o.velocity)


class GainError(ValueError):
    """A gain file or value the controller cannot use; the message names the key."""


class Gain(NamedTuple):
    """One entry of a controller's GAINS table: the declaration of a gain (the gains files' schema
    and docs/CONFIG.md are generated from these tables, hydro_control.registry)."""
    default: float
    lower: float
    upper: float
    unit: str = ""
    doc: str = ""


class Controller:
    """Base class: gain validation and output saturation."""

    #: gain name → Gain(default, lower bound, upper bound, unit, description); subclasses extend it
    GAINS: dict[str, Gain] = {}
    #: reference rows the controller needs (3: q, q̇, q̈; 4 with q⃛)
    reference_rows = 3
    needs_feedforward = False
    #: False for a law that reads only the ``hydraulics/state`` rows (p, spool, length, velocity):
    #: the controller node then does not subscribe ``joint_states`` (one message less on the
    #: lockstep critical path) and hands it q = q̇ = NaN
    uses_joint_states = True

    def __init__(self, model, gains: dict | None = None, dt: float = 1e-3):
        self.model = model
        self.dt = float(dt)
        self.n = len(model.hyd.specs)
        self.limit = np.asarray(model.hyd.input_range, dtype=float)
        self.gains = {}
        for key, gain in self.GAINS.items():
            self.gains[key] = gain.default
        self.set_gains(gains or {})
        self.reset()

    def set_gains(self, gains: dict) -> None:
        """Validate and apply gains (scalars or one value per actuator); raise GainError naming the
        bad key and keep the old values."""
        new = dict(self.gains)
        for key, value in gains.items():
            if key not in self.GAINS:
                close = difflib.get_close_matches(str(key), list(self.GAINS), n=1)
                hint = f"did you mean '{close[0]}'?" if close else f"known: {sorted(self.GAINS)}"
                raise GainError(f"unknown gain '{key}' for {type(self).__name__} ({hint})")
            lo, hi = self.GAINS[key].lower, self.GAINS[key].upper
            items = value if isinstance(value, (list, tuple, np.ndarray)) else [value]
            if any(isinstance(v, (bool, np.bool_, str, bytes)) or v is None for v in items):
                raise GainError(f"gain '{key}' = {value!r}: a number or a list of numbers (one per actuator)")
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise GainError(f"gain '{key}' = {value!r}: a number or a list of numbers (one per actuator)") from None
            if arr.ndim > 1 or (arr.ndim == 1 and arr.size not in (1, self.n)):
                raise GainError(f"gain '{key}': one value or {self.n} (one per actuator), got {arr.size}")
            if not np.all(np.isfinite(arr)) or np.any(arr < lo) or np.any(arr > hi):
                raise GainError(f"gain '{key}' = {value!r} outside [{lo}, {hi}]")
            new[key] = arr if arr.ndim == 1 and arr.size > 1 else float(arr.reshape(-1)[0])
        self.gains = new

    def reset(self) -> None:
        """Forget all internal state (integrators, filters, estimates)."""

    def saturate(self, volts) -> np.ndarray:
        return np.clip(np.asarray(volts, dtype=float), -self.limit, self.limit)

    def update(self, measurement: Measurement, reference=None, feedforward=None) -> np.ndarray:
        raise NotImplementedError

    #: s, T_f of the velocity estimator used where the machine measures no velocity
    velocity_filter = None

    def control(self, measurement: Measurement, reference=None, feedforward=None) -> np.ndarray:
        """One control step as the node and the runner take it: the velocities the machine does not
        measure (NaN) estimated from the positions (hydro_control.estimation), then :meth:`update`."""
        est = self.__dict__.get("_estimator")
        if est is None:
            est = self._estimator = VelocityEstimator(self.dt, self.velocity_filter or DEFAULT_TIME_CONSTANT)
        return self.update(est(measurement), reference, feedforward)

    def reset_estimator(self) -> None:
        if "_estimator" in self.__dict__:
            self._estimator.reset()
