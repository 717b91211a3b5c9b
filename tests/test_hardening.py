"""Issue 13 (hardening), one test per numbered point: bad input → the stated outcome."""
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from hydro_common.layout import HYDRAULICS

from conftest import spin_until

pytestmark = pytest.mark.timeout(300)
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def nan_command(n, step=0, t=0.0):
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="actuator", size=n, stride=n)]
    msg.layout.data_offset = 2
    msg.data = [float(step), float(t)] + [float("nan")] * n
    return msg


def diagnostics(node, executor, name, seconds=5.0):
    """The key → value map of the newest /diagnostics status of node ``name``."""
    got = []
    sub = node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: got.append(m), 10)
    spin_until(executor, lambda: any(s.name.endswith(name) for m in got for s in m.status), seconds)
    node.destroy_subscription(sub)
    for msg in reversed(got):
        for status in msg.status:
            if status.name.endswith(name):
                return {kv.key: kv.value for kv in status.values}, status
    return {}, None


@pytest.mark.dds
def test_a_flood_of_bad_commands_cannot_drown_the_log(launch, ros):
    """13.5: NaN commands as fast as this process can send them (≈ 30 kHz here) for 3 s against a
    realtime plant: the valves stay neutral, the log gets about one line per second (not one per
    message), and /diagnostics counts the rejections: the realtime plant decodes the newest command
    before each step (about 3 000 rejected here) and counts the older ones as superseded; what
    arrives beyond its reader's depth of 10 per step DDS sheds."""
    node, executor = ros
    states = {}
    node.create_subscription(Float64MultiArray, "hydraulics/state",
                             lambda m: states.__setitem__(*HYDRAULICS.read(m)[0][:1], HYDRAULICS.read(m)[1]), QOS)
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime")
    pub = node.create_publisher(Float64MultiArray, "valve_command", QOS)
    assert spin_until(executor, lambda: len(states) > 5 and pub.get_subscription_count() > 0, 30), plant.log()
    before = len(plant.log().splitlines())
    # at least 3 s and at least 5000 messages, however slow this machine is (the hang guard: 120 s)
    msg, sent, start = nan_command(5), 0, time.monotonic()
    while (sent < 5000 or time.monotonic() < start + 3.0) and time.monotonic() < start + 120.0:
        pub.publish(msg)
        sent += 1
        if sent % 200 == 0:
            executor.spin_once(timeout_sec=0)
    flood = time.monotonic() - start
    values, status = diagnostics(node, executor, "plant")
    lines = [line for line in plant.log().splitlines()[before:] if "rejected" in line]
    assert sent >= 5000, sent
    assert 1 <= len(lines) <= flood + 5, (flood, lines)     # ≈ one per second of flood
    assert "in the last" in lines[-1]                       # the line carries the count
    rejected = int(values.get("valve_command rejected, valves to neutral", 0))
    superseded = int(values.get("valve_command superseded", 0))
    assert 100 <= rejected <= sent, (rejected, sent)
    assert superseded > 0 and rejected + superseded <= sent, (rejected, superseded, sent)
    spool = HYDRAULICS.rows_by_name(states[max(states)])["spool"]
    assert np.all(np.abs(spool) < 1e-6)
    assert plant.proc.poll() is None


