"""`hydro` tools that behave like ros2's (issue 21.6): one /clock when a lockstep bag is played with
--clock, `hydro run --help` lists the ament index's executables, every option's help states its
default and unit, `topic echo --once --timeout` bounds the wait for a message, docs/PARAMETERS.md
is what the nodes declare."""
import argparse
import os
import subprocess
import sys

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy

from conftest import PREFIX, REPO, spin_until

pytestmark = pytest.mark.timeout(240)
HYDRO = str(PREFIX / "bin" / "hydro")
QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def env_for(domain_id):
    return dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")


@pytest.mark.dds
@pytest.mark.slow
def test_play_clock_of_a_lockstep_bag_is_its_recorded_simulation_time(launch, ros, tmp_path):
    """A lockstep bag (bench_step: the plant's recorded /clock, 1 kHz simulation time) played with
    --clock: /clock carries the recorded simulation time only — every value one the plant published,
    in order, none from the player's receive-time clock (1.8e9 s) — also when --topics leaves /clock
    out; the other topics are played as usual."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    bag = tmp_path / "bag"
    out = subprocess.run([HYDRO, "launch", str(REPO / "config/scenarios/bench_step.yaml"), "--duration", "0.3",
                          "--record", str(bag), "--log-dir", str(tmp_path / "logs"), "--quiet"],
                         capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stdout + out.stderr
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        recorded = [(m := reader.deserialize(raw, c.msgtype)).clock.sec * 10**9 + m.clock.nanosec
                    for c, _, raw in reader.messages() if c.topic == "/clock"]
        receive = [t for _, t, _ in reader.messages()]
        joint_states = sum(c.msgcount for c in reader.connections if c.topic == "/joint_states")
    assert len(recorded) >= 300 and recorded[0] == 0 and receive[0] > 1.0e18      # sim time vs wall time
    node, executor = ros
    for extra in ([], ["--topics", "/joint_states"]):
        clocks, states = [], []
        subs = [node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                         QOS),
                node.create_subscription(JointState, "joint_states", lambda m: states.append(m), QOS)]
        player = launch.command(HYDRO, "bag", "play", bag, "--clock", "--rate", "4", "--wait-matching", "30", *extra)
        assert spin_until(executor, lambda: player.proc.poll() is not None and len(clocks) >= len(recorded)
                          and len(states) >= joint_states, 90), \
            f"{len(clocks)} of {len(recorded)} clocks, {len(states)} of {joint_states} states\n" + player.log()
        assert player.wait_exit(10) == 0, player.log()
        spin_until(executor, lambda: False, 0.3)          # a quiet window: a second clock would arrive now
        assert clocks == recorded, (extra, clocks[:5], player.log())   # sim time only, monotone, all of it
        assert all(b > a for a, b in zip(clocks, clocks[1:]))
        assert "replaying it as the one clock" in player.log()
        for sub in subs:
            node.destroy_subscription(sub)


@pytest.mark.dds
def test_play_clock_without_a_recorded_clock_publishes_the_players_time(launch, ros, tmp_path):
    """A bag without /clock (a hand-written one: 50 messages 20 ms apart in receive time) with
    --clock 100: the player's own /clock, monotone, from the first receive time to about the last;
    with --clock-topics-all one /clock per message, each its receive time (ros2 bag play's options)."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray
    store = get_typestore(Stores.ROS2_JAZZY)
    Msg = store.types["std_msgs/msg/Float64MultiArray"]
    Layout = store.types["std_msgs/msg/MultiArrayLayout"]
    bag, t0 = tmp_path / "bag", 1_800_000_000 * 10**9
    stamps = [t0 + i * 20_000_000 for i in range(50)]
    with Writer(bag, version=9) as writer:
        conn = writer.add_connection("/probe", "std_msgs/msg/Float64MultiArray", typestore=store)
        for i, t in enumerate(stamps):
            writer.write(conn, t, store.serialize_cdr(Msg(layout=Layout(dim=[], data_offset=0),
                                                          data=np.array([float(i)])), "std_msgs/msg/Float64MultiArray"))
    node, executor = ros
    for option, check in ((["--clock", "100"], "ticks"), (["--clock-topics-all"], "per message")):
        clocks, got = [], []
        subs = [node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                         QOS),
                node.create_subscription(Float64MultiArray, "probe", lambda m: got.append(m), QOS)]
        player = launch.command(HYDRO, "bag", "play", bag, *option, "--wait-matching", "30")
        assert spin_until(executor, lambda: player.proc.poll() is not None and len(got) >= 50, 90), player.log()
        assert player.wait_exit(10) == 0, player.log()
        spin_until(executor, lambda: False, 0.3)
        assert len(got) == 50 and clocks, player.log()
        assert all(b >= a for a, b in zip(clocks, clocks[1:]))
        if check == "ticks":
            assert clocks[0] == stamps[0] and stamps[0] <= clocks[-1] <= stamps[-1] + 200_000_000
        else:
            assert clocks == stamps
        for sub in subs:
            node.destroy_subscription(sub)


