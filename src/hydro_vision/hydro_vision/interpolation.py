"""Velocity-limited path interpolation in Cartesian space (seed 003 §3.2, eq. 23–24) and the goal
offset (§5.2: the gripper's goal is 0.5 m above the target) (no rclpy).

Eq. 23–24::

    p_n = p_(n−1) + d_n·e_n,   d_n = v_max·T·f(‖p_t − p_g‖/(v_max·T)),   e_n = (p_t − p_g)/‖p_t − p_g‖

with f = tanh (the seed's choice; f(0) = 0, f ≤ 1), T the interpolation period, p_t the point to
reach (here the gripper's goal) and p_g "the gripper". d_n = 0 (no step) at the goal.

Which gripper position, and where the recursion continues from: the seed writes the step from
p_(n−1) but sets its direction and length from the gripper. :func:`interpolation_step` measures
from ``p_prev`` = p_(n−1) by default, i.e. from where the *plan* has put the gripper, and adds the
step to p_(n−1). Then

* every step is bounded, ‖p_n − p_(n−1)‖ = d_n < v_max·T (tanh < 1), so the planned gripper speed
  never exceeds v_max;
* the step never overshoots (tanh x < x, so d_n < ‖p_t − p_(n−1)‖, along the straight line to the
  goal) and a static goal is reached monotonically: the remaining distance in units of v_max·T
  obeys x_n = x_(n−1) − tanh x_(n−1), which decreases by about one unit per step while far and as
  x³/3 near the goal (x = 1 → 0.24 → 4.5·10⁻³ → 3·10⁻⁸ → 0: at v_max·T = 1 cm the goal is within
  1 mm two steps after coming within 1 cm);
* for small distances d ≈ distance (tanh x ≈ x − x³/3): the last steps land on the goal.

Passing the *measured* gripper as ``p_gripper`` gives the seed's literal reading (direction and
length from the measured gripper, step added to p_(n−1)). The step stays bounded, but when the arm
lags its plan the points run past the goal by about the tracking lag before turning back (the
remaining distance is measured from a point behind the plan), so convergence then depends on the
controller; :class:`hydro_vision.pbvs.PbvsPlanner` uses the plan's own gripper position for that
reason.
"""
from __future__ import annotations

import math

import numpy as np


def goal_from_target(p_target, goal_offset) -> np.ndarray:
    """The gripper's goal (3,): the target position plus the configured offset (§5.2: 0.5 m above)."""
    return np.asarray(p_target, dtype=float).reshape(3) + np.asarray(goal_offset, dtype=float).reshape(3)


def step_length(distance, v_max: float, period: float):
    """d = v_max·T·tanh(distance/(v_max·T)) (eq. 24), vectorised; 0 at distance 0, < v_max·T."""
    scale = float(v_max) * float(period)
    return scale * np.tanh(np.asarray(distance, dtype=float) / scale)


def interpolation_step(p_prev, p_goal, v_max: float, period: float, p_gripper=None) -> np.ndarray:
    """p_n = p_(n−1) + d·e (eq. 23–24). d and e are measured from ``p_gripper`` if given (the seed's
    literal reading), else from ``p_prev`` (module docstring); no step when at the goal."""
    p_prev = np.asarray(p_prev, dtype=float).reshape(3)
    origin = p_prev if p_gripper is None else np.asarray(p_gripper, dtype=float).reshape(3)
    delta = np.asarray(p_goal, dtype=float).reshape(3) - origin
    distance = math.sqrt(float(delta @ delta))
    if distance == 0.0:
        return p_prev.copy()
    scale = float(v_max) * float(period)
    return p_prev + (scale * math.tanh(distance / scale) / distance) * delta


class VelocityLimitedInterpolator:
    """Eq. 23–24 as a stateful 20 Hz generator: :meth:`step` once per period with the current goal."""

    def __init__(self, p_start, v_max: float, period: float):
        if not (v_max > 0 and period > 0):
            raise ValueError(f"v_max and period must be positive, got {v_max}, {period}")
        self.v_max = float(v_max)
        self.period = float(period)
        self.point = np.asarray(p_start, dtype=float).reshape(3).copy()

    def step(self, p_goal, p_gripper=None) -> np.ndarray:
        """Advance one period towards ``p_goal``; returns the new point p_n (a copy)."""
        self.point = interpolation_step(self.point, p_goal, self.v_max, self.period, p_gripper)
        return self.point.copy()
