"""controller_node — thin rclpy adapter around the controllers of hydro_control (docs/topics.md).

Subscribes ``hydraulics/state`` (stamped), ``reference`` (stamped) and, for controllers that use
them, ``joint_states`` (not the cylinder-length-space laws: velocity, computed force, MCCPM,
adaptive) and ``feedforward`` (stamped); publishes ``valve_command`` stamped with the step it answers.

Parameters: ``robot``, ``controller`` (see hydro_control.registry), ``gains_file`` (a YAML file: path
or name under config/controllers; default the controller's own), ``rate`` (Hz, the plant's), ``mode``
(lockstep | realtime), ``max_input_age`` (s, realtime: older reference/feedforward → neutral),
``decimation`` (the controller runs on every N-th plant step, k % N = 0, and the command is held
in between: a control period of N/rate, e.g. the thesis' 10 ms at N = 10).
Every gain is also a ROS parameter ``gains.<name>``: given at start (``-p``, a params file) it is
the gain the law uses, ``ros2 param set`` applies a valid value at once and refuses a bad one with
the reason (the old value stays); the file is ``gains_file`` (not ``gains``, which would collide
with the nested ``gains.<name>`` in ``ros2 param dump``).

A managed node (hydro_common.lifecycle): configure loads the model and calibrates, activate starts
commanding (the law and its estimator start afresh), deactivate answers every plant state with
neutral valves (the loop goes on, the machine holds), ``autostart`` (default true) does
configure + activate at start.

Switching controllers at run time, as ros2_control's controller manager (hydro_control.
controller_manager, docs/DESIGN.md "Switching controllers"): ``controllers`` (start only) names more
controllers, loaded and configured inactive — registry types or aliases with ``<name>.type`` and
``<name>.gains_file``; their gains are ``<name>.gains.<key>`` (the node's own controller keeps
``gains.<key>``). The services ``~/list_controllers``, ``~/load_controller``,
``~/configure_controller``, ``~/switch_controller`` and ``~/unload_controller``
(controller_manager_msgs; ``/controller/switch_controller``) switch between them while the loop
runs: one law at a time commands the valves, the incoming one takes over bumplessly at the next
control step (the log says which step), none active: neutral valves. The node subscribes
``joint_states`` and ``feedforward`` if any of its controllers reads them.

The step protocol is the step host's (hydro_common.steps, docs/topics.md): lockstep, the command of
step k is computed once, only from the state of step k (hydraulics/state stamped k, joint_states of
time t_k), the reference stamped k and the feedforward stamped k, in whatever order they arrive;
realtime, on each state's arrival with the newest reference and feedforward (older than
max_input_age: valves to neutral, the controller reset).
"""
from __future__ import annotations

import sys

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from hydro_common.checks import as_float, as_int, one_of
from hydro_common.layout import FEEDFORWARD, HYDRAULICS, REFERENCE, VALVE_COMMAND, LayoutError
from hydro_common.lifecycle import ManagedNode
from hydro_common.node import array_message, output_qos, run_node
from hydro_common.parameters import declare, settable
from hydro_common.step_node import StepHost, read_joints
from hydro_sim.model import load_model

from .base import Measurement
from .manager_services import attach_manager
from .registry import CONTROLLERS


class ControllerNode(ManagedNode):
    NAME = "controller"

    def configure(self):
        robot = declare(self, "robot", "hdhsm7", "config/robots name or YAML path (start only)")
        name = declare(self, "controller", "pid_position", "hydro_control.registry name (start only)",
                       check=one_of(*CONTROLLERS))
        gains = declare(self, "gains_file", "", "gains YAML (path or config/controllers name; start only)")
        self.rate = declare(self, "rate", 1000.0, "the plant's steps per second (start only)", check=as_float(0.0, 1e6))
        mode = declare(self, "mode", "lockstep", "lockstep | realtime (start only)", check=one_of("lockstep", "realtime"))
        max_age = declare(self, "max_input_age", 0.05, "s, realtime: older reference/feedforward → neutral (settable)",
                          check=as_float(0.0), on_set=lambda age: setattr(self.core, "max_age", age))
        decimation = declare(self, "decimation", 1, "control every N-th plant step (start only)", check=as_int(1))
        self.model = load_model(robot, dt=1.0 / self.rate)                # the nominal model, no simulator
        self.manager, c = attach_manager(self, self.model, decimation / self.rate, name, gains)   # + controllers
        self.controller = c                                               # the law of `controller`
        settable(self, "gains", c.gains, c.set_gains)
        self.n_act, self.nq, self.names = len(self.model.hyd.specs), self.model.n_mech, list(self.model.joint_names)
        self.host, self._msg = (host := StepHost(self)), None
        self.pub = self.health.publisher(Float64MultiArray, "valve_command", output_qos())
        host.clock(Float64MultiArray, "hydraulics/state", lambda m: self._stamped(HYDRAULICS, m, self.n_act))
        if "joint_states" in self.manager.inputs:
            host.port(JointState, "joint_states", lambda m: read_joints(m, self.names, self.rate, True), same_step=True)
        host.port(Float64MultiArray, "reference", lambda m: self._stamped(REFERENCE, m, self.nq), stale=True)
        if "feedforward" in self.manager.inputs:
            host.port(Float64MultiArray, "feedforward", lambda m: self._stamped(FEEDFORWARD, m, self.nq), stale=True)
        self.core = host.start(self._publish, compute=self._compute, mode=mode, decimation=decimation,
                               dt=1.0 / self.rate, max_age=max_age, neutral=np.zeros(self.n_act),
                               on_stale=self.manager.reset)
        self.get_logger().info(f"{robot}: controller {name}, {self.n_act} valves, {mode}")

    def _stamped(self, layout, msg, size):
        (step, t), values = layout.read(msg, size)
        if layout is REFERENCE and values.shape[0] < self.manager.reference_rows:
            raise LayoutError(f"this controller needs {self.manager.reference_rows} rows (q_d … q⃛_d), "
                              f"got {values.shape[0]}")
        return step, t, values

    def _compute(self, step, t, inputs):
        rows = HYDRAULICS.rows_by_name(inputs["hydraulics/state"])
        q, qd = inputs.get("joint_states") or (np.full(self.nq, np.nan),) * 2
        m = Measurement(t, q, qd, rows["p_a"], rows["p_b"], rows["spool"], rows["length"], rows["velocity"])
        volts = self.manager.compute(m, inputs["reference"], inputs.get("feedforward"), step)  # the active law
        if not np.all(np.isfinite(volts)):
            self.health.count("controller output not finite", f"step {step}: valves to neutral", "error")
            return np.zeros(self.n_act)
        return volts

    def _publish(self, emit):
        self._msg = array_message(VALVE_COMMAND, emit.value, stamp=(emit.step, emit.t), msg=self._msg)
        self.pub.publish(self._msg)


def main(args=None):
    return run_node(ControllerNode, "controller", args)


if __name__ == "__main__":
    sys.exit(main())