def test_run_help_lists_the_packages_and_executables_of_the_ament_index():
    """`hydro run --help` lists `PACKAGE EXECUTABLE` as ros2 pkg executables does: every console
    script our packages declare (their installed metadata), and exactly the executable files under
    lib/<pkg> of the packages that ament_index_python finds."""
    from importlib import metadata
    from ament_index_python.packages import get_packages_with_prefixes
    env = dict(os.environ, AMENT_PREFIX_PATH=str(PREFIX))
    out = subprocess.run([HYDRO, "run", "--help"], capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    listed = {tuple(line.split()) for line in out.stdout.split("as ros2 pkg executables):", 1)[1].splitlines()
              if line.strip()}
    declared = {(setup.parent.name, ep.name) for setup in (REPO / "src").glob("*/setup.py")
                for ep in metadata.distribution(setup.parent.name).entry_points if ep.group == "console_scripts"}
    assert ("hydro_sim", "plant_node") in declared and declared <= listed
    on_disk = set()
    for package, prefix in get_packages_with_prefixes().items():
        lib = os.path.join(prefix, "lib", package)
        for dirpath, _, files in os.walk(lib):
            on_disk |= {(package, os.path.relpath(os.path.join(dirpath, f), lib)) for f in files
                        if os.access(os.path.join(dirpath, f), os.X_OK)}
    assert listed == on_disk


def _walk(parser, path=("hydro",)):
    """(command path, parser) of every parser and subparser of `hydro`."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _walk(sub, (*path, name))


UNIT = r"(?<![\w'])(s|ms|Hz|Pa|bar|V|m|rad|count|number)(?![\w'])"


def test_every_option_states_its_default_and_unit():
    """Every option of every `hydro` subcommand, as its help renders it (the subcommand's own
    formatter): a default that is not None/False is shown, and a numeric option names its unit (s,
    Hz, …) or says it is a count or a number."""
    import re
    from hydro_bringup.cli import build_parser
    missing, unitless, checked = [], [], 0
    for path, parser in _walk(build_parser()):
        for action in parser._actions:
            if not action.option_strings or action.help == argparse.SUPPRESS or "-h" in action.option_strings:
                continue
            formatter = parser._get_formatter()
            formatter.add_argument(action)
            text = formatter.format_help()
            flat = "".join(text.split())                      # the same whatever the line wrapping
            name = f"{' '.join(path)} {action.option_strings[-1]}"
            checked += 1
            default = action.default
            if default is not None and default is not False and "".join(str(default).split()) not in flat:
                missing.append(f"{name} (default {default!r}): {text.strip()}")
            numeric = action.type in (int, float) or getattr(action.type, "__name__", "") == "positive_float" \
                or hasattr(action.type, "unit") \
                or (isinstance(default, (int, float)) and not isinstance(default, bool))
            if numeric and not re.search(UNIT, " ".join(text.split())):
                unitless.append(f"{name}: {text.strip()}")
    assert checked > 40
    assert not missing, "\n".join(missing)
    assert not unitless, "\n".join(unitless)


@pytest.mark.dds
def test_topic_echo_once_timeout_covers_the_wait_for_a_message(ros, domain_id):
    """`hydro topic echo T --once --timeout S`: a topic on the graph that publishes nothing ends with
    exit 1 and one line naming it and S; one that never appears too; a message that comes within S
    (published once the echo's reader has matched) is printed, exit 0."""
    from std_msgs.msg import String
    node, executor = ros
    pub = node.create_publisher(String, "silent", 10)
    spin_until(executor, lambda: False, 0.2)
    out = subprocess.run([HYDRO, "topic", "echo", "silent", "--once", "--timeout", "3"],
                         capture_output=True, text=True, timeout=120, env=env_for(domain_id))
    assert out.returncode == 1 and out.stdout == ""
    assert out.stderr.strip() == "error: no message on /silent [std_msgs/msg/String] within 3 s", out.stderr
    out = subprocess.run([HYDRO, "topic", "echo", "nowhere", "--once", "--timeout", "1"],
                         capture_output=True, text=True, timeout=120, env=env_for(domain_id))
    assert out.returncode == 1 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "topic /nowhere not found within 1 s" in out.stderr
    echo = subprocess.Popen([HYDRO, "topic", "echo", "silent", "--once", "--timeout", "120"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env_for(domain_id))
    try:
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 60), "the echo never subscribed"
        spin_until(executor, lambda: False, 0.5)          # the reader's side of the match
        pub.publish(String(data="hello"))
        stdout, stderr = echo.communicate(timeout=120)
    finally:
        echo.kill()
    assert echo.returncode == 0, stderr
    assert stdout.strip() == "data: hello\n---"


@pytest.mark.dds
@pytest.mark.slow
def test_parameters_doc_is_what_the_nodes_declare():
    """docs/PARAMETERS.md equals what tools/gen_param_docs.py reads from the nodes (each built in a
    private domain, configured if managed); it has a section for every node executable our
    packages declare (all console scripts but the three command-line tools) and the parameters
    declared at configure (the controller's gains.* for each controller, autostart's default)."""
    from importlib import metadata
    gen = subprocess.run([sys.executable, str(REPO / "tools/gen_param_docs.py"), "--check"], capture_output=True,
                         text=True, timeout=600)
    assert gen.returncode == 0, gen.stderr[-3000:]
    text = (REPO / "docs" / "PARAMETERS.md").read_text()
    scripts = {(setup.parent.name, ep.name) for setup in (REPO / "src").glob("*/setup.py")
               for ep in metadata.distribution(setup.parent.name).entry_points if ep.group == "console_scripts"}
    nodes = {s for s in scripts if s[1] not in ("hydro", "hydro-study", "hydro-size")}
    import re
    sections = set(re.findall(r"^## (\S+) — `(\S+) \1`$", text, re.M))
    assert {(pkg, exe) for exe, pkg in sections} == nodes
    for controller in ("velocity", "pid_position", "backstepping"):
        assert f"#### `controller:={controller}`" in text
    assert "| `gains.position_kp` |" in text and "| `gains.Kp` | 20 | 1/s |" in text
    assert "| `autostart` | boolean | true | start only |" in text
