"""The control nodes over DDS as separate processes (each test its own processes and ROS_DOMAIN_ID):
controller_node's gains (file validated at start, ROS parameters at run time), its realtime
stale-input neutral, and trajectory_node's JointTrajectory interface (the published reference is
the JTC interpolation; malformed trajectories are rejected with the reason)."""

import re

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hydro_common.layout import HYDRAULICS, REFERENCE, VALVE_COMMAND
from hydro_common.node import array_message, output_qos
from hydro_common.step_node import read_joints
from hydro_common.steps import Emit
from hydro_control.joint_trajectory import from_message, plant_limits
from hydro_sim.plant import load_plant

from conftest import spin_until

pytestmark = pytest.mark.timeout(180)
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


# -- controller_node: the gains file ----------------------------------------------------------------
@pytest.mark.dds
@pytest.mark.parametrize("gains, key", [
    ("position_kp: 0.4\n  no_such_gain: 1.0\n", "no_such_gain"),
    ("position_kp: -3.0\n", "position_kp"),
])
def test_a_bad_gains_file_exits_2_with_one_line_naming_the_key(launch, tmp_path, gains, key):
    path = tmp_path / "bad.yaml"
    path.write_text("gains:\n  " + gains)
    ctrl = launch("hydro_control", "controller_node", "-p", "robot:=pbvs_arm5", "-p", "controller:=pid_position",
                  "-p", f"gains_file:={path}")
    assert ctrl.wait_exit(60) == 2, ctrl.log()
    log = ctrl.log()
    assert "Traceback" not in log, log
    errors = [line for line in log.splitlines() if "ERROR" in line]
    assert len(errors) == 1 and f"{path}: gains.{key}: " in errors[0] and "cannot start" in errors[0], log


# -- controller_node: gains.<name> at run time -----------------------------------------------------
def call(executor, client, request, timeout=20):
    future = client.call_async(request)
    assert spin_until(executor, future.done, timeout), "no answer from the parameter service"
    return future.result()


@pytest.mark.dds
def test_gain_parameters_apply_a_valid_value_and_refuse_a_bad_one_with_the_reason(launch, ros):
    node, executor = ros
    ctrl = launch("hydro_control", "controller_node", "-p", "robot:=pbvs_arm5", "-p", "controller:=pid_position")
    setter = node.create_client(SetParameters, "/controller/set_parameters")
    getter = node.create_client(GetParameters, "/controller/get_parameters")
    assert spin_until(executor, lambda: setter.service_is_ready() and getter.service_is_ready(), 60), ctrl.log()

    def set_gain(value):
        msg = Parameter("gains.position_kp", Parameter.Type.DOUBLE, value).to_parameter_msg()
        return call(executor, setter, SetParameters.Request(parameters=[msg])).results[0]

    def get_gain():
        return call(executor, getter, GetParameters.Request(names=["gains.position_kp"])).values[0].double_value

    assert get_gain() == 0.4                                        # config/controllers/pid_position.yaml
    ok = set_gain(0.55)
    assert ok.successful, ok.reason
    ctrl.wait_for_output(lambda text: "gains changed" in text and "position_kp" in text, 60, "'gains changed'")
    assert get_gain() == 0.55
    bad = set_gain(-1.0)
    # the schema's message, as a gains file or a mapping gets it (tests/test_gains.py)
    assert not bad.successful and bad.reason == "gains.position_kp: must be within [0, 1000], got -1.0", bad.reason
    assert get_gain() == 0.55                                       # the old value kept
    assert ctrl.proc.poll() is None


