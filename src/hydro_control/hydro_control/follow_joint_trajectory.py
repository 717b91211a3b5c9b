"""The trajectory node's ``follow_joint_trajectory`` action (control_msgs/FollowJointTrajectory) and
its ``controller_state`` topic (control_msgs/JointTrajectoryControllerState), as ros2_controllers'
JointTrajectoryController (JTC) serves them, so MoveIt can drive the simulated arm (rclpy adapter;
the rules are :mod:`hydro_control.trajectory_goal`, the interpolation :mod:`hydro_control.joint_trajectory`).

Names are relative to the node's namespace: ``follow_joint_trajectory`` (``-r __ns:=/arm1`` makes
it ``/arm1/follow_joint_trajectory``) and ``controller_state``. JTC's action is
``<controller>/follow_joint_trajectory``, what MoveIt's controller list names; rcl does not apply a
``-r`` remapping to an action's name (checked: ``-r follow_joint_trajectory:=…`` leaves it), so the
parameter ``action_name`` sets it, e.g. ``-p action_name:=arm_controller/follow_joint_trajectory``.

A goal is checked (:func:`~hydro_control.trajectory_goal.check_goal`, its tolerances, then the
trajectory as the ``joint_trajectory`` topic's: :meth:`ReferenceSource.prepare`) and, if followable,
becomes the reference from the step it was checked for, as a ``joint_trajectory`` message would;
if not, it ends at once, aborted with its code (INVALID_JOINTS, INVALID_GOAL, OLD_HEADER_TIMESTAMP)
and the reason, and the running goal goes on. A followable goal preempts the running one (aborted,
INVALID_GOAL, "Current goal preempted by new incoming action.", JTC's). While it runs, every measured
``joint_states`` (the machine's, stamped with simulation time: the plant's steps) is checked
against the goal's tolerances (GoalTracker) and ends it SUCCESSFUL, PATH_TOLERANCE_VIOLATED or
GOAL_TOLERANCE_VIOLATED; a violated goal, and a canceled one, hold the last measured position (JTC's
``set_hold_position``: one point, time_from_start 0). A ``joint_trajectory`` message accepted during
a goal replaces its trajectory and so ends it (aborted, INVALID_GOAL, saying so; JTC would go on
checking the goal against the new trajectory). Feedback (header stamp = simulation time, desired,
actual, error over all the robot's joints, time_from_start from the trajectory's start) goes out
every 1/``action_monitor_rate`` s of simulation time and with the last sample.

The goal stays ACCEPTED while it runs and passes through EXECUTING to its end state when it ends:
rclpy's execute callback would have to wait for the trajectory to play out, and a waiting task keeps
rclpy 7.1's EventsExecutor busy (measured: 4.0 s of CPU in 5 s, 0.34 s with the wait-set executor),
so the result is given by an execute callback that runs only once the outcome is known.

Nothing here holds up the node's thread, whose callbacks answer the loop (issue 22.4): the action
server is on a hidden node (``_<node>_action``) spun on a thread of its own, where rclpy decodes the
goals (60–110 ms for 10 000 points), and a goal or a ``joint_trajectory`` message (subscribed raw,
read from its CDR bytes by :mod:`hydro_control.trajectory_cdr`) is checked on the worker thread of
:mod:`hydro_control.trajectory_worker` for a step a little ahead and committed on the node's thread
(a timer, canceled until the worker wakes it); a cancel reaches it after the goal's check.

``controller_state`` every 1/``state_publish_rate`` s of simulation time (JTC humble's
``state_publish_rate``, default 50 Hz): reference (the published reference at the measured step),
feedback (measured q, q̇), error (reference − feedback); ``output`` empty (the valve commands are the
controller node's ``valve_command``), speed_scaling_factor 1.

Parameters (JTC's ``constraints``, the defaults a goal's 0 keeps): ``constraints.goal_time`` (s, 0:
wait for the goal tolerance for ever), ``constraints.stopped_velocity_tolerance`` (0.01, joint units
per s), ``constraints.<joint>.trajectory`` and ``constraints.<joint>.goal`` (position, 0: not checked);
``state_publish_rate``, ``action_monitor_rate`` (Hz of simulation time), ``action_name``.
"""
from __future__ import annotations

import gc
import math
import sys
import threading

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTrajectoryControllerState
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hydro_common.checks import as_float
from hydro_common.parameters import declare
from hydro_common.step_node import raw_stamp_step, read_joints
from hydro_common.steps import StepError

