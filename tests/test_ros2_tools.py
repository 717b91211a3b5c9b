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
