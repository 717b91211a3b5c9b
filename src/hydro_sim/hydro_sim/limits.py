"""The position limits of a plant's model as a check function ``limits(q) -> reason or None``
(no rclpy): the plant node validates its start pose with it, the trajectory node every accepted
joint_trajectory (hydro_control.joint_trajectory)."""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .actuator import CYLINDER


def box_limits(names, lower, upper) -> Callable:
    """limits(q) for per-joint bounds (infinite bounds ignored)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)

    def check(q):
        q = np.atleast_2d(q)
        low, high = q < lower - 1e-12, q > upper + 1e-12
        if np.any(low | high):
            m, j = np.argwhere(low | high)[0]
            return (f"joint {names[j]} at {q[m, j]:.6g} outside [{lower[j]:.6g}, {upper[j]:.6g}]")
        return None
    return check


def plant_limits(plant) -> Callable | None:
    """The position limits of a plant's model: a serial robot's URDF limits
    (robot.model.lowerPositionLimit / upperPositionLimit), the platform's leg-length range (every
    pose's legs within [min_length, min_length + stroke]), a bench cylinder's stroke [0, stroke]."""
    names = list(plant.joint_names)
    robot = getattr(plant, "robot", None)
    if robot is not None:
        return box_limits(names, robot.model.lowerPositionLimit, robot.model.upperPositionLimit)
    platform = getattr(plant, "platform", None)
    if platform is not None:
        lo, hi = platform.min_length, platform.max_length

        def legs(q):
            for pose in np.atleast_2d(q):
                length = platform.leg_lengths(pose, check=False)
                bad = (length < lo - 1e-12) | (length > hi + 1e-12)
                if np.any(bad):
                    i = int(np.argmax(bad))
                    return (f"pose (z, α, β) = {np.round(pose, 6).tolist()} needs leg {i + 1} at "
                            f"{length[i]:.4f} m, outside [{lo}, {hi}] m")
            return None
        return legs
    params = getattr(getattr(plant, "hyd", None), "params", None)
    if params is not None and len(params) == len(names):
        cyl = [p.kind == CYLINDER for p in params]
        return box_limits(names, [0.0 if c else -math.inf for c in cyl],
                          [float(p.stroke) if c else math.inf for p, c in zip(params, cyl)])
    return None
