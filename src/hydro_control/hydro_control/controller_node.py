"""controller_node — thin rclpy adapter around the controllers of hydro_control (docs/topics.md).

Subscribes ``hydraulics/state`` (stamped), ``reference`` (stamped) and, for controllers that use
them, ``joint_states`` (not the cylinder-length-space laws: velocity, computed force, MCCPM,
adaptive) and ``feedforward`` (stamped); publishes ``valve_command`` stamped with the step it answers.

Parameters: ``robot``, ``controller`` (see hydro_control.registry), ``gains`` (a YAML file: path or
name under config/controllers; default the controller's own), ``rate`` (Hz, the plant's), ``mode``
(lockstep | realtime), ``max_input_age`` (s, realtime: older reference/feedforward → neutral),
``decimation`` (the controller runs on every N-th plant step, k % N = 0, and the command is held
in between: a control period of N/rate, e.g. the thesis' 10 ms at N = 10).
Every gain is also a ROS parameter ``gains.<name>``: ``ros2 param set`` applies a valid value at
once and refuses a bad one with the reason (the old value stays).

Lockstep: the command of step k is computed only from the state of step k (hydraulics/state
stamped k, joint_states of time t_k), the reference stamped k and the feedforward stamped k, in
whatever order they arrive; inputs of other steps wait in small buffers. Realtime: the command is
computed on each state's arrival with the newest inputs.
"""
from __future__ import annotations

import sys

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from hydro_common.layout import FEEDFORWARD, HYDRAULICS, REFERENCE, VALVE_COMMAND, LayoutError
from hydro_common.node import Health, array_message, as_float, as_int, declare, one_of, output_qos, run_node
from hydro_sim.plant import load_plant

from .base import GainError, Measurement
from .registry import CONTROLLERS, make_controller

BUFFER = 200          # steps kept per input while waiting for the others


