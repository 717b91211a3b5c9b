"""The closed loop as four processes over DDS in lockstep (plant, trajectory, feedforward,
controller; own ROS_DOMAIN_ID) equals the in-process run of the same controller class sample by
sample, and it tracks."""
import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from hydro_common.layout import HYDRAULICS, VALVE_COMMAND
from hydro_common.node import output_qos
from hydro_control.registry import make_controller
from hydro_control.runner import run_closed_loop
from hydro_control.trajectories import make_reference
from hydro_dynamics.feedforward import load_feedforward
from hydro_sim.plant import load_plant

from conftest import spin_until

pytestmark = [pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(240)]
QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def test_four_process_lockstep_equals_the_in_process_run(launch, ros):
    node, executor = ros
    steps = 400
    commands, states = {}, {}
    # transient local, as the recorders: the controller may publish its first commands before this
    # reader has matched its writer (a volatile reader once missed more than 5 % of 400 steps)
    node.create_subscription(Float64MultiArray, "valve_command",
                             lambda m: commands.__setitem__(*[(s[0][0], s[1]) for s in [VALVE_COMMAND.read(m)]][0]),
                             output_qos())
    node.create_subscription(Float64MultiArray, "hydraulics/state",
                             lambda m: states.__setitem__(*[(s[0][0], s[1]) for s in [HYDRAULICS.read(m)]][0]), QOS)
    # the plant first: it waits for its first command, re-publishing state 0, until this test sees it
    procs = [launch("hydro_sim", "plant_node", "-p", "robot:=platform3", "-p", f"max_steps:={steps}",
                    "-p", "initial_positions:=[0.6, 0.0, 0.0]",             # T2 starts at z = 600 mm
                    # a fresh clone compiles the nodes' numba kernels on their first messages: the
                    # safety timeout (neutral valves after 1 s) must not step in during a comparison
                    "-p", "lockstep_timeout:=60.0")]
    logs = lambda: "\n".join(p.log()[-2000:] for p in procs)   # noqa: E731
    assert spin_until(executor, lambda: 0 in states, 60), logs()
    procs += [launch("hydro_control", "controller_node", "-p", "robot:=platform3", "-p", "controller:=computed_force"),
              launch("hydro_control", "feedforward_node", "-p", "robot:=platform3"),
              launch("hydro_control", "trajectory_node", "-p", "robot:=platform3", "-p", "trajectory:=T2")]
    # the plant exits after max_steps (having waited for its readers' acknowledgements); what this
    # test has then received is compared — not one particular last message, which a loaded machine
    # may deliver late
    assert spin_until(executor, lambda: procs[0].proc.poll() is not None, 180), logs()
    spin_until(executor, lambda: steps - 1 in commands and steps in states, 2)
    assert procs[0].proc.returncode == 0, logs()
    assert "stepping with neutral valves" not in procs[0].log(), logs()
    # the same run in-process: the same classes, gains (calibrated the same way) and reference times
    plant, model = load_plant("platform3", initial=[0.6, 0.0, 0.0]), load_plant("platform3")
    controller = make_controller("computed_force", model)
    run = run_closed_loop(plant, controller, make_reference(plant, "T2"), steps,
                          feedforward=load_feedforward("platform3").compute)
    # every sample this test received equals the in-process one (a reader on a loaded machine may
    # miss a few of 400: the comparison covers at least 95 % of the steps)
    got_c = [k for k in range(steps) if k in commands]
    got_s = [k for k in range(steps) if k in states]
    assert len(got_c) >= 0.95 * steps and len(got_s) >= 0.95 * steps, (len(got_c), len(got_s))
    dds = np.array([commands[k] for k in got_c])
    assert np.array_equal(dds, run["volts"][got_c]), np.abs(dds - run["volts"][got_c]).max()
    lengths = np.array([HYDRAULICS.row(states[k], "length") for k in got_s])
    assert np.array_equal(lengths, run["length"][got_s])
    error = np.abs(run["length"] - run["length_ref"])
    assert error.max() < 2e-3                   # mm-level tracking on T2 from its start pose
