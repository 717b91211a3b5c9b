"""The per-point JointTrajectory checks and spline of hydro_control.joint_trajectory before issue 22.4
vectorised them (commit 4b5f015's from_message, _segment and path_samples, verbatim but for these
imports): the reference test_joint_trajectory_vectorised compares the new code with. Not used by
the package."""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from hydro_control.joint_trajectory import TrajectoryError, cubic, evaluate, linear, quintic


def _time(t) -> float:
    return float(t.sec) + float(t.nanosec) * 1e-9


class JointTrajectorySpline:
    """The reference of one accepted JointTrajectory: ``spline(t)`` → (4, nq) rows in the model's
    joint order. Built by :func:`from_message` (which validates); ``knots`` are the absolute times of
    the lead-in start and of every point, ``segments`` the (t_a, t_b, coefficients) pieces."""

    def __init__(self, segments, hold):
        self.segments = segments                      # [(t_a, t_b, c (6, n))], contiguous, increasing
        self.hold = np.asarray(hold, float)           # the last point's positions
        self.start = segments[0][0] if segments else math.inf
        self.end = segments[-1][1] if segments else -math.inf
        self._bounds = np.array([s[0] for s in segments])

    @property
    def knots(self):
        return [s[0] for s in self.segments] + [self.end]

    def __call__(self, t: float) -> np.ndarray:
        if not self.segments or t >= self.end:
            rows = np.zeros((4, self.hold.size))
            rows[0] = self.hold
            return rows
        i = max(int(np.searchsorted(self._bounds, t, side="right")) - 1, 0)
        ta, _, c = self.segments[i]
        return evaluate(c, max(t - ta, 0.0))


def from_message(msg, model_joints, now: float, current, limits: Callable | None = None
                 ) -> JointTrajectorySpline:
    """Validate a JointTrajectory and build its spline.

    ``model_joints``: the model's joint names (the reference's column order); ``now``: the reception
    time t_r on the reference's time axis (the first time the new spline is sampled); ``current``:
    the current reference rows at t_r ((≥ 3, nq): q, q̇, q̈), the lead-in's start and the hold of the
    joints the message does not name; ``limits``: ``limits(q (m, nq)) → reason or None``
    (:func:`plant_limits`). Raises TrajectoryError with the reason."""
    model_joints = list(model_joints)
    nq = len(model_joints)
    current = np.asarray(current, float)
    names = list(msg.joint_names)
    if not names:
        raise TrajectoryError("no joint_names")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise TrajectoryError(f"duplicate joint name(s) {dup}")
    unknown = [n for n in names if n not in model_joints]
    if unknown:
        raise TrajectoryError(f"unknown joint(s) {unknown} (this robot has {model_joints})")
    points = list(msg.points)
    if not points:
        raise TrajectoryError("no points")
    cols = [model_joints.index(n) for n in names]
    n = len(names)
    times, q, v, a = [], [], [], []
    for i, p in enumerate(points):
        pos, vel, acc = (np.asarray(list(x), float) for x in (p.positions, p.velocities, p.accelerations))
        if pos.size != n:
            raise TrajectoryError(f"point {i}: {pos.size} positions for {n} joint names")
        for what, x in (("velocities", vel), ("accelerations", acc)):
            if x.size not in (0, n):
                raise TrajectoryError(f"point {i}: {x.size} {what} for {n} joint names (give {n} or none)")
        if acc.size and not vel.size:
            raise TrajectoryError(f"point {i}: accelerations without velocities")
        if len(p.effort):
            raise TrajectoryError(f"point {i}: efforts are not supported (a position reference)")
        for what, x in (("positions", pos), ("velocities", vel), ("accelerations", acc)):
            if not np.all(np.isfinite(x)):
                raise TrajectoryError(f"point {i}: {what} not finite: {x.tolist()}")
        t = _time(p.time_from_start)
        if t < 0.0:
            raise TrajectoryError(f"point {i}: negative time_from_start {t}")
        if times and t <= times[-1]:
            raise TrajectoryError(f"time_from_start not strictly increasing: point {i - 1} at {times[-1]} s, "
                                  f"point {i} at {t} s")
        times.append(t)
        q.append(pos), v.append(vel if vel.size else None), a.append(acc if acc.size else None)
    if v[-1] is not None and np.any(np.abs(v[-1]) > np.finfo(np.float32).eps):
        j = int(np.argmax(np.abs(v[-1]) > np.finfo(np.float32).eps))
        raise TrajectoryError(f"velocity of the last point is not zero: joint {names[j]} {v[-1][j]}")
    stamp = _time(msg.header.stamp)
    start = now if stamp == 0.0 else stamp
    if start + times[-1] < now:
        raise TrajectoryError(f"trajectory with start time {start} s ends in the past ({start + times[-1]} s "
                              f"< {now} s)")

    def full(values, fill):               # the message's columns into the model's joint order
        row = fill.copy()
        row[cols] = values
        return row
    hold, zero = current[0].copy(), np.zeros(nq)
    Q = [full(x, hold) for x in q]
    V = [None if x is None else full(x, zero) for x in v]
    A = [None if x is None else full(x, zero) for x in a]
    T_abs = [start + t for t in times]
    segments = []
    # the lead-in: from the current reference at t_r to the first point (if that is later)
    if T_abs[0] > now:
        segments.append((now, T_abs[0], _segment(current[0], current[1], current[2],
                                                 Q[0], V[0], A[0], T_abs[0] - now)))
    for k in range(len(points) - 1):
        segments.append((T_abs[k], T_abs[k + 1], _segment(Q[k], V[k], A[k],
                                                          Q[k + 1], V[k + 1], A[k + 1], T_abs[k + 1] - T_abs[k])))
    # a trajectory that began in the past: drop the segments that are over
    segments = [s for s in segments if s[1] > now]
    spline = JointTrajectorySpline(segments, Q[-1])
    if limits is not None:
        reason = limits(path_samples(spline, Q))
        if reason:
            raise TrajectoryError(f"beyond the joint limits: {reason}")
    return spline


