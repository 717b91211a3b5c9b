"""JointTrajectory (trajectory_msgs) → the stamped ``reference`` rows, interpolated as ros2_controllers'
JointTrajectoryController (JTC) does with its default ``interpolation_method: splines`` (no rclpy).

The message is read through plain attributes (``joint_names``, ``points[i].positions``,
``.velocities``, ``.accelerations``, ``.effort``, ``.time_from_start.sec/.nanosec``,
``header.stamp.sec/.nanosec``), so the rclpy message, a rosbags message or a test double all work.

Interpolation, per segment between two points a → b of duration T (JTC ``Trajectory::sample`` and
``interpolate_between_points``):

* both points carry positions only → **linear**: q = q_a + (q_b − q_a)·τ/T, q̇ constant, q̈ = q⃛ = 0
  (the velocity jumps at the knots, as in JTC);
* both carry velocities (no accelerations) → **cubic Hermite** through (q_a, q̇_a) and (q_b, q̇_b):
  q, q̇ continuous at the knots, q̈ jumps, q⃛ constant in the segment;
* both carry velocities and accelerations → **quintic** through (q, q̇, q̈) at both ends: q, q̇, q̈
  continuous.
A segment whose two points carry different fields uses the lower degree (JTC: ``has_velocity`` is
true only when both points have velocities).

Timing: the trajectory starts at ``header.stamp`` (zero = the reception time, as JTC); point i is
due at start + time_from_start_i. From the reception time t_r to the first point a lead-in segment
starts from the current reference (q, q̇, q̈ at t_r; JTC's ``state_before_traj_msg`` with open-loop
control, i.e. the last command), with the degree the first point allows. Between knots k and k+1 the
segment k applies (t_k ≤ t < t_{k+1}); after the last point the last position is held with zero
derivatives (JTC holds the last point).

Joints: any order and any subset of the model's joints; a joint the message does not name holds the
current reference position (JTC ``fill_partial_goal``: current position, zero velocity and
acceleration where the points carry them).

A malformed trajectory raises :class:`TrajectoryError` with the reason: no joints, a duplicate or
unknown joint, no points, field sizes that do not match the joint names, accelerations without
velocities, efforts, non-finite values, negative or non-increasing times, a non-zero velocity at the
last point (JTC's default ``allow_nonzero_velocity_at_trajectory_end: false``), an end in the past
(non-zero stamp), or positions beyond the robot's limits anywhere on the interpolated path
(:func:`plant_limits`).
"""
from __future__ import annotations

import array
import math
from typing import Callable

import numpy as np

# the limits of the plant's model live with the plant (its node validates its start pose with them)
from hydro_sim.limits import box_limits, plant_limits  # noqa: F401  (re-exported)


class TrajectoryError(ValueError):
    """A JointTrajectory that cannot be followed; the message says why."""


# -- segment polynomials -------------------------------------------------------------------------------
def linear(qa, qb, T):
    """Coefficients (6, n) of q(τ) = Σ c_k τ^k through q_a at τ = 0 and q_b at τ = T."""
    qa, qb = np.asarray(qa, float), np.asarray(qb, float)
    c = np.zeros((6, qa.size))
    c[0], c[1] = qa, (qb - qa) / T
    return c


def cubic(qa, va, qb, vb, T):
    """Cubic Hermite coefficients (6, n) through (q_a, q̇_a) at τ = 0 and (q_b, q̇_b) at τ = T."""
    qa, va, qb, vb = (np.asarray(x, float) for x in (qa, va, qb, vb))
    c = np.zeros((6, qa.size))
    c[0], c[1] = qa, va
    c[2] = (3.0 * (qb - qa) - (2.0 * va + vb) * T) / T**2
    c[3] = (2.0 * (qa - qb) + (va + vb) * T) / T**3
    return c


def quintic(qa, va, aa, qb, vb, ab, T):
    """Quintic coefficients (6, n) through (q, q̇, q̈) at both ends of [0, T]."""
    qa, va, aa, qb, vb, ab = (np.asarray(x, float) for x in (qa, va, aa, qb, vb, ab))
    c = np.zeros((6, qa.size))
    c[0], c[1], c[2] = qa, va, 0.5 * aa
    c[3] = (20.0 * (qb - qa) - (8.0 * vb + 12.0 * va) * T - (3.0 * aa - ab) * T**2) / (2.0 * T**3)
    c[4] = (30.0 * (qa - qb) + (14.0 * vb + 16.0 * va) * T + (3.0 * aa - 2.0 * ab) * T**2) / (2.0 * T**4)
    c[5] = (12.0 * (qb - qa) - 6.0 * (vb + va) * T - (aa - ab) * T**2) / (2.0 * T**5)
    return c


