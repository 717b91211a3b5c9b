"""The fifth platform trajectory ``surface`` (seed 001 §3.3, eq. 3.17–3.18; no rclpy): the platform's
path along an isoparametric line of a :class:`hydro_dynamics.hermite.HermiteSurface` at a constant
feed, with its analytic derivatives up to the jerk.

eq. 3.17–3.18 — :class:`SurfacePath`: q = (z, α, β) = (S_z + offset − C·n_z, α(n), β(n)) along an
isoparametric line v = v_c. The x, y motion of the contact point is not the platform's (its
support locks x, y; eq. 3.18 keeps only z, α, β): an XY table under the workpiece would carry
S_x, S_y (and, for a tool of length C, the tip's lateral shift C·n_x, C·n_y).

Time law and derivatives
------------------------
Constant feed speed V along the arc length s of the path, with smooth start and stop: the speed
rises as V·σ(t/T_a), σ(τ) = 10τ³ − 15τ⁴ + 6τ⁵ (quintic smoothstep, so ṡ, s̈ and s⃛ are continuous
and zero at rest), cruises at V, and falls symmetrically; total time L/V + T_a. The pose is held
before the start and after the end.

q̇, q̈, q⃛ are ANALYTIC by the chain rule: every quantity is carried as a third-order jet
(value and first three time derivatives) through s(t) → U(t) (arc-length inversion:
U̇ = ṡ/‖C'(U)‖, whose jet is solved order by order) → S, S_u, S_v (Faà di Bruno with the
polynomial's exact U-derivatives) → N = S_u × S_v (Leibniz) → α, β (atan2 / sqrt jets). Only the
value U(s) is found numerically (Newton on the Gauss–Legendre arc length, to ~1e-13).

Smoothness at the patch boundaries (the knots U = 1 … nu−1, :meth:`SurfacePath.knot_times`): the
C² bicubic surface has S_uuu piecewise constant, jumping at the knots. z = S_z involves S up to
S_uu through s̈, so z, ż, z̈ are continuous and z⃛ jumps; the normal N = S_u × S_v already has S_u,
so N'' contains S_uuu and α, β are only C¹: α̈, β̈ jump at the knots (by a few 0.01 rad/s² on the
default path) and α⃛, β⃛ carry an impulse there that no sampled reference shows. This is a property
of the thesis' bicubic surface, not of the time law; a quintic (C⁴) surface would remove it.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .hermite import BLEND, HermiteSurface, blend


# -- third-order jets (value and three time derivatives along axis 0) --------------------------
def _e(a, like):
    """Broadcast a scalar-per-sample jet entry against a vector one."""
    a = np.asarray(a)
    return a.reshape(a.shape + (1,) * (np.ndim(like) - a.ndim))


def _jmul(a, b):
    k = min(len(a), len(b))
    return np.stack([sum(math.comb(m, r) * _e(a[r], b[m - r]) * _e(b[m - r], a[r]) for r in range(m + 1))
                     for m in range(k)])


def _jdiv(a, b):
    h = []
    for m in range(min(len(a), len(b))):
        acc = a[m] - sum(math.comb(m, r) * h[r] * b[m - r] for r in range(m))
        h.append(acc / b[0])
    return np.stack(h)


def _jsqrt(a):
    h = [np.sqrt(a[0])]
    for m in range(1, len(a)):
        acc = a[m] - sum(math.comb(m, r) * h[r] * h[m - r] for r in range(1, m))
        h.append(acc / (2.0 * h[0]))
    return np.stack(h)


def _jatan2(y, x):
    """atan2 of jets: θ̇ = (x ẏ − y ẋ)/(x² + y²), its jet one order lower."""
    lo = len(x) - 1
    num = _jmul(x[:lo], y[1:]) - _jmul(y[:lo], x[1:])
    rate = _jdiv(num, _jmul(x[:lo], x[:lo]) + _jmul(y[:lo], y[:lo]))
    return np.concatenate([np.arctan2(y[0], x[0])[None], rate])


def _jcross(a, b):
    return np.stack([sum(math.comb(m, r) * np.cross(a[r], b[m - r]) for r in range(m + 1))
                     for m in range(min(len(a), len(b)))])


def _compose(f, u):
    """Jet of f(U(t)) from f and its first three U-derivatives at U(t) (f: (4, ..., d) or (4, ...))
    and the jet of U (Faà di Bruno to third order)."""
    u1, u2, u3 = (_e(u[k], f[0]) for k in (1, 2, 3))
    return np.stack([f[0], f[1] * u1, f[2] * u1**2 + f[1] * u2,
                     f[3] * u1**3 + 3.0 * f[2] * u1 * u2 + f[1] * u3])


# -- time law -----------------------------------------------------------------------------------
def feed_law(t, length: float, feed: float, ramp: float):
    """Jet (s, ṡ, s̈, s⃛) (4, n) of the arc length: speed V·σ(t/T_a) up, V, then down
    (σ = quintic smoothstep); T_a shrinks to L/V when the path is shorter than one ramp's worth."""
    if feed <= 0.0 or length <= 0.0:
        raise ValueError(f"feed law needs feed > 0 and length > 0 (got {feed}, {length})")
    t = np.asarray(t, dtype=float)
    ta = min(float(ramp), length / feed) if ramp > 0 else 0.0
    total = length / feed + ta

    def up(tau):         # ∫σ, σ, σ', σ'' at τ ∈ [0, 1] (in τ units)
        return (2.5 * tau**4 - 3.0 * tau**5 + tau**6, 10 * tau**3 - 15 * tau**4 + 6 * tau**5,
                30 * tau**2 - 60 * tau**3 + 30 * tau**4, 60 * tau - 180 * tau**2 + 120 * tau**3)

    s, v, a, j = (np.zeros_like(t) for _ in range(4))
    if ta > 0:
        m = (t > 0) & (t < ta)
        i0, i1, i2, i3 = up(t[m] / ta)
        s[m], v[m], a[m], j[m] = feed * ta * i0, feed * i1, feed * i2 / ta, feed * i3 / ta**2
    m = (t >= ta) & (t <= total - ta)
    s[m], v[m] = feed * ta / 2.0 + feed * (t[m] - ta), feed
    if ta > 0:
        m = (t > total - ta) & (t < total)
        i0, i1, i2, i3 = up((total - t[m]) / ta)
        s[m], v[m], a[m], j[m] = length - feed * ta * i0, feed * i1, -feed * i2 / ta, feed * i3 / ta**2
    s[t >= total] = length
    return np.stack([s, v, a, j]), total


