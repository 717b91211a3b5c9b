"""Real-time uniform B-spline trajectory planner (seed 003 §3.4, eq. 27–29), cubic as in the seed or
quintic (no rclpy).

Eq. 29: q_d(t) = Σ_{i=0..p} B_{i,p}(t/T − i_t)·q_interp((i + i_t − p)·T), i_t = ⌊t/T⌋ (the seed
prints |t/T|), p = 3. Segment i_t is a polynomial in u = t/T − i_t ∈ [0, 1) with the control points
P_0 … P_p = q_interp((i_t − p)T) … q_interp(i_t·T); in matrix form

    q_d = [u^p … u 1]·M_p·[P_0 … P_p]ᵀ,   M_3 = (1/6)[[−1, 3, −3, 1], [3, −6, 3, 0], [−3, 0, 3, 0], [1, 4, 1, 0]]

and the k-th time derivative is the k-th u-derivative times 1/T^k. :func:`basis_matrix` derives
M_p from the Cox–de Boor recursion (eq. 27) on the uniform knots u_i = i for any degree.

The seed's four requirements, and what this planner gives:

I.   continuous q_d(t) from the discrete points: yes, any degree.
II.  causal: segment i_t uses the points of slots i_t − p … i_t only, and slot i_t's point is
     known at time i_t·T (the seed's "k < t/T" should read k ≤ t/T: eq. 29 uses q_interp(i_t·T)).
III. "3-order differentiable" (∂³q_d/∂t³ exists): NOT for the cubic. A degree-p uniform B-spline is
     C^(p−1): the cubic is C² — q_d, q̇_d, q̈_d continuous — and its jerk is constant on each segment,
     (P_3 − 3P_2 + 3P_1 − P_0)/T³, jumping at every knot (the seed's Property I, "(p − 1)-order
     continuous, which means p-order differentiable", conflates the two). The jerk is bounded:
     |q⃛_d| ≤ max|Δ³P|/T³ ≤ 4·max|ΔP|/T³ (the k-th derivative of a B-spline is a B-spline of degree
     p − k on the k-th differences Δ^kP/T^k, inside their convex hull), so a controller that uses
     q⃛_d gets a bounded, piecewise-constant signal. ``degree=5`` (quintic, C⁴) makes the jerk
     continuous (piecewise cubic) and q⁗ continuous too, at one more period of delay.
IV.  converges to a constant input in finite time: once p + 1 consecutive slots hold the same
     point, q_d equals it exactly and every derivative is exactly 0 (the segment is evaluated
     relative to its last control point, so identical points give exact zeros) — p periods after a
     constant input begins (3 for the cubic, 5 for the quintic).

The delay: a ramp input is followed with a lag of (p + 1)/2 periods (2T cubic, 3T quintic).

Online use (:class:`OnlineBSpline`): :meth:`~OnlineBSpline.start` (t0, q0) fills the slots ≤ 0 with
q0, so the plan starts at rest exactly where the arm is. :meth:`~OnlineBSpline.push` queues one
point per period; each point takes the next free slot (slot k covers t0 + kT). A sample at time t
needs slot i_t; if no point has been pushed for it (a late or dropped point), the last point is
held — repeated into that slot — and a point pushed later takes the slot after: a late point
delays the plan by one period instead of making it jump, and a missing point makes the plan
decelerate towards the last one (the hold of the seed's real-time setting). A producer that
pushes each period's point at the start of the period runs one slot ahead, so a point may be up to
one period late without a hold. At most ``max_pending`` points wait; beyond that the oldest
waiting point is dropped (``dropped`` counts them).
"""
from __future__ import annotations

import math
from collections import deque
from functools import lru_cache

import numpy as np
from numpy.polynomial import Polynomial

ORDERS = 4   # rows of a sample: q_d, q̇_d, q̈_d, q⃛_d (docs/topics.md `reference`)