from .joint_trajectory import TrajectoryError, read_message
from .trajectory_cdr import decode
from .trajectory_goal import INVALID_GOAL, SUCCESSFUL, GoalError, GoalTracker, Outcome, default_tolerances
from .trajectory_worker import Cancel, Check, Lead, Worker, no_gc

PREEMPTED = "Current goal preempted by new incoming action."


def duration(t: float) -> Duration:
    """builtin_interfaces/Duration of t s (negative: sec < 0, 0 ≤ nanosec < 10⁹)."""
    sec = math.floor(t)
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Duration(sec=int(sec), nanosec=nanosec)


def point(rows, t: float) -> JointTrajectoryPoint:
    """A JointTrajectoryPoint of rows (q[, q̇[, q̈]]); a row holding NaN (not measured) is left empty."""
    fields = [list(map(float, r)) if np.all(np.isfinite(r)) else [] for r in rows]
    return JointTrajectoryPoint(**dict(zip(("positions", "velocities", "accelerations"), fields)),
                                time_from_start=duration(t))


class Goal:
    """The running goal: its handle, tracker, the spline followed and the trajectory's start time."""

    def __init__(self, handle, tracker: GoalTracker, spline, t0: float):
        self.handle, self.tracker, self.spline, self.t0 = handle, tracker, spline, t0


class NoGcActionServer(ActionServer):
    """rclpy's, taking (and decoding) requests with no automatic garbage collection meanwhile."""

    def take_data(self):
        with no_gc():
            return super().take_data()


