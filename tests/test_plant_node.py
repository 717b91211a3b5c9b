"""The plant node over DDS as a separate process (own ROS_DOMAIN_ID) with a test-only command
publisher in another: closed-form velocity at a constant opening, lockstep determinism, rejection
of malformed commands and the realtime watchdog."""
import copy
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from hydro_common.layout import HYDRAULICS
from hydro_common.paths import robots_directory

from conftest import spin_until

pytestmark = [pytest.mark.dds, pytest.mark.timeout(180)]
PUBLISHER = Path(__file__).parent / "nodes" / "command_publisher.py"
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)




class Recorder:
    def __init__(self, node):
        self.states = {}
        self.joints = {}
        self.sub = node.create_subscription(Float64MultiArray, "hydraulics/state", self._on_state, QOS)
        self.sub_js = node.create_subscription(JointState, "joint_states", self._on_js, QOS)

    def _on_state(self, msg):
        (step, time), values = HYDRAULICS.read(msg)
        self.states[step] = dict(HYDRAULICS.rows_by_name(values), time=time)

    def _on_js(self, msg):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.joints[round(t * 1000)] = (list(msg.position), list(msg.velocity), list(msg.effort))


def bench_yaml(tmp_path):
    desc = yaml.safe_load((robots_directory() / "hydroid_bench.yaml").read_text())
    desc = copy.deepcopy(desc)
    desc["bench"].update(damping=0.0, spring=0.0, initial_position=0.05)
    cyl = desc["hydraulics"]["actuators"]["cylinder"]
    cyl["friction"]["viscous"] = 0.0
    cyl["leakage"]["internal"] = 0.0
    desc["hydraulics"]["fluid"]["laminar_transition"] = 1.0e4
    path = tmp_path / "bench.yaml"
    path.write_text(yaml.safe_dump(desc))
    return path


@pytest.mark.slow
def test_constant_opening_gives_the_closed_form_velocity(launch, ros, tmp_path):
    node, executor = ros
    rec = Recorder(node)
    plant = launch("hydro_sim", "plant_node", "-p", f"robot:={bench_yaml(tmp_path)}", "-p", "max_steps:=600")
    assert spin_until(executor, lambda: 0 in rec.states, 30), plant.log()
    ctrl = launch.script(PUBLISHER, "--volts", "6.0")
    assert spin_until(executor, lambda: 599 in rec.states, 60), plant.log() + ctrl.log()
    velocity = rec.states[599]["velocity"][0]
    k = 6.666e-5 / math.sqrt(3.5e6)
    expected = k * 0.4 * math.sqrt((5.0e6 * 0.0025) / (0.0025**3 + 0.00125**3))
    assert velocity == pytest.approx(expected, rel=5e-3)           # observed 4.1e-4 (step 599)
    assert plant.wait_exit(30) == 0


def record_run(launch, ros, steps):
    node, executor = ros
    rec = Recorder(node)
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", f"max_steps:={steps}")
    # both topics matched (the plant re-publishes state 0 until the controller answers)
    assert spin_until(executor, lambda: 0 in rec.states and 0 in rec.joints, 30), plant.log()
    ctrl = launch.script(PUBLISHER, "--volts", "0", "0", "0", "0", "0", "--target-length", "0", "0.30", "0.28",
                         "0", "0", "--gain", "200")
    assert spin_until(executor, lambda: steps in rec.states and len(rec.joints) > steps, 90), \
        plant.log() + ctrl.log()
    assert plant.wait_exit(30) == 0
    ctrl.stop()
    node.destroy_subscription(rec.sub)
    node.destroy_subscription(rec.sub_js)
    return rec


@pytest.mark.slow
def test_lockstep_runs_are_identical(launch, ros):
    steps = 300
    first = record_run(launch, ros, steps)
    second = record_run(launch, ros, steps)
    assert sorted(first.states) == list(range(steps + 1)) == sorted(second.states)
    for k in range(steps + 1):
        assert first.states[k].keys() == second.states[k].keys()
        assert all(np.array_equal(first.states[k][name], second.states[k][name]) for name in first.states[k]), k
    assert first.joints == second.joints
    moved = first.states[steps]["length"][1] - first.states[0]["length"][1]   # C2 length
    assert abs(moved) > 1e-3                                                           # it did something


