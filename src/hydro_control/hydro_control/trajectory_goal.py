"""FollowJointTrajectory goal bookkeeping as ros2_controllers' JointTrajectoryController (JTC,
jazzy) keeps it, without rclpy: goal checks with their error codes, the tolerances a goal asks for
over the node's defaults, and the per-sample tolerance check that ends a goal.

Messages are read through plain attributes (``joint_names``, ``points[i].time_from_start``,
``header.stamp``; a JointTolerance's ``name``, ``position``, ``velocity``, ``acceleration``), so
the rclpy messages or test doubles work.

Codes (control_msgs/FollowJointTrajectory Result): SUCCESSFUL 0, INVALID_GOAL −1, INVALID_JOINTS −2,
OLD_HEADER_TIMESTAMP −3, PATH_TOLERANCE_VIOLATED −4, GOAL_TOLERANCE_VIOLATED −5.

Tolerances (JTC ``tolerances.hpp``): per joint a position, velocity and acceleration bound on
|desired − measured|, 0 = not checked. A goal's value > 0 replaces the node's default, 0 keeps the
default, −1 erases it (no limit); any other negative value is illegal. The defaults are JTC's
parameters ``constraints.<joint>.trajectory`` (path position), ``constraints.<joint>.goal`` (goal
position), ``constraints.stopped_velocity_tolerance`` (goal velocity, 0.01) and
``constraints.goal_time`` (0: wait for the goal tolerance for ever).

The check per measured sample at time t of a goal whose last point is due at ``end`` (JTC
``update()``): while t < end — and at the first sample, even if it is already past the end — every
joint must be within its path tolerance, else the goal is aborted with PATH_TOLERANCE_VIOLATED; from
t ≥ end every joint within its goal tolerance ends it SUCCESSFUL; outside it, with a non-zero goal
time tolerance, once t − end exceeds it the goal is aborted with GOAL_TOLERANCE_VIOLATED; with a zero
one the goal waits. A velocity error is checked only where the velocity is measured; accelerations
are not measured, so an acceleration tolerance is accepted and never violated (JTC: an error of 0
for a state interface the hardware lacks).

Departures from JTC, on purpose: a goal JTC would refuse at the goal request (``REJECT``, no reason
given to the client) is accepted here and aborted at once with its code and the reason, as the
ROS 1 JTC did and as control_msgs' codes intend; a goal tolerance that names an unknown joint or
has an illegal value is refused the same way (JTC logs it and silently uses its defaults); partial
goals are allowed (JTC's ``allow_partial_joints_goal: true``: the joints the goal does not name hold
their position).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

SUCCESSFUL, INVALID_GOAL, INVALID_JOINTS, OLD_HEADER_TIMESTAMP = 0, -1, -2, -3
PATH_TOLERANCE_VIOLATED, GOAL_TOLERANCE_VIOLATED = -4, -5
ERASE = -1.0
FLOAT_EPS = float(np.finfo(np.float32).eps)       # JTC compares with std::numeric_limits<float>::epsilon()


class GoalError(ValueError):
    """A goal that cannot be executed: ``code`` (a Result error code) and the reason."""

    def __init__(self, code: int, reason: str):
        super().__init__(reason)
        self.code = code


@dataclass(frozen=True)
class StateTolerance:
    """Bounds on |desired − measured| of one joint; 0 = not checked."""
    position: float = 0.0
    velocity: float = 0.0
    acceleration: float = 0.0


@dataclass(frozen=True)
class Tolerances:
    """Per model joint (its order) the path and the goal tolerances, and the goal time tolerance (s)."""
    path: tuple
    goal: tuple
    goal_time: float = 0.0


@dataclass(frozen=True)
class Outcome:
    """How a goal ended: ``status`` succeeded | aborted | canceled, the Result's code and string."""
    status: str
    code: int
    message: str


@dataclass
class Sample:
    """One measured sample of a running goal: rows desired (q, q̇, q̈), actual (q, q̇; q̇ NaN where
    not measured) and error = desired − actual (q, q̇), each (·, nq); the outcome if it ended the goal."""
    t: float
    desired: np.ndarray
    actual: np.ndarray
    error: np.ndarray
    outcome: Outcome | None = field(default=None)


def _seconds(t) -> float:
    return float(t.sec) + float(t.nanosec) * 1e-9


def default_tolerances(names, trajectory=None, goal=None, stopped_velocity: float = 0.01,
                       goal_time: float = 0.0) -> Tolerances:
    """The node's defaults: ``trajectory``/``goal`` map a joint to its path/goal position tolerance
    (missing: 0), every joint's goal velocity tolerance is ``stopped_velocity``."""
    trajectory, goal = trajectory or {}, goal or {}
    for what, values in (("trajectory", trajectory), ("goal", goal)):
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise ValueError(f"constraints: {what} tolerance for unknown joint(s) {unknown} (joints {list(names)})")
    for what, value in [("stopped_velocity_tolerance", stopped_velocity), ("goal_time", goal_time),
                        *((f"{n}.trajectory", v) for n, v in trajectory.items()),
                        *((f"{n}.goal", v) for n, v in goal.items())]:
        if not np.isfinite(value) or value < 0.0:
            raise ValueError(f"constraints.{what}: must be a finite value ≥ 0 (0: not checked), got {value}")
    return Tolerances(path=tuple(StateTolerance(position=float(trajectory.get(n, 0.0))) for n in names),
                      goal=tuple(StateTolerance(position=float(goal.get(n, 0.0)), velocity=float(stopped_velocity))
                                 for n in names),
                      goal_time=float(goal_time))