_D = [np.array([math.factorial(k) / math.factorial(k - d) if k >= d else 0.0 for k in range(6)])
      for d in range(4)]


def evaluate(c, tau) -> np.ndarray:
    """(4, n) rows q, q̇, q̈, q⃛ of the polynomial with coefficients c (6, n) at τ."""
    rows = np.empty((4, c.shape[1]))
    for d in range(4):
        powers = np.array([tau ** (k - d) if k >= d else 0.0 for k in range(6)])
        rows[d] = (_D[d] * powers) @ c
    return rows


# -- the trajectory ----------------------------------------------------------------------------------
def _time(t) -> float:
    return float(t.sec) + float(t.nanosec) * 1e-9


FIELDS = ("positions", "velocities", "accelerations", "effort")


class TrajectoryArrays:
    """A JointTrajectory as arrays, read once (no Python object per point afterwards): ``names``,
    ``stamp`` (s), ``times`` (m,) the points' time_from_start, ``sizes`` (m, 4) the sizes of each
    point's positions, velocities, accelerations and effort, and ``flat[f]`` / ``offsets[f]`` the
    values of field f (positions, velocities, accelerations) of every point, concatenated: point i's
    are ``flat[f][offsets[f][i]:offsets[f][i + 1]]``. :func:`read_message` builds it from a message's
    attributes, :func:`hydro_control.trajectory_cdr.decode` from its serialised bytes."""

    def __init__(self, names, stamp: float, times, sizes, flat):
        self.names, self.stamp = list(names), float(stamp)
        self.times, self.sizes = np.asarray(times, float), np.asarray(sizes, np.int64).reshape(-1, 4)
        self.flat = [np.asarray(x, float) for x in flat]
        self.offsets = [np.concatenate([[0], np.cumsum(self.sizes[:, f])]) for f in range(3)]

    def __len__(self):
        return len(self.times)

    def field(self, f: int, i: int) -> np.ndarray:
        return self.flat[f][self.offsets[f][i]:self.offsets[f][i + 1]]

    def matrix(self, f: int, n: int) -> np.ndarray:
        """(m, n) values of field f, NaN rows where a point's size is not n."""
        out = np.full((len(self), n), np.nan)
        ok = self.sizes[:, f] == n
        if ok.all():
            return self.flat[f].reshape(len(self), n)
        if n:
            rows = self.offsets[f][:-1][ok]
            out[ok] = self.flat[f][rows[:, None] + np.arange(n)]
        return out


def read_message(msg) -> TrajectoryArrays:
    """The arrays of a JointTrajectory message (rclpy, rosbags or a test double)."""
    points = list(msg.points)
    values = [[getattr(p, f) for p in points] for f in FIELDS]
    sizes = np.array([[len(x) for x in column] for column in values], np.int64).T.reshape(-1, 4)
    flat = []
    for f in range(3):
        n = sizes[:, f]
        if all(type(x) is array.array and x.typecode == "d" for x in values[f]):   # rclpy's: their bytes
            flat.append(np.frombuffer(b"".join(values[f]), float))       # (one np.array of 10 000 arrays:
        elif len(points) and (n == n[0]).all():                           # 15 ms with the GIL held)
            flat.append(np.array(values[f], float).reshape(-1))
        else:
            flat.append(np.concatenate([np.asarray(x, float).reshape(-1) for x in values[f]] or [np.zeros(0)]))
    secs = np.array([float(p.time_from_start.sec) for p in points])
    nsecs = np.array([float(p.time_from_start.nanosec) for p in points])
    return TrajectoryArrays(msg.joint_names, _time(msg.header.stamp), secs + nsecs * 1e-9, sizes, flat)