# -- controller_node: realtime, no reference -------------------------------------------------------
@pytest.mark.dds
def test_realtime_controller_without_reference_warns_and_commands_neutral(launch, ros):
    node, executor = ros
    commands = []
    node.create_subscription(Float64MultiArray, "valve_command",
                             lambda m: commands.append(VALVE_COMMAND.read(m)), QOS)
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime", "-p", "rate:=200.0")
    ctrl = launch("hydro_control", "controller_node", "-p", "robot:=pbvs_arm5", "-p", "controller:=pid_position",
                  "-p", "mode:=realtime", "-p", "rate:=200.0")
    logs = lambda: plant.log()[-2000:] + ctrl.log()[-2000:]      # noqa: E731
    assert spin_until(executor, lambda: len(commands) >= 50, 60), logs()
    ctrl.wait_for_output(lambda text: "older than max_input_age: valves to neutral" in text, 60,
                         "the stale-input warning", logs)
    volts = np.array([c.values for c in commands])
    assert volts.shape[1] == 5 and np.all(volts == 0.0)
    steps = [c.stamp[0] for c in commands]
    assert steps == sorted(steps) and len(set(steps)) == len(steps)    # one command per plant state


# -- realtime: the trajectory node follows the plant's clock ---------------------------------------
@pytest.mark.dds
@pytest.mark.slow
def test_realtime_trajectory_started_late_follows_the_plant_clock(launch, ros):
    """A realtime loop whose trajectory node starts 2 s after the plant: its references are stamped
    with the plant's steps (the first state s gets s and s + 1, each later state k gets k + 1) and
    start there, so the controller computes (not
    neutral) — with the node's own wall clock they were 2 s stale and the valves stayed neutral."""
    node, executor = ros
    states, refs, commands = {}, [], []
    node.create_subscription(Float64MultiArray, "hydraulics/state",
                             lambda m: states.__setitem__(HYDRAULICS.read(m)[0][0], 1), QOS)
    node.create_subscription(Float64MultiArray, "reference",
                             lambda m: refs.append((REFERENCE.read(m)[0][0], max(states, default=-1),
                                                    REFERENCE.read(m)[1])), output_qos())   # from the first
    node.create_subscription(Float64MultiArray, "valve_command", lambda m: commands.append(VALVE_COMMAND.read(m)), QOS)
    common = ("-p", "robot:=pbvs_arm5", "-p", "mode:=realtime", "-p", "rate:=200.0")
    plant = launch("hydro_sim", "plant_node", *common)
    # max_input_age 0.5 s: on a loaded machine the trajectory node may lag the plant by tens of
    # milliseconds; what the test is about is the 2 s by which its own clock was off
    # the supervisor off: pid_position's seed-bench gains chatter the valves of pbvs_arm5 (W4, G5 at
    # ±10 V, a true saturation trip after 1 s: tests/test_supervisor.py); this test is about the clock
    ctrl = launch("hydro_control", "controller_node", *common, "-p", "controller:=pid_position",
                  "-p", "max_input_age:=0.5", "-p", "supervisor.enabled:=false")
    logs = lambda: plant.log()[-2000:] + ctrl.log()[-2000:]      # noqa: E731
    assert spin_until(executor, lambda: len(commands) >= 400, 60), logs()          # 2 s at 200 Hz
    traj = launch("hydro_control", "trajectory_node", *common, "-p", "trajectory:=sine", "-p", "amplitude:=[0.05]")
    assert spin_until(executor, lambda: len(refs) >= 300, 60), logs() + traj.log()
    first = refs[0][0]
    assert first > 300                                   # it started where the plant was, not at step 0
    steps = np.array([s for s, _, _ in refs])
    assert np.all(np.diff(steps) > 0) and np.mean(np.diff(steps) == 1) > 0.95     # one per plant step
    q0 = refs[0][2][0]
    assert np.allclose(q0, load_plant("pbvs_arm5").outputs().q, atol=2e-3)   # the sine from its start: no jump
    assert f"following the plant from step {first}" in traj.log()
    late = [c for c in commands if c.stamp[0] > first + 100]
    assert len(late) > 100
    assert np.mean([np.any(c.values != 0.0) for c in late]) > 0.9, logs()    # the controller computes


# -- trajectory_node: JointTrajectory --------------------------------------------------------------
def duration(t):
    sec = int(t)
    return Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)))


def joint_trajectory(names, points):
    msg = JointTrajectory(joint_names=list(names))
    for t, q, v in points:
        msg.points.append(JointTrajectoryPoint(positions=list(q), velocities=list(v), time_from_start=duration(t)))
    return msg