@lru_cache(maxsize=None)
def _cox_de_boor(degree: int) -> tuple[tuple[Polynomial, ...], ...]:
    """The pieces of B_{i,degree}, i = 0 … on the uniform knots u_i = i (eq. 27): entry [i][k] is
    B_{i,degree} on [k, k + 1) as a polynomial in u."""
    n = degree + 1                                        # B_{0,p} spans p + 1 unit intervals
    width = n + degree                                    # enough bases for the recursion
    zero = Polynomial([0.0])
    basis = [[Polynomial([1.0]) if k == i else zero for k in range(width + 1)] for i in range(width)]
    u = Polynomial([0.0, 1.0])
    for p in range(1, degree + 1):                        # uniform knots: u_{i+p} − u_i = p
        basis = [[(u - i) / p * basis[i][k] + (i + p + 1 - u) / p * basis[i + 1][k]
                  for k in range(width + 1)] for i in range(len(basis) - 1)]
    return tuple(tuple(row) for row in basis)


@lru_cache(maxsize=None)
def basis_matrix(degree: int) -> np.ndarray:
    """M_p, (p + 1) × (p + 1): row r holds the coefficients of u^(p − r), column j the weight of
    control point P_j, for the local parameter u ∈ [0, 1) of a segment (eq. 27–29 in matrix form).
    N_j(u) = B_{0,p}(u + p − j); entries are multiples of 1/p!."""
    if degree < 1:
        raise ValueError(f"degree must be ≥ 1, got {degree}")
    b0 = _cox_de_boor(degree)[0]
    m = np.zeros((degree + 1, degree + 1))
    for j in range(degree + 1):
        piece = b0[degree - j]                                 # B_{0,p} on [p − j, p − j + 1)
        local = piece(Polynomial([degree - j, 1.0]))           # composed with u + p − j
        coef = np.zeros(degree + 1)
        coef[:len(local.coef)] = local.coef
        m[:, j] = coef[::-1]                                   # u^p first
    scaled = m * math.factorial(degree)
    exact = np.round(scaled)
    assert np.allclose(scaled, exact, atol=1e-9), "uniform B-spline weights are multiples of 1/p!"
    m = exact / math.factorial(degree)
    m.setflags(write=False)
    return m


def _derivative_tables(degree: int):
    """(factor, exponent), ORDERS × (p + 1): d^k/du^k u^m = m!/(m − k)!·u^(m − k) for the row
    [u^p … 1] (exponent clipped at 0 where the factor is 0)."""
    powers = np.arange(degree, -1, -1)
    factor = np.zeros((ORDERS, degree + 1))
    exponent = np.zeros((ORDERS, degree + 1))
    for k in range(ORDERS):
        for col, m in enumerate(powers):
            if m >= k:
                factor[k, col] = math.factorial(m) / math.factorial(m - k)
                exponent[k, col] = m - k
    return factor, exponent