def resolve(default: float, value: float, what: str) -> float:
    """JTC ``resolve_tolerance_source``: > 0 replaces the default, 0 keeps it, −1 erases it (0: no
    limit); GoalError(INVALID_GOAL) for any other negative value or a non-finite one."""
    value = float(value)
    if not np.isfinite(value):
        raise GoalError(INVALID_GOAL, f"{what} {value} is not a tolerance")
    if value > 0.0:
        return value
    if abs(value - ERASE) < FLOAT_EPS:
        return 0.0
    if value < 0.0:
        raise GoalError(INVALID_GOAL, f"{what} {value} is not a tolerance (> 0 a bound, 0 the default, -1 no limit)")
    return float(default)


def goal_tolerances(defaults: Tolerances, names, goal) -> Tolerances:
    """The tolerances of a FollowJointTrajectory goal (its ``path_tolerance``, ``goal_tolerance``,
    ``goal_time_tolerance``) over the defaults; GoalError with the code and reason if refused."""
    names = list(names)
    goal_time = resolve(defaults.goal_time, _seconds(goal.goal_time_tolerance), "goal_time_tolerance")
    out = {}
    for kind in ("path", "goal"):
        rows = list(getattr(defaults, kind))
        for tol in getattr(goal, f"{kind}_tolerance"):
            if tol.name not in names:
                raise GoalError(INVALID_JOINTS, f"{kind}_tolerance names joint '{tol.name}', not one of {names}")
            i = names.index(tol.name)
            d = rows[i]
            rows[i] = StateTolerance(*(resolve(getattr(d, c), getattr(tol, c), f"{kind}_tolerance of joint "
                                               f"'{tol.name}': {c}") for c in ("position", "velocity", "acceleration")))
        out[kind] = tuple(rows)
    return Tolerances(path=out["path"], goal=out["goal"], goal_time=goal_time)


def check_goal(trajectory, names, now: float) -> None:
    """The checks that carry their own code, before the trajectory itself is validated (JTC
    ``validate_trajectory_msg``): joint names (none, duplicate, not the robot's: INVALID_JOINTS), no
    points (INVALID_GOAL), a non-zero header stamp whose last point is before ``now`` (the simulation
    time the goal would start at: OLD_HEADER_TIMESTAMP). GoalError with the reason."""
    joints, names = list(trajectory.joint_names), list(names)
    if not joints:
        raise GoalError(INVALID_JOINTS, "empty joint_names on the trajectory")
    duplicate = sorted({n for n in joints if joints.count(n) > 1})
    if duplicate:
        raise GoalError(INVALID_JOINTS, f"duplicate joint name(s) {duplicate}")
    unknown = [n for n in joints if n not in names]
    if unknown:
        raise GoalError(INVALID_JOINTS, f"joint(s) {unknown} not among the controller's joints {names}")
    if not len(trajectory.points):
        raise GoalError(INVALID_GOAL, "empty trajectory (no points)")
    start = _seconds(trajectory.header.stamp)
    end = start + _seconds(trajectory.points[-1].time_from_start)
    if start != 0.0 and end < now:
        raise GoalError(OLD_HEADER_TIMESTAMP, f"trajectory with start time {start:.9g} s ends in the past "
                                              f"({end:.9g} s < {now:.9g} s)")


def _violations(error, tolerances, names) -> list[str]:
    """'joint: position error e > tol' for every bound exceeded; error rows (q, q̇), q̇ NaN = not measured."""
    out = []
    for j, (name, tol) in enumerate(zip(names, tolerances)):
        for row, what in ((0, "position"), (1, "velocity")):
            bound, e = getattr(tol, what), error[row, j]
            if bound > 0.0 and np.isfinite(e) and abs(e) > bound:
                out.append(f"{name} {what} error {e:.6g} > {bound:.6g}")
    return out


class GoalTracker:
    """One accepted goal. ``desired(t)`` → rows (≥ 3, nq) of the followed trajectory (its spline,
    the model's joint order); ``start`` the first time it is followed (earlier samples belong to the
    previous reference and are ignored); ``end`` the time its last point is due. :meth:`update` with
    each measured sample (in time order) returns the :class:`Sample`, with the outcome that ends it."""

    def __init__(self, names, desired, start: float, end: float, tolerances: Tolerances):
        self.names, self.desired, self.tolerances = list(names), desired, tolerances
        self.start, self.end = float(start), float(end)
        self.samples = 0
        self.outcome: Outcome | None = None

    def update(self, t: float, q, qd) -> Sample | None:
        """The sample at t (q, q̇ measured; q̇ NaN where not measured), or None for a sample before
        ``start`` or after the goal ended."""
        if self.outcome is not None or t < self.start - 1e-12:
            return None
        desired = np.asarray(self.desired(t), float)[:3]
        actual = np.vstack([np.asarray(q, float), np.asarray(qd, float)])
        error = desired[:2] - actual
        sample = Sample(t, desired, actual, error)
        first = self.samples == 0
        self.samples += 1
        before_last_point = t < self.end
        if before_last_point or first:
            if (bad := _violations(error, self.tolerances.path, self.names)):
                sample.outcome = Outcome("aborted", PATH_TOLERANCE_VIOLATED,
                                         f"Aborted due to path tolerance violation at t = {t:.6g} s: {'; '.join(bad)}")
        if sample.outcome is None and not before_last_point:
            bad = _violations(error, self.tolerances.goal, self.names)
            late = t - self.end
            if not bad:
                sample.outcome = Outcome("succeeded", SUCCESSFUL, "Goal successfully reached!")
            elif self.tolerances.goal_time != 0.0 and late > self.tolerances.goal_time:
                sample.outcome = Outcome("aborted", GOAL_TOLERANCE_VIOLATED,
                                         f"Aborted due to goal_time_tolerance exceeding by {late:.6f} seconds: "
                                         f"{'; '.join(bad)}")
        self.outcome = sample.outcome
        return sample
