"""The thesis' path generation (seed 001 §3.3, eq. 3.12–3.16, 3.19–3.25): a machining surface as
bicubic Hermite patches, isoparametric Hermite curves and the tool normal → platform angles (α, β)
(no rclpy). The platform's path over such a surface, the fifth platform trajectory ``surface``
(eq. 3.17–3.18, its time law and analytic derivatives), is :mod:`hydro_dynamics.surface_path`.

Equation map
------------
* eq. 3.19–3.21 — :class:`HermitePatch`: S(u, v) = F(u)·G·F(v)ᵀ, 0 ≤ u, v ≤ 1, with the Hermite
  blending row F(u) = [1 − 3u² + 2u³, 3u² − 2u³, u − 2u² + u³, −u² + u³] (:func:`blend`) and the
  geometry matrix G of eq. 3.20 (corner points, corner tangents S_u, S_v, corner twists S_uv).
* eq. 3.22–3.23 — the partials S_u = F_u·G·Fᵀ, S_v = F·G·F_vᵀ (and higher ones, :meth:`derivative`).
* eq. 3.13 — the unit normal. The thesis writes (S_v × S_u)/‖·‖; which of ±n that is depends on how
  u and v are laid on the surface. Here n = ±(S_u × S_v)/‖·‖, oriented so that n_z > 0 (the cutter
  axis is the platform normal R·ẑ, whose z-component is positive inside the workspace).
* eq. 3.24–3.25 — :func:`spline_tangents`: the tangents S_u0 … S_uk of the isoparametric Hermite
  curve through the points S_0 … S_k (unit parameter step per segment) from the tridiagonal system
  T_{i−1} + 4T_i + T_{i+1} = 3(S_{i+1} − S_{i−1}) — C² continuity at the inner knots. End
  conditions: ``natural`` (the thesis' first and last rows [2 1 …] and […1 2], right-hand sides
  3(S_1 − S_0) and 3(S_k − S_{k−1}): S'' = 0 at both ends; the thesis prints 3S_k − 3S_{k−2} for the
  last row, which belongs to row k − 1) or ``clamped`` (given end tangents). Solved with
  scipy.linalg.solve_banded. :class:`HermiteSurface` builds a C² composite surface from a grid of
  points the same way (tangents along rows and columns, twists by splining the u-tangents along v:
  de Boor's bicubic spline construction, the "total surface by changing v_c" of §3.3.2).
* eq. 3.14–3.16 — :func:`tool_angles`: the cutter axis R·ẑ must equal n. With the project's
  W_R_P = R_y(β)·R_x(α) (eq. 2.8) R·ẑ = (cos α sin β, −sin α, cos α cos β), so
  β = atan2(n_x, n_z), α = atan2(−n_y, √(n_x² + n_z²)). The thesis' eq. 3.15 matrix has the
  opposite sign on every sin α term (a rotation R_x(−α)), hence its α = atan(n_y / √(n_x² + n_z²));
  the sign here is the one consistent with eq. 2.8 as this project implements it
  (tests/test_hermite.py round-trips it through parallel.rotation).
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import solve_banded

# -- Hermite blending functions (eq. 3.21, 3.23) -----------------------------------------------
BLEND = np.array([[1.0, 0.0, -3.0, 2.0],      # coefficients of 1, u, u², u³
                  [0.0, 0.0, 3.0, -2.0],
                  [0.0, 1.0, -2.0, 1.0],
                  [0.0, 0.0, -1.0, 1.0]])


def blend(u, order: int = 0) -> np.ndarray:
    """The Hermite blending row F(u) (eq. 3.21) or its ``order``-th derivative (F_u: eq. 3.23),
    shape (..., 4); order ≥ 4 gives zeros."""
    u = np.asarray(u, dtype=float)
    coef = BLEND.copy()
    for _ in range(order):
        coef = coef[:, 1:] * np.arange(1, coef.shape[1])
    if coef.shape[1] == 0:
        return np.zeros(u.shape + (4,))
    powers = u[..., None] ** np.arange(coef.shape[1])
    return powers @ coef.T


class HermitePatch:
    """One bicubic Hermite patch S(u, v) = F(u)·G·F(v)ᵀ (eq. 3.20), 0 ≤ u, v ≤ 1.

    ``points``, ``su``, ``sv``, ``suv``: (2, 2, d) arrays indexed [i, j] for the corner (u, v) = (i, j):
    the corner points S(i, j), tangents S_u(i, j), S_v(i, j) and twists S_uv(i, j)."""

    def __init__(self, points, su, sv, suv):
        p, su, sv, suv = (np.asarray(x, dtype=float) for x in (points, su, sv, suv))
        if not (p.shape == su.shape == sv.shape == suv.shape) or p.ndim != 3 or p.shape[:2] != (2, 2):
            raise ValueError(f"patch corners need equal (2, 2, d) arrays, got {p.shape}, {su.shape}, "
                             f"{sv.shape}, {suv.shape}")
        g = np.empty((4, 4) + p.shape[2:])
        g[:2, :2], g[:2, 2:], g[2:, :2], g[2:, 2:] = p, sv, su, suv      # eq. 3.20
        self.geometry = g

    def derivative(self, u, v, du: int = 0, dv: int = 0) -> np.ndarray:
        """∂^(du+dv) S / ∂u^du ∂v^dv at (u, v) (eq. 3.20, 3.22); u, v broadcast; shape (..., d)."""
        fu, fv = blend(u, du), blend(v, dv)
        return np.einsum("...i,ijk,...j->...k", fu, self.geometry, fv)

    def point(self, u, v) -> np.ndarray:
        return self.derivative(u, v)

    def partials(self, u, v):
        """(S_u, S_v) (eq. 3.22)."""
        return self.derivative(u, v, 1, 0), self.derivative(u, v, 0, 1)

    def normal(self, u, v) -> np.ndarray:
        """Unit normal ±(S_u × S_v)/‖S_u × S_v‖ with n_z ≥ 0 (eq. 3.13; see the module docstring)."""
        return _unit_up(np.cross(*self.partials(u, v)))


def _unit_up(n):
    n = np.asarray(n, dtype=float)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    if np.any(norm < 1e-300):
        raise ValueError("degenerate surface point: S_u × S_v = 0")
    sign = np.where(n[..., 2:3] < 0.0, -1.0, 1.0)
    return sign * n / norm


# -- isoparametric Hermite curves (eq. 3.24–3.25) ----------------------------------------------
def spline_tangents(points, end: str = "natural", end_tangents=None) -> np.ndarray:
    """Tangents T_0 … T_k of the C² Hermite curve through points S_0 … S_k, unit parameter step
    (eq. 3.25). ``end``: ``natural`` (S'' = 0 at both ends: rows [2 1], [1 2]) or ``clamped``
    (T_0, T_k = ``end_tangents``). points: (k+1,) or (k+1, d); returns the same shape."""
    p = np.asarray(points, dtype=float)
    n = p.shape[0]
    if n < 2:
        raise ValueError("a Hermite curve needs at least two points")
    rhs = np.empty_like(p)
    ab = np.zeros((3, n))              # solve_banded layout: ab[1 + i − j, j] = A[i, j]
    ab[0, 1:], ab[1, :], ab[2, :-1] = 1.0, 4.0, 1.0
    rhs[1:-1] = 3.0 * (p[2:] - p[:-2])
    if end == "natural":
        ab[1, 0] = ab[1, -1] = 2.0
        rhs[0], rhs[-1] = 3.0 * (p[1] - p[0]), 3.0 * (p[-1] - p[-2])
    elif end == "clamped":
        if end_tangents is None:
            raise ValueError("clamped end conditions need end_tangents = (T_0, T_k)")
        t0, tk = (np.asarray(x, dtype=float) for x in end_tangents)
        ab[1, 0] = ab[1, -1] = 1.0
        ab[0, 1] = ab[2, -2] = 0.0
        rhs[0], rhs[-1] = t0, tk
    else:
        raise ValueError(f"unknown end condition {end!r} (natural, clamped)")
    return solve_banded((1, 1), ab, rhs)


class HermiteCurve:
    """Composite cubic Hermite curve C(U), U ∈ [0, k], segment i on [i, i + 1] from points P_i, P_i+1
    and tangents T_i, T_i+1 (eq. 3.24); tangents default to :func:`spline_tangents` (natural)."""

    def __init__(self, points, tangents=None, end: str = "natural", end_tangents=None):
        self.points = np.asarray(points, dtype=float)
        self.tangents = (spline_tangents(self.points, end, end_tangents) if tangents is None
                         else np.asarray(tangents, dtype=float))
        if self.tangents.shape != self.points.shape:
            raise ValueError("points and tangents must have the same shape")
        self.segments = self.points.shape[0] - 1

    def locate(self, U):
        U = np.asarray(U, dtype=float)
        i = np.clip(np.floor(U).astype(int), 0, self.segments - 1)
        return i, U - i

    def derivative(self, U, order: int = 0) -> np.ndarray:
        i, u = self.locate(U)
        geo = np.stack([self.points[i], self.points[i + 1], self.tangents[i], self.tangents[i + 1]], axis=-1)
        f = blend(u, order)
        if self.points.ndim > 1:
            return np.einsum("...k,...dk->...d", f, geo)
        return np.einsum("...k,...k->...", f, geo)

    __call__ = derivative


class HermiteSurface:
    """C² composite bicubic surface through a grid of points P[i, j] (i along u, j along v), patch
    (i, j) on [i, i+1] × [j, j+1] with tangents and twists from the tridiagonal solve (§3.3.2)."""

    def __init__(self, grid, end: str = "natural"):
        p = np.asarray(grid, dtype=float)
        if p.ndim != 3 or p.shape[0] < 2 or p.shape[1] < 2:
            raise ValueError(f"grid must be (nu+1, nv+1, d) with nu, nv ≥ 1, got {p.shape}")
        self.grid = p
        self.su = np.stack([spline_tangents(p[:, j], end) for j in range(p.shape[1])], axis=1)
        self.sv = np.stack([spline_tangents(p[i, :], end) for i in range(p.shape[0])], axis=0)
        self.suv = np.stack([spline_tangents(self.su[i, :], end) for i in range(p.shape[0])], axis=0)
        self.shape = (p.shape[0] - 1, p.shape[1] - 1)

    def patch(self, i: int, j: int) -> HermitePatch:
        sl = (slice(i, i + 2), slice(j, j + 2))
        return HermitePatch(self.grid[sl], self.su[sl], self.sv[sl], self.suv[sl])

    def derivative(self, U, V, du: int = 0, dv: int = 0) -> np.ndarray:
        """∂S at global parameters U ∈ [0, nu], V ∈ [0, nv] (unit steps, so local = global rates)."""
        U, V = np.broadcast_arrays(np.asarray(U, dtype=float), np.asarray(V, dtype=float))
        i = np.clip(np.floor(U).astype(int), 0, self.shape[0] - 1)
        j = np.clip(np.floor(V).astype(int), 0, self.shape[1] - 1)
        g = np.empty(U.shape + (4, 4, self.grid.shape[2]))
        g[..., 0, 0, :], g[..., 0, 1, :] = self.grid[i, j], self.grid[i, j + 1]
        g[..., 1, 0, :], g[..., 1, 1, :] = self.grid[i + 1, j], self.grid[i + 1, j + 1]
        g[..., 0, 2, :], g[..., 0, 3, :] = self.sv[i, j], self.sv[i, j + 1]
        g[..., 1, 2, :], g[..., 1, 3, :] = self.sv[i + 1, j], self.sv[i + 1, j + 1]
        g[..., 2, 0, :], g[..., 2, 1, :] = self.su[i, j], self.su[i, j + 1]
        g[..., 3, 0, :], g[..., 3, 1, :] = self.su[i + 1, j], self.su[i + 1, j + 1]
        g[..., 2, 2, :], g[..., 2, 3, :] = self.suv[i, j], self.suv[i, j + 1]
        g[..., 3, 2, :], g[..., 3, 3, :] = self.suv[i + 1, j], self.suv[i + 1, j + 1]
        return np.einsum("...a,...abd,...b->...d", blend(U - i, du), g, blend(V - j, dv))

    def point(self, U, V):
        return self.derivative(U, V)

    def normal(self, U, V):
        return _unit_up(np.cross(self.derivative(U, V, 1, 0), self.derivative(U, V, 0, 1)))


# -- tool normal → platform angles (eq. 3.14–3.16) ---------------------------------------------
def tool_angles(n):
    """(α, β) with R_y(β)·R_x(α)·ẑ ∥ n (n need not be unit; n_z > 0): β = atan2(n_x, n_z),
    α = atan2(−n_y, √(n_x² + n_z²)) (eq. 3.16 with the sign of eq. 2.8; module docstring)."""
    n = np.asarray(n, dtype=float)
    return (np.arctan2(-n[..., 1], np.hypot(n[..., 0], n[..., 2])), np.arctan2(n[..., 0], n[..., 2]))


def platform_normal(alpha, beta) -> np.ndarray:
    """R_y(β)·R_x(α)·ẑ = (cos α sin β, −sin α, cos α cos β)."""
    alpha, beta = np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float)
    return np.stack([np.cos(alpha) * np.sin(beta), -np.sin(alpha), np.cos(alpha) * np.cos(beta)], axis=-1)