@pytest.mark.dds
@pytest.mark.slow
def test_parameters_answer_ros2_param_and_refuse_what_cannot_change(launch, ros):
    """13.4, through the parameter services `ros2 param` uses (`hydro param`): every parameter of the
    plant, the trajectory and the controller node has a value (dump lists initial_positions and
    target); a start-only parameter is read-only (a set is refused with the reason and changes
    nothing); watchdog / lockstep_timeout / max_input_age / gains apply at once when valid and are
    refused with the reason otherwise."""
    from conftest import PREFIX
    hydro = str(PREFIX / "bin" / "hydro")
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime")
    traj = launch("hydro_control", "trajectory_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime")
    ctrl = launch("hydro_control", "controller_node", "-p", "robot:=pbvs_arm5", "-p", "controller:=backstepping",
                  "-p", "mode:=realtime")
    for proc in (plant, traj, ctrl):
        proc.wait_for_output(lambda text: "[INFO]" in text, 60, "start")

    def run(*args, code=0):
        proc = launch.command(hydro, "param", *args, "--timeout", "20")
        assert proc.wait_exit(60) == code, proc.log()
        return proc.log()

    import yaml
    dump = yaml.safe_load(run("dump", "/plant"))["/plant"]["ros__parameters"]
    assert dump["initial_positions"] == [0.0] * 5 and dump["robot"] == "pbvs_arm5" and dump["watchdog"] == 0.05
    assert {"rate", "mode", "max_steps", "lockstep_timeout", "disturbance"} <= set(dump)
    assert yaml.safe_load(run("dump", "/trajectory"))["/trajectory"]["ros__parameters"]["target"] == []
    assert "gains.k1" in run("list", "/controller")
    assert "read-only parameter: rate" in run("set", "/plant", "rate", "500.0", code=1)
    assert "double value is: 1000.0" in run("get", "/plant", "rate")
    assert "must be > 0" in run("set", "/plant", "watchdog", "-1.0", code=1)
    run("set", "/plant", "watchdog", "0.2")
    assert "double value is: 0.2" in run("get", "/plant", "watchdog")
    plant.wait_for_output(lambda text: "watchdog set to 0.2" in text, 10, "applied")
    assert "must be > 0" in run("set", "/controller", "max_input_age", "0", code=1)
    run("set", "/controller", "max_input_age", "0.1")
    assert "read-only parameter: controller" in run("set", "/controller", "controller", "pid_position", code=1)
    assert "k1" in run("set", "/controller", "gains.k1", "-5.0", code=1)         # a bad gain: its reason
    for proc in (plant, traj, ctrl):
        assert proc.proc.poll() is None


@pytest.mark.dds
def test_future_stamps_are_refused_and_headers_are_exact(launch, ros):
    """13.6: in realtime a command stamped from the future (t = 1e9) is rejected with the reason and
    the valves go to neutral, even while such commands keep arriving (they would defeat the
    sim-time half of the watchdog); the joint_states header of step k is exactly k·1 ms.

    The valid commands carry the plant's time as last received (a fixed t = 0 was older than the
    watchdog once the plant had run 0.5 s before the test's publisher matched: stale, neutral, a
    failure that depended on how fast the machine was); each outcome must show within 2 s of the
    plant's own (simulated) time."""
    from sensor_msgs.msg import JointState
    node, executor = ros
    states, stamps = {}, {}

    def on_state(m):
        (step, t), values = HYDRAULICS.read(m)
        states[step] = (t, HYDRAULICS.rows_by_name(values))

    def on_js(m):
        stamps[len(stamps)] = (m.header.stamp.sec, m.header.stamp.nanosec)

    node.create_subscription(Float64MultiArray, "hydraulics/state", on_state, QOS)
    node.create_subscription(JointState, "joint_states", on_js, QOS)
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime", "-p", "watchdog:=0.5")
    pub = node.create_publisher(Float64MultiArray, "valve_command", QOS)
    assert spin_until(executor, lambda: len(states) > 5 and pub.get_subscription_count() > 0, 120), plant.log()

    def command(future):
        step = max(states)
        msg = nan_command(5, step, states[step][0] + (1e9 if future else 0.0))
        msg.data = list(msg.data[:2]) + [5.0] * 5
        return msg

    def spool():
        return states[max(states)][1]["spool"]

    def within_plant_steps(predicate, steps=2000, what=""):
        """Spin (publishing) until predicate() holds; fail once the plant has run `steps` more steps
        (its simulated time) without it. The wall-clock bound is a hang guard only."""
        first, hang_guard = max(states), time.monotonic() + 120
        while not predicate():
            assert max(states) - first < steps, f"not within {steps} plant steps: {what}\n{plant.log()}"
            assert time.monotonic() < hang_guard, f"hang guard: {what}\n{plant.log()}"
            executor.spin_once(timeout_sec=0.01)

    # a valid one opens the valves
    within_plant_steps(lambda: pub.publish(command(False)) or np.all(spool() > 0.3), what="valves open")
    # from the future, repeatedly: refused, neutral
    within_plant_steps(lambda: pub.publish(command(True)) or np.all(np.abs(spool()) < 0.05), what="neutral")
    assert "is from the future" in plant.log()
    # every header is k ms exactly (the subscription saw the steps from some k0 on, in order)
    seen = sorted(stamps.values())
    ns = np.array([s * 1_000_000_000 + n for s, n in seen])
    assert np.all(ns % 1_000_000 == 0), ns[ns % 1_000_000 != 0][:5]


