"""Platform3's dynamics interface on the compiled kernels of :mod:`hydro_dynamics.parallel_kernels`
(no rclpy): the same calls as :class:`hydro_dynamics.parallel.Platform3`, one pose and motion at a
time, about a microsecond each; tests/test_platform_fast.py keeps the two equal.
"""
from __future__ import annotations

import numpy as np

from .parallel import LegState, Platform3, PlatformError
from .parallel_kernels import (OK, SINGULAR, energy, forward_dynamics, inverse_dynamics, inverse_jacobian,
                               leg_states, mass_matrix, pack)


class CompiledPlatform3:
    """Platform3's dynamics interface (one pose and motion per call, no batch axis) on the kernels:
    ``CompiledPlatform3(load_platform("platform3"))``. Kinematic and workspace functions not listed
    here (forward_kinematics, workspace) are the reference's."""

    def __init__(self, platform: Platform3):
        self.platform = platform
        self.name = platform.name
        self.params = pack(platform)               # default payload
        self.gravity = platform.gravity

    def __getattr__(self, name):                   # geometry attributes (min_length, p_a, …)
        return getattr(self.platform, name)

    def _params(self, payload):
        return self.params if payload is None or (isinstance(payload, str) and payload == "default") \
            else pack(self.platform, payload)

    def _raise(self, status, q, length=None):
        if status == SINGULAR:
            raise PlatformError(f"singular pose q = {np.asarray(q).tolist()}")
        if status != OK:
            # the reference's message (leg number, length and range)
            self.platform._check_lengths(self.platform.leg_lengths(q, check=False))
            raise PlatformError(f"pose unreachable: leg {status}")

    @staticmethod
    def _vec(x):
        return np.ascontiguousarray(x, dtype=float)

    def legs(self, q, qd=(0.0, 0.0, 0.0), qdd=(0.0, 0.0, 0.0), check: bool = True) -> LegState:
        st = LegState(*(np.empty((3, 3)) for _ in range(3)), np.empty(3), np.empty((3, 3)), np.empty((3, 3)),
                      np.empty(3), np.empty(3), np.empty((3, 3)), np.empty((3, 3)))
        p = self.params
        status = leg_states(self._vec(q), self._vec(qd), self._vec(qdd), p.p_a, p.b, p.geo, check, st.a, st.r,
                            st.n, st.length, st.a_dot, st.a_ddot, st.rate, st.acc, st.omega, st.alpha)
        self._raise(status, q)
        return st

    def leg_lengths(self, q, check: bool = True):
        return self.legs(q, check=check).length

    def leg_velocities(self, q, qd):
        return self.legs(q, qd).rate

    def leg_accelerations(self, q, qd, qdd):
        return self.legs(q, qd, qdd).acc

    def inverse_jacobian(self, q):
        out = np.empty((3, 3))
        p = self.params
        inverse_jacobian(self._vec(q), p.p_a, p.b, p.geo, out)
        return out

    def inverse_dynamics(self, q, qd, qdd, payload=None, gravity=None):
        p = self._params(payload)
        g = self.gravity if gravity is None else gravity
        out = np.empty(3)
        self._raise(inverse_dynamics(self._vec(q), self._vec(qd), self._vec(qdd), self._vec(g), p.p_a, p.b,
                                     p.geo, p.bodies, out), q)
        return out

    def mass_matrix(self, q, payload=None):
        p = self._params(payload)
        out = np.empty((3, 3))
        self._raise(mass_matrix(self._vec(q), p.p_a, p.b, p.geo, p.bodies, out), q)
        return out

    def forward_dynamics(self, q, qd, forces, payload=None):
        p = self._params(payload)
        out = np.empty(3)
        self._raise(forward_dynamics(self._vec(q), self._vec(qd), self._vec(forces), p.p_a, p.b, p.geo,
                                     p.bodies, out), q)
        return out

    def energy(self, q, qd, payload=None):
        p = self._params(payload)
        return energy(self._vec(q), self._vec(qd), p.p_a, p.b, p.geo, p.bodies)
