"""trajectory_node — publishes ``reference`` (stamped rows q_d, q̇_d, q̈_d, q⃛_d × joints) and
``desired_joint_states`` from :mod:`hydro_control.trajectories` (thin rclpy adapter).

Parameters: ``robot``, ``trajectory`` (hold | step | sine | seed000 | T1 … T4), ``amplitude``,
``frequency``, ``target``, ``start_time``, ``initial_positions`` (the start position; default the
plant's), ``rate`` (Hz, the plant's), ``mode`` (lockstep | realtime).

Lockstep (docs/topics.md): the reference of step 0 is sent at start (again every 0.5 s until the
plant's first state arrives, and with every state 0 the waiting plant re-publishes, so nodes may
start in any order); each ``hydraulics/state`` stamped k is answered with the reference of step
k + 1, ahead of the plant. Realtime: the plant's clock too — each state k is answered with the
reference of step k + 1 (no gap filling: a late joiner starts at the plant's step), and the source
starts at the first state this node receives (its time 0 is that state's time, so a trajectory node
started while the plant runs begins its trajectory then, without a jump). A node's own wall clock
would disagree with the plant's step count by however long apart they started, and the controller
would find every reference stale.

``joint_trajectory`` (trajectory_msgs/JointTrajectory, the topic interface of ros2_controllers'
JointTrajectoryController): an accepted trajectory replaces the current reference from the next
step on, interpolated as JTC does (:mod:`hydro_control.joint_trajectory`: linear / cubic Hermite /
quintic by what the points carry, a lead-in from the current reference, joints in any order, the
unnamed ones held); ``header.stamp`` zero starts it at the reception (the next step this node
publishes), a non-zero stamp is a time on the reference's axis (step · dt, the simulation time in
lockstep). A malformed one (unknown joint, non-increasing times, NaN, sizes, beyond the robot's
limits, …) is rejected with a logged reason and the previous reference continues.

Limits: a source that starts outside the robot's limits (joint limits, platform3's leg range) is
refused at start (exit 2); one that leaves them later (the built-in trajectories run for ever:
T2 leaves platform3's workspace at about 25 s) is held at its last reachable pose, at rest, logged
once and counted on /diagnostics, until a new joint_trajectory is accepted.
"""
from __future__ import annotations

import sys

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from hydro_common.layout import HYDRAULICS, REFERENCE, LayoutError
from hydro_common.node import (Health, array_message, as_float, as_floats, declare, one_of, output_qos, run_node,
                               time_stamp)
from hydro_sim.plant import load_plant

from .joint_trajectory import TrajectoryError, from_message, plant_limits
from .trajectories import TRAJECTORIES, make_reference


