"""A tuned controller saved with `param dump` and loaded into a fresh node computes the same commands
bit for bit (issue 21.1): the dump goes through the parameter services `ros2 param dump` uses
(`hydro param dump`, names nested as ros2cli nests them — the gains file is `gains_file`, so it no
longer collides with `gains.<name>`), the load through rcl's own --params-file parser."""
import numpy as np
import pytest
import yaml
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from hydro_bringup.param import nested
from hydro_common.layout import HYDRAULICS, REFERENCE, VALVE_COMMAND
from hydro_common.node import array_message
from hydro_control.controller_node import ControllerNode
from hydro_sim.plant import load_plant
from hydro_sim.sensors import Machine

from conftest import PREFIX

pytestmark = pytest.mark.dds
TUNED = {"gains.position_kp": 0.7, "gains.position_ki": 0.05, "gains.position_kd": 0.6}
COMMON = {"robot": "pbvs_arm5", "controller": "pid_position"}


def commands(nodes, steps=300):
    """Drive the nodes with the same messages of one closed loop (the first node's commands move the
    plant); return each node's commands."""
    machine = Machine(load_plant("pbvs_arm5"))
    out = [[] for _ in nodes]
    for node, sent in zip(nodes, out):
        node.host.publish = lambda emit, sent=sent: sent.append(VALVE_COMMAND.read(
            array_message(VALVE_COMMAND, emit.value, stamp=(emit.step, emit.t))).values)
    names = list(machine.plant.joint_names)
    q0 = machine.measure().q
    for k in range(steps):
        r = machine.measure()
        t = k * 1e-3
        ref = np.vstack([q0 + 0.05 * np.sin(2 * np.pi * t), np.zeros(5), np.zeros(5)])
        js = JointState(name=names, position=r.q.tolist(), velocity=r.qd.tolist())
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        state = array_message(HYDRAULICS, np.array([getattr(r, n) for n in HYDRAULICS.row_names]), stamp=(k, t))
        for node in nodes:
            node.host.callbacks["reference"](array_message(REFERENCE, ref, stamp=(k, t)))
            node.host.callbacks["joint_states"](js)
            node.host.callbacks["hydraulics/state"](state)
        machine.set_valves(out[0][-1])
        machine.step()
    return [np.array(c) for c in out]


def test_a_dumped_controller_loads_into_a_fresh_node_and_computes_the_same_commands(launch, ros, tmp_path):
    node, _ = ros
    args = [a for key, value in {**COMMON, **TUNED}.items() for a in ("-p", f"{key}:={value}")]
    tuned = launch("hydro_control", "controller_node", *args)
    tuned.wait_for_output(lambda text: "controller pid_position" in text, 60, "start")
    dump = launch.command(PREFIX / "bin" / "hydro", "param", "dump", "/controller", "--timeout", "20")
    assert dump.wait_exit(60) == 0, dump.log()
    params = yaml.safe_load(dump.log())["/controller"]["ros__parameters"]
    assert params["gains"]["position_kp"] == 0.7 and params["gains_file"] == ""     # nested, no collision
    path = tmp_path / "controller.yaml"
    path.write_text(dump.log())

    a = ControllerNode(context=node.context, parameter_overrides=[Parameter(k, value=v) for k, v in
                                                                  {**COMMON, **TUNED}.items()])
    b = ControllerNode(context=node.context, cli_args=["--ros-args", "--params-file", str(path)])
    default = ControllerNode(context=node.context, parameter_overrides=[Parameter(k, value=v) for k, v in COMMON.items()])
    assert a.start() and b.start() and default.start()
    assert b.controller.gains["position_kp"] == 0.7
    ca, cb, cd = commands([a, b, default])
    assert len(ca) == 300 and np.array_equal(ca, cb)                 # bit for bit
    assert not np.allclose(ca[50:], cd[50:])                         # the tuned gains are what ran
    for n in (a, b, default):
        n.destroy_node()


def test_a_name_that_is_a_value_and_a_prefix_cannot_be_dumped():
    """The collision ros2cli's dump hit (TypeError) before `gains` became `gains_file`."""
    assert nested({"gains_file": "", "gains.kp": 1.0}) == {"gains_file": "", "gains": {"kp": 1.0}}
    with pytest.raises(TypeError, match="gains"):
        nested({"gains": "", "gains.kp": 1.0})