# -- the path along an isoparametric line --------------------------------------------------------
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


class SurfacePath:
    """The platform trajectory over the isoparametric line V = v_c of a :class:`HermiteSurface`
    from U = 0 to U = nu (eq. 3.17–3.18, time law in the module docstring).

    ``z_offset`` places the surface's heights in the platform's z range; ``tool_length`` C makes
    the platform origin sit C behind the tool tip along n (z = S_z + offset − C·n_z)."""

    TABLE = 32          # arc-length table points per segment (Newton starts there)

    def __init__(self, surface: HermiteSurface, v_c: float, feed: float = 0.05, ramp: float = 0.5,
                 z_offset: float = 0.0, tool_length: float = 0.0, start_time: float = 0.0):
        if not 0.0 <= v_c <= surface.shape[1]:
            raise ValueError(f"v_c = {v_c} outside [0, {surface.shape[1]}]")
        self.surface, self.v_c = surface, float(v_c)
        self.feed, self.ramp = float(feed), float(ramp)
        self.z_offset, self.tool_length, self.start_time = float(z_offset), float(tool_length), float(start_time)
        nu = surface.shape[0]
        # the line V = v_c as monomial cubics per segment: S(U, v_c) and S_v(U, v_c), (nu, 4, d)
        j = min(int(math.floor(self.v_c)), surface.shape[1] - 1)
        v = self.v_c - j
        self._coef = []
        for dv in (0, 1):
            rows = []
            for i in range(nu):
                g = surface.patch(i, j).geometry                      # (4, 4, d)
                rows.append(BLEND.T @ np.einsum("ijk,j->ik", g, blend(v, dv)))
            self._coef.append(np.array(rows))
        self.knots = np.linspace(0.0, nu, nu * self.TABLE + 1)
        ds = [self._arc(a, b) for a, b in zip(self.knots[:-1], self.knots[1:])]
        self.table = np.concatenate([[0.0], np.cumsum(ds)])
        self.length = float(self.table[-1])
        self.duration = feed_law(0.0, self.length, self.feed, self.ramp)[1]

    def line(self, U, du: int = 0, dv: int = 0) -> np.ndarray:
        """∂^du/∂U^du of S (dv = 0) or S_v (dv = 1) along V = v_c; equals surface.derivative(U, v_c, du, dv)."""
        U = np.asarray(U, dtype=float)
        nu = self.surface.shape[0]
        i = np.clip(np.floor(U).astype(int), 0, nu - 1)
        c = self._coef[dv][i]                                          # (..., 4, d)
        for _ in range(du):
            c = c[..., 1:, :] * np.arange(1, c.shape[-2])[:, None]
        if c.shape[-2] == 0:
            return np.zeros(U.shape + (self._coef[dv].shape[-1],))
        return np.einsum("...k,...kd->...d", (U - i)[..., None] ** np.arange(c.shape[-2]), c)

    def knot_times(self) -> np.ndarray:
        """Times at which the path crosses the patch boundaries U = 1 … nu−1 (bisection on s(t))."""
        targets = self.table[self.TABLE::self.TABLE][:-1]
        lo, hi = np.zeros_like(targets), np.full_like(targets, self.duration)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            below = feed_law(mid, self.length, self.feed, self.ramp)[0][0] < targets
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return self.start_time + 0.5 * (lo + hi)

    def _speed(self, U):
        return np.linalg.norm(self.line(U, 1), axis=-1)

    def _arc(self, a, b):
        a, b = np.asarray(a, float), np.asarray(b, float)
        x = 0.5 * (b - a)[..., None] * (_GL_X + 1.0) + a[..., None]
        return 0.5 * (b - a) * np.sum(_GL_W * self._speed(x), axis=-1)

    def parameter(self, s) -> np.ndarray:
        """U with arc length s(U) = s (Newton from the table; stays within its table interval)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        k = np.clip(np.searchsorted(self.table, s, side="right") - 1, 0, len(self.knots) - 2)
        lo, hi = self.knots[k], self.knots[k + 1]
        U = lo + (hi - lo) * (s - self.table[k]) / (self.table[k + 1] - self.table[k])
        for _ in range(4):
            U = np.clip(U - (self.table[k] + self._arc(lo, U) - s) / self._speed(U), lo, hi)
        return U

    def __call__(self, t):
        """(q, q̇, q̈, q⃛), each (len(t), 3), q = (z, α, β)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s_jet, _ = feed_law(t - self.start_time, self.length, self.feed, self.ramp)
        U0 = self.parameter(s_jet[0])
        d = {(a, b): self.line(U0, a, b) for a in range(4) for b in range(2)}
        cu = np.stack([d[1, 0], d[2, 0], d[3, 0], np.zeros_like(d[1, 0])])     # C' and its U-derivatives
        u = np.stack([U0, np.zeros_like(U0), np.zeros_like(U0), np.zeros_like(U0)])
        for _ in range(3):                                # U̇ = ṡ/‖C'(U)‖, one more order each pass
            cp = _compose(cu, u)
            speed = _jsqrt(_jdot(cp, cp))
            u = np.concatenate([U0[None], _jdiv(s_jet[1:], speed[:3])])
        p = _compose(np.stack([d[0, 0], d[1, 0], d[2, 0], d[3, 0]]), u)
        su = _compose(cu, u)
        sv = _compose(np.stack([d[0, 1], d[1, 1], d[2, 1], d[3, 1]]), u)
        normal = _jcross(su, sv)
        sign = np.where(normal[0][..., 2] < 0.0, -1.0, 1.0)[None, :, None]
        normal = sign * normal
        nx, ny, nz = normal[..., 0], normal[..., 1], normal[..., 2]
        beta = _jatan2(nx, nz)
        alpha = _jatan2(-ny, _jsqrt(_jmul(nx, nx) + _jmul(nz, nz)))
        z = p[..., 2] + np.array([self.z_offset, 0.0, 0.0, 0.0])[:, None]
        if self.tool_length:
            unit_z = _jdiv(nz, _jsqrt(_jdot(normal, normal)))
            z = z - self.tool_length * unit_z
        q = np.stack([z, alpha, beta], axis=-1)           # (4, n, 3)
        return tuple(q[k] for k in range(4))