class TrajectoryNode(Node):
    def __init__(self, **kwargs):
        super().__init__("trajectory", **kwargs)
        robot = declare(self, "robot", "hdhsm7", "config/robots name or YAML path (start only)")
        name = declare(self, "trajectory", "hold", "reference source (start only)", check=one_of(*TRAJECTORIES))
        amplitude = declare(self, "amplitude", [0.05], "sine amplitude, 1 or one per joint",
                            check=as_floats(allow_empty=False))
        frequency = declare(self, "frequency", [0.5], "sine frequency (Hz), 1 or one per joint",
                            check=as_floats(allow_empty=False))
        target = declare(self, "target", [], "step target, one per joint (empty: the start pose)", check=as_floats())
        start = declare(self, "start_time", 0.0, "s", check=as_float(0.0, strict=False))
        initial = declare(self, "initial_positions", [], "start pose (empty: the plant's default)", check=as_floats())
        rate = declare(self, "rate", 1000.0, "the plant's steps per second", check=as_float(0.0, 1e6))
        self.mode = declare(self, "mode", "lockstep", "lockstep | realtime", check=one_of("lockstep", "realtime"))
        plant = load_plant(robot, dt=1.0 / rate, initial=initial)     # the model: joints, start pose
        self.dt = 1.0 / rate
        self.reference = make_reference(plant, name, amplitude=amplitude, frequency=frequency,
                                        target=target or None, start_time=start)
        self.names = list(plant.joint_names)
        self.limits = plant_limits(plant)
        reason = self.limits(self.reference(0.0)[0]) if self.limits else None
        if reason:
            raise ValueError(f"trajectory {name} starts outside {robot}'s limits: {reason}")
        self.held_at = None                           # time at which the source left the limits
        self._previous, self._switch = None, 0.0      # the source before the last accepted trajectory
        self.last_step = -1                           # the newest step published
        self.last_state = -1                          # the newest state received (lockstep)
        self.n = len(self.names)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.health = Health(self)
        self.pub = self.health.publisher(Float64MultiArray, "reference", output_qos())
        self.pub_js = self.health.publisher(JointState, "desired_joint_states", output_qos())
        self._msg, self._js = None, JointState(name=self.names)
        self.started = False
        self.create_subscription(JointTrajectory, "joint_trajectory", self._on_joint_trajectory,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_subscription(Float64MultiArray, "hydraulics/state", self._on_state, qos)
        if self.mode == "lockstep":
            self.publish(0)
            self.create_timer(0.5, self._until_started)
        self.get_logger().info(f"{robot}: trajectory {name}, {self.n} joints, {self.mode}")

    def rows(self, t: float) -> np.ndarray:
        """The reference at t: the source's, or the one before the last switch for an earlier t."""
        return self._previous(t) if self._previous is not None and t < self._switch else self.reference(t)

    def _snapshot(self):
        """The reference as it is now, as a function of t (kept as the one before a switch)."""
        previous, switch, reference = self._previous, self._switch, self.reference
        return lambda t: previous(t) if previous is not None and t < switch else reference(t)

    def publish(self, step: int):
        t = step * self.dt
        rows = self.rows(t)
        if self.limits is not None and self.held_at is None and (reason := self.limits(rows[0])):
            rows = self._hold(step, reason)
        self.last_step = max(self.last_step, step)
        self._msg = array_message(REFERENCE, rows, stamp=(step, t), msg=self._msg)
        self.pub.publish(self._msg)
        self._js.header.stamp.sec, self._js.header.stamp.nanosec = time_stamp(t)
        self._js.position, self._js.velocity, self._js.effort = rows[0].tolist(), rows[1].tolist(), rows[2].tolist()
        self.pub_js.publish(self._js)

    def _hold(self, step: int, reason: str) -> np.ndarray:
        """The source has left the robot's limits at step (a built-in trajectory runs for ever: T2
        leaves platform3's workspace at about 25 s): from then on the reference holds the last
        reachable pose, at rest, until a new joint_trajectory is accepted — never a reference the
        feedforward and the plant would refuse."""
        t = step * self.dt
        last = self.rows(max(0.0, t - self.dt))
        held = np.zeros_like(last)
        held[0] = last[0]
        self._previous, self._switch = self._snapshot(), t
        self.reference = lambda _t: held
        self.held_at = t
        self.health.count("reference held at the limits",
                          f"the reference leaves the limits at t = {t:.6g} s ({reason}): holding the last "
                          f"reachable pose {np.round(held[0], 6).tolist()} until a new joint_trajectory",
                          always=True)
        return held

    def _next_step(self) -> int:
        """The first step a trajectory received now can change: the one after the newest reference
        sent (the controller already holds that one)."""
        return self.last_step + 1

    def _on_joint_trajectory(self, msg):
        step = self._next_step()
        now = step * self.dt
        try:
            spline = from_message(msg, self.names, now, self.rows(now), self.limits)
        except TrajectoryError as exc:
            self.health.count("joint_trajectory rejected", str(exc), always=True)
            return
        self._previous, self._switch, self.reference = self._snapshot(), now, spline
        self.held_at = None
        self.get_logger().info(f"joint_trajectory accepted: {len(msg.points)} points for {list(msg.joint_names)}, "
                               f"from step {step} (t = {now:.6g} s) to t = {spline.end:.6g} s")

    def _until_started(self):
        if not self.started:
            self.publish(0)

    def _on_state(self, msg):
        try:
            (step, _), _ = HYDRAULICS.read(msg)
        except LayoutError as exc:
            self.health.count("hydraulics/state rejected", str(exc))
            return
        if self.mode == "realtime":
            if not self.started:           # the source's time 0 is the plant's time now
                source, t_start = self.reference, step * self.dt
                self.reference = lambda t: source(t - t_start)
                self.started = True
                self.get_logger().info(f"following the plant from step {step} (t = {t_start:.6g} s)")
            if step + 1 > self.last_step:
                self.publish(step + 1)
            return
        if step == 0:              # the plant waits at step 0: a late feedforward or controller gets it too
            self.publish(0)
        self.started = True
        # every step up to k + 1, in order: a state this node's reader missed (matched after the
        # plant had gone on, e.g. while the controller held its command between control instants)
        # must not leave a reference unpublished; a repeated state re-sends k + 1 (idempotent)
        # a state seen before (the plant re-sends it while it waits) re-sends reference k too: a
        # reference a late reader missed would otherwise hold the loop for ever
        first = min(self.last_step + 1, step + 1) if step > self.last_state else step
        self.last_state = max(self.last_state, step)
        for k in range(first, step + 2):
            self.publish(k)


def main(args=None):
    return run_node(TrajectoryNode, "trajectory", args)


if __name__ == "__main__":
    sys.exit(main())