def test_malformed_command_and_watchdog_put_valves_to_neutral(launch, ros):
    node, executor = ros
    rec = Recorder(node)
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime",
                   "-p", "rate:=200.0", "-p", "watchdog:=0.3")     # generous: the test machine is shared
    pub = node.create_publisher(Float64MultiArray, "valve_command", QOS)
    assert spin_until(executor, lambda: len(rec.states) > 5 and pub.get_subscription_count() > 0, 30), plant.log()

    def command(volts, step=0.0, stamp=None, labels="actuator", offset=2):
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=labels, size=len(volts), stride=len(volts))]
        msg.layout.data_offset = offset
        latest = max(rec.states)
        t = rec.states[latest]["time"] if stamp is None else stamp
        msg.data = ([float(latest), t] if offset == 2 else []) + list(volts)
        return msg

    spool = lambda: rec.states[max(rec.states)]["spool"]   # noqa: E731
    # a valid command opens the valves (kept alive by re-sending every spin, faster than the watchdog)
    assert spin_until(executor, lambda: pub.publish(command([5.0] * 5)) or np.all(spool() > 0.3), 60), \
        f"spools {spool()}\n" + plant.log()
    # malformed: wrong size → rejected, neutral
    pub.publish(command([5.0] * 4))
    assert spin_until(executor, lambda: "rejected" in plant.log() and np.all(np.abs(spool()) < 0.05), 60), \
        plant.log()
    # valid again, then silence: the watchdog closes the valves
    for _ in range(5):
        pub.publish(command([5.0] * 5))
        executor.spin_once(timeout_sec=0.01)
    assert spin_until(executor, lambda: "watchdog" in plant.log() and np.all(np.abs(spool()) < 0.05), 60), \
        plant.log()
    assert plant.proc.poll() is None                                       # never stopped on input


def test_bad_robot_is_a_clear_error(launch):
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=nope")
    assert plant.wait_exit(30) == 2
    assert "unknown robot 'nope'" in plant.log() and "Traceback" not in plant.log()


@pytest.mark.parametrize("args, message", [
    (["-p", "rate:=abc"], "parameter 'rate' = 'abc': must be a number"),
    (["-p", "rate:=-5.0"], "parameter 'rate' = -5.0: must be > 0"),
    (["-p", "mode:=fast"], "parameter 'mode' = 'fast': must be one of 'lockstep', 'realtime'"),
    (["--params-file", "/nonexistent/params.yaml"], "Couldn't parse params file"),
    # issue 13.3: the start state and the run-time limits
    (["-p", "initial_positions:=[.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"], "every value must be finite"),
    (["-p", "initial_positions:=[9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"], "joint H1 at 9 outside [-3.2, 3.2]"),
    (["-p", "initial_positions:=[0.0, 0.0]"], "parameter 'initial_positions' = [0.0, 0.0]: needs 7 values, got 2"),
    (["-p", "watchdog:=-1.0"], "parameter 'watchdog' = -1.0: must be > 0"),
    (["-p", "lockstep_timeout:=0.0"], "parameter 'lockstep_timeout' = 0.0: must be > 0"),
    (["-p", "max_steps:=-3"], "parameter 'max_steps' = -3: must be an integer ≥ 0"),
    (["-p", "disturbance:=wind"], "parameter 'disturbance' = 'wind': must be one of '', 'milling'"),
    (["-p", "paused:=1"], "parameter 'paused' = 1: must be true or false"),
])
def test_bad_parameters_are_one_clear_line_and_exit_2(launch, args, message, tmp_path):
    plant = launch("hydro_sim", "plant_node", *args)
    assert plant.wait_exit(30) == 2
    log = plant.log()
    assert message in log and "Traceback" not in log


def test_bad_hydraulics_key_is_named(launch, tmp_path):
    desc = yaml.safe_load((robots_directory() / "hydroid_bench.yaml").read_text())
    del desc["hydraulics"]["actuators"]["cylinder"]["stroke"]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(desc))
    plant = launch("hydro_sim", "plant_node", "-p", f"robot:={path}")
    assert plant.wait_exit(30) == 2
    assert f"{path}: hydraulics.actuators.cylinder: missing key 'stroke'" in plant.log()


