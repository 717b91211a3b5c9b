"""The joint ↔ actuator transmissions of a serial robot as a table and one compiled function (no rclpy).

A row of the table ``T`` per actuator: kind (direct, reducer, triangle linkage), gear ratio, offset
(the piston position at q = 0, or a linkage's retracted length), the linkage's sides a, b and angle
offset φ0. :func:`transmission` maps (q, q̇) to the actuator positions, velocities and effort ratios;
the model (:mod:`hydro_sim.model`) and the serial plant (:mod:`hydro_sim.serial_plant`) share it.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from hydro_common.errors import ModelError

# transmission columns
T_KIND, T_RATIO, T_OFFSET, T_A, T_B, T_PHI0 = range(6)
DIRECT, REDUCER, LINKAGE = 0.0, 1.0, 2.0


@njit(cache=True)
def transmission(q, qd, T, x, xd, ratio):
    """Actuator position/velocity and the joint-effort ratio (τ = ratio·F) — the compiled twin of
    hydro_dynamics.actuation / linkage (l = √(a²+b²−2ab cos φ), dl/dθ = ab sin φ / l), which a test
    keeps equal."""
    for i in range(q.shape[0]):
        if T[i, T_KIND] == LINKAGE:
            phi = q[i] + T[i, T_PHI0]
            a, b = T[i, T_A], T[i, T_B]
            length = math.sqrt(a * a + b * b - 2.0 * a * b * math.cos(phi))
            r = a * b * math.sin(phi) / length
            x[i] = length - T[i, T_OFFSET]
        else:
            r = T[i, T_RATIO]
            x[i] = r * q[i] + T[i, T_OFFSET]
        ratio[i] = r
        xd[i] = r * qd[i]


def transmission_table(robot, hydraulics) -> np.ndarray:
    """The table T (one row per actuator) of a robot's transmissions and its actuators' specs; an
    actuator whose hydraulic type (cylinder or motor) contradicts the robot's is refused."""
    T = np.zeros((len(hydraulics.specs), 6))
    for i, (act, spec) in enumerate(zip(robot.actuators, hydraulics.specs)):
        tr = act.transmission
        if tr.linkage is not None:
            T[i] = [LINKAGE, 0.0, spec.params.retracted_length, tr.linkage.a, tr.linkage.b, tr.linkage.phi0]
        else:
            T[i] = [REDUCER if tr.kind == "reducer" else DIRECT, tr.gear_ratio, spec.position_at_zero, 0, 0, 0]
        if (spec.kind == "motor") != (act.kind in ("motor", "swing_motor")):
            raise ModelError(f"{robot.name}.hydraulics.actuators.{act.name}: type {spec.kind} does not "
                             f"match the robot's actuator type {act.kind}")
    return T
