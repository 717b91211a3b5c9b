"""The 3-DOF parallel platform as a plant (no rclpy): its forward dynamics (thesis eq. 2.47–2.52)
driven by the three leg cylinders; state and integration: :class:`hydro_sim.integrator.HydraulicPlant`,
on the fast path one compiled call per RK4 stage or run of sub-steps (:mod:`hydro_sim.platform_kernels`)."""
from __future__ import annotations

import numpy as np

from hydro_dynamics import parallel_kernels
from hydro_dynamics.parallel import PlatformError

from . import platform_kernels
from .actuator import content_for_pressure
from .integrator import HydraulicPlant
from .model import PlatformModel


class PlatformPlant(HydraulicPlant):
    """The 3-DOF parallel platform driven by its three leg cylinders (x_i = l_i − retracted length).

    ``fast`` (default): one RK4 stage is one compiled call (hydro_sim.platform_kernels on
    hydro_dynamics.parallel_kernels, the compiled twin of Platform3); ``fast=False`` runs the numpy
    reference Platform3 instead (tests/test_platform_fast.py keeps the two equal to round-off)."""

    def __init__(self, platform, dt: float | None = None, q0=None, payload=None, fast: bool = True):
        """``platform``: a :class:`~hydro_sim.model.PlatformModel` (its payload and ``fast``), or a
        Platform3 with ``payload`` and ``fast``; it starts at ``q0`` (default the model's)."""
        model = (platform if isinstance(platform, PlatformModel)
                 else PlatformModel(platform, dt=dt or 1e-3, payload=payload, fast=fast))
        super().__init__(model, dt)
        self.platform = model.platform
        self.payload = model.payload
        self.retracted = model.retracted.copy()
        #: an external load on the platform as equivalent axial leg forces (N; f·l̇ = F·v, e.g.
        #: hydro_dynamics.milling.platform_load), held over each step, added to the actuator forces
        #: in the forward dynamics; zero unless a disturbance sets it (experiments, plant_node)
        self.external_leg_force = np.zeros(3)
        self._pk_total = np.zeros(3)
        self.fast = model.fast
        if self.fast:
            self._pk = model.pk
            self._pk_work = np.zeros((parallel_kernels.work_rows(len(self._pk.bodies)), 3))
            self._pk_jinv = np.zeros((3, 3))
            self._pk_leg_rates = parallel_kernels.leg_rates_work
            self._pk_inverse_jacobian = parallel_kernels.inverse_jacobian
            self._platform_rhs = platform_kernels.platform_rhs
            self._platform_substeps = platform_kernels.platform_substeps
        self.reset(model.q0 if q0 is None else q0)

    def _legs(self, q, qd):
        if self.fast:
            pk = self._pk
            self._pk_leg_rates(q, qd, pk.p_a, pk.b, pk.geo, False, self._x, self._xd, self._pk_work)
            self._x -= self.retracted
            return
        st = self.platform.legs(q, qd, check=False)
        self._x[:] = st.length - self.retracted
        self._xd[:] = st.rate

    def _rhs(self, y, dy):
        if self.fast:
            pk = self._pk
            status = self._platform_rhs(y, dy, pk.p_a, pk.b, pk.geo, pk.bodies, self.retracted, self.cmd,
                                        self.hyd.fluid_array, self.hyd.P, self.pump, self.sp,
                                        self.hyd.supply.pressure, self._x, self._xd, self._force,
                                        self._hyd_force, self._pk_work, self.external_leg_force, self._pk_total)
            if status:
                self._dynamics_failed(y, status)
            return
        q, qd = y[:3], y[3:6]
        self._legs(q, qd)
        self._hydraulics(y, dy)
        dy[:3] = qd
        dy[3:6] = self.platform.forward_dynamics(q, qd, self._force + self.external_leg_force, self.payload,
                                                 check=False)     # a stage may reach past an end stop

    def step(self, volts=None):
        """As HydraulicPlant.step (the same RK4 sub-steps and stop enforcement); on the fast path the
        sub-steps between stop contacts run as one compiled call (platform_kernels.platform_substeps)."""
        self._check_reach()                 # a state out of reach (set from outside) is an error
        if not self.fast:
            super().step(volts)
            self._check_reach()
            return self.y
        if volts is not None:
            self.set_valves(volts)
        pk, (k1, k2, k3, k4, tmp) = self._pk, self._work
        h = self.dt / self.substeps
        self.contact_impulse[:] = 0.0
        done = 0
        while done < self.substeps:
            count, touched, status = self._platform_substeps(
                self.y, self.substeps - done, h, k1, k2, k3, k4, tmp, pk.p_a, pk.b, pk.geo, pk.bodies,
                self.retracted, self.cmd, self.hyd.fluid_array, self.hyd.P, self.pump, self.sp,
                self.hyd.supply.pressure, self._x, self._xd, self._force, self._hyd_force, self._pk_work,
                self._stops, self._stroke, self.external_leg_force, self._pk_total)
            if status:
                self._dynamics_failed(self.y, status)
            done += count
            if touched:
                self._enforce_stops(self.y)
        self.t += self.dt
        self._time = self.t
        self.contact_force = self.contact_impulse / self.dt
        if not np.all(np.isfinite(self.y)):
            raise FloatingPointError("plant state became non-finite")
        self._check_reach()
        return self.y

    REACH_TOL = 1e-6     # m: how far past an end stop a leg may be after a step (stops hold it at 0)

    def _check_reach(self):
        """After a step: every leg within its stroke (the end stops keep it there). The RK stages
        in between may reach past a stop by O(ẋ·h) — their dynamics do not check the range — but a
        state out of the legs' reach (set from outside, or stops that failed) is the reference's
        PlatformError."""
        self._legs(self.y[:3], self.y[3:6])
        if np.any(self._x < -self.REACH_TOL) or np.any(self._x > self._stroke + self.REACH_TOL):
            self.platform.leg_lengths(self.y[:3])          # raises "pose unreachable: leg i length …"

    def _dynamics_failed(self, y, status):
        """A compiled stage met an unreachable or singular pose: raise the reference's PlatformError."""
        self.platform.forward_dynamics(y[:3], y[3:6], self._force, self.payload, check=False)
        raise PlatformError(f"platform forward dynamics failed (status {status}) at q = {y[:3].tolist()}")

    def reset(self, q0, qd0=None):
        q0 = np.asarray(q0, dtype=float)
        qd0 = np.zeros(3) if qd0 is None else np.asarray(qd0, dtype=float)
        self.t = 0.0
        self.neutral()
        self.y = np.zeros(self.size)
        self.y[:3], self.y[3:6] = q0, qd0
        self._legs(q0, qd0)
        if self.pump:
            self.y[-2] = content_for_pressure(self.hyd.supply.pressure, self.sp[1], self.hyd.fluid)
        effort = self.platform.inverse_dynamics(q0, np.zeros(3), np.zeros(3), self.payload)
        _, _, S, _ = self._split(self.y)
        S[:] = self.hyd.initial_states(self._x, effort, self.hyd.supply.pressure)
        jinv = self.platform.inverse_jacobian(q0)
        # mass_matrix maps q̈ → leg forces and l̈ ≈ J⁻¹ q̈, so the leg-space inertia is M·J
        m_leg = self.platform.mass_matrix(q0, self.payload) @ np.linalg.inv(jinv)
        self._choose_substeps(0.5 * (m_leg + m_leg.T), np.ones(3))

    def _actuator_motion(self, q, qd):
        self._legs(q, qd)

    def _generalised_effort(self, q, actuator_effort):
        if self.fast:
            pk = self._pk
            self._pk_inverse_jacobian(q, pk.p_a, pk.b, pk.geo, self._pk_jinv)
            return self._pk_jinv.T @ actuator_effort
        return self.platform.inverse_jacobian(q).T @ actuator_effort    # generalised forces J⁻ᵀ·F

    def _stop_jacobian(self, q):
        """ẋ = J⁻¹q̇ (the leg rates) and the inverse of the symmetric mass matrix J⁻ᵀ·M of (z, α, β)."""
        jinv = self.platform.inverse_jacobian(q)
        m_q = jinv.T @ self.platform.mass_matrix(q, self.payload, check=False)   # at a stop, or just past it
        return jinv, np.linalg.inv(0.5 * (m_q + m_q.T))
