"""Tracking metrics of a run (no rclpy): IAE (thesis ch. 4: Σ|e|·T_s), RMS and max error, the
hydraulic-manipulator literature's ρ = max‖e‖ / max‖q̇‖ (Mattila et al., "A survey on control of
hydraulic robotic manipulators with projection to future trends", IEEE/ASME TMech 2017), and the
fraction of time a valve saturates.

ρ mixes units when a robot has revolute and prismatic joints, and its start-up transient (the
first correction from rest, where ‖q̇‖ is still small) sets it for every controller alike; so
``rho_settled`` gives it per joint type — revolute in rad per rad/s, prismatic in m per m/s — over
the run after a settling window (:data:`SETTLE`, s), the velocities those of the machine."""
from __future__ import annotations

import numpy as np

#: s: the start of a run left out of ``rho_settled`` (the transient from rest)
SETTLE = 1.0


def rho_by_type(t, err, velocity, kinds, settle: float = SETTLE) -> dict:
    """ρ = max‖e‖ / max‖q̇‖ per joint type over t ≥ t₀ + settle (module docstring)."""
    t, err, velocity = np.asarray(t), np.asarray(err), np.asarray(velocity)
    keep = t >= t[0] + settle
    if not keep.any():
        keep = np.ones_like(t, dtype=bool)
    out = {}
    for kind in sorted(set(kinds)):
        cols = [i for i, k in enumerate(kinds) if k == kind]
        vmax = np.linalg.norm(velocity[keep][:, cols], axis=1).max()
        out[kind] = float(np.linalg.norm(err[keep][:, cols], axis=1).max() / vmax) if vmax > 0 else float("nan")
    return out


def tracking_metrics(t, actual, desired, velocity, volts=None, limit=None, kinds=None,
                     settle: float = SETTLE) -> dict:
    """Per column (joint or cylinder) metrics of actual vs desired over time t (rows); with
    ``kinds`` ('revolute'/'prismatic' per column) also ``rho_settled`` per joint type."""
    t, actual, desired = np.asarray(t), np.asarray(actual), np.asarray(desired)
    err = actual - desired
    dt = np.diff(t, prepend=t[0] - (t[1] - t[0] if len(t) > 1 else 0.0))
    out = {"iae": (np.abs(err) * dt[:, None]).sum(axis=0).tolist(),
           "rms": np.sqrt(np.mean(err ** 2, axis=0)).tolist(),
           "max_error": np.abs(err).max(axis=0).tolist()}
    vmax = np.linalg.norm(np.asarray(velocity), axis=1).max()
    out["rho"] = float(np.linalg.norm(err, axis=1).max() / vmax) if vmax > 0 else float("nan")
    if kinds is not None:
        out["rho_settled"] = rho_by_type(t, err, velocity, kinds, settle)
        out["settle_s"] = settle
    if volts is not None and limit is not None:
        sat = np.abs(np.asarray(volts)) >= 0.999 * np.asarray(limit)
        out["saturation_fraction"] = sat.mean(axis=0).tolist()
    return out
