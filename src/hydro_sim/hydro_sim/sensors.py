"""The machine as a controller meets it: a plant (the truth) behind its sensors, its valve electronics
and its delays (no rclpy).

:class:`Machine` wraps a plant. Both transports use it — the plant node publishes
``machine.measure()`` and applies commands with ``machine.set_valves``; the in-process runner does
the same — so a seeded run is bitwise the same in both. A sensor set is the ``sensors: {<name>: …}``
section of a robot YAML (schema ``hydro_common.descriptions.SensorSet``; ``ideal`` is built in and
reproduces the exact plant outputs):

* positions (joints by type, revolute/prismatic; actuators by kind, cylinder/motor; the spool):
  reading = quantise(x + offset + σ·n), n ~ N(0, 1), quantise(v) = res·round(v / res) — a
  transducer with a calibration offset, electrical noise and an A/D or encoder count;
* velocities: measured with noise σ, or not measured (NaN; the controllers estimate them,
  hydro_control.estimation);
* chamber pressures: a first-order transducer of bandwidth f_c, discretised exactly for a signal
  held over the step (zero-order hold): y_k = a·y_{k−1} + (1 − a)·p_k, a = exp(−2π f_c Δt); then
  noise, quantisation and the range;
* ``measurement_delay`` d_m: the state published at step k is the reading of step k − d_m (the first
  reading before that);
* the valve path: D/A quantisation of the command, ``actuation_delay`` d_a steps (the valves start
  at neutral), electronic deadband (|u| < u_db → 0) and hysteresis, the play (backlash) operator
  of width h: y ← min(max(y, u − h/2), u + h/2) (Krasnosel'skii & Pokrovskii, *Systems with
  Hysteresis*, 1989; the standard model of valve hysteresis).

The joint efforts of ``joint_states`` are the plant's computed ones (no controller reads them).
Noise comes from one numpy Generator (PCG64) seeded with ``seed``; the draws happen once per plant
step in a fixed order (only for the sensors with noise), so a run is reproducible sample by sample.
"""
from __future__ import annotations

import difflib
from collections import deque

import numpy as np

from hydro_common.descriptions import SensorSet
from hydro_common.errors import ModelError
from hydro_common.schema import validate

from .actuator import MOTOR
from .integrator import PlantOutputs

IDEAL = "ideal"


def sensor_names(desc: dict) -> list[str]:
    """The sensor sets a description offers (``ideal`` first)."""
    return [IDEAL] + sorted((desc.get("sensors") or {}).keys())


