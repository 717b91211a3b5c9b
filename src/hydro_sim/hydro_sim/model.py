"""The read-only model of a machine: what a controller, the feedforward, a trajectory source, the
calibration or the scene may know of it (no rclpy, no integration state).

Pinocchio keeps a constant ``Model`` apart from the ``Data`` a computation writes into; hydro does
the same one level up: :func:`load_model` builds a :class:`Model` from a robot YAML (a name under
``config/robots/``, a path, or a ``(path, description)`` pair such as :func:`variant_description`
or :func:`hydro_sim.mismatch.machine_description` return) and a plant
(:func:`hydro_sim.plant.make_plant`) is a model plus its own state, scratch and integrator.

A model holds the description and, by kind,

* ``SerialModel`` — ``robot`` (hydro_dynamics.Robot: Pinocchio model, chain, actuators and their
  linkages) and ``T``, the transmission table of :mod:`hydro_sim.transmission`;
* ``PlatformModel`` — ``platform`` (hydro_dynamics.parallel.Platform3), ``payload``, ``fast``
  (compiled kinematics) and its packed parameters ``pk``;
* ``BenchModel`` — the bench's mass, damping, load spring, constant load and boundary components;

and for every kind ``hyd`` (the actuators' parameter records, fluid, supply and valve input ranges:
:class:`hydro_sim.hydraulics.HydraulicSystem`), ``n_act``, ``n_mech``, ``joint_names``, ``q0`` (the
default initial pose), ``dt`` (the period its user runs at), ``sensors`` (the description's sensor
sets), :attr:`limits` and :meth:`actuator_lengths`. Its attributes cannot be rebound, and its
methods allocate what they return: one model may serve any number of consumers, interleaved or
in threads (tests/test_model.py). (``robot``'s own convenience methods — gravity, mass_matrix —
use the Robot's one Pinocchio Data; a consumer that evaluates dynamics in a thread of its own
makes its own Data: ``model.robot.model.createData()``.)

The model a controller gets is the *nominal* description; the machine a plant simulates may
differ (hydro_sim.mismatch builds its description, hydro_sim.sensors its readings) and is built
into a plant only.
"""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from hydro_common.descriptions import Bench
from hydro_common.errors import ModelError
from hydro_common.paths import read_description
from hydro_common.schema import validate
from hydro_dynamics import parallel_kernels
from hydro_dynamics.parallel import Platform3
from hydro_dynamics.robot import Robot

from .hydraulics import HydraulicSystem
from .limits import plant_limits
from .transmission import transmission, transmission_table

PLATFORM_JOINTS = ("z", "alpha", "beta")
PLATFORM_START = (0.65, 0.0, 0.0)


class Model:
    """What every kind of model has (see the module docstring); built by :func:`load_model`."""

    kind = ""

    def __init__(self, name: str, description: dict, hydraulics: HydraulicSystem, joint_names, q0,
                 dt: float = 1e-3, path: Path | None = None):
        if not dt > 0:
            raise ModelError(f"{name}: time step must be positive, got {dt}")
        self.name = name
        self.path = path
        self.description = description
        self.hyd = hydraulics
        self.n_act = len(hydraulics.specs)
        self.joint_names = list(joint_names)
        self.n_mech = len(self.joint_names)
        self.dt = float(dt)
        q0 = np.array(q0, dtype=float).reshape(-1)
        if q0.shape != (self.n_mech,):
            raise ModelError(f"initial position needs {self.n_mech} values for {name}, got {q0.size}")
        self._q0 = q0
        self.sensors = dict((description.get("sensors") if isinstance(description, dict) else None) or {})

    def _seal(self):
        object.__setattr__(self, "_sealed", True)

    def __setattr__(self, key, value):
        if getattr(self, "_sealed", False):
            raise AttributeError(f"{type(self).__name__} is read-only: cannot set {key!r} "
                                 f"(a plant's state belongs to the plant, hydro_sim.plant)")
        object.__setattr__(self, key, value)

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, {self.n_mech} joints, {self.n_act} actuators)"

    @property
    def q0(self) -> np.ndarray:
        """The default initial pose (a new array)."""
        return self._q0.copy()

    @property
    def limits(self):
        """The position limits as a check ``limits(q) -> reason or None`` (hydro_sim.limits.plant_limits)."""
        return plant_limits(self)

    def supply_pressure(self) -> float:
        """The supply's nominal pressure (Pa abs): a constant supply's, or a pump's set pressure."""
        return float(self.hyd.supply.pressure)

    def actuator_motion(self, q, qd):
        """(x, ẋ) of every actuator at (q, q̇): piston position from retracted (m) or motor angle (rad)."""
        raise NotImplementedError

    def actuator_lengths(self, q, qd):
        """(length, velocity) of every actuator at (q, q̇) — the ``length``/``velocity`` rows the plant
        publishes (cylinder length pin to pin, motor angle), from the transmission or leg model.
        Controllers use it to map a joint reference into actuator space. New arrays, nothing shared
        written."""
        x, xd = self.actuator_motion(np.array(q, dtype=float), np.array(qd, dtype=float))
        return x + self.hyd.params.retracted_length, xd


