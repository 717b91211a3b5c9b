"""A controller switch in a running four-process loop (issue 21.3): platform3 in lockstep (plant,
trajectory T2, feedforward, controller), the controller node started with computed_force and an
alias ``contour`` (computed_force+mccpm) preloaded; this test process calls
/controller/switch_controller twice while the arm moves (computed_force → contour → computed_force).
The loop never stops — every plant step is answered, none with neutral valves — and the transient
is measured over the 0.2 s after each switch against the 0.2 s before: the largest step-to-step
change of a valve command may grow by at most what the two laws' difference can be, k1·(Kv·|E| +
v_int_max) (|E_r| ≤ |E|, the tracking error; the contour integral's clamp), and the tracking error
stays within 1.5× the larger of its value before and computed_force's own (before the first switch:
leaving MCCPM gives back computed-force control's tracking, the laws' difference) plus 0.1 mm.
Measured here: computed_force → contour max|Δu| 0.006 → 0.49 V (bound +1.65), max|e| 0.34 → 0.34 mm;
contour → computed_force 0.005 → 0.39 V (bound +1.29), 0.047 → 0.33 mm (computed_force's own: 0.34)."""
import re

import numpy as np
import pytest
from controller_manager_msgs.srv import ListControllers, SwitchController
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from hydro_common.layout import HYDRAULICS, VALVE_COMMAND
from hydro_common.node import output_qos
from hydro_control.calibration import calibrate
from hydro_control.registry import load_gains
from hydro_control.trajectories import make_reference
from hydro_sim.model import load_model
from hydro_sim.plant import load_plant

from conftest import spin_until

pytestmark = [pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(400)]
QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
STEPS, WINDOW = 3000, 200                     # 3 s of T2; 0.2 s windows
START = [0.6, 0.0, 0.0]


def test_a_switch_while_moving_keeps_the_loop_going_with_a_bounded_transient(launch, ros):
    node, executor = ros
    commands, states = {}, {}
    node.create_subscription(Float64MultiArray, "valve_command",
                             lambda m: commands.__setitem__(VALVE_COMMAND.read(m)[0][0], VALVE_COMMAND.read(m)[1]),
                             output_qos())
    node.create_subscription(Float64MultiArray, "hydraulics/state",
                             lambda m: states.__setitem__(HYDRAULICS.read(m)[0][0], HYDRAULICS.read(m)[1]), QOS)
    procs = [launch("hydro_sim", "plant_node", "-p", "robot:=platform3", "-p", f"max_steps:={STEPS}",
                    "-p", f"initial_positions:={START}", "-p", "lockstep_timeout:=60.0")]
    logs = lambda: "\n".join(p.log()[-3000:] for p in procs)   # noqa: E731
    assert spin_until(executor, lambda: 0 in states, 60), logs()
    procs += [launch("hydro_control", "controller_node", "-p", "robot:=platform3", "-p", "controller:=computed_force",
                     "-p", "controllers:=contour", "-p", "contour.type:=computed_force+mccpm"),
              launch("hydro_control", "feedforward_node", "-p", "robot:=platform3"),
              launch("hydro_control", "trajectory_node", "-p", "robot:=platform3", "-p", "trajectory:=T2")]
    switch = node.create_client(SwitchController, "/controller/switch_controller")
    listing = node.create_client(ListControllers, "/controller/list_controllers")
    assert spin_until(executor, lambda: switch.service_is_ready() and listing.service_is_ready(), 60), logs()

    def call(client, request):
        future = client.call_async(request)
        assert spin_until(executor, future.done, 60), logs()
        return future.result()

    strict = SwitchController.Request.STRICT
    for at, on, off in ((1000, "contour", "computed_force"), (2000, "computed_force", "contour")):
        assert spin_until(executor, lambda: max(states, default=0) >= at, 180), logs()
        r = call(switch, SwitchController.Request(activate_controllers=[on], deactivate_controllers=[off],
                                                  strictness=strict))
        assert r.ok, r.message
        active = [c.name for c in call(listing, ListControllers.Request()).controller if c.state == "active"]
        assert active == [on]
    assert spin_until(executor, lambda: procs[0].proc.poll() is not None, 240), logs()
    spin_until(executor, lambda: STEPS - 1 in commands and STEPS in states, 2)
    assert procs[0].proc.returncode == 0, logs()
    assert "stepping with neutral valves" not in procs[0].log(), logs()
    took = [(name, int(k)) for name, k in re.findall(r"(\w+) commands the valves from step (\d+)", procs[1].log())]
    assert [name for name, _ in took] == ["contour", "computed_force"], logs()

    # the loop never stopped: the plant stepped to the end, every step was answered (this reader
    # may miss a few of a loaded machine's messages: at least 95 % of them here)
    got = [k for k in range(STEPS) if k in commands and k in states]
    assert len(got) >= 0.95 * STEPS, len(got)
    plant = load_plant("platform3", initial=START)
    model = load_model("platform3")
    reference = make_reference(plant, "T2")
    gains = load_gains("computed_force+mccpm", model=model, calibration=calibrate(model))
    k1, kv, v_int = np.asarray(gains["k1"], float), gains["Kv"], gains["v_int_max"]
    report, own = [], None
    for name, ks in took:
        def window(lo, hi):
            ks_ = [k for k in range(lo, hi) if k in commands and k - 1 in commands and k in states]
            du = max(np.abs(commands[k] - commands[k - 1]).max() for k in ks_)
            error = max(np.abs(HYDRAULICS.row(states[k], "length")
                               - np.asarray(plant.actuator_lengths(*reference(k * 1e-3)[:2])[0])).max() for k in ks_)
            return du, error
        du_before, e_before = window(ks - WINDOW, ks)
        du_after, e_after = window(ks, ks + WINDOW)
        own = e_before if own is None else own              # computed_force's, before the first switch
        bound = float(np.max(k1 * (kv * e_before + v_int)))
        report.append(f"{name} from step {ks}: max|Δu| {du_before:.4f} → {du_after:.4f} V (bound +{bound:.4f}), "
                      f"max|e| {e_before * 1e3:.4f} → {e_after * 1e3:.4f} mm")
        assert du_after <= du_before + bound, report
        assert e_after <= 1.5 * max(e_before, own) + 1e-4, report
        assert all(np.abs(commands[k]).max() > 0 for k in range(ks, ks + WINDOW) if k in commands), report
    print("\n".join(report))
