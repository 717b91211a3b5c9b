"""The motion supervisor in the running four-process loop (issue 22.2): platform3 in lockstep
(plant, trajectory T2, feedforward, controller) with computed force's k2 = 10 V/N — inside its
declared range, the issue's destabilising gain. The controller node's supervisor trips on the
tracking error: one ERROR line, neutral valves from the trip's step, and /diagnostics at ERROR from
/controller with the reason (the actuator and the path tolerance). This test process then puts k2
back (ros2 param set over the parameter service) and calls /controller/reset_supervisor
(std_srvs/Trigger): the loop resumes — the law commands the valves again, /diagnostics leaves
ERROR, no second trip, and the machine comes back to its reference."""
import re

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from hydro_common.layout import HYDRAULICS, VALVE_COMMAND
from hydro_common.node import output_qos
from hydro_control.registry import load_gains
from hydro_control.trajectories import make_reference
from hydro_sim.model import load_model

from conftest import spin_until

pytestmark = [pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(400)]
QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
STEPS = 8000
START = [0.6, 0.0, 0.0]
ERROR = 2


def test_a_trip_reaches_diagnostics_at_error_and_the_reset_service_resumes(launch, ros):
    node, executor = ros
    commands, states, diagnostics = {}, {}, []
    node.create_subscription(Float64MultiArray, "valve_command",
                             lambda m: commands.__setitem__(VALVE_COMMAND.read(m)[0][0], VALVE_COMMAND.read(m)[1]),
                             output_qos())
    node.create_subscription(Float64MultiArray, "hydraulics/state",
                             lambda m: states.__setitem__(HYDRAULICS.read(m)[0][0], HYDRAULICS.read(m)[1]), QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics",
                             lambda m: diagnostics.extend((s, len(states)) for s in m.status if s.name == "/controller"), 100)
    procs = [launch("hydro_sim", "plant_node", "-p", "robot:=platform3", "-p", f"max_steps:={STEPS}",
                    "-p", f"initial_positions:={START}", "-p", "lockstep_timeout:=60.0")]
    logs = lambda: "\n".join(p.log()[-3000:] for p in procs)   # noqa: E731
    assert spin_until(executor, lambda: 0 in states, 60), logs()
    procs += [launch("hydro_control", "controller_node", "-p", "robot:=platform3", "-p", "controller:=computed_force",
                     "-p", "gains.k2:=10.0"),
              launch("hydro_control", "feedforward_node", "-p", "robot:=platform3"),
              launch("hydro_control", "trajectory_node", "-p", "robot:=platform3", "-p", "trajectory:=T2")]
    controller = procs[1]
    reset = node.create_client(Trigger, "/controller/reset_supervisor")
    params = node.create_client(SetParameters, "/controller/set_parameters")
    good_k2 = load_gains("computed_force", model=load_model("platform3"))["k2"]      # as the node calibrates

    # the trip: /diagnostics at ERROR naming the actuator and the bound, within a second of wall time
    # of the log line (published at once)
    errors = lambda: [s for s, _ in diagnostics if s.level == bytes([ERROR])]       # noqa: E731
    assert spin_until(executor, lambda: errors(), 120), logs()
    status = errors()[0]
    match = re.search(r"supervisor trip \(step (\d+), t = [\d.]+ s\): tracking error of (leg\d) [\d.]+ m > path "
                      r"tolerance 0.1 m", status.message)
    assert match, status.message
    k_trip = int(match.group(1))
    assert 400 < k_trip < 1500                        # in-process: step 681 (tests/test_supervisor.py)
    lines = [line for line in controller.log().splitlines() if "supervisor trip" in line]
    assert len(lines) == 1 and "[ERROR]" in lines[0] and match.group(0) in lines[0], controller.log()
    assert any(v.key == "supervisor trip" and v.value == "1" for v in status.values)

    # tripped: neutral valves from the trip's step on, the loop still stepping
    seen = len(states)
    assert spin_until(executor, lambda: len(states) > seen + 200, 60), logs()
    held = [k for k in sorted(commands) if k >= k_trip]
    assert len(held) > 100 and all(np.all(commands[k] == 0.0) for k in held), logs()
    assert np.any(commands[k_trip - 1] != 0.0)

    # k2 put right, then the reset: the law commands again
    assert spin_until(executor, lambda: params.service_is_ready() and reset.service_is_ready(), 30), logs()
    future = params.call_async(SetParameters.Request(parameters=[Parameter("gains.k2", value=[float(x) for x in good_k2])
                                                                 .to_parameter_msg()]))
    assert spin_until(executor, future.done, 30) and future.result().results[0].successful, future.result()
    future = reset.call_async(Trigger.Request())
    assert spin_until(executor, future.done, 30), logs()
    answer = future.result()
    assert answer.success and "it had tripped: supervisor trip (step" in answer.message, answer.message
    k_reset = max(commands)
    # the plant runs its STEPS; the test needs at least 2 s of them after the reset
    assert spin_until(executor, lambda: procs[0].proc.poll() is not None, 240), logs()
    spin_until(executor, lambda: STEPS - 1 in commands, 2)
    assert STEPS - k_reset > 2000, (k_reset, logs())
    after = [k for k in sorted(commands) if k > k_reset + 1]
    assert np.mean([np.any(commands[k] != 0.0) for k in after]) > 0.99, logs()       # resumed
    trips = [line for line in controller.log().splitlines() if "supervisor trip (step" in line and "[ERROR]" in line]
    assert len(trips) == 1 and any("[INFO]" in line and "supervisor reset (it had tripped" in line
                                   for line in controller.log().splitlines())
    later = [s for s, n in diagnostics if n > k_reset + 1500]
    assert later and all(s.level != bytes([ERROR]) for s in later), [(s.level, s.message) for s in later]
    # back on its reference: the last state's lengths within 1 mm of T2's
    model = load_model("platform3")
    reference = make_reference(model, "T2", q0=START)
    last = max(states)
    ref = reference(last * 1e-3)
    length_ref = model.actuator_lengths(ref[0], ref[1])[0]
    assert np.abs(HYDRAULICS.row(states[last], "length") - length_ref).max() < 1e-3
