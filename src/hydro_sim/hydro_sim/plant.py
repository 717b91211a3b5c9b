"""Hydraulic plants: valve-controlled actuators on rigid-body dynamics (no rclpy) — the factory
:func:`load_plant` and the plants' names in one place.

* :class:`SerialPlant` — a serial robot of ``hydro_dynamics`` (Pinocchio ABA) driven through each
  joint's transmission (triangle linkage, reducer or direct) by the actuators of the robot YAML's
  ``hydraulics`` section. State y = [q, q̇, actuator states (kernels.N_STATES each), supply states].
* :class:`PlatformPlant` — the 3-DOF parallel platform (forward dynamics of thesis eq. 2.47–2.52).
* :class:`ActuatorBench` — one cylinder or motor on a test bench (seed 002's servo cylinder: mass,
  damper c, load spring K, force measured through the spring) with boundary components for
  component tests: a velocity source, ports held at a pressure, any initial spool and pressures.

A plant is a read-only model (:mod:`hydro_sim.model`: description, hydraulics records, kinematics —
what a controller gets) plus its state and integrator. State, RK4 integration and end stops:
:mod:`hydro_sim.integrator`; the plants:
:mod:`hydro_sim.serial_plant`, :mod:`hydro_sim.platform_plant`, :mod:`hydro_sim.bench_plant`; their
compiled helpers: :mod:`hydro_sim.plant_kernels`, :mod:`hydro_sim.platform_kernels`,
:mod:`hydro_sim.transmission`.
"""
from __future__ import annotations

import numpy as np

from hydro_common.errors import ModelError

from .bench_plant import ActuatorBench
from .integrator import HydraulicPlant, PlantOutputs, PowerBalance
from .model import BenchModel, Model, PlatformModel, SerialModel, load_model, variant_description
from .platform_plant import PlatformPlant
from .serial_plant import SerialPlant
from .transmission import transmission

__all__ = ["ActuatorBench", "HydraulicPlant", "PlantOutputs", "PlatformPlant", "PowerBalance", "SerialPlant",
           "load_model", "load_plant", "make_plant", "transmission", "variant_description"]


def make_plant(model: Model, dt: float | None = None, initial=None) -> HydraulicPlant:
    """The plant of a model (hydro_sim.model.load_model): its kind's plant class with the model,
    state and integrator; ``dt`` the step (default the model's), ``initial`` the start pose (default
    the model's ``q0``)."""
    q0 = None if initial is None or len(initial) == 0 else initial
    if isinstance(model, PlatformModel):
        return PlatformPlant(model, dt=dt, q0=q0)
    if isinstance(model, BenchModel):
        return ActuatorBench(model, dt=dt, x0=None if q0 is None else float(q0[0]))
    if isinstance(model, SerialModel):
        q0 = None if q0 is None else np.asarray(q0, dtype=float)
        if q0 is not None and q0.shape != (model.n_mech,):
            raise ModelError(f"initial position needs {model.n_mech} values for {model.name}, got {len(q0)}")
        return SerialPlant(model, dt=dt, q0=q0)
    raise TypeError(f"make_plant needs a hydro_sim.model.Model, got {type(model).__name__}")


def load_plant(name, dt: float = 1e-3, initial=None) -> HydraulicPlant:
    """The plant for a config/robots YAML (a name or path, or a (path, description) pair such as
    :func:`variant_description` returns): serial robot, parallel platform or actuator bench — the
    plant of :func:`hydro_sim.model.load_model` (``initial``: its start pose and its model's q0)."""
    return make_plant(load_model(name, dt=dt, initial=initial))
