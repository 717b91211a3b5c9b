"""Well-constrained inverse kinematics of the 4 positioning joints of pbvs_arm5 (seed 003 §3.3,
eq. 25–26), its forward kinematics and position Jacobian in closed form (no rclpy).

Eq. 25 (rows 1–3, the forward kinematics; q1 is measured from the y axis, so x takes S1)::

    r = a1 + a2·C2 + a3·C23 + a4·C234,   x = r·S1,   y = r·C1,   z = a2·S2 + a3·S23 + a4·S234

Row 4 is the pitch constraint q2 + q3 + q4 = φ, φ the elevation of the gripper's pointing axis
(a_z = sin φ, horizontal part cos φ along (S1, C1)). The seed prints rows 25(4) and 26(4) garbled;
here φ comes from the geometry: the gripper points along a direction u (:func:`pitch_toward`:
φ = atan2(u_z, u·(S1, C1, 0)), the elevation of u's projection on the arm's vertical plane — the
arm has no yaw of its own, so a component of u across that plane cannot be followed). With the
target straight below the goal (the configured goal offset), u = −ẑ and φ = −π/2.

Closed form (:meth:`Arm5.solve`, eq. 26 with the wrist point written out):

* q1 = atan2(x, y) — the seed prints atan2(y, x), which is π/2 − q1 with its own eq. 25; the other
  solution q1 ∓ π (the arm reaching back over its base, r < 0) is kept only if it is inside the
  joint-1 limits;
* the wrist point in the arm plane: w = (ρ − a1 − a4·cos φ, z − a4·sin φ), ρ = ±√(x² + y²);
* the elbow: C3 = (|w|² − a2² − a3²)/(2·a2·a3), q3 = ±arccos(C3) (the seed's 26(3) has the
  numerator a2² + |w|² − a3², which belongs to the shoulder angle, and takes the q3 ≥ 0 branch);
* the shoulder: q2 = atan2(w_z, w_r) − atan2(a3·S3, a2 + a3·C3);  q4 = φ − q2 − q3 (mod 2π).

The branch is chosen by the joint limits, as the seed says ("atan2 is used to eliminate another
solution, the rotation ranges are bounded"): of the up to 2 × 2 candidates (q1 or q1 ∓ π, elbow
±) those inside ``kinematics.limits.position`` remain; pbvs_arm5's q3 ∈ [−2.6, 0.1] leaves the
elbow-up branch q3 ≤ 0 except within 0.1 rad of the stretched arm. If several remain, the one
nearest to ``q_ref`` (the previous solution: no branch flips along a path) wins, else the first in
the order (q1 = atan2(x, y), q3 ≤ 0).

Unreachable points are clamped to the nearest reachable point at the same pitch and the result
says so (:class:`IKResult`: ``reachable``, ``point``, ``clamp_distance``). The reachable set at a
fixed pitch is a solid of revolution (over the q1 range) of the image of the polygon
{q2, q3 within limits, φ − q2 − q3 within the q4 limits} under the two-link map; the nearest point
of that image lies on the image of the polygon's edges or of the fold q3 = 0, and every edge maps
to a circular arc (q2 fixed: radius a3 about the elbow; q3 fixed: radius |a2 + a3·e^{iq3}| about
the shoulder; q2 + q3 fixed: radius a2 about a3·e^{i(q2+q3)}). The nearest point on an arc is closed
form, so the clamp is exact, with no iteration. A point beyond the q1 range is clamped onto the
limiting half-plane (its distance then includes the part across the plane).

The length parameters come from the robot's D-H table (a1 = a[0], a2 = a[1], a3 = a[2],
a4 = d[4], see the header of config/robots/pbvs_arm5.yaml), which :meth:`Arm5.from_robot` checks
has the structure that makes the forward kinematics eq. 25. q5 (the gripper roll) is not part of
the IK.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hydro_common.errors import ModelError

TWO_PI = 2.0 * math.pi
_TOL = 1e-10   # rad: a limit check's slack (rounding in atan2/arccos), solutions clipped back inside


def pitch_toward(direction, q1: float) -> float:
    """Pitch φ (rad) that points the gripper along ``direction`` (3,), projected on the vertical
    plane of joint angle q1 (eq. 25(4)): φ = atan2(u_z, u_x·S1 + u_y·C1). Straight down: −π/2."""
    u = np.asarray(direction, dtype=float)
    return math.atan2(u[2], u[0] * math.sin(q1) + u[1] * math.cos(q1))


def _wrap(angle: float) -> float:
    """angle in (−π, π]."""
    a = math.fmod(angle + math.pi, TWO_PI)
    if a <= 0.0:
        a += TWO_PI
    return a - math.pi


@dataclass(frozen=True)
class IKResult:
    """One IK answer: ``q`` (4,) for joints 1–4 inside their limits; ``reachable`` False when the
    requested point had to be clamped; ``point`` the gripper position FK(q) (= ``requested`` when
    reachable, to rounding); ``clamp_distance`` = ‖requested − point‖ (0 when reachable);
    ``pitch`` the constraint φ that q2 + q3 + q4 satisfies (mod 2π)."""
    q: np.ndarray
    reachable: bool
    point: np.ndarray
    requested: np.ndarray
    clamp_distance: float
    pitch: float


class Arm5:
    """Closed-form kinematics of pbvs_arm5's positioning joints q1…q4 (seed 003 eq. 25–26)."""

    def __init__(self, a1: float, a2: float, a3: float, a4: float, limits):
        self.a1, self.a2, self.a3, self.a4 = float(a1), float(a2), float(a3), float(a4)
        lim = np.asarray(limits, dtype=float)
        if lim.shape[0] < 4 or lim.shape[1] != 2 or not np.all(lim[:4, 0] < lim[:4, 1]):
            raise ModelError(f"Arm5: need [low, high] position limits for joints 1-4, got {limits}")
        if lim[3, 1] - lim[3, 0] >= TWO_PI or lim[1, 1] - lim[1, 0] >= TWO_PI:
            raise ModelError("Arm5: the q2 and q4 ranges must be narrower than 2π")
        self.lower = lim[:4, 0].copy()
        self.upper = lim[:4, 1].copy()

    @classmethod
    def from_robot(cls, robot) -> "Arm5":
        """From a :class:`hydro_dynamics.robot.Robot` (or its description dict) whose D-H table has
        the eq.-25 structure: α = (π/2, 0, 0, π/2, 0), θ offsets (π/2, 0, 0, π/2, 0), joint 1
        reversed, a4 = d5 the only offset past the elbow."""
        desc = getattr(robot, "description", robot)
        kin = desc["kinematics"]
        dh = kin.get("dh")
        if kin.get("convention") != "dh" or dh is None:
            raise ModelError(f"{desc.get('name')}: Arm5 needs a D-H robot (kinematics.dh)")
        a, d = np.asarray(dh["a"], float), np.asarray(dh["d"], float)
        alpha, off = np.asarray(dh["alpha"], float), np.asarray(dh["theta_offset"], float)
        sign = np.asarray(dh.get("direction", [1.0] * len(a)), float)
        h = math.pi / 2
        expected = (len(a) == 5 and np.allclose(alpha, [h, 0, 0, h, 0]) and np.allclose(off, [h, 0, 0, h, 0])
                    and np.allclose(sign, [-1, 1, 1, 1, 1]) and np.allclose(d[:4], 0) and np.allclose(a[3:], 0))
        if not expected:
            raise ModelError(f"{desc.get('name')}: its D-H table does not have the structure of seed 003 "
                             "eq. 25 (see config/robots/pbvs_arm5.yaml)")
        return cls(a[0], a[1], a[2], d[4], kin["limits"]["position"])

    # -- eq. 25: forward kinematics and its Jacobian ------------------------------------------
    def position(self, q) -> np.ndarray:
        """Gripper-tip position (..., 3) of joint angles (..., ≥4) (eq. 25, rows 1–3)."""
        q = np.asarray(q, dtype=float)
        s2, s23, s234 = q[..., 1], q[..., 1] + q[..., 2], q[..., 1] + q[..., 2] + q[..., 3]
        r = self.a1 + self.a2 * np.cos(s2) + self.a3 * np.cos(s23) + self.a4 * np.cos(s234)
        z = self.a2 * np.sin(s2) + self.a3 * np.sin(s23) + self.a4 * np.sin(s234)
        return np.stack([r * np.sin(q[..., 0]), r * np.cos(q[..., 0]), z], axis=-1)

    def point(self, q) -> np.ndarray:
        """:meth:`position` of one configuration with scalar math (≈ 2 µs, for the 1 kHz loops)."""
        q1, q2, q3, q4 = float(q[0]), float(q[1]), float(q[2]), float(q[3])
        s23 = q2 + q3
        s234 = s23 + q4
        r = self.a1 + self.a2 * math.cos(q2) + self.a3 * math.cos(s23) + self.a4 * math.cos(s234)
        z = self.a2 * math.sin(q2) + self.a3 * math.sin(s23) + self.a4 * math.sin(s234)
        return np.array([r * math.sin(q1), r * math.cos(q1), z])

    def jacobian(self, q) -> np.ndarray:
        """3×4 position Jacobian ∂p/∂(q1…q4), eq. 25 differentiated."""
        q1, q2, q3, q4 = (float(v) for v in q[:4])
        s23, s234 = q2 + q3, q2 + q3 + q4
        c2, c23, c234 = math.cos(q2), math.cos(s23), math.cos(s234)
        n2, n23, n234 = math.sin(q2), math.sin(s23), math.sin(s234)
        r = self.a1 + self.a2 * c2 + self.a3 * c23 + self.a4 * c234
        s1, c1 = math.sin(q1), math.cos(q1)
        dr = (-(self.a2 * n2 + self.a3 * n23 + self.a4 * n234), -(self.a3 * n23 + self.a4 * n234),
              -self.a4 * n234)
        dz = (self.a2 * c2 + self.a3 * c23 + self.a4 * c234, self.a3 * c23 + self.a4 * c234, self.a4 * c234)
        return np.array([[r * c1, dr[0] * s1, dr[1] * s1, dr[2] * s1],
                         [-r * s1, dr[0] * c1, dr[1] * c1, dr[2] * c1],
                         [0.0, dz[0], dz[1], dz[2]]])

    # -- eq. 26: inverse kinematics -----------------------------------------------------------
    def _q4(self, phi: float, q2: float, q3: float) -> float | None:
        """q4 = φ − q2 − q3 shifted by 2πk into the q4 limits, or None if no shift fits."""
        q4 = phi - q2 - q3
        mid = 0.5 * (self.lower[3] + self.upper[3])
        q4 += TWO_PI * round((mid - q4) / TWO_PI)
        if self.lower[3] - _TOL <= q4 <= self.upper[3] + _TOL:
            return min(max(q4, self.lower[3]), self.upper[3])
        return None

    def _inside(self, i: int, value: float) -> bool:
        return self.lower[i] - _TOL <= value <= self.upper[i] + _TOL

    def _in_range(self, i: int, angle: float) -> float | None:
        """angle shifted by 2πk into the limits of joint i, or None."""
        mid = 0.5 * (self.lower[i] + self.upper[i])
        angle += TWO_PI * round((mid - angle) / TWO_PI)
        if self._inside(i, angle):
            return min(max(angle, self.lower[i]), self.upper[i])
        return None

    def _plane_exact(self, wr: float, wz: float, phi: float) -> list[tuple[float, float, float]]:
        """Both elbow branches (q3 ≤ 0 first) of the two-link arm reaching the wrist point (wr, wz)
        at pitch φ, those inside the limits of q2, q3, q4."""
        a2, a3 = self.a2, self.a3
        c3 = (wr * wr + wz * wz - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
        if not -1.0 - 1e-12 <= c3 <= 1.0 + 1e-12:
            return []
        t3 = math.acos(min(1.0, max(-1.0, c3)))
        out = []
        for q3 in (-t3, t3) if t3 > 0.0 else (0.0,):
            q2 = math.atan2(wz, wr) - math.atan2(a3 * math.sin(q3), a2 + a3 * math.cos(q3))
            q2 = self._in_range(1, q2)
            if q2 is None or not self._inside(2, q3):
                continue
            q3 = min(max(q3, self.lower[2]), self.upper[2])
            q4 = self._q4(phi, q2, q3)
            if q4 is not None:
                out.append((q2, q3, q4))
        return out

    def _plane_nearest(self, wr: float, wz: float, phi: float) -> tuple[float, float, float, float]:
        """(q2, q3, q4, distance²) of the reachable wrist point nearest to (wr, wz) at pitch φ: the
        minimum over the arcs that the edges of the feasible (q2, q3) polygon and the fold q3 = 0
        map to (module docstring)."""
        a2, a3 = self.a2, self.a3
        L2, U2, L3, U3, L4, U4 = (self.lower[1], self.upper[1], self.lower[2], self.upper[2],
                                  self.lower[3], self.upper[3])
        best = (0.0, 0.0, 0.0, math.inf)

        def arc(cx, cy, radius, off, t0, t1, to_q):
            nonlocal best
            if t0 > t1:
                return
            ts = math.atan2(wz - cy, wr - cx) - off
            ts = t0 + (ts - t0) % TWO_PI                         # into [t0, t0 + 2π)
            if ts > t1:                                          # outside: the nearer end, angularly
                ts = t1 if (ts - t1) < (t0 + TWO_PI - ts) else t0
            px, py = cx + radius * math.cos(ts + off), cy + radius * math.sin(ts + off)
            dist2 = (wr - px) ** 2 + (wz - py) ** 2
            if dist2 < best[3]:
                q2, q3 = to_q(ts)
                best = (q2, q3, sigma_k - q2 - q3, dist2)

        folds = [L3, U3] + ([0.0] if L3 < 0.0 < U3 else [])
        for k in (-2, -1, 0, 1, 2):                              # q4 = φ + 2πk − q2 − q3
            sigma_k = phi + TWO_PI * k
            slo, shi = max(sigma_k - U4, L2 + L3), min(sigma_k - L4, U2 + U3)
            if slo > shi:
                continue
            for c in (L2, U2):                                   # q2 fixed: radius a3 about the elbow
                arc(a2 * math.cos(c), a2 * math.sin(c), a3, c, max(L3, slo - c), min(U3, shi - c),
                    lambda t, c=c: (c, t))
            for c in folds:                                      # q3 fixed: about the shoulder
                ex, ey = a2 + a3 * math.cos(c), a3 * math.sin(c)
                arc(0.0, 0.0, math.hypot(ex, ey), math.atan2(ey, ex), max(L2, slo - c), min(U2, shi - c),
                    lambda t, c=c: (t, c))
            for s in (slo, shi):                                 # q2 + q3 fixed (q4 on a limit)
                arc(a3 * math.cos(s), a3 * math.sin(s), a2, 0.0, max(L2, s - U3), min(U2, s - L3),
                    lambda t, s=s: (t, s - t))
        return best

    @staticmethod
    def _nearest_to(candidates, ref):
        """The candidate (q, φ) nearest to ref in joint space, else the first."""
        if ref is None or len(candidates) == 1:
            return candidates[0]
        return min(candidates, key=lambda c: float(np.sum((np.asarray(c[0]) - ref) ** 2)))

    def solve(self, p, pitch: float | None = None, direction=None, q_ref=None) -> IKResult:
        """Joint angles q1…q4 that put the gripper tip at ``p`` (3,) with q2 + q3 + q4 = ``pitch``,
        or pointing along ``direction`` (3,) (:func:`pitch_toward`; give one of the two). ``q_ref``
        (≥ 4 values, e.g. the previous solution) breaks ties between branches and fixes q1 on the
        z axis. Unreachable points are clamped to the nearest reachable one (module docstring)."""
        if (pitch is None) == (direction is None):
            raise ValueError("give exactly one of pitch and direction")
        p = np.asarray(p, dtype=float).reshape(3)
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        rho = math.hypot(x, y)
        ref = None if q_ref is None else np.asarray(q_ref, dtype=float)[:4]
        if rho > 1e-12:
            theta = math.atan2(x, y)
        else:
            theta = float(ref[0]) if ref is not None else 0.0
        # candidate half-planes: (q1, radial coordinate in the arm plane, distance across the plane)
        planes = [(theta, rho, 0.0), (_wrap(theta + math.pi), -rho, 0.0)]
        for lim in (self.lower[0], self.upper[0]):
            planes.append((lim, rho * math.cos(theta - lim), abs(rho * math.sin(theta - lim))))
        exact, nearest = [], None
        for q1, radial, across in planes:
            if not self._inside(0, q1):
                continue
            q1 = min(max(q1, self.lower[0]), self.upper[0])
            phi = float(pitch) if direction is None else pitch_toward(direction, q1)
            wr, wz = radial - self.a1 - self.a4 * math.cos(phi), z - self.a4 * math.sin(phi)
            sols = [((q1, *sol), phi) for sol in self._plane_exact(wr, wz, phi)]
            if sols and across == 0.0:
                exact += sols                      # reachable
                continue
            if exact:
                continue
            if sols:                               # reachable in a limiting half-plane: off by `across`
                total, cand = across * across, self._nearest_to(sols, ref)
            else:
                q2, q3, q4, dist2 = self._plane_nearest(wr, wz, phi)
                total, cand = dist2 + across * across, ((q1, q2, q3, q4), phi)
            if nearest is None or total < nearest[0]:
                nearest = (total, *cand)
        if exact:
            q, phi = self._nearest_to(exact, ref)
            q = np.array(q)
            return IKResult(q, True, self.point(q), p, 0.0, phi)
        if nearest is None:   # unreachable only if the q1 range excludes every plane (impossible)
            raise ModelError(f"Arm5.solve: no joint-1 angle inside {self.lower[0]}…{self.upper[0]}")
        q = np.array(nearest[1])
        q = np.minimum(np.maximum(q, self.lower), self.upper)
        reached = self.point(q)
        return IKResult(q, False, reached, p, float(np.linalg.norm(p - reached)), nearest[2])
