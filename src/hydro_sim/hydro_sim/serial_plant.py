"""A serial hydraulic robot as a plant (no rclpy): the Pinocchio rigid-body dynamics (ABA) of
``hydro_dynamics`` driven through each joint's transmission (triangle linkage, reducer or direct) by
the actuators of the robot YAML's ``hydraulics`` section; state and integration:
:class:`hydro_sim.integrator.HydraulicPlant`."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .actuator import content_for_pressure
from .hydraulics import HydraulicSystem
from .integrator import HydraulicPlant
from .plant_kernels import serial_hydraulics
from .model import SerialModel
from .transmission import transmission


class SerialPlant(HydraulicPlant):
    """A serial hydraulic robot: ``SerialPlant(model)`` of a :class:`~hydro_sim.model.SerialModel`, or
    ``SerialPlant(robot)`` with ``robot.description['hydraulics']`` (or ``hydraulics``); it starts at
    ``q0`` (default the model's)."""

    def __init__(self, robot, hydraulics: HydraulicSystem | None = None, dt: float | None = None, q0=None):
        model = robot if isinstance(robot, SerialModel) else SerialModel(robot, hydraulics, dt=dt or 1e-3)
        super().__init__(model, dt)
        self.robot = robot = model.robot
        self.T = model.T
        self._pin, self._data = robot.model, robot.model.createData()    # the plant's own Pinocchio Data
        self.set_joint_limits(robot.model.lowerPositionLimit, robot.model.upperPositionLimit)
        self.reset(model.q0 if q0 is None else q0)

    def _rhs(self, y, dy):
        n = self.n_mech
        serial_hydraulics(y, dy, n, self.T, self.cmd, self.hyd.fluid_array, self.hyd.P, self.pump, self.sp,
                          self.hyd.supply.pressure, self._x, self._xd, self._ratio, self._force,
                          self._hyd_force, self._tau)
        dy[n:2 * n] = pin.aba(self._pin, self._data, y[:n], y[n:2 * n], self._tau)

    def reset(self, q0, qd0=None):
        """Start at rest (or at qd0) with chamber pressures holding gravity and the valves neutral."""
        q0 = np.asarray(q0, dtype=float)
        qd0 = np.zeros(self.n_mech) if qd0 is None else np.asarray(qd0, dtype=float)
        self.t = 0.0
        self.neutral()
        transmission(q0, qd0, self.T, self._x, self._xd, self._ratio)
        effort = self.robot.gravity(q0) / self._ratio
        self.y = np.zeros(self.size)
        self.y[:self.n_mech], self.y[self.n_mech:2 * self.n_mech] = q0, qd0
        p_s = self.hyd.supply.pressure
        if self.pump:
            self.y[-2] = content_for_pressure(p_s, self.sp[1], self.hyd.fluid)
        _, _, S, _ = self._split(self.y)
        S[:] = self.hyd.initial_states(self._x, effort, p_s)
        self._choose_substeps(self.robot.mass_matrix(q0), self._ratio)

    def _actuator_motion(self, q, qd):
        transmission(q, qd, self.T, self._x, self._xd, self._ratio)

    def _generalised_effort(self, q, actuator_effort):
        return self._ratio * actuator_effort

    def _stop_jacobian(self, q):
        x, xd, ratio = np.empty(self.n_act), np.empty(self.n_act), np.empty(self.n_act)
        transmission(q, np.zeros(self.n_mech), self.T, x, xd, ratio)
        return np.diag(ratio), self.robot.inverse_mass_matrix(q)