class SerialModel(Model):
    """A serial hydraulic robot: its Robot and the actuators of its ``hydraulics`` section."""

    kind = "serial"

    def __init__(self, robot: Robot, hydraulics: HydraulicSystem | None = None, dt: float = 1e-3, q0=None,
                 path: Path | None = None):
        names = [a.name for a in robot.actuators]
        hyd = hydraulics or HydraulicSystem(robot.description.get("hydraulics"), names, f"{robot.name}.hydraulics")
        super().__init__(robot.name, robot.description, hyd, robot.joint_names,
                         np.zeros(robot.nq) if q0 is None else q0, dt, path)
        self.robot = robot
        self.T = transmission_table(robot, hyd)
        self._seal()

    def transmission(self, q, qd):
        """(x, ẋ, ratio) of every actuator at (q, q̇); τ = ratio·F."""
        n = self.n_act
        x, xd, ratio = np.empty(n), np.empty(n), np.empty(n)
        transmission(q, qd, self.T, x, xd, ratio)
        return x, xd, ratio

    def actuator_motion(self, q, qd):
        return self.transmission(q, qd)[:2]


class PlatformModel(Model):
    """The 3-DOF parallel platform and its three leg cylinders (x_i = l_i − retracted length).
    ``fast``: the leg kinematics of hydro_dynamics.parallel_kernels (the compiled twin of
    Platform3, ``pk`` its packed parameters); else Platform3's numpy reference."""

    kind = "platform"

    def __init__(self, platform: Platform3, dt: float = 1e-3, q0=None, payload=None, fast: bool = True,
                 path: Path | None = None):
        hyd = HydraulicSystem(platform.description.get("hydraulics"), ["leg1", "leg2", "leg3"],
                              f"{platform.name}.hydraulics")
        super().__init__(platform.name, platform.description, hyd, PLATFORM_JOINTS,
                         PLATFORM_START if q0 is None or len(q0) == 0 else q0, dt, path)
        self.platform = platform
        self.payload = payload
        self.fast = bool(fast)
        self.retracted = hyd.params.retracted_length.copy()
        self.pk = parallel_kernels.pack(platform, payload) if self.fast else None
        self._seal()

    def actuator_motion(self, q, qd):
        if self.fast:
            pk = self.pk
            length, rate = np.empty(3), np.empty(3)
            work = np.empty((parallel_kernels.work_rows(len(pk.bodies)), 3))
            parallel_kernels.leg_rates_work(q, qd, pk.p_a, pk.b, pk.geo, False, length, rate, work)
            return length - self.retracted, rate
        st = self.platform.legs(q, qd, check=False)
        return st.length - self.retracted, np.array(st.rate, dtype=float)


