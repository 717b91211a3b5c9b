"""The trajectory node's follow_joint_trajectory action and controller_state, over DDS: plant,
trajectory and controller nodes as processes in lockstep (pbvs_arm5, pid_position), a client in
this process — a goal that moves the arm ends SUCCESSFUL with the measured positions within its goal
tolerance; a second goal preempts a running one (aborted, INVALID_GOAL, JTC's string); a canceled
goal holds the measured position; a malformed goal is aborted with INVALID_JOINTS and the reason."""
import numpy as np
import pytest
from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTolerance, JointTrajectoryControllerState
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectoryPoint

from conftest import spin_until

pytestmark = [pytest.mark.dds, pytest.mark.timeout(420)]
ROBOT, NAMES = "pbvs_arm5", ["swing", "big_arm", "small_arm", "wrist", "gripper"]
START = [0.362544, 1.157426, -2.278247, -0.449975, 0.0]      # config/scenarios/pbvs_arm5_closed_loop.yaml
CONTROLLER = "backstepping"                                  # the scenario's controller
# goal tolerances: 0.01 rad, and 0.05 rad/s — not JTC's stopped_velocity_tolerance of 0.01: the
# plant reports a velocity of -0.0166 rad/s for pbvs_arm5's gripper motor at rest (its position
# constant), so with 0.01 no goal would ever be reached
TOLERANCE = [(n, 0.01, 0.05) for n in NAMES]
Result = FollowJointTrajectory.Result
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def seconds(t):
    return Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))


def seconds_of(d):
    return d.sec + d.nanosec * 1e-9


def make_goal(names, points, goal_tolerance=(), path_tolerance=(), goal_time=0.0):
    """points: (time_from_start, positions); velocities zero at the last point."""
    goal = FollowJointTrajectory.Goal()
    goal.trajectory.joint_names = list(names)
    goal.trajectory.points = [JointTrajectoryPoint(positions=list(q), time_from_start=seconds(t)) for t, q in points]
    goal.goal_tolerance = [JointTolerance(name=n, position=p, velocity=v) for n, p, v in goal_tolerance]
    goal.path_tolerance = [JointTolerance(name=n, position=p) for n, p in path_tolerance]
    goal.goal_time_tolerance = seconds(goal_time)
    return goal


class Loop:
    """The three node processes and this test's client, joint_states and controller_state readers."""

    def __init__(self, launch, ros):
        self.node, self.executor = ros
        self.states, self.controller_states = {}, []
        self.node.create_subscription(JointState, "joint_states", self._on_state, QOS)
        self.node.create_subscription(JointTrajectoryControllerState, "controller_state",
                                      self.controller_states.append, QOS)
        common = ("-p", f"robot:={ROBOT}", "-p", f"initial_positions:={START}")
        # lockstep_timeout: a fresh clone compiles the numba kernels on the first messages
        self.procs = [launch("hydro_sim", "plant_node", *common, "-p", "lockstep_timeout:=60.0"),
                      launch("hydro_control", "controller_node", "-p", f"robot:={ROBOT}", "-p", f"controller:={CONTROLLER}"),
                      launch("hydro_control", "trajectory_node", *common, "-p", "trajectory:=hold")]
        self.client = ActionClient(self.node, FollowJointTrajectory, "follow_joint_trajectory")
        # every feedback message as sent, by goal: rclpy's client drops a goal's feedback once its
        # result is in, and the last feedback and the result travel apart (either may come first)
        self.feedback = {}
        self.node.create_subscription(
            FollowJointTrajectory.Impl.FeedbackMessage, "follow_joint_trajectory/_action/feedback",
            lambda m: self.feedback.setdefault(bytes(m.goal_id.uuid), []).append(m.feedback), QOS)
        assert spin_until(self.executor, self.client.server_is_ready, 120), self.logs()
        assert self.spin(lambda: len(self.states) > 100), self.logs()         # the loop runs

    def _on_state(self, msg):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.states[round(t * 1000)] = (np.array(msg.position), np.array(msg.velocity))

    def logs(self):
        return "\n".join(p.log()[-3000:] for p in self.procs)

    def spin(self, predicate, timeout=180):
        return spin_until(self.executor, predicate, timeout)

    def send(self, goal):
        """(goal handle, result future, feedback list) of an accepted goal."""
        sent = self.client.send_goal_async(goal)
        assert self.spin(sent.done, 60), "goal not answered"
        handle = sent.result()
        assert handle.accepted
        return handle, handle.get_result_async(), self.feedback.setdefault(bytes(handle.goal_id.uuid), [])

    def result(self, future):
        assert self.spin(future.done), "no result\n" + self.logs()
        return future.result().status, future.result().result

    def last(self):
        return self.states[max(self.states)]


