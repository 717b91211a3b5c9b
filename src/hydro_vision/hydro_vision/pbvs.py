"""The PBVS planning pipeline of seed 003 (Fig. 5, §3.2–3.4) without ROS, and the eq.-48 baseline
with the same interface, for the PBVS node and the experiments (no rclpy).

:class:`PbvsPlanner`, per vision frame (:meth:`~PbvsPlanner.update_target`, 20 Hz):

1. goal = target + ``goal_offset`` (:func:`~hydro_vision.interpolation.goal_from_target`);
2. velocity-limited interpolation (eq. 23–24) from the *plan's* gripper position p̂ = FK(q_(n−1)),
   the last joint point pushed — not the measured arm: the plan does not depend on how well the
   controller tracks it, never overshoots a static goal, and the interpolation cannot wind up
   beyond the workspace (after a clamp it continues from the reachable point);
3. well-constrained IK (eq. 25–26) with the pitch that points the gripper from the goal towards
   the target (``aim: goal``, −π/2 for a goal straight above the target) or from the interpolated
   point towards the target (``aim: interp``, keeps the camera on the target during the approach;
   the same at the goal); unreachable points are clamped (the step's ``ik`` reports it);
4. the step q_(n) − q_(n−1) is scaled down, all joints alike, so that no joint exceeds
   ``joint_speed_fraction`` × its velocity limit × T (a pitch change at the start, or a pass near
   a singular pose, would otherwise ask more of a joint than it has);
5. q_n (q5 held at its start value) is pushed to the online B-spline (eq. 29, ``degree`` 3 or 5).

:meth:`~PbvsPlanner.reference` (t), at the control rate, samples the B-spline: (4, 5) rows q_d,
q̇_d, q̈_d, q⃛_d for all five joints (the ``reference`` layout of docs/topics.md). The first
reference is the start pose at rest; each frame's point is used from the next period on (one
period of margin for late frames, :mod:`hydro_vision.bspline`).

A lost marker (``p_target`` None) keeps the last goal for ``lost_hold`` s (the interpolation goes
on towards it), then the interpolation stops: the same point is pushed every period and the
B-spline comes to rest on it within ``degree`` periods, with the bounds it always has (no jump in
q_d, q̇_d, q̈_d). A frame with the marker back resumes from there, velocity-limited. A frame that
never comes (no call) is the B-spline's hold.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from hydro_dynamics.robot import load_robot

from .baseline import LAWS, EulerBaseline
from .bspline import OnlineBSpline
from .ik import Arm5, IKResult
from .interpolation import goal_from_target, interpolation_step

AIMS = ("goal", "interp")


@dataclass(frozen=True)
class PlanStep:
    """What one vision frame did: ``status`` ``tracking`` (marker seen), ``lost-hold`` (lost,
    still going to the last goal), ``lost-rest`` (lost longer than lost_hold: at rest) or ``idle``
    (no target yet); ``goal`` (3,) or None; ``point`` the interpolated p_n (3,) or None; ``ik`` the
    IK answer or None; ``q`` the joint point pushed (n,); ``speed_scale`` ≤ 1 of the joint-speed
    limit (1: not limited)."""
    t: float
    status: str
    goal: np.ndarray | None
    point: np.ndarray | None
    ik: IKResult | None
    q: np.ndarray
    speed_scale: float


class _Target:
    """The goal and the lost-marker timing shared by both planners."""

    def __init__(self, goal_offset, lost_hold: float):
        self.offset = np.asarray(goal_offset, dtype=float).reshape(3)
        self.lost_hold = float(lost_hold)
        self.target = self.goal = None
        self.lost_since = None

    def update(self, t: float, p_target) -> str:
        if p_target is not None:
            p = np.asarray(p_target, dtype=float).reshape(3)
            if not np.all(np.isfinite(p)):
                raise ValueError(f"target position must be finite, got {p}")
            self.target, self.goal, self.lost_since = p, goal_from_target(p, self.offset), None
            return "tracking"
        if self.goal is None:
            return "idle"
        if self.lost_since is None:
            self.lost_since = float(t)
        return "lost-hold" if float(t) - self.lost_since < self.lost_hold else "lost-rest"


def _start_pose(robot, q_start) -> np.ndarray:
    q = np.array(q_start, dtype=float).reshape(-1)
    if q.size != robot.nq or not np.all(np.isfinite(q)):
        raise ValueError(f"q_start must be {robot.nq} finite values, got {q_start}")
    return q


class _Planner:
    """What both planners share: built from the config, the goal they steer to, their gripper."""

    @classmethod
    def from_config(cls, config: Mapping, q_start, t_start: float = 0.0, robot=None, **kwargs):
        """From the whole parsed config/vision/<robot>.yaml (its ``robot`` and ``planner``)."""
        if robot is None:
            robot = load_robot(config["robot"])
        return cls(robot, config["planner"], q_start, t_start, **kwargs)

    @property
    def goal(self) -> np.ndarray | None:
        return self._target.goal

    def gripper(self, q) -> np.ndarray:
        """Gripper-tip position (3,) of a joint vector (eq. 25)."""
        return self.arm.point(q)


class PbvsPlanner(_Planner):
    """Seed 003's PBVS planner: target → goal → interpolation → IK → B-spline (module docstring).
    ``planner`` is the ``planner`` section of config/vision/pbvs_arm5.yaml."""

    def __init__(self, robot, planner: Mapping, q_start, t_start: float = 0.0, degree: int | None = None):
        self.arm = Arm5.from_robot(robot)
        self.period = float(planner["period"])
        self.v_max = float(planner["v_max"])
        self.aim = planner.get("aim", "goal")
        if self.aim not in AIMS:
            raise ValueError(f"planner.aim must be one of {AIMS}, got {self.aim!r}")
        fraction = float(planner.get("joint_speed_fraction", 1.0))
        if not fraction > 0:
            raise ValueError(f"planner.joint_speed_fraction must be positive, got {fraction}")
        velocity = np.asarray(robot.description["kinematics"]["limits"]["velocity"], dtype=float)[:4]
        self.max_step = fraction * velocity * self.period
        self._target = _Target(planner["goal_offset"], planner["lost_hold"])
        self.degree = int(degree if degree is not None else planner.get("degree", 3))
        self._q = _start_pose(robot, q_start)
        self.spline = OnlineBSpline(self.period, self.degree)
        self.spline.start(t_start, self._q)
        self.last_step: PlanStep | None = None


    def update_target(self, t: float, p_target) -> PlanStep:
        """One vision frame at time t: the target position (3,) in the base frame, or None when the
        marker is lost; pushes one joint point to the B-spline."""
        status = self._target.update(t, p_target)
        q_prev = self._q
        q_new, point, ik, scale = q_prev.copy(), None, None, 1.0
        if status in ("tracking", "lost-hold"):
            goal, target = self._target.goal, self._target.target
            point = interpolation_step(self.arm.point(q_prev), goal, self.v_max, self.period)
            direction = target - (goal if self.aim == "goal" else point)
            if not np.any(direction):
                direction = -self._target.offset if np.any(self._target.offset) else np.array([0.0, 0.0, -1.0])
            ik = self.arm.solve(point, direction=direction, q_ref=q_prev)
            dq = ik.q - q_prev[:4]
            worst = float(np.max(np.abs(dq) / self.max_step))
            scale = 1.0 if worst <= 1.0 else 1.0 / worst
            q_new[:4] = q_prev[:4] + scale * dq
        self.spline.push(q_new)
        self._q = q_new
        self.last_step = PlanStep(float(t), status, None if self.goal is None else self.goal.copy(),
                                  point, ik, q_new.copy(), scale)
        return self.last_step

    def reference(self, t: float) -> np.ndarray:
        """(4, n_joints): q_d, q̇_d, q̈_d, q⃛_d at time t (eq. 29)."""
        return self.spline.sample(t)

    def reference_many(self, times) -> np.ndarray:
        """(len(times), 4, n_joints) for increasing times."""
        return self.spline.sample_many(times)


class BaselinePlanner(_Planner):
    """The eq.-48 interaction-matrix PBVS baseline (:mod:`hydro_vision.baseline`) with the interface
    of :class:`PbvsPlanner`: frames set the goal (held between frames), :meth:`reference` advances
    the Euler integration to t — call it at every control step, in increasing t. A lost marker keeps
    the last goal for ``lost_hold`` s, then q̇_d = 0 (an abrupt stop: the baseline has no smoothing).
    ``law`` (default ``planner.baseline_law``, else ``as_written``) is eq. 48 as printed or its
    quadratic reading. The gripper position in e_p is the plan's own, FK(q_d)."""

    def __init__(self, robot, planner: Mapping, q_start, t_start: float = 0.0, law: str | None = None):
        self.arm = Arm5.from_robot(robot)
        self.period = float(planner["period"])
        law = law or planner.get("baseline_law", "as_written")
        if law not in LAWS:
            raise ValueError(f"baseline law must be one of {LAWS}, got {law!r}")
        self._target = _Target(planner["goal_offset"], planner["lost_hold"])
        self._active = None
        self.euler = EulerBaseline(self.arm, _start_pose(robot, q_start), t_start,
                                   float(planner["baseline_gain"]), law)
        self.last_step: PlanStep | None = None


    def update_target(self, t: float, p_target) -> PlanStep:
        status = self._target.update(t, p_target)
        self._active = self._target.goal if status in ("tracking", "lost-hold") else None
        q = self.euler.rows[0].copy()
        self.last_step = PlanStep(float(t), status, None if self.goal is None else self.goal.copy(),
                                  None, None, q, 1.0)
        return self.last_step

    def reference(self, t: float) -> np.ndarray:
        return self.euler.advance(t, self._active)

    def reference_many(self, times) -> np.ndarray:
        return np.array([self.reference(t) for t in np.asarray(times, dtype=float).reshape(-1)])
