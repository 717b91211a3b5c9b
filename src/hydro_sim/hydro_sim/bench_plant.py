"""One actuator on a test bench as a plant (no rclpy): seed 002's servo cylinder (mass, damper c,
load spring K, force measured through the spring) with boundary components for component tests —
a velocity source, ports held at a pressure, any initial spool and pressures; state and
integration: :class:`hydro_sim.integrator.HydraulicPlant`."""
from __future__ import annotations

import numpy as np

from . import kernels as K
from .actuator import chamber_volumes, content_for_pressure, port_flows
from .integrator import HydraulicPlant
from .model import BenchModel


class ActuatorBench(HydraulicPlant):
    """One actuator on a test bench — seed 002's servo cylinder, or any cylinder or motor of a
    component test. The actuator (the single entry of ``hydraulics.actuators``, under any name) moves
    a mass (a motor: an inertia) against a damper c, a load spring K and a constant load; the
    measured force is K·(x − x₀) (seed 002: Hooke's law through the spring). Boundary components
    (``bench`` keys, docs/CONFIG.md):

    * ``motion: {velocity: [[t0, v0], [t1, v1], …]}`` — a velocity source: the actuator follows
      this piecewise-linear velocity (held after the last point) instead of its own dynamics;
    * ``initial_position``, ``initial_velocity``, ``initial_spool`` (−1 … 1),
      ``initial_pressures: [p_A, p_B]`` (Pa abs; the same as the actuator's own
      ``initial_pressures``, give one; default: holding the load, the other chamber at half supply);
    * a port held at a pressure is an actuator key, ``ports: {a: {pressure: …}}`` (hydraulics.py).
    """

    def __init__(self, desc, dt: float | None = None, x0: float | None = None):
        model = desc if isinstance(desc, BenchModel) else BenchModel(desc, dt=dt or 1e-3)
        super().__init__(model, dt)
        # the plant's own copies: an experiment may change the load while it runs (external_force)
        self.mass = model.mass
        self.damping = model.damping
        self.spring = model.spring
        self.spring_zero = model.spring_zero
        self.external_force = model.external_force      # constant, opposing extension
        self.profile = model.profile
        self._initial = (model.initial_velocity, model.initial_spool, model.initial_pressures)
        if self.profile is not None:
            self._stops[:] = False              # a velocity source is not stopped by the stops
            self._stop_idx = np.flatnonzero(self._stops)
            self._any_stops = False
        self.reset(float(model.q0[0]) if x0 is None else x0, model.initial_velocity)

    def prescribed_velocity(self, t):
        """(v, dv/dt) of the velocity source at time t (piecewise linear, held at the ends)."""
        tt, vv = self.profile[:, 0], self.profile[:, 1]
        if len(tt) == 1 or t <= tt[0] or t >= tt[-1]:
            return float(np.interp(t, tt, vv)), 0.0
        k = int(np.searchsorted(tt, t, side="right")) - 1
        return float(np.interp(t, tt, vv)), float((vv[k + 1] - vv[k]) / (tt[k + 1] - tt[k]))

    def _rhs(self, y, dy):
        if self.profile is not None:
            v, acc = self.prescribed_velocity(self._time)
            self._x[0], self._xd[0] = y[0], v
            self._hydraulics(y, dy)
            dy[0], dy[1] = v, acc
            return
        self._x[0], self._xd[0] = y[0], y[1]
        self._hydraulics(y, dy)
        dy[0] = y[1]
        dy[1] = (self._force[0] - self.damping * y[1] - self.load_force(y[0])) / self.mass

    def step(self, volts=None):
        y = super().step(volts)
        if self.profile is not None:       # the velocity state is the source's, not integrated
            y[1] = self.prescribed_velocity(self.t)[0]
        return y

    def load_force(self, x):
        """Force the load exerts against extension: spring plus the constant load."""
        return self.spring * (x - self.spring_zero) + self.external_force

    def reset(self, x0, v0=None):
        v_init, spool, pressures = self._initial
        v0 = v_init if v0 is None else v0
        if self.profile is not None:
            v0 = self.prescribed_velocity(0.0)[0]
        self.t = self._time = 0.0
        self.neutral()
        self.y = np.zeros(self.size)
        self.y[0], self.y[1] = x0, v0
        self._x[0] = x0
        if self.pump:
            self.y[-2] = content_for_pressure(self.hyd.supply.pressure, self.sp[1], self.hyd.fluid)
        _, _, S, _ = self._split(self.y)
        S[:] = self.hyd.initial_states(np.array([x0]), np.array([self.load_force(x0)]), self.hyd.supply.pressure)
        if pressures is not None:
            v_a, v_b = chamber_volumes(self.hyd.params[0], x0)
            S[0, K.MA] = content_for_pressure(pressures[0], v_a, self.hyd.fluid)
            S[0, K.MB] = content_for_pressure(pressures[1], v_b, self.hyd.fluid)
        S[0, K.SPOOL] = S[0, K.DRIVER] = spool
        self.cmd[0] = spool
        self._choose_substeps(np.array([[self.mass]]), np.ones(1), stiffness=self.spring, damping=self.damping)

    def _actuator_motion(self, q, qd):
        self._x[0], self._xd[0] = q[0], qd[0]

    def _generalised_effort(self, q, actuator_effort):
        return actuator_effort.copy()

    def _stop_jacobian(self, q):
        return np.ones((1, 1)), np.array([[1.0 / self.mass]])

    def measured_force(self) -> float:
        """The bench's force sensor: the load spring's force K·(x − x₀) (seed 002, Hooke's law)."""
        return self.spring * (self.y[0] - self.spring_zero)

    def port_flows(self):
        """(Q_A, Q_B): the valve's flow into port A and out of port B at the current state (m³/s)."""
        o = self.outputs()
        return port_flows(self.hyd.params[0], o.spool[0], o.p_a[0], o.p_b[0], self.supply_pressure(),
                          self.hyd.fluid)