@pytest.mark.slow
def test_a_goal_moves_the_arm_within_its_goal_tolerance_and_controller_state_reports_it(launch, ros):
    loop = Loop(launch, ros)
    q0, _ = loop.last()
    assert np.allclose(q0, START, atol=1e-3)
    middle, target = list(np.add(START, [0.05, 0.05, 0.1, 0.05, 0.0])), list(np.add(START, [0.1, 0.1, 0.2, 0.1, 0.0]))
    goal = make_goal(NAMES, [(1.0, middle), (2.0, target)],
                     goal_tolerance=TOLERANCE, path_tolerance=[(n, 0.05) for n in NAMES],
                     goal_time=2.0)
    handle, future, feedback = loop.send(goal)
    status, result = loop.result(future)
    assert (status, result.error_code) == (GoalStatus.STATUS_SUCCEEDED, Result.SUCCESSFUL), result.error_string
    assert result.error_string == "Goal successfully reached!"
    # it ended at the first measured state from the last point's time on within the goal tolerance
    # (|q - target| ≤ 0.01, |q̇| ≤ 0.05), found in this test's own joint_states
    stamp = lambda m: m.header.stamp.sec + m.header.stamp.nanosec * 1e-9           # noqa: E731
    t0 = stamp(feedback[0]) - seconds_of(feedback[0].desired.time_from_start)     # the trajectory's start
    end = round((t0 + 2.0) * 1000)
    assert loop.spin(lambda: max(loop.states) > end + 1000)
    inside = lambda k: (np.all(np.abs(loop.states[k][0] - target) <= 0.01)       # noqa: E731
                        and np.all(np.abs(loop.states[k][1]) <= 0.05))
    reached = next(k for k in range(end, max(loop.states)) if k in loop.states and inside(k))
    assert all(k in loop.states for k in range(end, reached + 1))
    assert loop.spin(lambda: any(round(stamp(f) * 1000) == reached for f in feedback), 30)
    final = feedback[-1]
    t_end = stamp(final)
    assert round(t_end * 1000) == reached                                       # its last feedback: that sample
    q_end, qd_end = loop.states[reached]
    assert np.allclose(final.actual.positions, q_end) and np.allclose(final.actual.velocities, qd_end)
    error = np.abs(q_end - target)
    print(f"goal reached at t = {t_end:.3f} s, {t_end - t0 - 2.0:.3f} s after its last point; "
          f"|q - target| = {np.round(error, 5).tolist()}, |q̇| = {np.round(np.abs(qd_end), 5).tolist()}")
    assert np.allclose(final.desired.positions, target) and list(final.joint_names) == NAMES
    assert np.allclose(final.error.positions, np.array(target) - q_end)
    # feedback in time order, every 0.05 s of simulation time (action_monitor_rate 20 Hz) during the goal
    stamps = np.array([f.header.stamp.sec + f.header.stamp.nanosec * 1e-9 for f in feedback])
    assert np.all(np.diff(stamps) > 0) and np.allclose(np.diff(stamps)[:-1], 0.05)
    mid = min(feedback, key=lambda f: abs(f.desired.time_from_start.sec + f.desired.time_from_start.nanosec * 1e-9 - 1.0))
    assert np.allclose(mid.desired.positions, middle, atol=1e-9)   # the first point, on time
    # the path tolerance held all along (it would have aborted the goal): every |error| ≤ 0.05
    path_error = np.max([np.abs(f.error.positions) for f in feedback], axis=0)
    print(f"max |desired - measured| along the path: {np.round(path_error, 5).tolist()}")
    assert np.all(path_error <= 0.05)
    # controller_state at 50 Hz of simulation time: reference, feedback, error of the robot's joints
    assert loop.spin(lambda: any(m.header.stamp.sec >= int(t_end) + 1 for m in loop.controller_states))
    msgs = [m for m in loop.controller_states if m.header.stamp.sec < int(t_end) + 1]
    steps = [round((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9) * 1000) for m in msgs]
    assert all(s % 20 == 0 for s in steps) and sorted(steps) == steps
    m = msgs[-1]
    q, qd = loop.states[steps[-1]]
    assert list(m.joint_names) == NAMES and np.allclose(m.feedback.positions, q) and np.allclose(m.feedback.velocities, qd)
    assert np.allclose(m.reference.positions, target) and np.allclose(m.error.positions, np.array(target) - q)