class OnlineBSpline:
    """Causal uniform B-spline (eq. 29) through points pushed once per ``period``; ``degree`` 3
    (the seed's cubic, C²) or 5 (quintic, C⁴). :meth:`sample` gives the (4, n) rows q_d, q̇_d, q̈_d,
    q⃛_d (module docstring: slots, hold, late points)."""

    def __init__(self, period: float, degree: int = 3, history: int = 256, max_pending: int = 4):
        if degree not in (3, 5):
            raise ValueError(f"degree must be 3 (cubic) or 5 (quintic), got {degree}")
        if not period > 0:
            raise ValueError(f"period must be positive, got {period}")
        self.period = float(period)
        self.degree = degree
        self.matrix = basis_matrix(degree)
        factor, self._exponent = _derivative_tables(degree)
        self._factor = factor / self.period ** np.arange(ORDERS)[:, None]   # d^k/dt^k = d^k/du^k / T^k
        self._history = max(int(history), degree + 1)
        self.max_pending = int(max_pending)
        self.t0 = None
        self.holds = 0          # slots filled by holding the last point
        self.dropped = 0        # pushed points dropped because too many were waiting

    # -- feeding -------------------------------------------------------------------------------
    def start(self, t0: float, q0) -> None:
        """Slot 0 is at t0; slots ≤ 0 hold q0: the plan starts at rest at q0."""
        q0 = np.array(q0, dtype=float).reshape(-1)
        self.t0 = float(t0)
        self.n = q0.size
        self._slots = deque([q0.copy() for _ in range(self.degree + 1)], maxlen=self._history)
        self._last_slot = 0                       # slot index of self._slots[-1]
        self._pending: deque[np.ndarray] = deque()
        self._segment = None                      # (index, coefficients, last point) of the cache
        self.holds = self.dropped = 0

    def push(self, q) -> None:
        """Queue the next point (n,): it takes the next free slot."""
        if self.t0 is None:
            raise RuntimeError("OnlineBSpline.push before start()")
        q = np.array(q, dtype=float).reshape(-1)
        if q.size != self.n:
            raise ValueError(f"point has {q.size} values, the spline {self.n}")
        self._pending.append(q)
        while len(self._pending) > self.max_pending:
            self._pending.popleft()
            self.dropped += 1

    @property
    def pending(self) -> int:
        """Points pushed and not yet in a slot."""
        return len(self._pending)

    @property
    def last_point(self) -> np.ndarray:
        """The newest point, queued or in a slot."""
        return (self._pending[-1] if self._pending else self._slots[-1]).copy()

    def _commit(self, index: int) -> None:
        """Fill every slot up to ``index``: queued points in order, else the last point (hold)."""
        while self._last_slot < index:
            if self._pending:
                self._slots.append(self._pending.popleft())
            else:
                self._slots.append(self._slots[-1])
                self.holds += 1
            self._last_slot += 1

    # -- evaluation ----------------------------------------------------------------------------
    def _index(self, t: float) -> tuple[int, float]:
        x = (float(t) - self.t0) / self.period
        i = math.floor(x + 1e-9)                  # a time on a knot (to rounding) starts its segment
        return i, min(max(x - i, 0.0), 1.0)

    def _coefficients(self, i: int):
        """(M·(P − P_p), P_p) of segment i (cached): relative to the last point, exact zeros for
        identical points (requirement IV)."""
        seg = self._segment
        if seg is not None and seg[0] == i:
            return seg[1], seg[2]
        if i > self._last_slot:
            self._commit(i)
        first = self._last_slot - len(self._slots) + 1          # oldest slot kept
        lo = i - self.degree
        if lo < first:
            raise ValueError(f"segment {i} is older than the {self._history} slots kept")
        pts = np.array([self._slots[s - first] for s in range(lo, i + 1)])
        last = pts[-1]
        coef = self.matrix @ (pts - last)
        self._segment = (i, coef, last)
        return coef, last

    def sample(self, t: float) -> np.ndarray:
        """(4, n): q_d, q̇_d, q̈_d, q⃛_d at time t (times before t0 give the start point at rest)."""
        if self.t0 is None:
            raise RuntimeError("OnlineBSpline.sample before start()")
        i, u = self._index(t)
        coef, last = self._coefficients(max(i, 0))
        if i < 0:
            u = 0.0
        out = (self._factor * u ** self._exponent) @ coef
        out[0] += last
        return out

    def sample_many(self, times) -> np.ndarray:
        """(len(times), 4, n) for increasing times (vectorised per segment)."""
        times = np.asarray(times, dtype=float).reshape(-1)
        out = np.empty((times.size, ORDERS, self.n))
        x = (times - self.t0) / self.period
        idx = np.floor(x + 1e-9).astype(int)
        u = np.clip(x - idx, 0.0, 1.0)
        u[idx < 0] = 0.0
        idx = np.maximum(idx, 0)
        for i in np.unique(idx):
            sel = idx == i
            coef, last = self._coefficients(int(i))
            w = self._factor[None] * u[sel, None, None] ** self._exponent[None]
            out[sel] = w @ coef
            out[sel, 0] += last
        return out