class JointTrajectorySpline:
    """The reference of one accepted JointTrajectory: ``spline(t)`` → (4, nq) rows in the model's
    joint order. Built by :func:`from_message` (which validates); ``knots`` are the absolute times of
    the lead-in start and of every point, ``segments`` the (t_a, t_b, coefficients) pieces (arrays
    ``ta``, ``tb`` (k,) and ``coeffs`` (k, 6, nq) underneath)."""

    def __init__(self, segments, hold, arrays=None):
        self.hold = np.asarray(hold, float)           # the last point's positions
        if arrays is None:
            segments = list(segments)
            arrays = (np.array([s[0] for s in segments], float), np.array([s[1] for s in segments], float),
                      np.array([s[2] for s in segments], float).reshape(len(segments), 6, self.hold.size))
        self.ta, self.tb, self.coeffs = arrays         # contiguous, increasing
        self.start = float(self.ta[0]) if len(self.ta) else math.inf
        self.end = float(self.tb[-1]) if len(self.tb) else -math.inf
        self._bounds = self.ta

    @property
    def segments(self):
        return list(zip(self.ta.tolist(), self.tb.tolist(), self.coeffs))

    @property
    def knots(self):
        return self.ta.tolist() + [self.end]

    def __call__(self, t: float) -> np.ndarray:
        if not len(self.ta) or t >= self.end:
            rows = np.zeros((4, self.hold.size))
            rows[0] = self.hold
            return rows
        i = max(int(np.searchsorted(self._bounds, t, side="right")) - 1, 0)
        return evaluate(self.coeffs[i], max(t - float(self.ta[i]), 0.0))


def _first(mask) -> int:
    """The index of the first True, or a number beyond every index."""
    hit = np.flatnonzero(mask)
    return int(hit[0]) if hit.size else 1 << 62


def check_points(pts: TrajectoryArrays, n: int) -> None:
    """The per-point checks of a trajectory with n joint names, over all points at once: the error
    is the one the first bad point gives, the point's checks in this order — position size, velocity
    and acceleration sizes, accelerations without velocities, efforts, non-finite positions /
    velocities / accelerations, a negative or not increasing time. TrajectoryError."""
    s, t = pts.sizes, pts.times
    finite = [np.ones(len(pts), bool) if not n else np.isfinite(pts.matrix(f, n)).all(axis=1) | (s[:, f] != n)
              for f in range(3)]
    checks = [  # (first bad point, message)
        (_first(s[:, 0] != n), lambda i: f"point {i}: {s[i, 0]} positions for {n} joint names"),
        (_first((s[:, 1] != 0) & (s[:, 1] != n)),
         lambda i: f"point {i}: {s[i, 1]} velocities for {n} joint names (give {n} or none)"),
        (_first((s[:, 2] != 0) & (s[:, 2] != n)),
         lambda i: f"point {i}: {s[i, 2]} accelerations for {n} joint names (give {n} or none)"),
        (_first((s[:, 2] > 0) & (s[:, 1] == 0)), lambda i: f"point {i}: accelerations without velocities"),
        (_first(s[:, 3] > 0), lambda i: f"point {i}: efforts are not supported (a position reference)"),
        *[(_first(~finite[f]), lambda i, f=f: f"point {i}: {FIELDS[f]} not finite: {pts.field(f, i).tolist()}")
          for f in range(3)],
        (_first(t < 0.0), lambda i: f"point {i}: negative time_from_start {t[i]}"),
        (_first(np.r_[False, t[1:] <= t[:-1]]), lambda i: f"time_from_start not strictly increasing: "
                                                          f"point {i - 1} at {t[i - 1]} s, point {i} at {t[i]} s"),
    ]
    i, _, message = min((i, k, message) for k, (i, message) in enumerate(checks))
    if i < 1 << 62:
        raise TrajectoryError(message(i))