@pytest.mark.slow
def test_preemption_cancel_and_a_malformed_goal(launch, ros):
    loop = Loop(launch, ros)
    far = list(np.add(START, [0.5, 0.3, 0.5, 0.3, 0.0]))
    slow = make_goal(NAMES, [(20.0, far)], goal_tolerance=TOLERANCE)
    first, first_result, first_feedback = loop.send(slow)
    assert loop.spin(lambda: len(first_feedback) >= 5), loop.logs()               # it runs
    # a second goal preempts it: the first is aborted with INVALID_GOAL and JTC's string
    back = list(np.add(START[:3], [0.02, 0.02, 0.05]))          # three joints: the others hold
    goal = make_goal(NAMES[:3], [(1.0, back)], goal_tolerance=TOLERANCE)
    second, second_result, _ = loop.send(goal)
    status, result = loop.result(first_result)
    assert (status, result.error_code) == (GoalStatus.STATUS_ABORTED, Result.INVALID_GOAL)
    assert result.error_string == "Current goal preempted by new incoming action."
    status, result = loop.result(second_result)
    assert (status, result.error_code) == (GoalStatus.STATUS_SUCCEEDED, Result.SUCCESSFUL), result.error_string
    q, _ = loop.last()
    assert np.all(np.abs(q[:3] - back) <= 0.011)
    # a malformed goal (an unknown joint) is aborted at once with INVALID_JOINTS and the reason
    bad, bad_result, bad_feedback = loop.send(make_goal(["swing", "elbow"], [(1.0, [0.0, 0.0])]))
    status, result = loop.result(bad_result)
    assert (status, result.error_code) == (GoalStatus.STATUS_ABORTED, Result.INVALID_JOINTS) and bad_feedback == []
    assert result.error_string == f"joint(s) ['elbow'] not among the controller's joints {NAMES}"
    # a canceled goal: canceled, and the arm holds the position measured at the cancel
    third, third_result, third_feedback = loop.send(slow)
    assert loop.spin(lambda: len(third_feedback) >= 10), loop.logs()
    cancel = third.cancel_goal_async()
    assert loop.spin(cancel.done, 60)
    status, result = loop.result(third_result)
    assert status == GoalStatus.STATUS_CANCELED and result.error_code == Result.SUCCESSFUL
    assert result.error_string.startswith("Goal canceled: holding position [")
    moving = third_feedback[-1]
    assert np.linalg.norm(np.array(moving.desired.velocities)) > 0.01      # it was moving when canceled
    t_cancel = max(loop.states)
    assert loop.spin(lambda: max(loop.states) > t_cancel + 2000), loop.logs()      # 2 s later
    # the reference since: one position at rest, where the arm was measured at the cancel
    after = [m for m in loop.controller_states if m.header.stamp.sec * 1000 > t_cancel + 100]
    held = np.array(after[0].reference.positions)
    assert all(np.array_equal(m.reference.positions, held) and not np.any(m.reference.velocities) for m in after)
    assert np.allclose(held, moving.actual.positions, atol=0.02)           # about where the arm was
    assert np.allclose(held, np.array(eval(result.error_string.split("position ")[1])), atol=1e-6)  # noqa: S307
    q, qd = loop.last()
    print(f"canceled at {t_cancel / 1000:.3f} s holding {held.tolist()}; 2 s later |q - held| = "
          f"{np.round(np.abs(q - held), 5).tolist()}")
    assert np.all(np.abs(q - held) <= 0.01) and np.all(np.abs(qd) < 0.05)     # at rest (the gripper: see TOLERANCE)


