"""hydro_control.trajectory_goal: FollowJointTrajectory goal checks, tolerances and the per-sample
outcome, against hand-computed cases of JointTrajectoryController's rules (ros2_controllers jazzy:
tolerances.hpp resolve_tolerance_source, joint_trajectory_controller.cpp update())."""
from types import SimpleNamespace as NS

import numpy as np
import pytest

from hydro_control.joint_trajectory import from_message
from hydro_control.trajectory_goal import (GOAL_TOLERANCE_VIOLATED, INVALID_GOAL, INVALID_JOINTS,
                                           OLD_HEADER_TIMESTAMP, PATH_TOLERANCE_VIOLATED, SUCCESSFUL,
                                           GoalError, GoalTracker, StateTolerance, Tolerances, check_goal,
                                           default_tolerances, goal_tolerances)

NAMES = ["a", "b"]


def duration(t):
    return NS(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))


def tol(name, position=0.0, velocity=0.0, acceleration=0.0):
    return NS(name=name, position=position, velocity=velocity, acceleration=acceleration)


def goal(path=(), goal_tol=(), goal_time=0.0):
    return NS(path_tolerance=list(path), goal_tolerance=list(goal_tol), goal_time_tolerance=duration(goal_time))


def trajectory(names, times, stamp=0.0):
    return NS(joint_names=list(names), header=NS(stamp=duration(stamp)),
              points=[NS(positions=[0.0] * len(names), velocities=[], accelerations=[], effort=[],
                         time_from_start=duration(t)) for t in times])


# -- tolerances ------------------------------------------------------------------------------------
def test_defaults_are_the_position_bounds_given_and_the_stopped_velocity_at_the_goal():
    d = default_tolerances(NAMES, trajectory={"a": 0.1}, goal={"b": 0.05}, stopped_velocity=0.01, goal_time=0.5)
    assert d.path == (StateTolerance(0.1, 0.0, 0.0), StateTolerance(0.0, 0.0, 0.0))
    assert d.goal == (StateTolerance(0.0, 0.01, 0.0), StateTolerance(0.05, 0.01, 0.0))
    assert d.goal_time == 0.5
    with pytest.raises(ValueError, match=r"goal tolerance for unknown joint\(s\) \['c'\]"):
        default_tolerances(NAMES, goal={"c": 0.1})
    with pytest.raises(ValueError, match=r"constraints.a.trajectory: must be a finite value ≥ 0.*-0.1"):
        default_tolerances(NAMES, trajectory={"a": -0.1})


def test_a_goal_value_replaces_keeps_or_erases_the_default():
    d = default_tolerances(NAMES, trajectory={"a": 0.1, "b": 0.3}, goal={"b": 0.05}, goal_time=0.5)
    t = goal_tolerances(d, NAMES, goal(path=[tol("a", position=0.2, velocity=0.7), tol("b", position=-1.0)],
                                       goal_tol=[tol("a", velocity=-1.0), tol("b", position=0.0, acceleration=2.0)]))
    assert t.path == (StateTolerance(0.2, 0.7, 0.0), StateTolerance(0.0, 0.0, 0.0))      # > 0 replaces, -1 erases
    assert t.goal == (StateTolerance(0.0, 0.0, 0.0), StateTolerance(0.05, 0.01, 2.0))    # 0 keeps the default
    assert t.goal_time == 0.5                                                            # 0 s: the default
    assert goal_tolerances(d, NAMES, goal(goal_time=1.25)).goal_time == 1.25
    assert goal_tolerances(d, NAMES, goal(goal_time=-1.0)).goal_time == 0.0              # erased: wait for ever
    assert goal_tolerances(d, NAMES, goal()) == d                                        # nothing asked: the defaults