def _segment(qa, va, aa, qb, vb, ab, T):
    """JTC's choice per segment: quintic if both ends carry velocities and accelerations, cubic if
    both carry velocities, else linear. The lead-in's start (the current reference, a_is_point None)
    carries q, q̇, q̈, as JTC zero-fills the start state's missing derivatives."""
    has_v = vb is not None and va is not None
    has_a = has_v and ab is not None and aa is not None
    if has_a:
        return quintic(qa, va, aa, qb, vb, ab, T)
    if has_v:
        return cubic(qa, va, qb, vb, T)
    return linear(qa, qb, T)


def path_samples(spline: JointTrajectorySpline, knots_q, per_segment: int = 16) -> np.ndarray:
    """Positions (m, nq) to check against the limits: every point, and each segment sampled at
    ``per_segment`` interior times plus its interior extrema (roots of q̇, per joint), so a cubic or
    quintic that overshoots between in-limit points is caught."""
    rows = [np.asarray(x, float) for x in knots_q]
    for ta, tb, c in spline.segments:
        T = tb - ta
        taus = list(np.linspace(0.0, T, per_segment + 2))
        dc = (np.arange(1, 6)[:, None] * c[1:])                   # q̇ coefficients, degree 4
        for j in range(c.shape[1]):
            coeffs = dc[:, j][::-1]
            if np.any(coeffs[:-1] != 0.0):
                nz = np.flatnonzero(coeffs)
                roots = np.roots(coeffs[nz[0]:]) if nz.size else []
                taus += [r.real for r in roots if abs(r.imag) < 1e-9 and 0.0 < r.real < T]
        rows += [evaluate(c, tau)[0] for tau in taus]
    return np.array(rows)

