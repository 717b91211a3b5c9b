"""Issue 22.5 over DDS: in the four-process lockstep loop (platform3: plant, trajectory, feedforward,
controller) each node in turn is killed (SIGKILL) and started again while the others run on; the
loop resumes — the plant's steps advance again, every one answered by the controller — without
restarting the others, and the nodes left waiting say what they wait for, once, in one line.

The resume times (from the restarted node's "active" line to the first command of the resumed loop)
are printed (pytest -s); they are measurements, not assertions."""
import os
import re
import signal
import time

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from hydro_common.layout import HYDRAULICS, VALVE_COMMAND

from conftest import spin_until

pytestmark = [pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(600)]
QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
ROBOT = "platform3"
NODES = {
    "plant": ("hydro_sim", "plant_node", "-p", f"robot:={ROBOT}", "-p", "initial_positions:=[0.6, 0.0, 0.0]"),
    "controller": ("hydro_control", "controller_node", "-p", f"robot:={ROBOT}", "-p", "controller:=computed_force"),
    "feedforward": ("hydro_control", "feedforward_node", "-p", f"robot:={ROBOT}"),
    "trajectory": ("hydro_control", "trajectory_node", "-p", f"robot:={ROBOT}", "-p", "trajectory:=T2"),
}
# what each node left running says while the killed one is away (before it is started again)
WAITS = {
    "plant": {"controller": "waiting for hydraulics/state: none since step", "trajectory":
              "waiting for hydraulics/state: none since step"},
    "trajectory": {"controller": "waiting for reference", "plant": "stepping with neutral valves"},
    "feedforward": {"controller": "waiting for feedforward of step", "plant": "stepping with neutral valves"},
    "controller": {"plant": "stepping with neutral valves"},
}


def log_time(text: str, needle: str) -> float:
    """The wall time (time.time()) of the first ROS log line holding ``needle``."""
    for line in text.splitlines():
        if needle in line and (m := re.search(r"\[(\d+\.\d+)\]", line)):
            return float(m.group(1))
    raise AssertionError(f"no line with {needle!r}")


def test_each_node_killed_and_restarted_in_turn_the_loop_resumes(launch, ros):
    node, executor = ros
    states, commands = [], []            # (step, wall time of arrival), in arrival order
    node.create_subscription(Float64MultiArray, "hydraulics/state",
                             lambda m: states.append((HYDRAULICS.read(m)[0][0], time.time())), QOS)
    node.create_subscription(Float64MultiArray, "valve_command",
                             lambda m: commands.append((VALVE_COMMAND.read(m)[0][0], time.time())), QOS)
    procs = {name: launch(*NODES[name]) for name in ("plant", "controller", "feedforward", "trajectory")}
    logs = lambda: "\n".join(f"--- {n} ---\n{p.log()[-3000:]}" for n, p in procs.items())    # noqa: E731
    assert spin_until(executor, lambda: states and states[-1][0] >= 500, 120), logs()
    resumed = {}
    for name in ("plant", "trajectory", "feedforward", "controller"):
        old = procs[name]
        os.killpg(old.proc.pid, signal.SIGKILL)
        assert old.wait_exit(30) == -signal.SIGKILL
        killed_at = time.time()
        others = {n: len(p.log()) for n, p in procs.items() if n != name}
        # every node left waiting says what it waits for (the hang guard: 30 s)
        for waiter, line in WAITS[name].items():
            assert spin_until(executor, lambda k=others[waiter], line=line: line in procs[waiter].log()[k:], 30), \
                f"{waiter}: no {line!r}\n{logs()}"
        spin_until(executor, lambda: False, 0.5)           # what was on its way before the kill
        n_commands = len(commands)
        procs[name] = new = launch(*NODES[name])
        assert spin_until(executor, lambda: "]: active" in new.log(), 120), logs()
        # resumed: from the first command after the restart on, 300 steps in a row answered by the
        # controller (while it waits the plant steps once per lockstep_timeout, unanswered)
        new_commands = lambda: commands[n_commands:]     # noqa: E731
        assert spin_until(executor, lambda: new_commands() and max(s for s, _ in new_commands())
                          >= new_commands()[0][0] + 300, 120), logs()
        start, first = new_commands()[0]
        after = {s for s, _ in new_commands()}
        assert set(range(start, start + 300)) <= after, sorted(set(range(start, start + 300)) - after)[:10]
        assert name != "plant" or start == 0, start          # a new plant run starts at step 0
        resumed[name] = (first - log_time(new.log(), "]: active"), first - killed_at)
        if name == "plant":        # the others took the new run for one, each in one line
            for waiter in ("controller", "trajectory"):
                text = procs[waiter].log()[others[waiter]:]
                assert "the plant was restarted" in text and "hydraulics/state again after" in text, text
                assert text.count("waiting for hydraulics/state") == 1, text
    for name, p in procs.items():
        assert p.proc.poll() is None, f"{name} exited\n{logs()}"
    print("\nresume after a SIGKILL and restart (s from the new node's 'active' line to the loop's first command; "
          "from the kill):")
    for name, (from_active, from_kill) in resumed.items():
        print(f"  {name:12s} {from_active:6.2f}   {from_kill:6.2f}")