class BenchModel(Model):
    """One actuator on a test bench (schema ``hydro_common.descriptions.Bench``): ``mass`` (a motor:
    inertia), ``damping``, ``spring`` and ``spring_zero``, ``external_force`` (a constant load
    opposing extension), ``profile`` (a velocity source [[t, v], …] or None) and the initial
    velocity, spool and pressures; its coordinate is the piston position (motor angle)."""

    kind = "bench"

    def __init__(self, desc: dict, dt: float = 1e-3, x0: float | None = None, path: Path | None = None):
        name = desc.get("name", "bench") if isinstance(desc, dict) else "bench"
        spec = validate(Bench, desc, name)
        bench = spec.bench
        where = f"{name}.bench"
        acts = spec.hydraulics.actuators
        if len(acts) != 1:
            raise ModelError(f"{name}.hydraulics.actuators: a bench has exactly one actuator, got {len(acts)}")
        hyd = HydraulicSystem(spec.hydraulics, list(acts), f"{name}.hydraulics")
        super().__init__(name, desc, hyd, list(acts), [bench.initial_position if x0 is None else x0], dt, path)
        self.mass = bench.mass
        self.damping = bench.damping
        self.spring = bench.spring
        self.spring_zero = bench.spring_zero
        self.external_force = bench.load_force
        self.initial_velocity = bench.initial_velocity
        self.initial_spool = bench.initial_spool
        self.initial_pressures = bench.initial_pressures
        if self.initial_pressures is not None and hyd.specs[0].initial_pressures is not None:
            raise ModelError(f"{where}.initial_pressures: the actuator gives initial_pressures too; give them once")
        profile = None if bench.motion is None else np.asarray(bench.motion.velocity, dtype=float)
        if profile is not None and np.any(np.diff(profile[:, 0]) <= 0):
            raise ModelError(f"{where}.motion.velocity: need [[t, v], …] with increasing t")
        self.profile = profile
        self._seal()

    def load_force(self, x):
        """Force the load exerts against extension: spring plus the constant load."""
        return self.spring * (x - self.spring_zero) + self.external_force

    def actuator_motion(self, q, qd):
        return np.array([q[0]], dtype=float), np.array([qd[0]], dtype=float)


def variant_description(name: str, change, new_name: str | None = None) -> tuple:
    """(path, description) of a config/robots description with ``change(actuator_name, spec)``
    applied to a deep copy of every actuator's hydraulics spec — a plant variant for an experiment
    (other valves, friction the controller does not know, …) without editing the YAML."""
    path, desc = read_description(name)
    desc = copy.deepcopy(desc)
    actuators = desc.get("hydraulics", {}).get("actuators", {})
    for act in list(actuators):
        actuators[act] = copy.deepcopy(actuators[act])   # YAML anchors share one spec between actuators
        change(act, actuators[act])
    if new_name:
        desc["name"] = new_name
    return path, desc


def load_model(name, dt: float = 1e-3, initial=None) -> Model:
    """The model of a config/robots YAML: ``name`` a robot name (``config/robots/<name>.yaml``), a
    path to a YAML, or a (path, description) pair (:func:`variant_description`,
    hydro_sim.mismatch.machine_description); ``dt`` the period its user runs at; ``initial`` the
    default initial pose (empty or None: the description's — serial zeros, platform (0.65, 0, 0),
    a bench's ``initial_position``). A serial robot, a parallel platform or an actuator bench."""
    path, desc = name if isinstance(name, tuple) else read_description(name)
    path = Path(path)
    kind = desc.get("type", "serial")
    initial = None if initial is None or len(initial) == 0 else initial
    if kind == "parallel_platform":
        return PlatformModel(Platform3(desc, desc.get("name", path.stem)), dt=dt, q0=initial, path=path)
    if kind == "actuator_bench":
        return BenchModel(desc, dt=dt, x0=None if initial is None else float(initial[0]), path=path)
    return SerialModel(Robot(desc, path.parent), dt=dt, q0=initial, path=path)

