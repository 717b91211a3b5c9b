"""Inverse-dynamics feedforward: reference (q_d, q̇_d, q̈_d) → joint effort and actuator effort.

* Serial robots (:class:`Feedforward`): τ_ff = ID(q_d, q̇_d, q̈_d) (Newton–Euler, seed 000 §4) and
  F_ff = τ_ff / ratio(q_d) through each joint's transmission (seed 000 eq. 14–15 for cylinders on
  linkages; F_ff = τ_ff for direct drives).
* The parallel platform (:class:`PlatformFeedforward`): F_ff = the leg forces of the thesis'
  Newton–Euler inverse dynamics (eq. 2.22–2.41, with the payload; the compiled twin of Platform3)
  and τ_ff = J⁻ᵀ·F_ff, the generalised forces on (z, α, β).

:func:`load_feedforward` picks one from a description name. No rclpy.
"""
from __future__ import annotations

import numpy as np

from hydro_common.paths import read_description

from .compiled_platform import CompiledPlatform3
from .parallel import Platform3
from .robot import Robot


class Feedforward:
    def __init__(self, robot: Robot, method: str = "nerm"):
        self.robot = robot
        self.method = method
        self.nq = robot.nq

    def compute(self, reference: np.ndarray) -> np.ndarray:
        """reference (3 or 4, nq) rows q_d, q̇_d, q̈_d[, q⃛_d] → (2, nq) rows τ_ff, F_ff (a new array)."""
        q, qd, qdd = reference[0], reference[1], reference[2]
        tau = self.robot.inverse_dynamics(q, qd, qdd, self.method)
        out = np.empty((2, self.robot.nq))
        out[0] = tau
        out[1] = self.robot.actuator_efforts(q, tau)
        return out


class PlatformFeedforward:
    """The platform's feedforward rows (τ_ff = J⁻ᵀF_ff on z, α, β; F_ff the leg forces)."""

    def __init__(self, platform, payload=None, compiled: bool = True):
        self.platform = CompiledPlatform3(platform) if compiled else platform
        self.payload = payload
        self.nq = 3

    def compute(self, reference: np.ndarray) -> np.ndarray:
        q, qd, qdd = (np.ascontiguousarray(r, dtype=float) for r in reference[:3])
        out = np.empty((2, 3))
        out[1] = self.platform.inverse_dynamics(q, qd, qdd, self.payload)
        out[0] = self.platform.inverse_jacobian(q).T @ out[1]
        return out


def load_feedforward(name, method: str = "nerm"):
    """The feedforward of a robot or platform description (config/robots/<name>.yaml, a path, or a
    (path, description) pair such as hydro_sim.plant.variant_description returns)."""
    path, desc = name if isinstance(name, tuple) else read_description(name)
    if desc.get("type") == "parallel_platform":
        return PlatformFeedforward(Platform3(desc, desc.get("name", path.stem)))
    return Feedforward(Robot(desc, path.parent), method)
