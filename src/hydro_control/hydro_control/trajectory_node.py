"""trajectory_node — publishes ``reference`` (stamped rows q_d, q̇_d, q̈_d, q⃛_d × joints) and
``desired_joint_states`` from :mod:`hydro_control.trajectories` (thin rclpy adapter).

Parameters: ``robot``, ``trajectory`` (hold | step | sine | seed000 | T1 … T4), ``amplitude``,
``frequency``, ``target``, ``start_time``, ``initial_positions`` (the start position; default the
plant's), ``rate`` (Hz, the plant's), ``mode`` (lockstep | realtime).

The step protocol is the step host's (hydro_common.steps, docs/topics.md) with a lead of one step:
the first state (step s) is answered with the references of steps s and s + 1, each later state k
with the reference of k + 1, ahead of the plant; lockstep, a state this node missed leaves no gap
and a repeated state (the waiting plant re-sends it) re-sends k and k + 1. Realtime: the plant's
clock too (no gap filling), and the source starts at the first state this node receives (its time
0 is that state's time, so a trajectory node started while the plant runs begins its trajectory
then, without a jump). A node's own wall clock would disagree with the plant's step count by
however long apart they started, and the controller would find every reference stale.

``joint_trajectory`` (trajectory_msgs/JointTrajectory, the topic interface of ros2_controllers'
JointTrajectoryController): an accepted trajectory replaces the current reference from a step a
little ahead (it is decoded and checked beside the loop, :mod:`hydro_control.trajectory_worker`:
the next step when the loop waits, some tens of steps for 10 000 points while it runs),
interpolated as JTC does (:mod:`hydro_control.joint_trajectory`: linear / cubic Hermite / quintic
by what the points carry, a lead-in from the current reference, joints in any order, the unnamed
ones held); ``header.stamp`` zero starts it at that step, a non-zero stamp is a time on the
reference's axis (step · dt, the simulation time in lockstep). A malformed one (unknown joint,
non-increasing times, NaN, sizes, beyond the robot's limits, …) is rejected with a logged reason
and the previous reference continues; neither holds up a reference (issue 22.4).

``follow_joint_trajectory`` (control_msgs/FollowJointTrajectory, the action of JTC that MoveIt
drives) and ``controller_state`` (control_msgs/JointTrajectoryControllerState):
:mod:`hydro_control.follow_joint_trajectory` — a goal's trajectory is accepted as a
``joint_trajectory`` message is, checked against the goal's tolerances on the measured
``joint_states``, preempted, canceled (hold), its parameters ``constraints.*``.

A managed node (hydro_common.lifecycle): configure loads the model and the source, activate
starts answering the plant's states (from the state it next receives, as a node started then
would), deactivate stops publishing references (a lockstep controller then waits for its
reference: the plant steps with neutral valves after its lockstep_timeout) and refuses new
trajectories and goals.

Limits: a source that starts outside the robot's limits (joint limits, platform3's leg range) is
refused at start (exit 2); one that leaves them later (the built-in trajectories run for ever:
T2 leaves platform3's workspace at about 25 s) is held at its last reachable pose, at rest, logged
once and counted on /diagnostics, until a new joint_trajectory is accepted.
"""
from __future__ import annotations

import sys

from std_msgs.msg import Float64MultiArray

from hydro_common.checks import as_float, as_floats, one_of
from hydro_common.layout import HYDRAULICS
from hydro_common.lifecycle import ManagedNode
from hydro_common.node import run_node
from hydro_common.parameters import declare
from hydro_common.step_node import ReferenceOutput, StepHost
from hydro_sim.model import load_model

from .follow_joint_trajectory import FollowJointTrajectoryServer
from .joint_trajectory import plant_limits
from .reference_source import ReferenceSource
from .trajectories import TRAJECTORIES, make_reference


class TrajectoryNode(ManagedNode):
    NAME = "trajectory"

    def configure(self):
        robot = declare(self, "robot", "hdhsm7", "config/robots name or YAML path (start only)")
        name = declare(self, "trajectory", "hold", "reference source (start only)", check=one_of(*TRAJECTORIES))
        amplitude = declare(self, "amplitude", [0.05], "sine amplitude, 1 or one per joint",
                            check=as_floats(allow_empty=False))
        frequency = declare(self, "frequency", [0.5], "sine frequency (Hz), 1 or one per joint",
                            check=as_floats(allow_empty=False))
        target = declare(self, "target", [], "step target, one per joint (empty: the start pose)", check=as_floats())
        start = declare(self, "start_time", 0.0, "s", check=as_float(0.0, strict=False))
        initial = declare(self, "initial_positions", [], "start pose (empty: the plant's default)", check=as_floats())
        self.dt = 1.0 / declare(self, "rate", 1000.0, "the plant's steps per second", check=as_float(0.0, 1e6))
        self.mode = declare(self, "mode", "lockstep", "lockstep | realtime", check=one_of("lockstep", "realtime"))
        model = load_model(robot, dt=self.dt, initial=initial)          # joints, start pose, limits
        reference = make_reference(model, name, amplitude=amplitude, frequency=frequency,
                                   target=target or None, start_time=start)
        self.source = ReferenceSource(reference, model.joint_names, plant_limits(model), self.dt)
        self.source.check_start(robot, name)
        self.host = StepHost(self)
        self.out = ReferenceOutput(self.health, model.joint_names, self.dt)
        self.action = FollowJointTrajectoryServer(self, self.source, self.out, self.dt)   # + joint_trajectory, controller_state
        self.host.clock(Float64MultiArray, "hydraulics/state", lambda m: (*HYDRAULICS.read(m).stamp, None))
        self.core = self.host.start(self.out.publish, compute=lambda step, t, _: self.rows(step + 1),
                                    start=self._start, mode=self.mode, lead=1, dt=self.dt, on_stale=self._fresh)
        self.get_logger().info(f"{robot}: trajectory {name}, {len(self.source.names)} joints, {self.mode}")

    def _start(self, step, t, _):
        if self.mode == "realtime":                # the source's time 0 is the plant's time now
            self.source.shift(step * self.dt)
            self.get_logger().info(f"following the plant from step {step} (t = {step * self.dt:.6g} s)")
        return [self.rows(step)]

    def _fresh(self):           # activated, or a new plant run: start as a node started now would
        self.action.stop("the plant was restarted" if self.active else "the node was activated")
        self.source.restart()
        self.out.last_step = -1

    def deactivated(self):
        self.action.stop("the node was deactivated")

    def released(self):                    # cleanup, shutdown: the checks' and the action's threads end
        self.action.close()

    def rows(self, step: int):
        rows = self.source.rows(step)
        if (reason := self.source.new_hold()) is not None:
            self.health.count("reference held at the limits", reason, always=True)
        return rows


def main(args=None):
    return run_node(TrajectoryNode, "trajectory", args)


if __name__ == "__main__":
    sys.exit(main())