def set_paused(node, executor, value: bool) -> None:
    """``ros2 param set /plant paused VALUE`` from the test process."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(node, "/plant")
    assert client.wait_for_services(timeout_sec=30)
    future = client.set_parameters([Parameter("paused", value=value)])
    assert spin_until(executor, future.done, 30)
    assert future.result().results[0].successful


@pytest.mark.slow
def test_paused_lockstep_plant_holds_and_goes_on_where_it_stopped(launch, ros, tmp_path):
    """Started paused, the lockstep plant publishes nothing (while a controller waits); resumed it
    starts at step 0. Paused again for longer than lockstep_timeout it takes no step (and no
    neutral-valve timeout), and resumed it goes on from the step it held: every step once, in order."""
    node, executor = ros
    rec = Recorder(node)
    plant = launch("hydro_sim", "plant_node", "-p", f"robot:={bench_yaml(tmp_path)}", "-p", "paused:=true",
                   "-p", "lockstep_timeout:=0.5")
    ctrl = launch.script(PUBLISHER, "--volts", "6.0")
    plant.wait_for_output(lambda text: "paused at step 0" in text, 30, "the paused line")
    spin_until(executor, lambda: rec.states, 2.0)
    assert rec.states == {}, "a paused plant published states"
    set_paused(node, executor, False)
    assert spin_until(executor, lambda: len(rec.states) > 200, 30), plant.log() + ctrl.log()
    set_paused(node, executor, True)
    holds = lambda text: re.findall(r"paused at step (\d+): set paused false", text)   # noqa: E731
    held = int(holds(plant.wait_for_output(lambda text: len(holds(text)) == 2, 60, "the second hold"))[1])
    spin_until(executor, lambda: False, 0.3)                 # the states before the pause arrive
    assert max(rec.states) == held
    spin_until(executor, lambda: max(rec.states) > held, 1.5)
    assert max(rec.states) == held, "a paused plant stepped"
    set_paused(node, executor, False)
    assert spin_until(executor, lambda: max(rec.states) > held + 200, 30), plant.log()
    assert sorted(rec.states)[:held + 201] == list(range(held + 201))
    assert rec.states[held + 1]["time"] == pytest.approx((held + 1) * 1e-3)
    log = plant.log()
    assert "neutral valves" not in log and f"resumed at step {held}" in log


def test_paused_realtime_plant_starts_when_resumed(launch, ros):
    node, executor = ros
    rec = Recorder(node)
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime",
                   "-p", "rate:=200.0", "-p", "paused:=true")
    plant.wait_for_output(lambda text: "paused at step 0" in text, 30, "the paused line")
    spin_until(executor, lambda: rec.states, 1.5)
    assert rec.states == {}
    set_paused(node, executor, False)
    assert spin_until(executor, lambda: len(rec.states) > 20, 30), plant.log()
    assert min(rec.states) <= 2                         # the run starts at the resume, not before
    plant.stop()


LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_robot_description_reaches_a_late_subscriber(launch, ros):
    """robot_description is latched (transient local): a subscriber created after the plant published
    it still receives the URDF file's exact text, once."""
    node, executor = ros
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5")
    plant.wait_for_output(lambda text: "RK4 sub-steps" in text, 30, "the start line")
    received = []
    node.create_subscription(String, "robot_description", lambda msg: received.append(msg.data), LATCHED)
    assert spin_until(executor, lambda: received, 30), plant.log()
    spin_until(executor, lambda: len(received) > 1, 0.5)
    assert received == [(robots_directory() / "pbvs_arm5.urdf").read_text()]
    assert "<visual>" in received[0]
    plant.stop()


def test_no_robot_description_without_a_urdf(launch, ros):
    node, executor = ros
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=platform3")
    plant.wait_for_output(lambda text: "no URDF, robot_description not published" in text, 30, "the no-URDF line")
    received = []
    node.create_subscription(String, "robot_description", lambda msg: received.append(msg.data), LATCHED)
    spin_until(executor, lambda: received, 2.0)
    assert received == [] and node.count_publishers("robot_description") == 0
    plant.stop()