class ControllerNode(Node):
    def __init__(self, **kwargs):
        super().__init__("controller", **kwargs)
        robot = declare(self, "robot", "hdhsm7", "config/robots name or YAML path (start only)")
        name = declare(self, "controller", "pid_position", "hydro_control.registry name (start only)",
                       check=one_of(*CONTROLLERS))
        gains_file = declare(self, "gains", "", "gains YAML (path or config/controllers name; start only)")
        rate = declare(self, "rate", 1000.0, "the plant's steps per second (start only)", check=as_float(0.0, 1e6))
        self.mode = declare(self, "mode", "lockstep", "lockstep | realtime (start only)",
                            check=one_of("lockstep", "realtime"))
        self.max_age = declare(self, "max_input_age", 0.05, "s, realtime: older reference/feedforward → neutral "
                               "(settable)", read_only=False, check=as_float(0.0))
        self.decimation = declare(self, "decimation", 1, "control every N-th plant step (start only)",
                                  check=as_int(1))
        self.dt = 1.0 / rate
        self.model = load_plant(robot, dt=self.dt)
        self.controller = make_controller(name, self.model, gains_file or None, self.dt * self.decimation)
        self.held = np.zeros(len(self.model.hyd.specs))
        self.n_act, self.nq = len(self.model.hyd.specs), self.model.n_mech
        self.rows = self.controller.reference_rows
        self.needs_ff = self.controller.needs_feedforward
        overrides = {}
        for key, value in self.controller.gains.items():   # one value or one per actuator, either way
            default = np.atleast_1d(value).astype(float).tolist() if np.ndim(value) else float(value)
            given = self.declare_parameter(f"gains.{key}", default, ParameterDescriptor(
                dynamic_typing=True, description=f"gain {key}")).value
            if given != default:                            # -p gains.Kp:=… or a --params-file
                overrides[key] = given
        if overrides:                                       # validated as a run-time set is
            try:
                self.controller.set_gains(overrides)
            except GainError as exc:
                raise ValueError(f"parameter 'gains.{next(iter(overrides))}': {exc}") from None
            self.get_logger().info(f"gains from the parameters: {overrides}")
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.states, self.joints, self.refs, self.ffs = {}, {}, {}, {}
        self.done = -1
        self.rejected = 0
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.health = Health(self)
        self.pub = self.health.publisher(Float64MultiArray, "valve_command", output_qos())
        self.create_subscription(Float64MultiArray, "hydraulics/state", self._on_state, qos)
        self.uses_joints = self.controller.uses_joint_states
        if self.uses_joints:
            self.create_subscription(JointState, "joint_states", self._on_joints, qos)
        self._no_joints = (np.full(self.nq, np.nan), np.full(self.nq, np.nan))
        self.create_subscription(Float64MultiArray, "reference", self._on_reference, qos)
        if self.needs_ff:
            self.create_subscription(Float64MultiArray, "feedforward", self._on_feedforward, qos)
        self._msg = None
        self.get_logger().info(f"{robot}: controller {name}, {self.n_act} valves, {self.mode}")

    # -- parameters -------------------------------------------------------------------------------
    def _on_set_parameters(self, params):
        """gains.<name> and max_input_age apply at once when valid (all or nothing); the start-only
        parameters are read-only (rclpy refuses a set before this runs)."""
        gains = {p.name[len("gains."):]: p.value for p in params if p.name.startswith("gains.")}
        age = None
        for p in params:
            if p.name.startswith("gains."):
                continue
            if p.name != "max_input_age":
                return SetParametersResult(successful=False, reason=f"{p.name}: read at start only; restart the node")
            try:
                age = as_float(0.0)(p.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=f"max_input_age = {p.value!r}: {exc}")
        if gains:
            try:
                self.controller.set_gains(gains)
            except GainError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            self.get_logger().info(f"gains changed: {gains}")
        if age is not None:
            self.max_age = age
            self.get_logger().info(f"max_input_age set to {age:g}")
        return SetParametersResult(successful=True)

    # -- inputs -----------------------------------------------------------------------------------
    def _reject(self, what, exc):
        self.rejected += 1
        self.health.count(f"{what} rejected", str(exc))

    def _on_state(self, msg):
        try:
            (step, t), values = HYDRAULICS.read(msg, self.n_act)
        except LayoutError as exc:
            return self._reject("hydraulics/state", exc)
        if self.mode == "lockstep" and step == self.done and self._msg is not None:
            self.pub.publish(self._msg)       # the plant re-sends a state while it waits: so does this
            return                            # node its command (the same one; the plant takes one)
        self.states[step] = (t, values)
        self._try(step)

    def _on_joints(self, msg):
        q, qd = np.asarray(msg.position, float), np.asarray(msg.velocity, float)
        if qd.size == 0:                  # no velocity sensor (sensor_msgs/JointState: empty = not measured)
            qd = np.full(self.nq, np.nan)
        if (q.shape != (self.nq,) or qd.shape != (self.nq,) or not np.all(np.isfinite(q))
                or np.any(np.isinf(qd))):
            return self._reject("joint_states", f"need {self.nq} finite positions and {self.nq} velocities "
                                "(or none: not measured)")
        step = int(round((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9) / self.dt))
        self.joints[step] = (q, qd)
        self._try(step)

    def _on_reference(self, msg):
        try:
            (step, t), rows = REFERENCE.read(msg, self.nq)
        except LayoutError as exc:
            return self._reject("reference", exc)
        if rows.shape[0] < self.rows:
            return self._reject("reference", f"this controller needs {self.rows} rows (q_d … q⃛_d), got {rows.shape[0]}")
        self.refs[step] = (t, rows)
        self._try(step)

    def _on_feedforward(self, msg):
        try:
            (step, t), rows = FEEDFORWARD.read(msg, self.nq)
        except LayoutError as exc:
            return self._reject("feedforward", exc)
        self.ffs[step] = (t, rows)
        self._try(step)

    # -- the step ---------------------------------------------------------------------------------
    def _latest(self, buffer, step):
        keys = [k for k in buffer if k <= step]
        return buffer[max(keys)] if keys else None

    def _try(self, step):
        if step % self.decimation:                 # between control instants: hold the command
            if step in self.states and step > self.done:
                self._publish(step, self.states[step][0], self.held)
        elif self.mode == "lockstep":
            ready = (step in self.states and (not self.uses_joints or step in self.joints) and step in self.refs
                     and (not self.needs_ff or step in self.ffs) and step > self.done)
            if ready:
                self._compute(step, self.refs[step][1], self.ffs[step][1] if self.needs_ff else None)
        elif step in self.states and (not self.uses_joints or step in self.joints) and step > self.done:
            t = self.states[step][0]
            ref, ff = self._latest(self.refs, step), self._latest(self.ffs, step)
            stale = ref is None or t - ref[0] > self.max_age or (self.needs_ff and (ff is None or t - ff[0] > self.max_age))
            if stale:
                self.get_logger().warning("reference/feedforward older than max_input_age: valves to neutral",
                                          throttle_duration_sec=1.0)
                self.held = np.zeros(self.n_act)
                self._publish(step, t, self.held)
                self.controller.reset()
                self.controller.reset_estimator()
            else:
                self._compute(step, ref[1], ff[1] if ff is not None else None)
        for buffer in (self.states, self.joints, self.refs, self.ffs):
            for k in [k for k in buffer if k < step - BUFFER]:
                del buffer[k]

    def _compute(self, step, ref, ff):
        t, values = self.states[step]
        q, qd = self.joints[step] if self.uses_joints else self._no_joints
        rows = HYDRAULICS.rows_by_name(values)
        m = Measurement(t, q, qd, rows["p_a"], rows["p_b"], rows["spool"], rows["length"], rows["velocity"])
        volts = self.controller.control(m, ref, ff)      # unmeasured velocities estimated
        if not np.all(np.isfinite(volts)):
            self.health.count("controller output not finite", f"step {step}: valves to neutral", "error")
            volts = np.zeros(self.n_act)
        self.held = volts
        self._publish(step, t, volts)

    def _publish(self, step, t, volts):
        self._msg = array_message(VALVE_COMMAND, volts, stamp=(step, t), msg=self._msg)
        self.pub.publish(self._msg)
        self.done = step
        for buffer, last in ((self.states, step), (self.joints, step), (self.refs, step - 1), (self.ffs, step - 1)):
            for k in [k for k in buffer if k <= last]:       # the newest reference stays (realtime)
                del buffer[k]


def main(args=None):
    return run_node(ControllerNode, "controller", args)


if __name__ == "__main__":
    sys.exit(main())
