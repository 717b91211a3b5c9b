"""The interaction-matrix PBVS baseline of seed 003 §5.3 (eq. 48), integrated at the control rate
(no rclpy).

Eq. 48: q̇_d = −λ·L⁺·e_p,  e_p = p_gripper − p_goal,  L = ‖p_gripper − p_goal‖·J,  λ = 0.1, with J the
3×4 position Jacobian of the gripper tip w.r.t. q1…q4 (:meth:`hydro_vision.ik.Arm5.jacobian`, eq. 25
differentiated) and p_goal the target plus the goal offset.

Two remarks on the formula as printed:

* the seed defines L⁺ = (LᵀL)⁻¹Lᵀ, which does not exist here: L is 3×4, so LᵀL (4×4) has rank 3.
  The Moore–Penrose pseudo-inverse of a full-row-rank L is Lᵀ(LLᵀ)⁻¹ (the minimum-norm joint
  velocity); numpy's SVD pinv is used, which also behaves at singular poses. The fourth joint
  direction (the gripper pitch) is not controlled by eq. 48: it moves only as the minimum-norm
  solution makes it.
* L⁺ of L = ‖e‖·J is J⁺/‖e‖, so as written the law is q̇ = −λ·J⁺·e/‖e‖: the gripper moves towards
  the goal at the constant speed λ (m/s in SI units) — not a law that slows down near the goal —
  and e/‖e‖ has no limit at e = 0, so the discrete law chatters about the goal with an amplitude
  of about λ·dt. ``law="quadratic"`` gives q̇ = −λ·‖e‖·J⁺·e (ė = −λ‖e‖e: fast far away, slow near
  the goal), the reading in which the distance factor makes the law quadratic. Which one the
  seed simulated cannot be told from the text; its λ = 0.1 is unitless in print, and its figures
  are in mm.

:class:`EulerBaseline` integrates q̇_d by explicit Euler at each control step and returns the same
(4, n) rows as the B-spline planner: q_d, q̇_d (the law), q̈_d and q⃛_d by backward differences
(the jerk the seed plots for its comparison, §5.3: the law's q̇_d is only piecewise smooth, so
these differences are large where the goal jumps or the speed saturates). q_d is kept inside the
joint limits; joint 5 (the roll) stays where it started.
"""
from __future__ import annotations

import math

import numpy as np

LAWS = ("as_written", "quadratic")


def interaction_matrix(arm, q, p_goal) -> np.ndarray:
    """L = ‖p_gripper − p_goal‖·J (3×4, eq. 48) at q."""
    e = arm.point(q) - np.asarray(p_goal, dtype=float)
    return math.sqrt(float(e @ e)) * arm.jacobian(q)


def baseline_rate(arm, q, p_goal, gain: float, law: str = "as_written") -> np.ndarray:
    """q̇_d (4,) of eq. 48 at q: −λ·L⁺·e_p (``as_written``) or −λ·‖e_p‖·J⁺·e_p (``quadratic``);
    zero at the goal."""
    e = arm.point(q) - np.asarray(p_goal, dtype=float)
    dist = math.sqrt(float(e @ e))
    if dist == 0.0:
        return np.zeros(4)
    if law == "as_written":
        return -gain * (np.linalg.pinv(dist * arm.jacobian(q)) @ e)
    if law == "quadratic":
        return -gain * dist * (np.linalg.pinv(arm.jacobian(q)) @ e)
    raise ValueError(f"law must be one of {LAWS}, got {law!r}")


class EulerBaseline:
    """Eq. 48 integrated at the control rate: :meth:`advance` (t, goal or None) → (4, n) rows."""

    def __init__(self, arm, q_start, t_start: float, gain: float, law: str = "as_written"):
        if law not in LAWS:
            raise ValueError(f"law must be one of {LAWS}, got {law!r}")
        self.arm, self.gain, self.law = arm, float(gain), law
        q = np.array(q_start, dtype=float).reshape(-1)
        self.t = float(t_start)
        self.rows = np.zeros((4, q.size))       # q, q̇, q̈, q⃛ at self.t (starts at rest)
        self.rows[0] = q

    def advance(self, t: float, p_goal) -> np.ndarray:
        """The rows at time t ≥ the last one: q_k = q_(k−1) + dt·q̇_(k−1), q̇_k = eq. 48 at q_k
        (0 if p_goal is None), q̈_k, q⃛_k by backward differences; a copy."""
        dt = float(t) - self.t
        if dt <= 0.0:
            return self.rows.copy()
        q_prev, v_prev, a_prev = self.rows[0], self.rows[1], self.rows[2]
        q = q_prev + dt * v_prev
        q[:4] = np.clip(q[:4], self.arm.lower, self.arm.upper)
        v = np.zeros_like(q)
        if p_goal is not None:
            v[:4] = baseline_rate(self.arm, q, p_goal, self.gain, self.law)
        a = (v - v_prev) / dt
        self.rows = np.stack([q, v, a, (a - a_prev) / dt])
        self.t = float(t)
        return self.rows.copy()