# -- 13.7 realtime deadlines ------------------------------------------------------------------------
def test_deadline_schedule_catches_up_and_bounds_the_backlog():
    """13.7 (the realtime plant's scheduler, hydro_sim.schedule, on a fake clock): on-time steps keep
    sim time = wall time; after a 10 ms stall the 10 late steps are taken back to back and the drift
    returns to < one period; a 200 ms stall keeps at most 50 steps of backlog, skips the rest and
    reports them (the drift then equals the skipped time), and counts the overruns."""
    from hydro_sim.schedule import DeadlineSchedule
    T = 1e-3
    s = DeadlineSchedule(T, 0.0, max_catchup=50)
    assert s.take(0.5 * T) is None
    for k in range(1, 101):                                  # on time, 20 µs late each
        assert s.take(k * T + 2e-5) == pytest.approx(k * T)
    assert s.k == 100 and s.overruns == 0 and abs(s.drift(100 * T + 2e-5)) < T
    now = 110 * T + 1e-5                                     # a 10 ms stall
    taken = 0
    while s.take(now) is not None:                           # back to back at the same instant
        taken += 1
    assert taken == 10 and s.skipped == 0 and s.overruns == 9
    assert abs(s.drift(now)) < T
    now = 310 * T + 1e-5                                     # a 200 ms stall
    taken = 0
    while s.take(now) is not None:
        taken += 1
    assert taken == 50 and s.skipped == 150
    assert s.drift(now) == pytest.approx(150 * T, abs=T)     # the skipped time is the lag
    assert s.take(now + 0.5 * T) is None and s.take(now + T) is not None   # on schedule again


def test_deadline_schedule_restarts_after_a_pause_without_catching_up():
    """A paused realtime plant (hydro_sim.schedule.restart at the resume): the paused time is neither
    caught up nor skipped nor counted as lateness or drift; earlier skipped steps stay the lag."""
    from hydro_sim.schedule import DeadlineSchedule
    T = 1e-3
    s = DeadlineSchedule(T, 0.0, max_catchup=50)
    for k in range(1, 11):
        s.take(k * T)
    while s.take(0.2) is not None:                           # a 190 ms stall: 140 steps skipped
        pass
    lag = s.drift(0.2)
    assert s.skipped == 140 and lag == pytest.approx(140 * T, abs=T)
    s.restart(5.0)                                           # resumed 4.8 s later
    assert s.take(5.0 + 0.5 * T) is None                     # nothing due at once: no catch-up burst
    assert s.take(5.0 + T) == pytest.approx(5.0 + T)         # the next step one period after the resume
    assert s.skipped == 140 and s.drift(5.0 + T) == pytest.approx(lag, abs=T)
    overruns = s.overruns
    for k in range(2, 100):
        assert s.take(5.0 + k * T + 1e-5) == pytest.approx(5.0 + k * T)
    assert s.overruns == overruns


@pytest.mark.dds
def test_realtime_plant_reports_its_schedule(launch):
    """The realtime plant with max_steps logs its rate line (deadline lateness, drift, overruns);
    the figures are `make bench`'s job — here only that they are there and sane."""
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime", "-p", "max_steps:=2000")
    assert plant.wait_exit(60) == 0
    log = plant.log()
    assert "realtime rate: 1800 steps" in log and "start after the deadline median" in log, log
    assert "skipped" in log and "Traceback" not in log


# -- 13.8 shutdown --------------------------------------------------------------------------------
@pytest.mark.dds
@pytest.mark.slow
@pytest.mark.parametrize("package, executable, args", [
    ("hydro_sim", "plant_node", ("-p", "robot:=pbvs_arm5", "-p", "mode:=realtime")),
    ("hydro_control", "trajectory_node", ("-p", "robot:=pbvs_arm5", "-p", "mode:=realtime")),
])
def test_sigint_while_publishing_is_a_clean_exit_every_time(launch, package, executable, args):
    """13.8: SIGINT at arbitrary moments of a 1 kHz publishing loop, 8 times: exit 0 each time, no
    traceback, no RCLError."""
    import random
    import signal
    rng = random.Random(13)
    for i in range(8):
        proc = launch(package, executable, *args)
        proc.wait_for_output(lambda text: "[INFO]" in text, 60, "start")
        time.sleep(0.2 + rng.random() * 0.3)
        proc.proc.send_signal(signal.SIGINT)
        code = proc.wait_exit(20)
        log = proc.log()
        assert code == 0 and "Traceback" not in log and "RCLError" not in log, (i, code, log[-2000:])