def _jdot(a, b):
    return np.stack([sum(math.comb(m, r) * np.einsum("...d,...d->...", a[r], b[m - r]) for r in range(m + 1))
                     for m in range(min(len(a), len(b)))])


# -- the default machining surface ---------------------------------------------------------------
DEFAULT_SURFACE = {"x": (-0.20, 0.20, 5), "y": (-0.15, 0.15, 4), "amplitude": 0.03, "v_c": 1.0,
                   "feed": 0.05, "ramp": 0.5, "z_offset": 0.70}


def default_surface() -> HermiteSurface:
    """A 4 × 3-patch C² surface through a 5 × 4 grid over 0.4 m × 0.3 m with heights
    h = A·cos(πx/0.4)·cos(πy/0.3), A = 30 mm (slopes up to ~0.24 rad)."""
    c = DEFAULT_SURFACE
    x, y = np.linspace(*c["x"]), np.linspace(*c["y"])
    gx, gy = np.meshgrid(x, y, indexing="ij")
    h = c["amplitude"] * np.cos(np.pi * gx / 0.4) * np.cos(np.pi * gy / 0.3)
    return HermiteSurface(np.stack([gx, gy, h], axis=-1))


@lru_cache(maxsize=1)
def default_path() -> SurfacePath:
    """The ``surface`` trajectory: the line V = 1 (y = −0.05 m) of :func:`default_surface`, 50 mm/s
    feed, 0.5 s ramps, the surface 0.70 m up (the middle of platform3's z range, where its tilt
    workspace is widest); about 9 s."""
    c = DEFAULT_SURFACE
    return SurfacePath(default_surface(), c["v_c"], c["feed"], c["ramp"], c["z_offset"])


def surface_trajectory(t, path: SurfacePath | None = None):
    """The fifth platform trajectory → (q, q̇, q̈, q⃛), each (len(t), 3), SI; ``path`` defaults to
    :func:`default_path`."""
    return (default_path() if path is None else path)(t)
