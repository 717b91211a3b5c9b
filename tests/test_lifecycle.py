"""Managed (lifecycle) nodes over DDS (issue 21.2): plant, trajectory and controller processes in
lockstep (pbvs_arm5, backstepping), driven by this process through the standard lifecycle services
(lifecycle_msgs ChangeState / GetState, what `ros2 lifecycle set/get` calls).

* a controller started with autostart:=false waits unconfigured (the plant waits at step 0); configure
  then activate closes the loop;
* deactivating the controller answers every later plant state with neutral valves (all zeros) and
  the plant keeps stepping; activating it again commands again;
* deactivating the plant holds the simulation (no states), activating resumes it at the same step;
* a configure that fails (a gain outside its range) is refused with the reason, the node stays
  unconfigured and alive; cleanup → configure works again;
* shutdown ends the process with exit code 0, and Ctrl-C in the unconfigured state stops cleanly
  (no traceback)."""
import numpy as np
import pytest
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from conftest import spin_until
from hydro_common.layout import VALVE_COMMAND

pytestmark = [pytest.mark.dds, pytest.mark.timeout(420)]
ROBOT = "pbvs_arm5"
START = [0.362544, 1.157426, -2.278247, -0.449975, 0.0]
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


class Lifecycle:
    """The lifecycle services of one node, called from the test's node."""

    def __init__(self, ros, name):
        self.node, self.executor = ros
        self.change = self.node.create_client(ChangeState, f"/{name}/change_state")
        self.get = self.node.create_client(GetState, f"/{name}/get_state")
        assert spin_until(self.executor, lambda: self.change.service_is_ready() and self.get.service_is_ready(), 90)

    def _call(self, client, request):
        # asked again after 3 s without an answer: a client whose service was just discovered may
        # send before the server's reply writer has matched it, and that request is lost (a known
        # rmw race) — harmless here: get_state is idempotent, and a repeated transition is refused
        for _ in range(30):
            future = client.call_async(request)
            if spin_until(self.executor, future.done, 3.0):
                return future.result()
            client.remove_pending_request(future)
        raise AssertionError(f"{client.srv_name}: no answer in 90 s")

    def state(self) -> str:
        return self._call(self.get, GetState.Request()).current_state.label

    def set(self, transition: int) -> bool:
        return self._call(self.change, ChangeState.Request(transition=Transition(id=transition))).success


@pytest.fixture
def loop(launch, ros):
    node, executor = ros
    states, commands = [], []
    node.create_subscription(JointState, "joint_states",
                             lambda m: states.append(round((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9) * 1000)), QOS)
    node.create_subscription(Float64MultiArray, "valve_command", lambda m: commands.append(VALVE_COMMAND.read(m)), QOS)
    common = ("-p", f"robot:={ROBOT}", "-p", f"initial_positions:={START}")
    procs = {"plant": launch("hydro_sim", "plant_node", *common, "-p", "lockstep_timeout:=60.0"),
             "trajectory": launch("hydro_control", "trajectory_node", *common, "-p", "trajectory:=sine",
                                  "-p", "amplitude:=[0.05]"),
             "controller": launch("hydro_control", "controller_node", "-p", f"robot:={ROBOT}",
                                  "-p", "controller:=backstepping", "-p", "autostart:=false")}
    return node, executor, states, commands, procs


def logs(procs):
    return "\n".join(f"--- {name}\n{p.log()[-2500:]}" for name, p in procs.items())