@pytest.mark.parametrize("g, code, reason", [
    (goal(path=[tol("a", position=-0.5)]), INVALID_GOAL,
     "path_tolerance of joint 'a': position -0.5 is not a tolerance (> 0 a bound, 0 the default, -1 no limit)"),
    (goal(goal_tol=[tol("b", velocity=float("nan"))]), INVALID_GOAL, "goal_tolerance of joint 'b': velocity nan"),
    (goal(goal_tol=[tol("c", position=0.1)]), INVALID_JOINTS, "goal_tolerance names joint 'c', not one of ['a', 'b']"),
    (goal(goal_time=-2.0), INVALID_GOAL, "goal_time_tolerance -2.0 is not a tolerance"),
])
def test_an_illegal_tolerance_refuses_the_goal_with_its_code_and_reason(g, code, reason):
    with pytest.raises(GoalError) as info:
        goal_tolerances(default_tolerances(NAMES), NAMES, g)
    assert info.value.code == code and reason in str(info.value)


# -- goal checks -----------------------------------------------------------------------------------
@pytest.mark.parametrize("traj, now, code, reason", [
    (trajectory([], [1.0]), 0.0, INVALID_JOINTS, "empty joint_names"),
    (trajectory(["a", "a"], [1.0]), 0.0, INVALID_JOINTS, "duplicate joint name(s) ['a']"),
    (trajectory(["a", "x"], [1.0]), 0.0, INVALID_JOINTS, "joint(s) ['x'] not among the controller's joints ['a', 'b']"),
    (trajectory(["a"], []), 0.0, INVALID_GOAL, "empty trajectory"),
    (trajectory(["a"], [0.5, 1.0], stamp=2.0), 3.5, OLD_HEADER_TIMESTAMP,
     "trajectory with start time 2 s ends in the past (3 s < 3.5 s)"),
])
def test_goal_checks_give_jtcs_codes(traj, now, code, reason):
    with pytest.raises(GoalError) as info:
        check_goal(traj, NAMES, now)
    assert info.value.code == code and reason in str(info.value)


def test_a_goal_that_ends_now_or_later_or_starts_at_reception_passes():
    check_goal(trajectory(["b", "a"], [0.5, 1.0], stamp=2.0), NAMES, 3.0)    # ends exactly now
    check_goal(trajectory(["a"], [0.5]), NAMES, 100.0)                      # stamp 0: starts at reception


# -- the per-sample outcome ------------------------------------------------------------------------
def ramp(t):
    """Joint a goes from 0 to 1 at 1/s over [0, 1] s and holds; b holds 0."""
    rows = np.zeros((4, 2))
    rows[0, 0], rows[1, 0] = (t, 1.0) if t < 1.0 else (1.0, 0.0)
    return rows


def tracker(path=(0.0, 0.0), goal_pos=(0.0, 0.0), goal_vel=(0.0, 0.0), goal_time=0.0, start=0.0):
    t = Tolerances(path=tuple(StateTolerance(p) for p in path),
                   goal=tuple(StateTolerance(p, v) for p, v in zip(goal_pos, goal_vel)), goal_time=goal_time)
    return GoalTracker(NAMES, ramp, start=start, end=1.0, tolerances=t)


def test_the_path_tolerance_aborts_the_goal_while_it_moves():
    g = tracker(path=(0.05, 0.0))
    s = g.update(0.5, [0.46, 0.0], [1.0, 0.0])                 # error 0.04 ≤ 0.05
    assert s.outcome is None
    assert np.allclose(s.desired, [[0.5, 0.0], [1.0, 0.0], [0.0, 0.0]])
    assert np.allclose(s.error, [[0.04, 0.0], [0.0, 0.0]])
    s = g.update(0.6, [0.54, 0.3], [1.0, 0.0])                 # a: 0.06 > 0.05; b unchecked (0)
    assert (s.outcome.status, s.outcome.code) == ("aborted", PATH_TOLERANCE_VIOLATED)
    assert s.outcome.message == "Aborted due to path tolerance violation at t = 0.6 s: a position error 0.06 > 0.05"
    assert g.update(0.7, [0.7, 0.0], [1.0, 0.0]) is None       # ended: later samples change nothing