def from_message(msg, model_joints, now: float, current, limits: Callable | None = None
                 ) -> JointTrajectorySpline:
    """Validate a JointTrajectory (a message, or its :class:`TrajectoryArrays`) and build its spline.

    ``model_joints``: the model's joint names (the reference's column order); ``now``: the reception
    time t_r on the reference's time axis (the first time the new spline is sampled); ``current``:
    the current reference rows at t_r ((≥ 3, nq): q, q̇, q̈), the lead-in's start and the hold of the
    joints the message does not name; ``limits``: ``limits(q (m, nq)) → reason or None``
    (:func:`plant_limits`). Raises TrajectoryError with the reason. The checks and the coefficients
    are computed over all points at once (numpy), so the cost per point is microseconds."""
    model_joints = list(model_joints)
    nq = len(model_joints)
    current = np.asarray(current, float)
    pts = msg if isinstance(msg, TrajectoryArrays) else read_message(msg)
    names = pts.names
    if not names:
        raise TrajectoryError("no joint_names")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise TrajectoryError(f"duplicate joint name(s) {dup}")
    unknown = [n for n in names if n not in model_joints]
    if unknown:
        raise TrajectoryError(f"unknown joint(s) {unknown} (this robot has {model_joints})")
    if not len(pts):
        raise TrajectoryError("no points")
    cols = [model_joints.index(n) for n in names]
    n, m = len(names), len(pts)
    check_points(pts, n)
    times = pts.times
    has_v, has_a = pts.sizes[:, 1] > 0, pts.sizes[:, 2] > 0
    last_v = pts.field(1, m - 1)
    if has_v[-1] and np.any(np.abs(last_v) > np.finfo(np.float32).eps):
        j = int(np.argmax(np.abs(last_v) > np.finfo(np.float32).eps))
        raise TrajectoryError(f"velocity of the last point is not zero: joint {names[j]} {last_v[j]}")
    start = now if pts.stamp == 0.0 else pts.stamp
    if start + times[-1] < now:
        raise TrajectoryError(f"trajectory with start time {start} s ends in the past ({start + times[-1]} s "
                              f"< {now} s)")
    # the message's columns into the model's joint order: unnamed joints hold q, at rest
    Q = np.repeat(current[0][None, :], m, axis=0)
    Q[:, cols] = pts.matrix(0, n)
    V, A = np.zeros((m, nq)), np.zeros((m, nq))
    V[np.ix_(has_v, cols)] = pts.matrix(1, n)[has_v]
    A[np.ix_(has_a, cols)] = pts.matrix(2, n)[has_a]
    T_abs = start + times
    # the lead-in (from the current reference at t_r to the first point, if that is later) as row 0
    lead = bool(T_abs[0] > now)
    if lead:
        Q = np.vstack([current[0], Q])
        V, A = np.vstack([current[1], V]), np.vstack([current[2], A])
        has_v, has_a = np.r_[True, has_v], np.r_[True, has_a]
        T_abs = np.r_[now, T_abs]
    ta, tb = T_abs[:-1], T_abs[1:]
    keep = tb > now                         # a trajectory that began in the past: the segments over go
    coeffs = _coefficients(Q[:-1][keep], V[:-1][keep], A[:-1][keep], Q[1:][keep], V[1:][keep], A[1:][keep],
                           (tb - ta)[keep], (has_v[:-1] & has_v[1:])[keep], (has_a[:-1] & has_a[1:])[keep])
    spline = JointTrajectorySpline(None, Q[-1], arrays=(ta[keep], tb[keep], coeffs))
    if limits is not None:
        reason = limits(path_samples(spline, Q[1:] if lead else Q))
        if reason:
            raise TrajectoryError(f"beyond the joint limits: {reason}")
    return spline


def _coefficients(qa, va, aa, qb, vb, ab, T, cubic_, quintic_) -> np.ndarray:
    """(k, 6, nq) coefficients of k segments: JTC's choice per segment — quintic if both ends carry
    velocities and accelerations, cubic if both carry velocities, else linear (the formulas of
    :func:`linear`, :func:`cubic`, :func:`quintic`, over all segments at once)."""
    k, nq = qa.shape
    c = np.zeros((k, 6, nq))
    T = T[:, None]
    c[:, 0] = qa
    c[:, 1] = (qb - qa) / T
    if cubic_.any():
        s = cubic_ & ~quintic_
        qa_, va_, qb_, vb_, T_ = qa[s], va[s], qb[s], vb[s], T[s]
        c[s, 1] = va_
        c[s, 2] = (3.0 * (qb_ - qa_) - (2.0 * va_ + vb_) * T_) / T_**2
        c[s, 3] = (2.0 * (qa_ - qb_) + (va_ + vb_) * T_) / T_**3
    if quintic_.any():
        s = quintic_
        qa_, va_, aa_, qb_, vb_, ab_, T_ = qa[s], va[s], aa[s], qb[s], vb[s], ab[s], T[s]
        c[s, 1], c[s, 2] = va_, 0.5 * aa_
        c[s, 3] = (20.0 * (qb_ - qa_) - (8.0 * vb_ + 12.0 * va_) * T_ - (3.0 * aa_ - ab_) * T_**2) / (2.0 * T_**3)
        c[s, 4] = (30.0 * (qa_ - qb_) + (14.0 * vb_ + 16.0 * va_) * T_ + (3.0 * aa_ - 2.0 * ab_) * T_**2) / (2.0 * T_**4)
        c[s, 5] = (12.0 * (qb_ - qa_) - 6.0 * (vb_ + va_) * T_ - (aa_ - ab_) * T_**2) / (2.0 * T_**5)
    return c


# power coefficients p_k of a quartic in u ∈ [0, 1] → its Bernstein coefficients: b_i = Σ_k≤i C(i,k)/C(4,k) p_k
_BERNSTEIN = np.array([[math.comb(i, k) / math.comb(4, k) if k <= i else 0.0 for k in range(5)] for i in range(5)])