class FakePlant:
    """The test node in the plant's place: publishes hydraulics/state stamped k and waits for the
    trajectory node's reference of step k + 1 (lockstep)."""

    def __init__(self, node, executor, dt, n_act):
        self.executor, self.dt, self.n_act = executor, dt, n_act
        self.refs = {}
        self.pub = node.create_publisher(Float64MultiArray, "hydraulics/state", QOS)
        self.pub_jt = node.create_publisher(JointTrajectory, "joint_trajectory", QOS)
        node.create_subscription(Float64MultiArray, "reference", self._on_ref, QOS)
        self.k = 0

    def _on_ref(self, msg):
        (step, t), rows = REFERENCE.read(msg)
        self.refs[step] = (t, rows)

    def run_to(self, k_end, log, hang_guard=60.0):
        """Step to k_end, re-sending the state every 0.5 s while it waits, as the plant does (a state
        published before the trajectory node's reader matched is not lost for ever)."""
        while self.k < k_end:
            for _ in range(int(hang_guard / 0.5)):
                self.pub.publish(array_message(HYDRAULICS, np.zeros((5, self.n_act)), stamp=(self.k, self.k * self.dt)))
                if spin_until(self.executor, lambda: self.k + 1 in self.refs, 0.5):
                    break
            assert self.k + 1 in self.refs, log()
            self.k += 1


@pytest.mark.dds
def test_trajectory_node_follows_a_joint_trajectory_and_rejects_malformed_ones(launch, ros):
    node, executor = ros
    dt, robot = 1e-3, "hdhsm7"
    plant = load_plant(robot, dt=dt)
    names = list(plant.joint_names)
    fake = FakePlant(node, executor, dt, len(plant.hyd.specs))
    traj = launch("hydro_control", "trajectory_node", "-p", f"robot:={robot}", "-p", "trajectory:=hold")
    fake.run_to(20, traj.log)                                                  # references of steps ≤ 20 sent
    assert np.array_equal(fake.refs[0][1][0], plant.y[:plant.n_mech])          # hold: the start pose

    # joints in another order, a subset; velocities given → cubic Hermite segments after a lead-in
    points = [(0.05, [0.2, -0.1], [0.5, 0.0]), (0.12, [0.3, 0.1], [0.0, 0.2]), (0.2, [0.25, 0.0], [0.0, 0.0])]
    good = joint_trajectory(["H3", "H1"], points)
    fake.pub_jt.publish(good)
    traj.wait_for_output(lambda text: "joint_trajectory accepted" in text, 60, "the accepted trajectory")
    assert "from step 21" in traj.log()
    hold = np.zeros((4, len(names)))
    hold[0] = plant.y[:plant.n_mech]
    expected = from_message(good, names, 21 * dt, hold, plant_limits(plant))

    # malformed ones while it runs: each rejected with the reason, the reference goes on unchanged
    bad = [(joint_trajectory(["H3", "nope"], [(0.1, [0.0, 0.0], [])]), "unknown joint(s) ['nope']"),
           (joint_trajectory(["H2"], [(0.1, [0.0], []), (0.1, [0.1], [])]), "time_from_start not strictly increasing"),
           (joint_trajectory(["H2"], [(0.1, [float("nan")], [])]), "point 0: positions not finite"),
           (joint_trajectory(["H2", "H4"], [(0.1, [0.0], [])]), "point 0: 1 positions for 2 joint names"),
           (joint_trajectory(["H2"], [(0.1, [2.0], [])]), "beyond the joint limits: joint H2 at 2 outside")]
    fake.run_to(60, traj.log)
    for msg, reason in bad:
        fake.pub_jt.publish(msg)
        traj.wait_for_output(lambda text, r=reason: f"joint_trajectory rejected: {r}" in text, 60, repr(reason))
    fake.run_to(300, traj.log)
    for k in range(21, 301):
        t, rows = fake.refs[k]
        assert t == pytest.approx(k * dt, abs=1e-12)
        assert np.allclose(rows, expected(k * dt), rtol=0, atol=1e-12), k
    for k in range(0, 21):
        assert np.array_equal(fake.refs[k][1], hold), k                     # before: the old reference
    i1, i3 = names.index("H1"), names.index("H3")
    for t_point, q, v in points:                                              # through the points
        k = int(round((0.021 + t_point) / dt))
        assert fake.refs[k][1][0, [i3, i1]] == pytest.approx(q, abs=1e-12)
        assert fake.refs[k][1][1, [i3, i1]] == pytest.approx(v, abs=1e-12)
    others = [j for j in range(len(names)) if j not in (i1, i3)]
    assert all(np.array_equal(fake.refs[k][1][0, others], hold[0, others]) for k in range(300))
    assert np.array_equal(fake.refs[300][1][1:], np.zeros((3, len(names))))   # after the end: at rest
    assert traj.log().count("joint_trajectory accepted") == 1


