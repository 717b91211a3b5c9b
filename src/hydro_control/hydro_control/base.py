"""What every controller of hydro_control shares (no rclpy).

A controller is a plain class: ``Controller(model, gains, dt)``, ``reset()``, and a pure
``update(measurement, reference, feedforward) -> volts`` for one control step. ``model`` is the
*nominal* model of the robot — :func:`hydro_sim.model.load_model` of the robot's description (a
plant's ``model`` in tests), never the machine the plant simulates (which may differ: hydro_sim.mismatch).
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

import array
import functools
from dataclasses import dataclass
from typing import Annotated, Any, NamedTuple

import numpy as np
from pydantic import AfterValidator, create_model
from pydantic_core import PydanticCustomError

from hydro_common.schema import Schema, field, validate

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
    """One entry of a controller's GAINS table: the declaration of a gain. The gains' schema
    (:func:`gains_model`: the one check of a gain's type and range, for gains files, mappings and
    :meth:`Controller.set_gains` alike) and docs/CONFIG.md are generated from these tables.
    ``calibrate``: the value may be ``calibrate`` in a gains file — identified on the controller's
    model when the gains are loaded (hydro_control.registry.load_gains, hydro_control.calibration)."""
    default: float
    lower: float
    upper: float
    unit: str = ""
    doc: str = ""
    calibrate: bool = False


#: the value of a gain with ``Gain.calibrate`` that the calibration identifies at load
CALIBRATE = "calibrate"


def _plain(value):
    """A gain value as YAML gives it: arrays and tuples as lists, numpy scalars as Python numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple, array.array)):
        return [v.item() if isinstance(v, np.generic) else v for v in value]
    return value.item() if isinstance(value, np.generic) else value


def _gain_check(gain: Gain):
    """The check of one gain's value: a number or a non-empty list of numbers (one per actuator),
    each finite and within [lower, upper], or ``calibrate`` where the gain allows it."""
    def check(value):
        value = _plain(value)
        if gain.calibrate and value == CALIBRATE:
            return value
        values = value if isinstance(value, list) else [value]
        if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            also = ", or 'calibrate'" if gain.calibrate else ""
            hint = ""
            if isinstance(value, str):
                try:
                    float(value)
                    hint = " (YAML 1.1 reads 1e4 as a string: write 1.0e+4)"
                except ValueError:
                    pass
            raise PydanticCustomError("gain_type", "expected a number or a list of numbers (one per actuator)"
                                      + also + ", got {got}" + hint, {"got": repr(value)})
        for v in values:
            if not (np.isfinite(v) and gain.lower <= v <= gain.upper):
                raise PydanticCustomError("gain_range", "must be within [{lo}, {hi}], got {got}",
                                          {"lo": f"{gain.lower:g}", "hi": f"{gain.upper:g}", "got": repr(v)})
        return value
    return check


@functools.lru_cache(maxsize=None)
def gains_model(owner) -> type[Schema]:
    """The schema of a mapping of ``owner.GAINS`` (a controller class, or any class with a GAINS
    table): unknown keys (with the nearest name), types and ranges."""
    fields = {key: (Annotated[Any, AfterValidator(_gain_check(g))],
                    field(g.default, unit=g.unit, desc=g.doc, range_doc=f"[{g.lower:g}, {g.upper:g}]",
                          type_doc="number, list or 'calibrate'" if g.calibrate else "number or list"))
              for key, g in owner.GAINS.items()}
    return create_model(f"Gains_{owner.__name__}", __base__=Schema, __doc__=f"Gains of {owner.__name__}.",
                        **fields)


def check_gains(owner, gains: dict, where: str = "gains") -> dict:
    """``gains`` checked against the schema of ``owner.GAINS`` (:func:`gains_model`) — the one range
    check of every gain, wherever it comes from — as the given keys with their values as YAML gives
    them (lists, numbers, ``calibrate``). A bad one raises GainError naming the key and the value:
    ``gains.Kp: must be within [0, 1000], got -1.0``, ``gains.K_p: unknown key (did you mean 'Kp'?)``
    (``where``: the prefix, a file's ``path.yaml: gains`` or ``robots.<name>`` part)."""
    checked = validate(gains_model(owner), dict(gains), where, error=GainError)
    return {key: getattr(checked, key) for key in gains}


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
        """Check and apply gains (scalars or one value per actuator): the GAINS schema
        (:func:`check_gains`), then one value or one per actuator; raise GainError naming the bad
        key and keep the old values. Subclasses add checks of relations between gains."""
        new = dict(self.gains)
        for key, value in check_gains(type(self), gains).items():
            if isinstance(value, str):
                raise GainError(f"gains.{key}: 'calibrate' is identified when the gains are loaded on a model "
                                "(hydro_control.registry.load_gains), give a number here")
            arr = np.asarray(value, dtype=float)
            if arr.ndim == 1 and arr.size not in (1, self.n):
                raise GainError(f"gains.{key}: need one value or {self.n} (one per actuator), got {arr.size}")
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
        return self.update(self.estimate(measurement), reference, feedforward)

    def estimate(self, measurement: Measurement) -> Measurement:
        """The measurement with the velocities the machine does not measure (NaN) estimated — one
        sample of the velocity estimator (call it once per control step)."""
        est = self.__dict__.get("_estimator")
        if est is None:
            est = self._estimator = VelocityEstimator(self.dt, self.velocity_filter or DEFAULT_TIME_CONSTANT)
        return est(measurement)

    def reset_estimator(self) -> None:
        if "_estimator" in self.__dict__:
            self._estimator.reset()

    def take_estimator(self, previous: "Controller | None") -> None:
        """Continue the velocity estimates of ``previous`` (the law that commanded the valves until
        now): its last positions and estimates become this estimator's state (this law's own T_f
        from here on), so a switch does not restart the estimates at zero. None: start afresh."""
        self.reset_estimator()
        theirs = None if previous is None else previous.__dict__.get("_estimator")
        if theirs is not None:
            if "_estimator" not in self.__dict__:
                self._estimator = VelocityEstimator(self.dt, self.velocity_filter or DEFAULT_TIME_CONSTANT)
            self._estimator.continue_from(theirs)

    def start(self, measurement: Measurement, last_command, reference=None, feedforward=None,
              previous: "Controller | None" = None) -> None:
        """Take over the valves at a run-time switch (hydro_control.controller_manager), bumplessly
        where the law allows: called once, with the measurement of the first step this law commands
        (velocities already estimated), the last valve command sent (volts; zeros after neutral),
        that step's reference and feedforward, and the law that commanded before (None after
        neutral valves); :meth:`update` of the same step follows. The default forgets all state
        (:meth:`reset`): a law whose command is a function of the step's measurement, reference and
        feedforward alone then gives exactly what it would give had it run all along. Laws with
        state override it (docs/DESIGN.md "Switching controllers"): initialise integrators and
        filters from the measurement and ``last_command``, take over what ``previous`` learnt when
        it is the same law."""
        self.reset()