def _interior_roots(dc, T):
    """(segment, joint, root) of the real roots in (0, T) of each segment's q̇ polynomials, dc (k, 5, nq)
    (ascending powers), as np.roots finds them (leading and trailing zero coefficients stripped, the
    companion matrix's eigenvalues), in (segment, joint, eigenvalue) order."""
    k, _, nq = dc.shape
    p = np.moveaxis(dc, 1, 2)[:, :, ::-1].reshape(k * nq, 5)     # highest power first, per (segment, joint)
    # exact exclusion first: q̇ with Bernstein coefficients on [0, T] all ≥ 0 (or all ≤ 0), not all
    # zero, has no root inside (0, T) — a monotone joint in most segments, no eigenvalues to compute
    bern = np.moveaxis(dc * (T[:, None, None] ** np.arange(5)[None, :, None]), 1, 2).reshape(k * nq, 5) @ _BERNSTEIN.T
    signed = ((bern >= 0.0).all(axis=1) | (bern <= 0.0).all(axis=1)) & (bern != 0.0).any(axis=1)
    nz = p != 0.0
    lead = np.where(nz.any(axis=1), nz.argmax(axis=1), 5)
    trail = 4 - np.where(nz.any(axis=1), nz[:, ::-1].argmax(axis=1), 5)  # index of the last non-zero
    degree = trail - lead
    seg, joint, roots = [], [], []
    for d in range(1, 5):
        rows = np.flatnonzero((degree == d) & (lead < 4) & ~signed)
        if not rows.size:
            continue
        coeffs = p[rows[:, None], lead[rows][:, None] + np.arange(d + 1)]
        companion = np.zeros((rows.size, d, d))
        companion[:, 0, :] = -coeffs[:, 1:] / coeffs[:, :1]
        if d > 1:
            companion[:, np.arange(1, d), np.arange(d - 1)] = 1.0
        r = np.linalg.eigvals(companion)                          # (rows, d)
        Tr = T[rows // nq][:, None]
        ok = (np.abs(r.imag) < 1e-9) & (r.real > 0.0) & (r.real < Tr)
        which, order = np.nonzero(ok)
        seg.append(rows[which] // nq), joint.append(rows[which] % nq), roots.append(r.real[which, order])
        # order within a row: the eigenvalue order (np.nonzero goes row by row)
        joint[-1] = joint[-1] * 8 + order
    if not seg:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    return np.concatenate(seg), np.concatenate(joint), np.concatenate(roots)


def path_samples(spline: JointTrajectorySpline, knots_q, per_segment: int = 16) -> np.ndarray:
    """Positions (m, nq) to check against the limits: every point, and each segment sampled at
    ``per_segment`` interior times plus its interior extrema (roots of q̇, per joint), so a cubic or
    quintic that overshoots between in-limit points is caught. Rows in the order: the points, then
    per segment its samples and extrema (joint by joint) — the first row beyond a limit is the one
    a check in time order would find."""
    knots_q = np.asarray(knots_q, float)
    c, T = spline.coeffs, spline.tb - spline.ta
    k = len(T)
    if not k:
        return knots_q
    taus = np.linspace(0.0, T, per_segment + 2, axis=1)                 # (k, per_segment + 2)
    dc = np.arange(1, 6)[None, :, None] * c[:, 1:]                      # q̇ coefficients, degree 4
    seg_r, key_r, tau_r = _interior_roots(dc, T)
    out = np.empty((len(knots_q) + taus.size + tau_r.size, c.shape[2]))
    out[:len(knots_q)] = knots_q
    # segment s's rows: its samples, then its extrema in (joint, eigenvalue) order
    order = np.lexsort((key_r, seg_r))
    seg_r, tau_r = seg_r[order], tau_r[order]
    before = np.searchsorted(seg_r, np.arange(k))                       # extrema of earlier segments
    first = len(knots_q) + np.arange(k) * (per_segment + 2) + before
    samples = first[:, None] + np.arange(per_segment + 2)
    out[samples.reshape(-1)] = (_powers(taus) @ c).reshape(-1, c.shape[2])
    if tau_r.size:
        rank = np.arange(tau_r.size) - before[seg_r]                    # index among its segment's extrema
        out[first[seg_r] + per_segment + 2 + rank] = (_powers(tau_r)[:, None, :] @ c[seg_r])[:, 0]
    return out


def _powers(tau):
    """τ⁰ … τ⁵ along a new last axis."""
    out = np.empty(np.shape(tau) + (6,))
    out[..., 0] = 1.0
    for k in range(1, 6):
        out[..., k] = out[..., k - 1] * tau
    return out