def test_combined_controllers_read_every_default_gains_file():
    """'computed_force+mccpm' through the registry (the controller node's path, the experiments')
    has the gains of computed_force.yaml and mccpm.yaml as the two files say them, k1 and k2
    calibrated on the model — not the placeholder k1 of the class."""
    import yaml
    from hydro_common.paths import config_directory
    from hydro_control import registry
    from hydro_control.calibration import calibrate
    from hydro_sim.model import load_model
    model = load_model("platform3")
    a = registry.make_controller("computed_force+mccpm", model).gains
    folder = config_directory("hydro_control") / "controllers"
    files = {**yaml.safe_load((folder / "computed_force.yaml").read_text())["gains"],
             **yaml.safe_load((folder / "mccpm.yaml").read_text())["gains"]}
    assert files["k1"] == files["k2"] == "calibrate" and {"Kv", "Kiv", "Kp"} <= set(files)
    cal = calibrate(model)
    expected = {k: (cal[k] if v == "calibrate" else v) for k, v in files.items()}
    assert set(expected) <= set(a)
    assert all(np.array_equal(a[k], expected[k]) for k in expected), {k: (a[k], expected[k]) for k in expected}
    assert not np.array_equal(a["k1"], 50.0)                        # calibrated, not the class's placeholder


@pytest.mark.dds
def test_trajectory_node_answers_each_state_with_the_next_reference_and_fills_what_is_still_needed(ros):
    """Lockstep (docs/topics.md) through the node's step host: the first state 0 gets the references
    of steps 0 and 1; a node whose reader matched late sees state 0, then 7 (states 1–6 went out
    before the plant's writer saw its reader): it publishes 7 and 8 — the references the plant still
    needs (those of steps it has passed are skipped, counted) — and a repeated state re-sends k and
    k + 1 (a reference k a late reader missed would hold the loop)."""
    from hydro_common.node import array_message
    from hydro_control.trajectory_node import TrajectoryNode
    from rclpy.parameter import Parameter
    node, _ = ros
    traj = TrajectoryNode(context=node.context, parameter_overrides=[Parameter("robot", value="pbvs_arm5")])
    assert traj.start()
    sent = []
    traj.host.publish = lambda emit: sent.append(emit.step)
    state = lambda k: array_message(HYDRAULICS, np.zeros((5, 5)), stamp=(k, k * 1e-3))   # noqa: E731
    on_state = traj.host.callbacks["hydraulics/state"]
    on_state(state(0))
    assert sent == [0, 1]
    on_state(state(7))
    assert sent[2:] == [7, 8] and traj.core.counts["skipped"] == 5
    on_state(state(7))                     # the plant re-publishing the state it waits on
    assert sent[4:] == [7, 8]
    traj.destroy_node()


