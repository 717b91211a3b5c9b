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
from .transmission import transmission, transmission_table


class SerialPlant(HydraulicPlant):
    """A serial hydraulic robot: ``SerialPlant(robot)`` uses ``robot.description['hydraulics']``."""

    def __init__(self, robot, hydraulics: HydraulicSystem | None = None, dt: float = 1e-3, q0=None):
        names = [a.name for a in robot.actuators]
        hyd = hydraulics or HydraulicSystem(robot.description.get("hydraulics"), names,
                                            f"{robot.name}.hydraulics")
        super().__init__(hyd, robot.nq, dt)
        self.robot = robot
        self.model, self.data = robot.model, robot.model.createData()
        self.T = transmission_table(robot, hyd)
        self.set_joint_limits(self.model.lowerPositionLimit, self.model.upperPositionLimit)
        self.reset(np.zeros(robot.nq) if q0 is None else q0)

    def _rhs(self, y, dy):
        n = self.n_mech
        serial_hydraulics(y, dy, n, self.T, self.cmd, self.hyd.fluid_array, self.hyd.P, self.pump, self.sp,
                          self.hyd.supply.pressure, self._x, self._xd, self._ratio, self._force,
                          self._hyd_force, self._tau)
        dy[n:2 * n] = pin.aba(self.model, self.data, y[:n], y[n:2 * n], self._tau)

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

    @property
    def joint_names(self):
        return self.robot.joint_names

    def _actuator_motion(self, q, qd):
        transmission(q, qd, self.T, self._x, self._xd, self._ratio)

    def _generalised_effort(self, q, actuator_effort):
        return self._ratio * actuator_effort

    def _stop_jacobian(self, q):
        x, xd, ratio = np.empty(self.n_act), np.empty(self.n_act), np.empty(self.n_act)
        transmission(q, np.zeros(self.n_mech), self.T, x, xd, ratio)
        return np.diag(ratio), self.robot.inverse_mass_matrix(q)