# -- 13.2 joint limits ------------------------------------------------------------------------------
@pytest.mark.parametrize("robot, seconds", [("hdhsm7", 12.0), ("pbvs_arm5", 4.0)])
def test_every_joint_stays_inside_its_limits_at_full_opening(robot, seconds):
    """13.2: every valve held fully open, each direction: at every step every joint is inside its
    YAML limits (rigid stops: give 0 at step ends, asserted to 1e-12 rad), and the motor-driven joints
    that ran away before (hdhsm7 H1 to 12.1 rad, H4 9.6, H6 13.0, H7 14.6) end on their limits; the
    stop pushes (joint_contact_force), the state stays finite."""
    from hydro_sim.actuator import MOTOR
    from hydro_sim.plant import load_plant
    plant = load_plant(robot)
    lo, hi = plant.robot.model.lowerPositionLimit.copy(), plant.robot.model.upperPositionLimit.copy()
    n = plant.n_mech
    motors = [plant.robot.joint_names.index(a.joint) for a, p in zip(plant.robot.actuators, plant.hyd.params)
              if p.kind == MOTOR]
    for sign in (1.0, -1.0):
        plant.reset(np.zeros(n))
        pushed = np.zeros(n)
        for _ in range(int(seconds / plant.dt)):
            plant.step(sign * plant.hyd.input_range)
            q = plant.y[:n]
            assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12), (sign, q - np.clip(q, lo, hi))
            pushed = np.maximum(pushed, -sign * plant.joint_contact_force)
        assert np.all(np.isfinite(plant.y))
        end = hi if sign > 0 else lo
        assert np.allclose(plant.y[:n][motors], end[motors], atol=1e-9), (sign, plant.y[:n][motors], end[motors])
        assert np.all(pushed[motors] > 0)                     # the stops held them, pushing back


def _numbered(i):
    msg = Float64MultiArray()
    msg.data = [float(i)]
    return msg


@pytest.mark.dds
def test_command_readers_hold_a_bounded_number_of_messages(ros):
    """The plant's two command readers (hydro_common.node): the Inbox keeps at most ``maxlen``
    serialized messages (the newest), the PolledSubscription no more than its KEEP_LAST depth, and
    neither decodes more than asked: ``newest_only`` returns the newest and counts the rest."""
    from hydro_common.node import Inbox, PolledSubscription
    node, executor = ros
    inbox = Inbox(node, Float64MultiArray, "numbers", QOS, maxlen=5)
    polled = PolledSubscription(node, Float64MultiArray, "numbers",
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    pub = node.create_publisher(Float64MultiArray, "numbers", QOS)
    assert spin_until(executor, lambda: pub.get_subscription_count() == 2, 60)
    for i in range(30):
        pub.publish(_numbered(i))
    assert spin_until(executor, lambda: len(inbox) == 5 and _last(inbox) == 29, 60)
    messages, skipped = inbox.take()
    assert [m.data[0] for m in messages] == [25.0, 26.0, 27.0, 28.0, 29.0] and skipped == 0
    assert inbox.take() == ([], 0)
    messages, skipped = polled.take(newest_only=True)       # the DDS history: the 10 newest
    assert [m.data[0] for m in messages] == [29.0] and skipped == 9
    assert polled.take() == ([], 0)
    for i in range(3):
        pub.publish(_numbered(100 + i))
    assert spin_until(executor, lambda: len(inbox) == 3, 60)
    messages, _ = polled.take()
    assert [m.data[0] for m in messages] == [100.0, 101.0, 102.0]
    polled.destroy()


def _last(inbox):
    from rclpy.serialization import deserialize_message
    return deserialize_message(inbox._queue[-1], Float64MultiArray).data[0]
