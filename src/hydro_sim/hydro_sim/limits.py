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


_NEAR = 1e-9        # m: far more than the rounding of leg_lengths' batch form, far less than any stroke


def leg_lengths(platform, poses) -> np.ndarray:
    """(m, 3) leg lengths of m poses (z, α, β) of a Platform3 — its leg_lengths (l_i = ‖(0, 0, z) +
    R_y(β)·R_x(α)·ᴾa_i − b_i‖) over all poses at once (equal to rounding)."""
    z, alpha, beta = np.asarray(poses, float).T
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    out = np.empty((len(z), 3))
    p_a, b = np.asarray(platform.p_a, float), np.asarray(platform.b, float)
    for i, ((px, py, pz), (bx, by, bz)) in enumerate(zip(p_a, b)):
        x = cb * px + sb * (sa * py + ca * pz) - bx
        y = ca * py - sa * pz - by
        h = cb * (sa * py + ca * pz) - sb * px + z - bz
        out[:, i] = np.sqrt(x * x + y * y + h * h)
    return out


def plant_limits(plant) -> Callable | None:
    """The position limits of a plant's model: a serial robot's URDF limits
    (robot.model.lowerPositionLimit / upperPositionLimit), the platform's leg-length range (every
    pose's legs within [min_length, min_length + stroke]), a bench cylinder's stroke [0, stroke].
    Each checks all rows at once (a trajectory's path samples: 190 000 rows for 10 000 points) and
    names the first row beyond a limit."""
    names = list(plant.joint_names)
    robot = getattr(plant, "robot", None)
    if robot is not None:
        return box_limits(names, robot.model.lowerPositionLimit, robot.model.upperPositionLimit)
    platform = getattr(plant, "platform", None)
    if platform is not None:
        lo, hi = platform.min_length, platform.max_length

        def legs(q):
            poses = np.atleast_2d(np.asarray(q, float))
            # every pose at once; the poses within 1e-9 m of a bound (or beyond) then one by one with
            # the platform's own leg_lengths, in order: the first bad one is the one a loop finds
            length = leg_lengths(platform, poses)
            near = np.flatnonzero(((length < lo + _NEAR) | (length > hi - _NEAR)).any(axis=1))
            for pose in poses[near]:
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