@pytest.mark.dds
def test_lockstep_controller_answers_a_repeated_state_with_the_same_command(ros):
    """The plant re-sends state k while it waits for command k: the controller sends command k
    again — the same message, not a second update of its integrators — so a command the plant's
    reader missed cannot hold the loop for ever; a new state is computed as before."""
    from hydro_common.layout import REFERENCE
    from hydro_common.node import array_message
    from hydro_control.controller_node import ControllerNode
    from rclpy.parameter import Parameter
    node, _ = ros
    ctrl = ControllerNode(context=node.context, parameter_overrides=[
        Parameter("robot", value="pbvs_arm5"), Parameter("controller", value="pid_position")])
    assert ctrl.start()
    sent = []

    class Probe:
        def publish(self, msg):
            sent.append(VALVE_COMMAND.read(msg))
    ctrl.pub = Probe()
    model = load_plant("pbvs_arm5")
    out = model.outputs()
    rows = np.vstack([out.p_a, out.p_b, out.spool, out.length, out.velocity])
    ref = np.vstack([out.q + 0.01, np.zeros(5), np.zeros(5)])
    from sensor_msgs.msg import JointState
    ctrl.core.report = None
    offer = lambda topic, msg, size: ctrl.core.offer(topic, *ctrl._stamped(HYDRAULICS if topic == "hydraulics/state"  # noqa: E731
                                                                         else REFERENCE, msg, size))
    send = lambda emits: [ctrl._publish(e) for e in emits]                                           # noqa: E731
    from sensor_msgs.msg import JointState
    for k in (0, 1):
        send(offer("reference", array_message(REFERENCE, ref, stamp=(k, k * 1e-3)), 5))
        js = JointState(position=out.q.tolist(), velocity=[0.0] * 5)
        js.header.stamp.nanosec = k * 1_000_000
        if "joint_states" in ctrl.core._by_name:
            send(ctrl.core.offer("joint_states", *read_joints(js, ctrl.names, ctrl.rate, True)))
    send(offer("hydraulics/state", array_message(HYDRAULICS, rows, stamp=(0, 0.0)), 5))
    assert [c.stamp[0] for c in sent] == [0] and np.any(sent[0].values != 0.0)
    updates = []
    update = ctrl.controller.update
    ctrl.controller.update = lambda *a: updates.append(1) or update(*a)
    send(offer("hydraulics/state", array_message(HYDRAULICS, rows, stamp=(0, 0.0)), 5))          # repeated
    assert [c.stamp[0] for c in sent] == [0, 0] and np.array_equal(sent[1].values, sent[0].values)
    assert updates == []                                                     # not computed again
    send(offer("hydraulics/state", array_message(HYDRAULICS, rows, stamp=(1, 1e-3)), 5))
    assert [c.stamp[0] for c in sent] == [0, 0, 1] and updates == [1]
    ctrl.destroy_node()


