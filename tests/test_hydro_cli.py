"""`hydro` command line: run, topic echo/list/pub, bag record/info/play checked with independent
readers (rosbags AnyReader, the mcap library), launch (duration, dying node, no orphans), the
launch files and scenarios."""
import ast
from importlib import metadata
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from conftest import PREFIX, REPO, spin_until

pytestmark = pytest.mark.timeout(240)
HYDRO = str(PREFIX / "bin" / "hydro")
QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def env_for(domain_id):
    return dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")




def stamp(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_run_resolves_executables_through_the_ament_index():
    out = subprocess.run([HYDRO, "run", "hydro_studies", "hydro-study", "--help"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0 and "hdhsm" in out.stdout
    out = subprocess.run([HYDRO, "run", "hydro_sim", "nope"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and "no executable 'nope' in package 'hydro_sim' (found: camera_node, plant_node)" in out.stderr


@pytest.mark.dds
@pytest.mark.slow
def test_record_info_play_echo(launch, ros, domain_id, tmp_path):
    node, executor = ros
    received = {}
    node.create_subscription(JointState, "joint_states", lambda m: received.setdefault(stamp(m), m), QOS)
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime", "-p", "rate:=200.0")
    assert spin_until(executor, lambda: len(received) > 5, 30), plant.log()

    # echo --once prints YAML that parses back to the published message
    echo = subprocess.run([HYDRO, "topic", "echo", "joint_states", "--once"], capture_output=True, text=True,
                          timeout=60, env=env_for(domain_id))
    assert echo.returncode == 0, echo.stderr
    assert echo.stdout.rstrip().endswith("---")
    data = yaml.safe_load(echo.stdout.rstrip()[:-3])
    t = data["header"]["stamp"]["sec"] * 1_000_000_000 + data["header"]["stamp"]["nanosec"]
    assert spin_until(executor, lambda: t in received, 10), f"echoed stamp {t} never reached this subscriber"
    published = received[t]
    assert data["name"] == list(published.name)
    assert data["position"] == list(published.position) and data["effort"] == list(published.effort)
    assert set(data) == {"header", "name", "position", "velocity", "effort"}
    field = subprocess.run([HYDRO, "topic", "echo", "joint_states", "--once", "--field", "name.1"],
                           capture_output=True, text=True, timeout=60, env=env_for(domain_id))
    assert yaml.safe_load(field.stdout.split("---")[0]) == "big_arm"
    # `topic list` reports what discovery found within its --wait window (as ros2 topic list does):
    # asked again until the plant's topics are there (a loaded machine discovers slowly; 60 s hang guard)
    for _ in range(12):
        listing = subprocess.run([HYDRO, "topic", "list", "-t", "--wait", "5"], capture_output=True, text=True,
                                 timeout=60, env=env_for(domain_id))
        if "/joint_states" in listing.stdout:
            break
    assert "/joint_states [sensor_msgs/msg/JointState]" in listing.stdout

    # record while 300 joint_states (~1.5 s at 200 Hz) reach this process after both topics matched
    bag = tmp_path / "bag"
    rec = launch.command(HYDRO, "bag", "record", "-o", bag, "joint_states", "hydraulics/state")
    rec.wait_for_output(lambda log: "matched /joint_states" in log and "matched /hydraulics/state" in log, 30,
                        "'matched' for both topics", extra=plant.log)
    # a fresh subscription counts only what is published from now on (`received` has a backlog)
    window = []
    fresh = node.create_subscription(JointState, "joint_states", lambda m: window.append(stamp(m)), QOS)
    assert spin_until(executor, lambda: len(window) >= 300, 60), plant.log() + rec.log()
    node.destroy_subscription(fresh)
    window = len(window)
    assert rec.stop(timeout=30) == 0, rec.log()
    plant.stop()
    assert (bag / "metadata.yaml").is_file()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap"

    # independent reader 1: rosbags AnyReader
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {"/joint_states": "sensor_msgs/msg/JointState",
                         "/hydraulics/state": "std_msgs/msg/Float64MultiArray"}
        times, decoded = [], []
        for conn, t_ns, raw in reader.messages():
            times.append(t_ns)
            if conn.topic == "/joint_states":
                decoded.append(reader.deserialize(raw, conn.msgtype))
    assert np.all(np.diff(times) >= 0)
    # the recorder saw the same stream; it may lag on a loaded machine (one callback per spin) and
    # drops what is still queued at SIGINT, hence only a quarter of the window is demanded
    print("window", window, "decoded", len(decoded))
    assert window // 4 < len(decoded)
    assert re.search(rf"^wrote .*/joint_states {len(decoded)}$", rec.log(), re.M), rec.log()   # its own count
    assert spin_until(executor, lambda: all(stamp(m) in received for m in decoded), 60)
    for msg in decoded:
        ours = received[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec]
        assert list(msg.position) == list(ours.position) and list(msg.name) == list(ours.name)

    # independent reader 2: the mcap library with its ROS 2 decoder
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    counts = {}
    with open(bag / "bag.mcap", "rb") as fh:
        for schema, channel, message, ros_msg in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/joint_states":
                ours = received[ros_msg.header.stamp.sec * 1_000_000_000 + ros_msg.header.stamp.nanosec]
                assert list(ros_msg.position) == list(ours.position)
    assert counts["/joint_states"] == len(decoded) and counts["/hydraulics/state"] > 100

    info = subprocess.run([HYDRO, "bag", "info", str(bag)], capture_output=True, text=True, timeout=60)
    assert f"Topic: /joint_states | Type: sensor_msgs/msg/JointState | Count: {len(decoded)}" in info.stdout

    # play into a fresh subscriber (this process, new subscription) and compare
    # (both recorded topics get a reader, so the player starts once matched, not after --wait-matching)
    replayed, replayed_state = [], []
    node.create_subscription(JointState, "joint_states", lambda m: replayed.append(m), QOS)
    node.create_subscription(Float64MultiArray, "hydraulics/state", lambda m: replayed_state.append(m), QOS)
    player = launch.command(HYDRO, "bag", "play", bag, "--rate", "4", "--wait-matching", "30")
    assert spin_until(executor, lambda: player.proc.poll() is not None and len(replayed) >= len(decoded)
                      and len(replayed_state) >= counts["/hydraulics/state"], 90), \
        f"{len(replayed)} of {len(decoded)} replayed\n" + player.log()
    assert player.wait_exit(10) == 0, player.log()
    spin_until(executor, lambda: False, 0.3)          # a quiet window: duplicates would arrive now
    assert len(replayed) == len(decoded) and len(replayed_state) == counts["/hydraulics/state"]
    for a, b in zip(replayed, decoded):
        assert stamp(a) == b.header.stamp.sec * 1_000_000_000 + b.header.stamp.nanosec
        assert list(a.position) == list(b.position)


@pytest.mark.dds
def test_topic_pub_builds_messages_from_yaml(launch, ros, domain_id):
    node, executor = ros
    got = []
    node.create_subscription(Float64MultiArray, "probe", lambda m: got.append(m), QOS)
    proc = launch.command(HYDRO, "topic", "pub", "probe", "std_msgs/msg/Float64MultiArray",
                          "{layout: {dim: [{label: actuator, size: 2, stride: 2}]}, data: [1.5, -2.0]}",
                          "--times", "3", "-r", "20", "--wait-matching", "30")
    assert spin_until(executor, lambda: len(got) >= 3 and proc.proc.poll() is not None, 30), \
        f"{len(got)} of 3 received\n" + proc.log()
    assert proc.wait_exit(10) == 0, proc.log()
    assert len(got) == 3
    assert list(got[0].data) == [1.5, -2.0] and got[0].layout.dim[0].label == "actuator"
    bad = subprocess.run([HYDRO, "topic", "pub", "probe", "std_msgs/msg/Float64MultiArray", "{nope: 1}"],
                         capture_output=True, text=True, timeout=60, env=env_for(domain_id))
    assert bad.returncode == 2 and "no field 'nope'" in bad.stderr


@pytest.mark.dds
@pytest.mark.slow
def test_launch_stops_at_duration_records_and_leaves_no_orphans(tmp_path):
    logs = tmp_path / "logs"
    out = subprocess.run([HYDRO, "launch", str(REPO / "config/scenarios/bench_step.yaml"), "--duration", "0.5",
                          "--record", str(tmp_path / "bag"), "--log-dir", str(logs), "--quiet"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "duration 0.5 s reached" in out.stdout
    assert (logs / "plant.log").read_text().count("lockstep") >= 1
    pg = subprocess.run(["pgrep", "-f", str(logs)], capture_output=True, text=True, timeout=30)
    assert pg.stdout.strip() == ""                                  # nothing left running
    report = subprocess.run([HYDRO, "report", str(tmp_path / "bag"), "--out", str(tmp_path / "report")],
                            capture_output=True, text=True, timeout=120)
    assert report.returncode == 0, report.stderr
    assert "| cylinder |" in report.stdout and (tmp_path / "report" / "run.png").stat().st_size > 0


@pytest.mark.dds
@pytest.mark.slow
def test_launch_record_holds_every_topic_from_step_0_and_the_latched_description(launch, ros, tmp_path):
    """hydro launch --record starts the plant paused and resumes it once the recorder has matched
    every node's topics: the bag (read by the mcap library) has step 0 of the states and of the
    commands of the node started after the plant, and the latched robot_description (published once,
    before any step) — recorded transient local, as rosbag2 adapts to the offer, and played back
    latched: a transient-local reader (which a volatile writer cannot serve) gets it."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rclpy.qos import DurabilityPolicy
    from std_msgs.msg import String
    bag, logs = tmp_path / "bag", tmp_path / "logs"
    out = subprocess.run([HYDRO, "launch", str(REPO / "config/scenarios/hdhsm7_open_loop.yaml"), "--duration", "0.3",
                          "--record", str(bag), "--log-dir", str(logs), "--quiet"],
                         capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stdout + out.stderr
    plant_log = (logs / "plant.log").read_text()
    assert "paused at step 0" in plant_log and "resumed at step 0" in plant_log
    steps, description = {}, []
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        for _, channel, _, msg in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            if channel.topic in ("/hydraulics/state", "/valve_command"):
                steps.setdefault(channel.topic, []).append(int(msg.data[0]))
            elif channel.topic in ("/joint_states", "/clock"):
                stamp_of = msg.header.stamp if channel.topic == "/joint_states" else msg.clock
                steps.setdefault(channel.topic, []).append(round((stamp_of.sec + stamp_of.nanosec * 1e-9) * 1e3))
            elif channel.topic == "/robot_description":
                description.append(msg.data)
    for topic in ("/joint_states", "/hydraulics/state", "/clock", "/valve_command"):
        assert steps[topic][0] == 0, (topic, steps[topic][:5])
        assert set(range(300)) <= set(steps[topic]), topic          # and no step lost up to 0.3 s
    assert description == [(REPO / "config/robots/hdhsm7.urdf").read_text()]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    offered = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
               for t in meta["topics_with_message_count"]}
    assert [q["durability"] for q in offered["/robot_description"]] == ["transient_local"]
    assert [q["durability"] for q in offered["/joint_states"]] == ["volatile"]

    node, executor = ros
    received = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(String, "robot_description", lambda m: received.append(m.data), latched)
    player = launch.command(HYDRO, "bag", "play", bag, "--topics", "/robot_description", "--wait-matching", "30")
    assert spin_until(executor, lambda: received, 60), player.log()
    assert player.wait_exit(30) == 0 and received == description


@pytest.mark.dds
def test_record_writes_what_had_arrived_when_it_was_stopped(launch, ros, tmp_path):
    """A burst the recorder cannot keep up with (900 messages published back to back, one callback
    per spin there), then Ctrl-C as soon as all have reached its reader: every message that had
    reached it is still written — the recorder drains its readers before it closes the bag (it used
    to drop what was still queued)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    node, executor = ros
    bag = tmp_path / "bag"
    rec = launch.command(HYDRO, "bag", "record", "-o", bag, "burst")
    pub = node.create_publisher(Float64MultiArray, "burst", QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    rec.wait_for_output(lambda text: "matched /burst" in text, 60, "the match")
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 30)
    spin_until(executor, lambda: False, 0.5)                         # the readers' side of the match
    for i in range(900):
        pub.publish(Float64MultiArray(data=[float(i)]))
    # every message reached the recorder's reader (acknowledged: reliable, depth 1000) before Ctrl-C;
    # stopping right after publishing left how many had arrived to the machine's speed (88 once)
    from rclpy.duration import Duration
    assert pub.wait_for_all_acked(Duration(seconds=120)), "hang guard: the recorder acknowledged not all 900"
    rec.stop(timeout=30)
    assert rec.proc.returncode == 0, rec.log()
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        got = [int(reader.deserialize(raw, c.msgtype).data[0]) for c, _, raw in reader.messages()]
    assert got == list(range(900)), (len(got), rec.log())


@pytest.mark.dds
def test_launch_reports_a_dying_required_node(tmp_path):
    scenario = tmp_path / "broken.yaml"
    scenario.write_text(yaml.safe_dump({"name": "broken", "nodes": [
        {"name": "plant", "package": "hydro_sim", "executable": "plant_node", "parameters": {"robot": "no_such"}},
        {"name": "valve_signal", "package": "hydro_bringup", "executable": "valve_signal_node"}]}))
    logs = tmp_path / "logs"
    out = subprocess.run([HYDRO, "launch", str(scenario), "--log-dir", str(logs), "--quiet"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "/plant: configure failed" in out.stderr                  # its lifecycle, driven by hydro launch
    assert "unknown robot 'no_such'" in out.stderr                   # its last log lines
    assert subprocess.run(["pgrep", "-f", str(logs)], capture_output=True, text=True, timeout=30).stdout.strip() == ""
    bad = subprocess.run([HYDRO, "launch", str(tmp_path / "missing.yaml")], capture_output=True, text=True,
                         timeout=60)
    assert bad.returncode == 2 and "not found" in bad.stderr and "Traceback" not in bad.stderr


def test_launch_files_refer_to_existing_executables_and_match_the_scenarios():
    """The generated launch files are current; what they start is tests/test_launch_files.py's."""
    gen = subprocess.run([sys.executable, str(REPO / "tools/gen_launch.py"), "--check"], capture_output=True, text=True,
                         timeout=120)
    assert gen.returncode == 0, gen.stderr
    # console scripts of the installed packages (what setup.py declared)
    entry_points = {setup.parent.name: {ep.name for ep in metadata.distribution(setup.parent.name).entry_points
                                        if ep.group == "console_scripts"}
                    for setup in (REPO / "src").glob("*/setup.py")}
    launch_files = sorted(p for p in (REPO / "src/hydro_bringup/launch").glob("*.launch.py")
                          if "by tools/gen_launch.py" in p.read_text())     # not the hand-written view.launch.py
    assert len(launch_files) == len(list((REPO / "config/scenarios").glob("*.yaml"))) >= 2
    for path in launch_files:
        tree = ast.parse(path.read_text())
        calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") in ("Node", "LifecycleNode")]
        assert calls
        for call in calls:
            kw = {k.arg: k.value for k in call.keywords}
            package, executable = kw["package"].value, kw["executable"].value
            assert executable in entry_points[package], f"{path.name}: {package}/{executable}"


@pytest.mark.dds
@pytest.mark.slow
def test_topic_hz_reports_the_publishing_rate(launch, domain_id):
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=hydroid_bench", "-p", "mode:=realtime", "-p", "rate:=100.0")
    out = subprocess.run([HYDRO, "topic", "hz", "joint_states", "--count", "150"], capture_output=True, text=True,
                         timeout=120, env=env_for(domain_id))
    assert out.returncode == 0, out.stderr + plant.log()
    rates = [float(line.split(":")[1]) for line in out.stdout.splitlines() if line.startswith("average rate")]
    assert rates and 20.0 < rates[-1] < 150.0        # the node's 100 Hz timer (broad: shared machine)


@pytest.mark.dds
@pytest.mark.slow
def test_sqlite3_storage_and_play_options(launch, ros, domain_id, tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from rosgraph_msgs.msg import Clock
    node, executor = ros
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=hydroid_bench", "-p", "mode:=realtime", "-p", "rate:=100.0")
    bag = tmp_path / "bag"
    rec = launch.command(HYDRO, "bag", "record", "-o", bag, "-a", "--storage", "sqlite3")
    rec.wait_for_output(lambda log: "matched /joint_states" in log and "matched /hydraulics/state" in log, 30,
                        "'matched' for both plant topics", extra=plant.log)
    # record while 150 joint_states (~1.5 s at 100 Hz) are published (a fresh subscription: no backlog)
    seen = []
    watch = node.create_subscription(JointState, "joint_states", lambda m: seen.append(stamp(m)), QOS)
    assert spin_until(executor, lambda: len(seen) >= 150, 60), plant.log() + rec.log()
    assert rec.stop(timeout=30) == 0, rec.log()
    plant.stop()
    node.destroy_subscription(watch)
    assert list(bag.glob("*.db3"))
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
    # as above: observed 152–155 recorded for a window of 150
    assert topics["/joint_states"] >= 0.9 * len(seen) and "/hydraulics/state" in topics, (topics, len(seen))
    got, clocks, other = [], [], []
    node.create_subscription(JointState, "joint_states", lambda m: got.append(m), QOS)
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(m), QOS)
    node.create_subscription(Float64MultiArray, "hydraulics/state", lambda m: other.append(m), QOS)
    player = launch.command(HYDRO, "bag", "play", bag, "--topics", "/joint_states", "--clock-topics-all", "--rate", "5",
                            "--wait-matching", "30")
    assert spin_until(executor, lambda: player.proc.poll() is not None and len(got) >= topics["/joint_states"], 90), \
        f"{len(got)} of {topics['/joint_states']} replayed\n" + player.log()
    assert player.wait_exit(10) == 0, player.log()
    spin_until(executor, lambda: False, 0.3)          # a quiet window: other topics would arrive now
    assert len(got) == topics["/joint_states"] and not other       # only the selected topic
    assert len(clocks) == len(got)                # a /clock before every message (no /clock in a realtime bag)


@pytest.mark.dds
@pytest.mark.parametrize("record", [False, True])
def test_launch_stops_cleanly_on_sigterm(tmp_path, record):
    """`timeout`, a CI runner or systemd stop a launch with SIGTERM: the nodes are stopped and it
    says so, with no traceback (rclpy's own SIGTERM handler once shut the watcher's context down
    under it: an ExternalShutdownException traceback). Recording, the signal comes while the plant
    is still paused (the launcher waiting for the nodes and the recorder): it stops at once, with a
    readable bag."""
    import signal
    import time
    logs = tmp_path / "logs"
    extra = ["--record", str(tmp_path / "bag")] if record else []
    proc = subprocess.Popen([HYDRO, "launch", str(REPO / "config/scenarios/bench_step.yaml"), "--log-dir", str(logs),
                             "--quiet", *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    end = time.monotonic() + 60
    started = "paused at step 0" if record else "lockstep"
    while not (logs / "plant.log").exists() or started not in (logs / "plant.log").read_text():
        assert time.monotonic() < end and proc.poll() is None, "the plant did not start"
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=30)
    assert "stopped: SIGTERM" in out and "Traceback" not in out, out
    pg = subprocess.run(["pgrep", "-f", str(logs)], capture_output=True, text=True, timeout=30)
    assert pg.stdout.strip() == ""                                  # nothing left running
    if record:
        info = subprocess.run([HYDRO, "bag", "info", str(tmp_path / "bag")], capture_output=True, text=True,
                              timeout=60)
        assert info.returncode == 0 and "Messages:" in info.stdout, info.stdout + info.stderr


def test_view_refuses_what_it_cannot_show_with_one_line(tmp_path):
    """`hydro view` on a missing bag, a folder that is no bag, or a robot it cannot draw: exit 2 and
    a one-line reason, no traceback, no server left running."""
    (tmp_path / "empty").mkdir()
    for args, reason in (([str(tmp_path / "nope")], "no such bag"),
                         ([str(tmp_path / "empty")], "cannot read the bag"),
                         ([str(REPO / "config"), "--robot", "hydroid_bench"], "cannot read the bag")):
        out = subprocess.run([HYDRO, "view", *args, "--port", "0"], capture_output=True, text=True, timeout=120)
        assert out.returncode == 2 and reason in out.stderr and "Traceback" not in out.stderr, out.stderr
    from hydro_bringup.scene import scene_for
    from hydro_common.errors import ModelError
    with pytest.raises(ModelError, match="not an actuator bench"):
        scene_for("hydroid_bench")


@pytest.mark.dds
@pytest.mark.slow
def test_realistic_rig_over_dds_recorded_and_reported_with_any_signal(tmp_path):
    """Issue 19: the four-process platform3 loop with the plant as a mismatched machine behind the
    thesis rig's sensors: the bag holds what the sensors measured (no velocities, no pressures)
    and the ground truth; hydro report plots chosen signals with units and exports every signal."""
    import csv
    scenario = yaml.safe_load((REPO / "config/scenarios/platform3_closed_loop.yaml").read_text())
    scenario["nodes"][0]["parameters"].update(mismatch="typical", sensors="rig", seed=3)
    path = tmp_path / "realistic.yaml"
    path.write_text(yaml.safe_dump(scenario))
    out = subprocess.run([HYDRO, "launch", str(path), "--duration", "0.3", "--record", str(tmp_path / "bag"),
                          "--log-dir", str(tmp_path / "logs"), "--quiet"], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "machine mismatch: typical; sensors: rig" in (tmp_path / "logs" / "plant.log").read_text()
    rep = subprocess.run([HYDRO, "report", str(tmp_path / "bag"), "--out", str(tmp_path / "report"), "--signals",
                          "q,error,q_true,volts", "--csv", str(tmp_path / "run.csv")],
                         capture_output=True, text=True, timeout=120)
    assert rep.returncode == 0, rep.stderr
    assert (tmp_path / "report" / "signals.png").stat().st_size > 0
    rows = list(csv.DictReader((tmp_path / "run.csv").open()))
    assert len(rows) > 200
    names = ["z", "alpha", "beta"]
    for r in rows[5:]:
        for j in names:
            q, q_d, err = float(r[f"q_{j}"]), float(r[f"q_d_{j}"]), float(r[f"error_{j}"])
            if q_d == q_d:                                          # a reference at that time
                assert err == pytest.approx(q - q_d, rel=1e-7, abs=1e-10)   # CSV: 9 digits
            assert abs(q - float(r[f"q_true_{j}"])) < 2e-3          # a reading near the truth …
        assert float(r["qd_z"]) != float(r["qd_z"])                 # … and no velocity sensor: NaN
        assert float(r["p_a_actuator1"]) != float(r["p_a_actuator1"])
    assert any(float(r["q_z"]) != float(r["q_true_z"]) for r in rows)   # quantised, noisy
    bad = subprocess.run([HYDRO, "report", str(tmp_path / "bag"), "--out", str(tmp_path / "r2"), "--signals", "qq"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1 and "unknown signal 'qq'" in bad.stderr and "Traceback" not in bad.stderr