# -- in process: the server's rules on messages given by hand ---------------------------------------
class Handle:
    """A stand-in for rclpy's ServerGoalHandle: what the server asks of it, recorded."""

    def __init__(self, goal, uuid):
        self.request, self.goal_id = goal, type("GoalId", (), {"uuid": bytes([uuid] * 16)})()
        self.calls, self.feedback, self.is_cancel_requested = [], [], False

    def execute(self):
        self.calls.append("execute")

    def publish_feedback(self, feedback):
        self.feedback.append(feedback)

    def succeed(self):
        self.calls.append("succeed")

    def abort(self):
        self.calls.append("abort")

    def canceled(self):
        self.calls.append("canceled")


def joint_state(k, q, qd):
    from rclpy.serialization import serialize_message
    msg = JointState(name=NAMES, position=list(q), velocity=list(qd), effort=[0.0] * 5)
    msg.header.stamp.sec, msg.header.stamp.nanosec = k // 1000, (k % 1000) * 1_000_000
    return serialize_message(msg)


def test_a_path_violation_aborts_and_holds_the_measured_position_and_a_topic_trajectory_ends_a_goal(ros):
    from rclpy.parameter import Parameter
    from hydro_control.trajectory_node import TrajectoryNode
    node, _ = ros
    traj = TrajectoryNode(context=node.context, parameter_overrides=[
        Parameter("robot", value=ROBOT), Parameter("initial_positions", value=START)])
    assert traj.start()
    server = traj.action
    traj.out.last_step = 99                              # the node has published the reference of step 99
    target = list(np.add(START, [0.1, 0.0, 0.0, 0.0, 0.0]))
    handle = Handle(make_goal(NAMES, [(1.0, target)], path_tolerance=[("swing", 0.02)]), 1)
    server._on_goal(handle)
    assert handle.calls == [] and server.goal.handle is handle                 # running, from step 100
    q = np.array(START)
    server._on_joint_states(joint_state(99, q, np.zeros(5)))                   # the previous reference's
    assert handle.feedback == []
    server._on_joint_states(joint_state(100, q, np.zeros(5)))                  # its first step: feedback
    [first] = handle.feedback
    assert seconds_of(first.desired.time_from_start) == 0.0 and np.allclose(first.desired.positions, START)
    # swing lags 0.021 rad behind the ramp (0.1 rad/s) at step 300: aborted, holding that position
    late = q + [0.1 * 0.2 - 0.021, 0.0, 0.0, 0.0, 0.0]
    server._on_joint_states(joint_state(300, late, np.zeros(5)))
    assert handle.calls == ["execute"] and server.goal is None
    result = server._finish(handle)
    assert handle.calls == ["execute", "abort"] and result.error_code == Result.PATH_TOLERANCE_VIOLATED
    assert result.error_string == ("Aborted due to path tolerance violation at t = 0.3 s: "
                                   "swing position error 0.021 > 0.02")
    assert seconds_of(handle.feedback[-1].desired.time_from_start) == pytest.approx(0.2)   # the last sample's
    rows = traj.source.rows(101)
    assert np.allclose(rows[0], late) and not np.any(rows[1:])
    # a joint_trajectory message accepted while a goal runs replaces its trajectory: the goal ends
    second = Handle(make_goal(NAMES, [(1.0, target)]), 2)
    server._on_goal(second)
    traj.action.on_joint_trajectory(make_goal(NAMES, [(2.0, START)]).trajectory)
    server._on_joint_states(joint_state(301, late, np.zeros(5)))
    result = server._finish(second)
    assert second.calls == ["execute", "abort"] and result.error_code == Result.INVALID_GOAL
    assert result.error_string == "Current goal preempted by a joint_trajectory message."
    # a goal stamped in the past (simulation time) is refused with OLD_HEADER_TIMESTAMP
    old = make_goal(NAMES, [(0.05, START)])
    old.trajectory.header.stamp.sec, old.trajectory.header.stamp.nanosec = 0, 100_000_000     # 0.1 + 0.05 < 0.1
    third = Handle(old, 3)
    traj.out.last_step = 199
    server._on_goal(third)
    result = server._finish(third)
    assert third.calls == ["execute", "abort"] and result.error_code == Result.OLD_HEADER_TIMESTAMP
    assert "ends in the past (0.15 s < 0.2 s)" in result.error_string
    traj.destroy_node()
