"""Reference sources for runs without the PBVS planner (no rclpy): functions t → (4, nq) rows
q_d, q̇_d, q̈_d, q⃛_d in the model's joint order (docs/topics.md ``reference``).

* ``seed000`` — the drive set of the robot YAML (seed 000 Table 2, ADAMS/RecurDyn STEP); q⃛ by a
  1 µs central difference of the analytic q̈ (exact for the direct drives, whose q̈ is linear in t
  inside the ramp; through the D2 linkage to O(h²)).
* ``T1`` … ``T4`` — the thesis' platform trajectories (hydro_dynamics.parallel.platform_trajectory).
* ``surface`` — the platform following a milling path over a bicubic Hermite surface (thesis §3.3,
  hydro_dynamics.surface_path.surface_trajectory).
* ``step`` — from the start position to ``target`` at ``start_time`` (seed 002: a 20 mm step).
* ``sine`` — q0 + amplitude·sin(2π f t) per joint (``amplitude``, ``frequency``: one value or one
  per joint).
* ``hold`` — the start position.
"""
from __future__ import annotations

import math

import numpy as np

from hydro_dynamics.parallel import platform_trajectory
from hydro_dynamics.trajectory import drive_trajectory

TRAJECTORIES = ("hold", "step", "sine", "seed000", "T1", "T2", "T3", "T4", "surface")


def _per_joint(value, n, name):
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        return np.full(n, arr[0])
    if arr.size != n:
        raise ValueError(f"'{name}' needs 1 or {n} values, got {arr.size}")
    return arr


def make_reference(model, name: str, q0=None, amplitude=0.05, frequency=0.5, target=None,
                   start_time=0.0):
    """The reference function of trajectory ``name`` for a model (hydro_sim.model.load_model, or a
    plant: its model) in its joints, from ``q0`` (default the model's start pose ``model.q0``)."""
    n = model.n_mech
    q0 = np.asarray(model.q0 if q0 is None else q0, dtype=float).copy()
    if name == "hold":
        rows = np.zeros((4, n))
        rows[0] = q0
        return lambda t: rows.copy()
    if name == "step":
        goal = q0 if target is None else _per_joint(target, n, "target")

        def step(t):
            rows = np.zeros((4, n))
            rows[0] = goal if t >= start_time else q0
            return rows
        return step
    if name == "sine":
        amp, freq = _per_joint(amplitude, n, "amplitude"), _per_joint(frequency, n, "frequency")
        w = 2 * math.pi * freq

        def sine(t):
            s, c = np.sin(w * (t - start_time)), np.cos(w * (t - start_time))
            on = t >= start_time
            return np.vstack([q0 + on * amp * s, on * amp * w * c, -on * amp * w**2 * s, -on * amp * w**3 * c])
        return sine
    if name in ("T1", "T2", "T3", "T4", "surface"):
        if n != 3:
            raise ValueError(f"trajectory {name} is the platform's (z, α, β); this robot has {n} joints")

        def platform(t):
            return np.vstack([r[0] for r in platform_trajectory(name, t)])
        return platform
    if name == "seed000":
        robot = getattr(model, "robot", None)
        if robot is None or "seed000" not in robot.description.get("drives", {}):
            raise ValueError("trajectory 'seed000' needs a robot with drives.seed000 (hdhsm7)")
        h = 1e-6

        def drives(t):
            q, qd, qdd = (x[0] for x in drive_trajectory(robot, "seed000", [t]))
            _, _, qdd_p = drive_trajectory(robot, "seed000", [t + h])
            _, _, qdd_m = drive_trajectory(robot, "seed000", [max(t - h, 0.0)])
            jerk = (qdd_p[0] - qdd_m[0]) / (t + h - max(t - h, 0.0))
            return np.vstack([q, qd, qdd, jerk])
        return drives
    raise ValueError(f"unknown trajectory {name!r} (one of {', '.join(TRAJECTORIES)})")
