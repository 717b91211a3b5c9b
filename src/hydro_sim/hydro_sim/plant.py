"""Hydraulic plants: valve-controlled actuators on rigid-body dynamics (no rclpy) — the factory
:func:`load_plant` and the plants' names in one place.

* :class:`SerialPlant` — a serial robot of ``hydro_dynamics`` (Pinocchio ABA) driven through each
  joint's transmission (triangle linkage, reducer or direct) by the actuators of the robot YAML's
  ``hydraulics`` section. State y = [q, q̇, actuator states (kernels.N_STATES each), supply states].
* :class:`PlatformPlant` — the 3-DOF parallel platform (forward dynamics of thesis eq. 2.47–2.52).
* :class:`ActuatorBench` — one cylinder or motor on a test bench (seed 002's servo cylinder: mass,
  damper c, load spring K, force measured through the spring) with boundary components for

State, RK4 integration and end stops: :mod:`hydro_sim.integrator`; the plants:
:mod:`hydro_sim.serial_plant`, :mod:`hydro_sim.platform_plant`, :mod:`hydro_sim.bench_plant`; their
compiled helpers: :mod:`hydro_sim.plant_kernels`, :mod:`hydro_sim.platform_kernels`,
:mod:`hydro_sim.transmission`.
"""
from __future__ import annotations

import copy

import numpy as np

from hydro_common.errors import ModelError
from hydro_common.paths import read_description
from hydro_dynamics.parallel import Platform3
from hydro_dynamics.robot import Robot

from .bench_plant import ActuatorBench
from .integrator import HydraulicPlant, PlantOutputs, PowerBalance
from .platform_plant import PlatformPlant
from .serial_plant import SerialPlant
from .transmission import transmission

__all__ = ["ActuatorBench", "HydraulicPlant", "PlantOutputs", "PlatformPlant", "PowerBalance", "SerialPlant",
           "load_plant", "transmission", "variant_description"]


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


def load_plant(name, dt: float = 1e-3, initial=None):
    """The plant for a config/robots YAML (a name or path, or a (path, description) pair such as
    :func:`variant_description` returns): serial robot, parallel platform or actuator bench."""
    path, desc = name if isinstance(name, tuple) else read_description(name)
    kind = desc.get("type", "serial")
    if kind == "parallel_platform":
        q0 = (0.65, 0.0, 0.0) if initial is None or len(initial) == 0 else initial
        return PlatformPlant(Platform3(desc, desc.get("name", path.stem)), dt=dt, q0=q0)
    if kind == "actuator_bench":
        return ActuatorBench(desc, dt=dt, x0=None if initial is None or len(initial) == 0 else float(initial[0]))
    robot = Robot(desc, path.parent)
    q0 = None if initial is None or len(initial) == 0 else np.asarray(initial, dtype=float)
    if q0 is not None and q0.shape != (robot.nq,):
        raise ModelError(f"initial position needs {robot.nq} values for {robot.name}, got {len(q0)}")
    return SerialPlant(robot, dt=dt, q0=q0)
