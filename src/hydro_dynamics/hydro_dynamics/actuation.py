"""How each joint is driven: actuator type and transmission (no rclpy).

The transmission maps actuator effort to joint effort, ``tau = ratio(q) · F``: a cylinder on a
triangle linkage has ratio dl/dθ (seed 000 eq. 14–15), a motor behind a reducer the gear ratio,
a direct drive (prismatic cylinder, swing motor) 1. One description serves plant, feedforward and
controllers.
"""
from __future__ import annotations

from dataclasses import dataclass

from hydro_common.descriptions import RobotActuator
from hydro_common.schema import validate

from .linkage import CylinderLinkage


@dataclass(frozen=True)
class Transmission:
    kind: str                         # "direct", "reducer" or "linkage"
    gear_ratio: float = 1.0
    linkage: CylinderLinkage | None = None

    def ratio(self, q_joint):
        """Joint effort per unit actuator effort at joint position q_joint."""
        if self.linkage is not None:
            return self.linkage.arm(q_joint)
        return self.gear_ratio

    def actuator_effort(self, q_joint, tau_joint):
        """Actuator thrust/torque that produces joint effort tau_joint (virtual work)."""
        return tau_joint / self.ratio(q_joint)

    def joint_effort(self, q_joint, actuator_effort):
        return actuator_effort * self.ratio(q_joint)


@dataclass(frozen=True)
class Actuator:
    name: str
    joint: str
    kind: str                         # cylinder, motor, swing_motor, ...
    transmission: Transmission


def parse_actuator(spec: dict | RobotActuator, where: str) -> Actuator:
    """An actuator entry of a robot description (schema: hydro_common.descriptions.RobotActuator)."""
    spec = validate(RobotActuator, spec, where)
    tr = spec.transmission
    if tr.type == "direct":
        transmission = Transmission("direct")
    elif tr.type == "reducer":
        transmission = Transmission("reducer", gear_ratio=tr.ratio)
    else:
        transmission = Transmission("linkage", linkage=CylinderLinkage(tr.a, tr.b, tr.phi0))
    return Actuator(spec.name, spec.joint, spec.type, transmission)
