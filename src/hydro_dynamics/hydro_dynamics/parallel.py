"""3-DOF hydraulic parallel platform of seed 001 (thesis ch. 2), no rclpy.

Pose q = (z, α, β), platform origin x_p = (0, 0, z) at its mass centre, W_R_P = R_y(β)·R_x(α)
(eq. 2.8). Three legs: a cylinder (lower part, universal joint at the base point b_i) and a piston
(upper part, spherical joint at the platform point a_i). A triangular support locks x, y and the
rotation about z; its constraint forces do no work on the three free coordinates.

Exact kinematics are used throughout: the platform's angular velocity is ω = α̇·R_y(β)x̂ + β̇·ŷ.
The thesis writes ω_p = (α̇, β̇, 0) (eq. 2.14), which is exact only at β = 0 — with it, J⁻¹ would
not be the derivative of the leg lengths, and the power balance would fail (tests/test_parallel.py).
Leg parts are slender bodies with transverse inertia only (no spin), so the universal-joint
reaction moment M_i of eq. 2.26 is zero: its component along the leg is the only one the joint
can carry and no moment about the leg axis is needed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hydro_common.descriptions import Platform
from hydro_common.errors import ModelError
from hydro_common.paths import read_description
from hydro_common.schema import validate

from .spatial import cross, rot_x, rot_y
from .surface_path import surface_trajectory
from .urdf_gen import link_inertia

E_Z = np.array([0.0, 0.0, 1.0])
E_Y = np.array([0.0, 1.0, 0.0])


class PlatformError(ValueError):
    """Unreachable or singular pose, or failed forward kinematics; the message says which."""


def rotation(alpha: float, beta: float) -> np.ndarray:
    """W_R_P = R_y(β)·R_x(α) (eq. 2.8)."""
    return rot_y(beta) @ rot_x(alpha)


@dataclass
class LegState:
    """Everything eq. 2.9–2.23 give for one pose and motion (arrays over the three legs)."""
    a: np.ndarray        # (3,3) platform joints in W
    r: np.ndarray        # (3,3) R·ᴾa_i
    n: np.ndarray        # (3,3) unit leg vectors
    length: np.ndarray   # (3,)
    a_dot: np.ndarray
    a_ddot: np.ndarray
    rate: np.ndarray     # l̇
    acc: np.ndarray      # l̈
    omega: np.ndarray    # (3,3) leg angular velocities (eq. 2.20)
    alpha: np.ndarray    # (3,3) leg angular accelerations (eq. 2.21)


class Platform3:
    """Kinematics, Newton–Euler inverse dynamics, forward kinematics/dynamics and workspace."""

    def __init__(self, desc: dict, name: str = "platform3"):
        spec = validate(Platform, desc, name)
        self.name = name
        self.description = desc
        self.gravity = np.asarray(spec.gravity, dtype=float)
        angles = np.deg2rad(np.asarray(spec.joint_angles_deg, dtype=float))
        rp, rb = spec.platform.joint_radius, spec.base.joint_radius
        self.p_a = np.column_stack([rp * np.cos(angles), rp * np.sin(angles), np.zeros(3)])   # ᴾa_i
        self.b = np.column_stack([rb * np.cos(angles), rb * np.sin(angles), np.zeros(3)])     # ᵂb_i
        legs = spec.legs
        self.min_length = legs.min_length
        self.max_length = self.min_length + legs.stroke
        self.m_cyl = legs.cylinder.mass
        self.e_cyl = legs.cylinder.com_from_base
        self.i_cyl = legs.cylinder.inertia_transverse
        self.m_pis = legs.piston.mass
        self.e_pis = legs.piston.com_from_platform
        self.i_pis = legs.piston.inertia_transverse
        if self.e_pis > self.min_length or self.e_cyl > self.min_length:
            raise ModelError(f"{name}.legs: centres of mass must lie within the shortest leg")
        self.bodies = []                    # rigid bodies moving with the platform: (m, com in P, I in P)
        plat = desc["platform"]
        self.bodies.append((spec.platform.mass, np.asarray(spec.platform.com, float),
                            link_inertia(plat, f"{name}.platform")))
        self.default_payload = None
        if spec.payload is not None:
            self.default_payload = (spec.payload.mass, np.asarray(spec.payload.com, float),
                                    link_inertia(desc["payload"], f"{name}.payload"))

    # -- kinematics -------------------------------------------------------------------------
    @staticmethod
    def _angular(q, qd, qdd):
        """ω, dω/dt and the column e_α (ω = e_α α̇ + e_β β̇); qd, qdd may carry a leading batch axis."""
        beta = q[2]
        e_alpha = np.array([math.cos(beta), 0.0, -math.sin(beta)])      # R_y(β)·x̂
        qd, qdd = np.asarray(qd, dtype=float), np.asarray(qdd, dtype=float)
        omega = qd[..., 1, None] * e_alpha + qd[..., 2, None] * E_Y
        omega_dot = (qdd[..., 1, None] * e_alpha + qdd[..., 2, None] * E_Y
                     + (qd[..., 1] * qd[..., 2])[..., None] * cross(E_Y, e_alpha))
        return omega, omega_dot, e_alpha

    def _check_lengths(self, length):
        bad = (length < self.min_length - 1e-12) | (length > self.max_length + 1e-12)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise PlatformError(f"pose unreachable: leg {i + 1} length {length[i]:.4f} m outside "
                                f"[{self.min_length}, {self.max_length}] m")

    def leg_lengths(self, q, check: bool = True) -> np.ndarray:
        """l_i = ‖x_p + R·ᴾa_i − b_i‖ (eq. 2.9–2.12)."""
        z, alpha, beta = q
        a = np.array([0.0, 0.0, z]) + self.p_a @ rotation(alpha, beta).T
        length = np.linalg.norm(a - self.b, axis=1)
        if check:
            self._check_lengths(length)
        return length

    def legs(self, q, qd=(0.0, 0.0, 0.0), qdd=(0.0, 0.0, 0.0), check: bool = True) -> LegState:
        """Leg kinematics (eq. 2.9–2.21); qd and qdd may be batches (B, 3): motion arrays then get a
        leading batch axis, the geometry (a, r, n, length) does not."""
        q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        r = self.p_a @ rotation(q[1], q[2]).T
        a = np.array([0.0, 0.0, q[0]]) + r
        vec = a - self.b
        length = np.linalg.norm(vec, axis=1)
        if check:
            self._check_lengths(length)
        n = vec / length[:, None]
        omega, omega_dot, _ = self._angular(q, qd, qdd)
        w_p, wd_p = omega[..., None, :], omega_dot[..., None, :]
        a_dot = E_Z * qd[..., 0, None, None] + cross(w_p, r)                                   # eq. 2.14
        a_ddot = E_Z * qdd[..., 0, None, None] + cross(wd_p, r) + cross(w_p, cross(w_p, r))    # eq. 2.18
        rate = np.einsum("...ij,ij->...i", a_dot, n)                                          # eq. 2.15
        acc = (np.einsum("...ij,ij->...i", a_ddot, n)
               + (np.einsum("...ij,...ij->...i", a_dot, a_dot) - rate**2) / length)           # d/dt of 2.15
        w = cross(n, a_dot) / length[:, None]                                                 # eq. 2.20
        wd = (cross(n, a_ddot) - 2.0 * rate[..., None] * w) / length[:, None]                  # eq. 2.21
        return LegState(a, r, n, length, a_dot, a_ddot, rate, acc, w, wd)

    def inverse_jacobian(self, q) -> np.ndarray:
        """J⁻¹ with l̇ = J⁻¹ q̇ (eq. 2.16–2.17): rows [n_i,z, (R·ᴾa_i × n_i)·e_α, (R·ᴾa_i × n_i)·e_β]."""
        st = self.legs(q, check=False)
        return self._jinv(st, float(np.asarray(q, dtype=float)[2]))

    @staticmethod
    def _jinv(st: LegState, beta: float) -> np.ndarray:
        e_alpha = np.array([math.cos(beta), 0.0, -math.sin(beta)])
        rxn = cross(st.r, st.n)
        return np.column_stack([st.n[:, 2], rxn @ e_alpha, rxn @ E_Y])

    def jacobian(self, q) -> np.ndarray:
        jinv = self.inverse_jacobian(q)
        if abs(np.linalg.det(jinv)) < 1e-9:
            raise PlatformError(f"singular pose q = {np.asarray(q).tolist()}: det J⁻¹ = {np.linalg.det(jinv):.3g}")
        return np.linalg.inv(jinv)

    def leg_velocities(self, q, qd) -> np.ndarray:
        return self.legs(q, qd).rate

    def leg_accelerations(self, q, qd, qdd) -> np.ndarray:
        return self.legs(q, qd, qdd).acc

    # -- dynamics ---------------------------------------------------------------------------
    def _payload(self, payload):
        if payload is None or payload == "default":
            return [] if self.default_payload is None else [self.default_payload]
        if payload == 0 or payload is False:
            return []
        if isinstance(payload, (int, float)):
            m, com, inertia = self.default_payload
            return [(float(payload), com, inertia * float(payload) / m)]
        return [payload]

    def inverse_dynamics(self, q, qd, qdd, payload=None, gravity=None, check: bool = True) -> np.ndarray:
        """Axial actuator forces F (N, push positive) by the thesis' Newton–Euler route (eq. 2.22–2.41).

        payload: None = the YAML payload, 0 = none, a mass (scales the YAML payload), or (m, com, I).
        qd, qdd (and gravity) may be batches (B, 3) at the one pose q; the result is then (B, 3).
        """
        q = np.asarray(q, dtype=float)
        g = self.gravity if gravity is None else np.asarray(gravity, dtype=float)
        st = self.legs(q, qd, qdd, check=check)
        jinv = self._jinv(st, float(q[2]))
        if abs(np.linalg.det(jinv)) < 1e-9:
            raise PlatformError(f"singular pose q = {q.tolist()}")
        qdd = np.asarray(qdd, dtype=float)
        omega, omega_dot, e_alpha = self._angular(q, qd, qdd)
        rot = rotation(q[1], q[2])
        g_leg = g[..., None, :]
        # legs: accelerations of the two parts (eq. 2.22–2.23)
        n, length, w, wd = st.n, st.length, st.omega, st.alpha
        s_cyl = self.e_cyl
        s_pis = (length - self.e_pis)[:, None]
        spin = cross(wd, n) + cross(w, cross(w, n))
        acc_cyl = s_cyl * spin
        acc_pis = st.acc[..., None] * n + 2.0 * st.rate[..., None] * cross(w, n) + s_pis * spin
        # moment balance of each leg about its base joint gives the transverse platform force (2.25–2.31)
        big_n = ((self.i_cyl + self.i_pis) * wd + cross(s_cyl * n, self.m_cyl * (acc_cyl - g_leg))
                 + cross(s_pis * n, self.m_pis * (acc_pis - g_leg)))
        f_normal = cross(n, big_n) / length[:, None]            # force of leg i on the platform, ⟂ n_i
        # platform (+ payload): generalised inertia/gravity forces on (z, α, β), minus leg normal forces
        gen = 0.0
        for m, com, inertia in self.bodies + self._payload(payload):
            rho = rot @ com
            acc = E_Z * qdd[..., 0, None] + cross(omega_dot, rho) + cross(omega, cross(omega, rho))
            i_w = rot @ inertia @ rot.T
            force = m * (acc - g)
            moment = omega_dot @ i_w.T + cross(omega, omega @ i_w.T)
            # ∂v/∂q̇ columns: ẑ, e_α × ρ, e_β × ρ ; ∂ω/∂q̇ columns: 0, e_α, e_β
            gen = gen + np.stack([force[..., 2], force @ cross(e_alpha, rho) + moment @ e_alpha,
                                  force @ cross(E_Y, rho) + moment @ E_Y], axis=-1)
        gen = gen - np.stack([f_normal[..., 2].sum(-1),
                              np.einsum("...ij,ij->...", f_normal, cross(e_alpha, st.r)),
                              np.einsum("...ij,ij->...", f_normal, cross(E_Y, st.r))], axis=-1)
        axial = gen @ np.linalg.inv(jinv)                       # f^a = Jᵀ C (eq. 2.36–2.39)
        return axial + self.m_pis * np.einsum("...ij,ij->...i", acc_pis - g_leg, n)   # eq. 2.40–2.41

    def mass_matrix(self, q, payload=None, check: bool = True) -> np.ndarray:
        """M(q) column by column from the inverse dynamics with q̇ = 0, q̈ = e_j, G = 0 (eq. 2.52).

        As in the thesis, M maps q̈ to the three *leg forces* (F = M q̈ + F'), so it is not symmetric;
        the symmetric mass matrix of the coordinates (z, α, β), ∂²T/∂q̇², is J⁻ᵀ·M (J⁻¹ =
        :meth:`inverse_jacobian`; tests/test_parallel.py checks it against the kinetic energy).
        (The thesis writes q = 0 there; M depends on q, so the pose is kept.)"""
        zero = np.zeros((3, 3))
        return self.inverse_dynamics(q, zero, np.eye(3), payload, gravity=zero, check=check).T

    def forward_dynamics(self, q, qd, forces, payload=None, check: bool = True) -> np.ndarray:
        """q̈ = M⁻¹(q)(F − F'(q, q̇)) with F' = Dynamics(q, q̇, 0) (eq. 2.47–2.51); the bias and the
        three columns of M come from one batched inverse-dynamics evaluation."""
        qd = np.asarray(qd, dtype=float)
        batch_qd = np.vstack([qd, np.zeros((3, 3))])
        batch_qdd = np.vstack([np.zeros(3), np.eye(3)])
        batch_g = np.vstack([self.gravity, np.zeros((3, 3))])
        out = self.inverse_dynamics(q, batch_qd, batch_qdd, payload, gravity=batch_g, check=check)
        return np.linalg.solve(out[1:].T, np.asarray(forces, dtype=float) - out[0])

    def energy(self, q, qd, payload=None) -> tuple[float, float]:
        """(kinetic, potential) energy of platform, payload and legs — an energy bookkeeping
        independent of the force balance, for checking it."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        st = self.legs(q, qd, check=False)
        omega, _, _ = self._angular(q, qd, np.zeros(3))
        rot = rotation(q[1], q[2])
        kin, pot = 0.0, 0.0
        for m, com, inertia in self.bodies + self._payload(payload):
            rho = rot @ com
            v = E_Z * qd[0] + cross(omega, rho)
            kin += 0.5 * m * v @ v + 0.5 * omega @ (rot @ inertia @ rot.T) @ omega
            pot -= m * self.gravity @ (np.array([0, 0, q[0]]) + rho)
        for i in range(3):
            n, w = st.n[i], st.omega[i]
            v_cyl = self.e_cyl * cross(w, n)
            s = st.length[i] - self.e_pis
            v_pis = st.rate[i] * n + s * cross(w, n)
            kin += 0.5 * (self.m_cyl * v_cyl @ v_cyl + self.m_pis * v_pis @ v_pis
                          + (self.i_cyl + self.i_pis) * w @ w)
            pot -= self.gravity @ (self.m_cyl * (self.b[i] + self.e_cyl * n) + self.m_pis * (self.b[i] + s * n))
        return kin, pot

    # -- forward kinematics and workspace ------------------------------------------------------
    def forward_kinematics(self, lengths, q0=(0.65, 0.0, 0.0), tol: float = 1e-12, max_iter: int = 50,
                           return_iterations: bool = False):
        """Pose from leg lengths by Newton–Raphson on L(q) − l = 0 (eq. 2.43–2.46), q ← q + J·(l − L(q)).

        Raises PlatformError when the lengths are out of range, J is singular or it does not converge."""
        target = np.asarray(lengths, dtype=float)
        self._check_lengths(target)
        q = np.asarray(q0, dtype=float).copy()
        for it in range(1, max_iter + 1):
            residual = target - self.leg_lengths(q, check=False)
            step = self.jacobian(q) @ residual
            q += step
            if np.max(np.abs(step)) < tol:
                if np.max(np.abs(target - self.leg_lengths(q, check=False))) > 1e-9:
                    break
                return (q, it) if return_iterations else q
        raise PlatformError(f"forward kinematics did not converge in {max_iter} iterations from q0 = "
                            f"{np.asarray(q0).tolist()} (leg residual {np.max(np.abs(residual)):.3g} m)")

    def workspace(self, z_samples: int = 41, directions: int = 72, tilt_max: float = 0.8):
        """Total orientation workspace (§2.7): for each z, X_max(z) = the largest tilt radius
        √(α² + β²) reachable in every direction (α, β) = ρ(cos φ, sin φ) within the leg limits.
        Returns (z, X_max) arrays; X_max = nan where even the level pose is unreachable."""
        zs = np.linspace(self.min_length, self.max_length, z_samples)
        phis = np.linspace(0.0, 2.0 * np.pi, directions, endpoint=False)
        xmax = np.full(z_samples, np.nan)
        for k, z in enumerate(zs):
            def ok(rho, phi):
                ln = self.leg_lengths((z, rho * math.cos(phi), rho * math.sin(phi)), check=False)
                return bool(np.all((ln >= self.min_length) & (ln <= self.max_length)))
            if not ok(0.0, 0.0):
                continue
            radii = []
            for phi in phis:
                lo, hi = 0.0, tilt_max
                if ok(hi, phi):
                    radii.append(hi)
                    continue
                for _ in range(40):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if ok(mid, phi) else (lo, mid)
                radii.append(lo)
            xmax[k] = min(radii)
        return zs, xmax


def load_platform(name: str = "platform3") -> Platform3:
    """Load ``config/robots/<name>.yaml`` (or a path) describing a 3-DOF parallel platform."""
    path, desc = read_description(name)
    if desc.get("type") != "parallel_platform":
        raise ModelError(f"{path}: not a parallel platform description (type: parallel_platform)")
    return Platform3(desc, desc.get("name", path.stem))


# -- thesis trajectories (z in mm, angles in rad in the thesis; SI here) -------------------------
def _sin_terms(amp, omega, t, phase):
    """amp·sin(ω t + phase) and its first three derivatives."""
    arg = omega * t + phase
    return (amp * np.sin(arg), amp * omega * np.cos(arg), -amp * omega**2 * np.sin(arg),
            -amp * omega**3 * np.cos(arg))


def platform_trajectory(name: str, t):
    """Thesis trajectories T1–T4 (§2.3.2, Table 4.4) → (q, q̇, q̈, q⃛), each (len(t), 3), SI units.

    T1 z = 650 mm, α = (π/15)cos(1.2πt), β = (π/15)sin(1.2πt); T2 = T3: z = 600 + 10t mm, α = 0,
    β = (π/18)sin(0.4πt); T4 z = 650 + 5t mm, α = (π/16)cos(1.2πt), β = (π/16)sin(1.2πt)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if name == "surface":       # the fifth: a milling path over a Hermite surface (thesis §3.3)
        return surface_trajectory(t)
    out = [np.zeros((t.size, 3)) for _ in range(4)]
    spec = {"T1": (0.650, 0.0, np.pi / 15, 1.2 * np.pi, np.pi / 15, 1.2 * np.pi),
            "T2": (0.600, 0.010, 0.0, 0.0, np.pi / 18, 0.4 * np.pi),
            "T3": (0.600, 0.010, 0.0, 0.0, np.pi / 18, 0.4 * np.pi),
            "T4": (0.650, 0.005, np.pi / 16, 1.2 * np.pi, np.pi / 16, 1.2 * np.pi)}
    if name not in spec:
        raise KeyError(f"unknown platform trajectory {name!r} (T1, T2, T3, T4, surface)")
    z0, vz, a_amp, a_w, b_amp, b_w = spec[name]
    out[0][:, 0], out[1][:, 0] = z0 + vz * t, vz
    for k, x in enumerate(_sin_terms(a_amp, a_w, t, np.pi / 2)):     # cos = sin(· + π/2)
        out[k][:, 1] = x
    for k, x in enumerate(_sin_terms(b_amp, b_w, t, 0.0)):
        out[k][:, 2] = x
    return tuple(out)


PLATFORM_TRAJECTORIES = ("T1", "T2", "T3", "T4")