def sensor_set(desc: dict, name: str | None, where: str = "sensors") -> SensorSet | None:
    """The validated set ``name`` of a description (None for ``ideal``/empty)."""
    if not name or name == IDEAL:
        return None
    sets = desc.get("sensors") or {}
    if name not in sets:
        close = difflib.get_close_matches(name, list(sets) + [IDEAL], n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ModelError(f"{where}: {desc.get('name', 'robot')} has no sensor set {name!r}{hint} "
                         f"(available: {', '.join(sensor_names(desc))})")
    return validate(SensorSet, sets[name], f"{desc.get('name', 'robot')}.sensors.{name}")


def joint_kinds(plant) -> list[str]:
    """'revolute' or 'prismatic' per mechanical coordinate of a plant."""
    if hasattr(plant, "robot"):
        return [j.kind for j in plant.robot.chain.joints]
    if hasattr(plant, "platform"):
        return ["prismatic", "revolute", "revolute"]          # (z, α, β)
    return ["revolute" if plant.hyd.params[0].kind == MOTOR else "prismatic"]


def quantise(x, resolution):
    return x if resolution <= 0 else resolution * np.round(x / resolution)


def play(y, u, width):
    """The play (backlash) operator of width ``width``: y moves only when u leaves y ± width/2."""
    half = 0.5 * width
    return np.minimum(np.maximum(y, u - half), u + half)


class _Position:
    """Per-coordinate arrays of a bank of position sensors (work only where a term is non-zero)."""

    def __init__(self, sensors):
        self.offset = np.array([s.offset for s in sensors], dtype=float)
        self.noise = np.array([s.noise for s in sensors], dtype=float)
        self.resolution = np.array([s.resolution for s in sensors], dtype=float)
        self.has_offset, self.noisy = bool(np.any(self.offset)), bool(np.any(self.noise))
        self.q_idx = np.flatnonzero(self.resolution > 0)
        self.q_res = self.resolution[self.q_idx]

    def read(self, x, rng):
        y = x + self.offset if self.has_offset else x.copy()
        if self.noisy:
            y += self.noise * rng.standard_normal(x.shape[0])
        if self.q_idx.size:
            y[self.q_idx] = self.q_res * np.round(y[self.q_idx] / self.q_res)
        return y


class Sensors:
    """A sensor set for one plant: :meth:`read` turns true outputs into a reading (the noise drawn
    once per call, for the sensors that have noise, in a fixed order)."""

    def __init__(self, spec: SensorSet, plant, dt: float):
        self.spec = spec
        kinds = joint_kinds(plant)
        motor = np.asarray(plant.hyd.params.kind) == MOTOR
        self.joint = _Position([getattr(spec, k) for k in kinds])
        self.actuator = _Position([spec.motor if m else spec.cylinder for m in motor])
        self.spool = _Position([spec.spool] * len(motor))
        self.retracted = np.asarray(plant.hyd.params.retracted_length, dtype=float).copy()
        p = spec.pressure
        self.alpha = float(np.exp(-2.0 * np.pi * p.bandwidth * dt)) if p.bandwidth > 0 else 0.0
        self.p_state = None
        self.range = None if p.range is None else (float(p.range[0]), float(p.range[1]))
        self.nan_q, self.nan_x = np.full(len(kinds), np.nan), np.full(len(motor), np.nan)

    def _pressure(self, raw, state, rng):
        y = self.alpha * state + (1.0 - self.alpha) * raw if self.alpha > 0 else raw
        p = self.spec.pressure
        out = y + p.noise * rng.standard_normal(raw.shape[0]) if p.noise > 0 else y.copy()
        if p.resolution > 0:
            out = quantise(out, p.resolution)
        if self.range is not None:
            np.clip(out, *self.range, out=out)
        return y, out

    def _velocity(self, v, sensor, nan, rng):
        if not sensor.measured:
            return nan.copy()
        return v + sensor.noise * rng.standard_normal(v.shape[0]) if sensor.noise > 0 else v.copy()

    def read(self, o: PlantOutputs, rng) -> PlantOutputs:
        s = self.spec
        q = self.joint.read(o.q, rng)
        qd = self._velocity(o.qd, s.joint_velocity, self.nan_q, rng)
        x = self.actuator.read(o.position, rng)
        xd = self._velocity(o.velocity, s.actuator_velocity, self.nan_x, rng)
        if not s.pressure.measured:
            p_a, p_b = self.nan_x.copy(), self.nan_x.copy()
        else:
            if self.p_state is None:                     # the transducer starts settled
                self.p_state = (o.p_a.copy(), o.p_b.copy())
            fa, p_a = self._pressure(o.p_a, self.p_state[0], rng)
            fb, p_b = self._pressure(o.p_b, self.p_state[1], rng)
            self.p_state = (fa, fb)
        spool = self.spool.read(o.spool, rng) if s.spool_measured else self.nan_x.copy()
        return PlantOutputs(q, qd, o.effort.copy(), p_a, p_b, spool, x, xd, x + self.retracted)


class Machine:
    """A plant behind a sensor set, valve electronics and delays — what the plant node publishes and
    commands, and what the in-process runner gives the controller. ``sensors``: a set name of the
    plant's description, a :class:`SensorSet`, or None/'ideal' (the exact outputs, no delay)."""

    def __init__(self, plant, sensors=None, seed: int = 0, description: dict | None = None):
        self.plant = plant
        if isinstance(sensors, str):
            desc = description if description is not None else _description(plant)
            sensors = sensor_set(desc, sensors)
        self.spec = sensors
        self.seed = int(seed)
        self.ideal = sensors is None
        self.n_act = len(plant.hyd.specs)
        self.limit = np.asarray(plant.hyd.input_range, dtype=float)
        self.reset_io()

    def reset_io(self):
        """Forget the sensors' and valves' history (the noise sequence restarts from the seed)."""
        spec = self.spec
        self.rng = np.random.Generator(np.random.PCG64(self.seed))
        self.sensors = None if self.ideal else Sensors(spec, self.plant, self.plant.dt)
        self.requested = np.zeros(self.n_act)
        d_a = 0 if self.ideal else spec.actuation_delay
        self.queue = deque([np.zeros(self.n_act)] * d_a)
        self.play_state = np.zeros(self.n_act)
        d_m = 0 if self.ideal else spec.measurement_delay
        self.readings = deque(maxlen=d_m + 1)
        self._step = None
        self._reading = None
        self.truth = None                      # the exact outputs of the step last measured

    # -- what the plant node and the runner use ------------------------------------------------------
    @property
    def t(self):
        return self.plant.t

    @property
    def dt(self):
        return self.plant.dt

    def step_index(self) -> int:
        return int(round(self.plant.t / self.plant.dt))

    def measure(self) -> PlantOutputs:
        """The reading of the current step (the same object when asked again in the same step);
        ``truth`` is then the plant's exact outputs of that step (ground truth, logs only)."""
        k = self.step_index()
        if self._step == k:
            return self._reading
        o = self.truth = self.plant.outputs()
        if not self.ideal:
            reading = self.sensors.read(o, self.rng)
            self.readings.append(reading)
            o = self.readings[0]               # d_m steps old (the first until d_m have passed)
        self._step, self._reading = k, o
        return o

    def set_valves(self, volts) -> None:
        """The command for the coming step, volts per valve (checked: finite, one per valve)."""
        volts = np.asarray(volts, dtype=float)
        if volts.shape != (self.n_act,) or not np.all(np.isfinite(volts)):
            raise ValueError(f"need {self.n_act} finite valve voltages, got {volts.tolist()}")
        self.requested = volts.copy()
        if self.ideal:
            self.plant.set_valves(volts)

    def neutral(self) -> None:
        """Valves to neutral at once (the driver's enable: no delay, no hysteresis left)."""
        self.requested = np.zeros(self.n_act)
        self.queue = deque([np.zeros(self.n_act)] * len(self.queue))
        self.play_state = np.zeros(self.n_act)
        self.plant.neutral()

    @property
    def commanded(self) -> bool:
        """Whether a non-neutral command is requested or still on its way."""
        return bool(np.any(self.requested != 0.0) or np.any(self.plant.cmd != 0.0)
                    or any(np.any(u != 0.0) for u in self.queue))

    def applied(self) -> np.ndarray:
        """The volts that reach the valves this step from the requested command."""
        v = self.spec.valve
        u = quantise(np.clip(self.requested, -self.limit, self.limit), v.resolution)
        self.queue.append(u)
        u = self.queue.popleft()
        if v.deadband > 0:
            u = np.where(np.abs(u) < v.deadband, 0.0, u)
        if v.hysteresis > 0:
            self.play_state = play(self.play_state, u, v.hysteresis)
            u = self.play_state
        return u

    def step(self):
        """One plant step with the command that reaches the valves now. The sensors sample every
        step, read or not (the delay line and the pressure filters advance)."""
        if not self.ideal:
            self.measure()
            self.plant.set_valves(self.applied())
        return self.plant.step()


def _description(plant) -> dict:
    for attr in ("robot", "platform"):
        if hasattr(plant, attr):
            return getattr(plant, attr).description
    return getattr(plant, "description", {}) or {}