def test_the_loop_is_driven_through_the_lifecycle_services(loop, ros):
    node, executor, states, commands, procs = loop
    controller, plant = Lifecycle(ros, "controller"), Lifecycle(ros, "plant")
    assert controller.state() == "unconfigured"
    assert plant.state() == "active"
    spin_until(executor, lambda: False, 1.0)
    assert max(states, default=0) == 0 and not commands, logs(procs)           # the plant waits at step 0

    assert controller.set(Transition.TRANSITION_CONFIGURE) and controller.state() == "inactive"
    assert controller.set(Transition.TRANSITION_ACTIVATE) and controller.state() == "active"
    assert spin_until(executor, lambda: len(commands) > 300, 120), logs(procs)     # the loop runs
    assert any(np.any(u) for _, u in commands)                                    # and commands

    # deactivate the controller: every later state answered with neutral valves, the plant steps on
    assert controller.set(Transition.TRANSITION_DEACTIVATE) and controller.state() == "inactive"
    n = len(commands)
    assert spin_until(executor, lambda: len(commands) > n + 300, 60), logs(procs)
    after = commands[n + 5:]                 # (a few in flight when the transition was answered)
    assert len(after) > 250 and all(not np.any(u) for _, u in after), after[:3]
    steps = [step for (step, _), _ in after]
    assert steps == list(range(steps[0], steps[0] + len(steps)))                 # one per step, in order

    assert controller.set(Transition.TRANSITION_ACTIVATE)
    n = len(commands)
    assert spin_until(executor, lambda: len(commands) > n + 200 and np.any(commands[-1][1]), 60), logs(procs)

    # deactivate the plant: no more states; activate: the same step goes on
    assert plant.set(Transition.TRANSITION_DEACTIVATE) and plant.state() == "inactive"
    spin_until(executor, lambda: False, 1.0)          # the states already on their way are in
    held = max(states)
    spin_until(executor, lambda: False, 1.5)
    assert max(states) == held, "the inactive plant stepped"
    assert plant.set(Transition.TRANSITION_ACTIVATE)
    assert spin_until(executor, lambda: max(states) > held + 200, 60), logs(procs)
    assert sorted(set(states)) == list(range(0, max(states) + 1))                # no step lost or repeated apart

    assert "ahead of the buffer" not in procs["controller"].log()     # re-activated mid-run: no complaint (F3)

    # shutdown: the controller process ends with 0 (then the plant waits: its lockstep_timeout)
    assert controller.set(Transition.TRANSITION_ACTIVE_SHUTDOWN)
    assert procs["controller"].wait_exit(30) == 0, procs["controller"].log()[-3000:]
    assert "Traceback" not in procs["controller"].log()


def test_a_failing_configure_leaves_the_node_unconfigured_and_alive(launch, ros):
    node, executor = ros
    proc = launch("hydro_control", "controller_node", "-p", f"robot:={ROBOT}", "-p", "controller:=backstepping",
                  "-p", "autostart:=false", "-p", "gains.k1:=-5.0")
    controller = Lifecycle(ros, "controller")
    assert controller.state() == "unconfigured"        # (a first round trip: the service path works)
    assert not controller.set(Transition.TRANSITION_CONFIGURE)
    assert controller.state() == "unconfigured"
    text = proc.wait_for_output(lambda t: "configure failed" in t, 30, "the reason")
    assert "gains.k1" in text and "-5" in text, text
    assert proc.proc.poll() is None                                              # still alive
    assert proc.stop() == 0 and "Traceback" not in proc.log()                    # Ctrl-C: clean


def test_cleanup_and_configure_again_and_ctrl_c_in_every_state(launch, ros):
    node, executor = ros
    for stop_in in ("unconfigured", "inactive", "active"):
        proc = launch("hydro_control", "feedforward_node", "-p", f"robot:={ROBOT}", "-p", "autostart:=false")
        ff = Lifecycle(ros, "feedforward")
        assert ff.state() == "unconfigured"
        if stop_in != "unconfigured":
            assert ff.set(Transition.TRANSITION_CONFIGURE)
            assert ff.set(Transition.TRANSITION_CLEANUP) and ff.state() == "unconfigured"
            assert ff.set(Transition.TRANSITION_CONFIGURE) and ff.state() == "inactive"
        if stop_in == "active":
            assert ff.set(Transition.TRANSITION_ACTIVATE) and ff.state() == "active"
        assert proc.stop() == 0, proc.log()
        assert "Traceback" not in proc.log() and "FATAL" not in proc.log(), proc.log()
        node.destroy_client(ff.change), node.destroy_client(ff.get)