@pytest.mark.dds
def test_trajectory_node_holds_the_last_reachable_pose_when_its_source_leaves_the_limits(ros):
    """platform3's T2 (z = 0.6 + 0.01·t) leaves the workspace after ~25 s: the node then holds the
    last pose whose legs (hydro_dynamics.parallel, computed here independently) are in range, at
    rest, once logged — never a reference the feedforward and the plant would refuse — until a new
    joint_trajectory is accepted; a source that starts outside the limits is refused at start."""
    from hydro_control.trajectories import make_reference
    from hydro_control.trajectory_node import TrajectoryNode
    node, _ = ros
    rate = 100.0
    traj = TrajectoryNode(context=node.context, parameter_overrides=[
        Parameter("robot", value="platform3"), Parameter("trajectory", value="T2"), Parameter("rate", value=rate)])
    assert traj.start()
    sent = {}

    class Probe:
        def publish(self, msg):
            (step, t), rows = REFERENCE.read(msg)
            sent[step] = rows
    traj.out.pub = Probe()
    traj.publish = lambda k: traj.out.publish(Emit(k, k * traj.dt, traj.rows(k)))     # noqa: E731
    plant = load_plant("platform3")
    source = make_reference(plant, "T2")
    platform = plant.platform
    legs = lambda pose: platform.leg_lengths(pose, check=False)                   # noqa: E731
    inside = lambda pose: bool(np.all((legs(pose) >= platform.min_length) & (legs(pose) <= platform.max_length)))  # noqa: E731
    exit_step = next(k for k in range(10000) if not inside(source(k * (1.0 / rate))[0]))
    assert 20 * rate < exit_step < 40 * rate                                     # T2 does leave (about 25 s)
    for k in range(exit_step + 300):
        traj.publish(k)
    for k in range(exit_step):
        assert np.array_equal(sent[k], source(k * (1.0 / rate))), k                 # followed exactly until then
    for k in range(exit_step, exit_step + 300):
        assert np.array_equal(sent[k][0], sent[exit_step - 1][0]) and not np.any(sent[k][1:]), k
        assert inside(sent[k][0])
    assert traj.health.totals == {"reference held at the limits": 1}
    # a new joint_trajectory, back down to z = 0.6 m in 2 s, is accepted and ends the hold
    k0 = exit_step + 300
    msg = JointTrajectory(joint_names=list(plant.joint_names), points=[
        JointTrajectoryPoint(positions=[0.6, 0.0, 0.0], velocities=[0.0] * 3,
                             time_from_start=Duration(sec=2, nanosec=0))])
    traj.action.on_joint_trajectory(msg)
    assert traj.source.held_at is None
    for k in range(k0, k0 + 201):
        traj.publish(k)
    assert sent[k0 + 200][0] == pytest.approx([0.6, 0.0, 0.0], abs=1e-9)
    assert sent[k0 + 100][0][0] < sent[k0][0][0]
    traj.destroy_node()
    refused = TrajectoryNode(context=node.context, parameter_overrides=[
        Parameter("robot", value="platform3"), Parameter("trajectory", value="step"),
        Parameter("target", value=[0.95, 0.0, 0.0])])
    assert not refused.start()               # configure fails: the node stays unconfigured
    assert re.search(r"trajectory step starts outside platform3's limits: pose .* needs leg", refused.last_error)
    refused.destroy_node()


@pytest.mark.dds
@pytest.mark.slow
def test_start_time_gain_parameters_apply_and_a_bad_one_stops_the_node_with_its_name(launch, ros):
    """-p gains.<name>:=… at start is the gain the controller uses (issue 21: it was ignored), checked
    as a run-time set is; a run-time set of a non-number is refused with the reason (issue 22: it
    killed the node)."""
    node, executor = ros
    ctrl = launch("hydro_control", "controller_node", "-p", "robot:=pbvs_arm5", "-p", "controller:=pid_position",
                  "-p", "gains.position_kp:=0.7")
    ctrl.wait_for_output(lambda text: "gains from the parameters" in text and "0.7" in text, 60, "the override")
    setter = node.create_client(SetParameters, "/controller/set_parameters")
    assert spin_until(executor, setter.service_is_ready, 60), ctrl.log()
    for bad in (Parameter("gains.position_kp", Parameter.Type.STRING, "abc"),
                Parameter("gains.position_kp", Parameter.Type.BOOL, True)):
        result = call(executor, setter, SetParameters.Request(parameters=[bad.to_parameter_msg()])).results[0]
        assert not result.successful and "position_kp" in result.reason, result.reason
    assert ctrl.proc.poll() is None
    worse = launch("hydro_control", "controller_node", "-p", "robot:=pbvs_arm5", "-p", "controller:=pid_position",
                   "-p", "gains.position_kp:=-5.0")
    assert worse.wait_exit(60) == 2, worse.log()
    assert "gains.position_kp: must be within [0, 1000], got -5.0" in worse.log() and "Traceback" not in worse.log()
    typo = launch("hydro_control", "controller_node", "-p", "robot:=pbvs_arm5", "-p", "controller:=pid_position",
                  "-p", "gains.position_KP:=1.0", "-p", "no_such_thing:=1")
    assert typo.wait_exit(60) == 2, typo.log()          # a gain it does not have: not run silently with the default
    assert ("parameter 'gains.position_KP' given, but this node has no such parameter (did you mean 'gains.position_kp'?)"
            in typo.log()), typo.log()