class ActionThread:
    """The action server on a node of its own (``_<node>_action``, hidden, in the node's namespace)
    spun by an executor on a thread of its own: rclpy decodes a goal in the executor that takes it
    (60–110 ms for 10 000 points), and there it does not hold up the node's thread. The node's
    parameters stay the node's."""

    def __init__(self, node, make_server):
        self.node = rclpy.create_node(f"_{node.get_name()}_action", namespace=node.get_namespace(),
                                      context=node.context, use_global_arguments=False,
                                      start_parameter_services=False)
        self.server = make_server(self.node)
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(self.node)
        self.log, self._stop = node.get_logger(), threading.Event()
        self.thread = threading.Thread(target=self._spin, name="follow_joint_trajectory", daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.node.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except ExternalShutdownException:
                return
            except Exception as exc:
                if self._stop.is_set() or not self.node.context.ok():
                    return
                self.log.error(f"follow_joint_trajectory: {type(exc).__name__}: {exc}")

    def close(self) -> None:
        self._stop.set()
        if self.thread is not threading.current_thread():
            self.thread.join(1.0)
        for release in (self.server.destroy, self.executor.shutdown, self.node.destroy_node):
            try:
                release()
            except Exception:       # the context already shut down (Ctrl-C)
                pass


class FollowJointTrajectoryServer:
    """The action and ``controller_state`` of a trajectory node: ``source`` its ReferenceSource,
    ``out`` its ReferenceOutput (``last_step``: the newest step published), ``dt`` the plant's period."""

    def __init__(self, node, source, out, dt: float):
        self.node, self.source, self.out, self.dt, self.rate = node, source, out, float(dt), 1.0 / float(dt)
        self.names = list(source.names)
        self.log = node.get_logger()
        positive = as_float(0.0, 1e6)
        tolerance = as_float(0.0, 1e6, strict=False)
        goal_time = declare(node, "constraints.goal_time", 0.0, "s past the last point to reach the goal "
                            "tolerance (0: for ever)", check=tolerance)
        stopped = declare(node, "constraints.stopped_velocity_tolerance", 0.01,
                          "goal velocity tolerance (joint units/s; 0: not checked)", check=tolerance)
        path = {n: declare(node, f"constraints.{n}.trajectory", 0.0, "path position tolerance (0: not checked)",
                           check=tolerance) for n in self.names}
        goal = {n: declare(node, f"constraints.{n}.goal", 0.0, "goal position tolerance (0: not checked)",
                           check=tolerance) for n in self.names}
        self.defaults = default_tolerances(self.names, path, goal, stopped, goal_time)
        state_rate = declare(node, "state_publish_rate", 50.0, "controller_state, Hz of simulation time",
                             check=positive)
        monitor_rate = declare(node, "action_monitor_rate", 20.0, "action feedback, Hz of simulation time",
                               check=positive)
        self.state_every = max(1, round(self.rate / state_rate))
        self.feedback_every = max(1, round(self.rate / monitor_rate))
        self.goal: Goal | None = None
        self.outcomes: dict[bytes, Outcome] = {}
        self.measured = None                 # the newest measured (step, q, q̇)
        self.last_step = -1
        self.state = JointTrajectoryControllerState(joint_names=self.names, speed_scaling_factor=1.0)
        self.state_pub = node.health.publisher(JointTrajectoryControllerState, "controller_state",
                                               QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        node.create_subscription(JointState, "joint_states", self._on_joint_states,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        action = declare(node, "action_name", "follow_joint_trajectory", "the action's name (start only)")
        # checks beside the loop: a timer (created canceled) wakes this thread to commit them
        self.lead = Lead(dt)
        self._wake = node.create_timer(1e-4, self._drain)
        self._wake.cancel()
        self.worker = Worker(self._wake.reset)
        node.context.on_shutdown(self.close)
        self.actions = ActionThread(node, lambda helper: NoGcActionServer(
            helper, FollowJointTrajectory, action, execute_callback=self._finish, goal_callback=self._on_request,
            handle_accepted_callback=self._on_accepted, cancel_callback=self._on_cancel))
        node.create_subscription(JointTrajectory, "joint_trajectory", self._on_raw_trajectory,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        # what exists now (the model, the modules: 100 000 objects) lives as long as the node: no full
        # collection scans it again (each took 25-70 ms on the node's thread); and a thread that
        # wants the GIL gets it after 1 ms, not 5, while the checks' or the action's thread computes
        gc.freeze()
        sys.setswitchinterval(0.001)

    def close(self) -> None:
        """Stop the checks' thread and the action server's (cleanup, shutdown, the context's end); idempotent."""
        self.worker.close()
        self.actions.close()

    def _drain(self) -> None:
        self._wake.cancel()                 # before taking the jobs: a wake meanwhile fires again
        self.worker.drain()

    def on_joint_trajectory(self, msg) -> None:
        """A ``joint_trajectory`` message (JTC's topic interface) checked at once, on this thread:
        accepted from the next step the node publishes, or rejected with the reason (an inactive
        node rejects every one). The subscription's messages go through the worker instead."""
        check = Check(self, lambda: read_message(msg))
        check.prepare()
        check.commit()

    def _on_raw_trajectory(self, raw) -> None:
        """The subscription: the bytes are decoded (trajectory_cdr) and checked beside the loop."""
        self.worker.submit(Check(self, lambda: decode(raw)))

    def topic_outcome(self, check: Check) -> None:
        if check.error is not None:
            return self.node.health.count("joint_trajectory rejected", str(check.error), always=True)
        self.log.info(f"joint_trajectory accepted: {len(check.arrays)} points for {check.arrays.names}, "
                      f"from step {check.step} (t = {check.step * self.dt:.6g} s) to t = {check.spline.end:.6g} s")

    def stop(self, reason: str) -> None:
        """The node is deactivated: the goal in progress is aborted, holding the measured position."""
        if self.goal is not None:
            q = self._hold()
            self._end(self.goal.handle, Outcome("aborted", INVALID_GOAL, f"{reason}: holding position {q}"))

    # -- goals -----------------------------------------------------------------------------------
    def _on_request(self, _goal):
        """JTC's rule: goals only while the controller runs (an active node)."""
        if getattr(self.node, "active", True):
            return GoalResponse.ACCEPT
        self.log.warning("follow_joint_trajectory goal rejected: the node is not active")
        return GoalResponse.REJECT

    def _on_accepted(self, handle):
        """The action's thread: the goal (decoded there by rclpy) is checked beside the loop."""
        self.worker.submit(Check(self, lambda: read_message(handle.request.trajectory), handle))

    def _on_goal(self, handle):
        """A goal checked at once, on this thread, from the next step the node publishes."""
        check = Check(self, lambda: read_message(handle.request.trajectory), handle)
        check.prepare()
        check.commit()

    def goal_outcome(self, check: Check, canceled: bool) -> None:
        handle, exc = check.handle, check.error
        if exc is not None:
            code = exc.code if isinstance(exc, GoalError) else INVALID_GOAL
            return self._end(handle, Outcome("aborted", code, str(exc)))
        if canceled:
            return self._end(handle, Outcome("canceled", SUCCESSFUL, "Goal canceled before it started"))
        if self.goal is not None:
            self._end(self.goal.handle, Outcome("aborted", INVALID_GOAL, PREEMPTED))
        trajectory, step = handle.request.trajectory, check.step
        now, stamp = step * self.dt, trajectory.header.stamp
        t0 = now if (stamp.sec, stamp.nanosec) == (0, 0) else stamp.sec + stamp.nanosec * 1e-9
        end = t0 + (lambda d: d.sec + d.nanosec * 1e-9)(trajectory.points[-1].time_from_start)
        self.goal = Goal(handle, GoalTracker(self.names, check.spline, now, end, check.tolerances), check.spline, t0)
        self.log.info(f"follow_joint_trajectory goal accepted: {len(check.arrays)} points for "
                      f"{check.arrays.names}, from step {step} (t = {now:.6g} s) to t = {end:.6g} s")

    def _on_cancel(self, handle):
        """The action's thread: the cancel reaches this node's thread after the goal's check."""
        self.worker.submit(Cancel(self, handle))
        return CancelResponse.ACCEPT

    def _end(self, handle, outcome: Outcome) -> None:
        """End a goal: its result goes out through :meth:`_finish`, which rclpy runs next."""
        if self.goal is not None and self.goal.handle is handle:
            self.goal = None
        self.outcomes[bytes(handle.goal_id.uuid)] = outcome
        text = f"follow_joint_trajectory goal {outcome.status} ({outcome.code}): {outcome.message}"
        if outcome.code == SUCCESSFUL:           # (rclpy: one severity per call site)
            self.log.info(text)
        else:
            self.log.warning(text)
        handle.execute()

    def _finish(self, handle):
        outcome = self.outcomes.pop(bytes(handle.goal_id.uuid))
        if outcome.status == "succeeded":
            handle.succeed()
        elif outcome.status == "canceled" and handle.is_cancel_requested:
            handle.canceled()
        else:
            handle.abort()
        return FollowJointTrajectory.Result(error_code=outcome.code, error_string=outcome.message)

    def _hold(self) -> list:
        """Hold the newest measured position (the reference's if none is measured or it is outside the
        limits) from the next step published; returns it."""
        step = self.out.last_step + 1
        reference = self.source.reference(step * self.dt)[0]
        for q in ([] if self.measured is None else [self.measured[1]]) + [reference]:
            msg = JointTrajectory(joint_names=self.names, points=[JointTrajectoryPoint(positions=list(map(float, q)))])
            try:
                self.source.accept(msg, step)
                return np.round(q, 6).tolist()
            except TrajectoryError as exc:
                self.log.warning(f"cannot hold the measured position: {exc}")
        return []

    # -- measurements ----------------------------------------------------------------------------
    def _on_joint_states(self, raw):
        try:
            step, t = raw_stamp_step(raw, self.rate)
        except StepError as exc:
            return self.node.health.count("joint_states rejected", str(exc))
        if step <= self.last_step:            # a state the waiting plant sent again
            return
        self.last_step = step
        self.lead.tick(step)
        publish_state = step % self.state_every == 0
        if self.goal is None and not publish_state:
            return
        try:
            _, _, (q, qd) = read_joints(deserialize_message(raw, JointState), self.names, self.rate, velocity=True)
        except ValueError as exc:
            return self.node.health.count("joint_states rejected", str(exc))
        self.measured = (step, q, qd)
        sample = self._track(step, t, q, qd) if self.goal is not None else None
        if publish_state:
            desired = sample.desired if sample is not None else self.source.reference(t)[:3]
            self._publish_state(t, desired, np.vstack([q, qd]))

    def _track(self, step, t, q, qd):
        goal = self.goal
        if self.source.reference is not goal.spline:        # a joint_trajectory message replaced it
            self._end(goal.handle, Outcome("aborted", INVALID_GOAL,
                                           "Current goal preempted by a joint_trajectory message."))
            return None
        sample = goal.tracker.update(t, q, qd)
        if sample is None:
            return None
        if sample.outcome is not None or (step - round(goal.tracker.start * self.rate)) % self.feedback_every == 0:
            feedback = FollowJointTrajectory.Feedback(joint_names=self.names, desired=point(sample.desired, t - goal.t0),
                                                      actual=point(sample.actual, t - goal.t0),
                                                      error=point(sample.error, t - goal.t0))
            feedback.header.stamp.sec, feedback.header.stamp.nanosec = duration(t).sec, duration(t).nanosec
            self._publish(goal.handle.publish_feedback, feedback)
        if sample.outcome is not None:
            if sample.outcome.status == "aborted":
                self._hold()
            self._end(goal.handle, sample.outcome)
        return sample

    def _publish_state(self, t, desired, actual) -> None:
        m = self.state
        m.header.stamp.sec, m.header.stamp.nanosec = duration(t).sec, duration(t).nanosec
        t0 = self.goal.t0 if self.goal is not None else t
        m.reference, m.feedback = point(desired, t - t0), point(actual, t - t0)
        m.error = point(desired[:2] - actual, t - t0)
        self.state_pub.publish(m)

    def _publish(self, publish, msg) -> None:
        try:
            publish(msg)
        except Exception:
            if self.node.context.ok():
                raise