def test_at_the_end_the_goal_tolerance_decides_within_the_goal_time():
    g = tracker(path=(0.05, 0.05), goal_pos=(0.01, 0.01), goal_vel=(0.01, 0.01), goal_time=0.2)
    assert g.update(-0.1, [5.0, 5.0], [0.0, 0.0]) is None      # before the goal started: not its sample
    assert g.update(0.999, [0.96, 0.0], [1.0, 0.0]).outcome is None      # moving, 0.039 within the path
    s = g.update(1.0, [0.985, 0.0], [0.0, 0.0])                # at the end: 0.015 > 0.01, goal time left
    assert s.outcome is None and np.allclose(s.desired[1], 0.0)
    assert g.update(1.1, [0.995, 0.0], [0.02, 0.0]).outcome is None      # in position, a still moving
    s = g.update(1.15, [0.995, -0.004], [0.005, 0.0])
    assert s.outcome.status == "succeeded" and s.outcome.code == SUCCESSFUL
    assert s.outcome.message == "Goal successfully reached!"


def test_the_goal_time_tolerance_exceeded_aborts_with_the_lateness():
    g = tracker(goal_pos=(0.01, 0.01), goal_time=0.2)
    assert g.update(1.2, [0.98, 0.0], [0.0, 0.0]).outcome is None       # 0.2 s late: not yet beyond
    s = g.update(1.25, [0.98, 0.0], [0.0, 0.0])
    assert (s.outcome.status, s.outcome.code) == ("aborted", GOAL_TOLERANCE_VIOLATED)
    assert s.outcome.message == ("Aborted due to goal_time_tolerance exceeding by 0.250000 seconds: "
                                 "a position error 0.02 > 0.01")


def test_a_zero_goal_time_waits_for_the_goal_tolerance_for_ever():
    g = tracker(goal_pos=(0.01, 0.01))
    assert g.update(100.0, [0.98, 0.0], [0.0, 0.0]).outcome is None
    assert g.update(100.001, [0.999, 0.0], [0.0, 0.0]).outcome.code == SUCCESSFUL


def test_the_path_tolerance_is_not_checked_past_the_end_and_unmeasured_velocity_never_violates():
    g = tracker(path=(0.01, 0.01), goal_vel=(0.01, 0.01))       # no goal position tolerance (JTC's default)
    assert g.update(0.5, [0.5, 0.0], [np.nan, np.nan]).outcome is None
    s = g.update(1.0, [0.7, 0.0], [np.nan, np.nan])             # 0.3 off, velocity not measured: reached
    assert s.outcome.code == SUCCESSFUL and np.isnan(s.error[1]).all()


def test_the_first_sample_checks_the_path_even_past_the_end():
    g = tracker(path=(0.01, 0.0))
    s = g.update(2.0, [0.9, 0.0], [0.0, 0.0])
    assert s.outcome.code == PATH_TOLERANCE_VIOLATED and "a position error 0.1 > 0.01" in s.outcome.message


def test_the_desired_rows_of_an_accepted_spline_are_what_the_tracker_compares():
    """With the spline of a JointTrajectory (linear: positions only) the desired q at the knots is
    the points' positions and the velocity their slope; error = desired − measured."""
    msg = NS(joint_names=["b"], header=NS(stamp=duration(0.0)),
             points=[NS(positions=[0.2], velocities=[], accelerations=[], effort=[], time_from_start=duration(1.0)),
                     NS(positions=[0.6], velocities=[], accelerations=[], effort=[], time_from_start=duration(3.0))])
    now = 10.0
    spline = from_message(msg, NAMES, now, np.zeros((4, 2)))
    g = GoalTracker(NAMES, spline, start=now, end=spline.end,
                    tolerances=default_tolerances(NAMES, goal={"b": 0.01}))
    s = g.update(11.0, [0.0, 0.19], [0.0, 0.2])
    assert np.allclose(s.desired, [[0.0, 0.2], [0.0, 0.2], [0.0, 0.0]]) and np.allclose(s.error[0], [0.0, 0.01])
    assert g.update(12.0, [0.0, 0.4], [0.0, 0.2]).outcome is None           # mid-segment, no path bound
    s = g.update(13.0, [0.0, 0.595], [0.0, 0.004])                          # due: 0.005 and 0.004 within
    assert spline.end == 13.0 and s.outcome.code == SUCCESSFUL
