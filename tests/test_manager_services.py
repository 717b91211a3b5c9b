"""hydro_control.manager_services on a small test node (the controller node's adapter, without its
step host): the controller_manager_msgs services answer as ros2_control's controller manager does
— list, load, configure, switch (STRICT refuses the whole request), unload — a refused request is
ok = false with its reason logged, never an exception out of a callback; every configured
controller's gains are parameters ``<name>.gains.<key>``: an override given at start is the gain
its law uses, a run-time set is applied or refused with the reason."""
import numpy as np
import pytest
from controller_manager_msgs.srv import (ConfigureController, ListControllers, LoadController, SwitchController,
                                         UnloadController)
from rclpy.node import Node
from rclpy.parameter import Parameter

from hydro_common.parameters import declare
from hydro_control.calibration import calibrate
from hydro_control.controller_manager import ControllerManager
from hydro_control.manager_services import ManagerServices
from hydro_sim.model import load_model

from conftest import spin_until

pytestmark = pytest.mark.dds


class ManagerNode(Node):
    """The manager part of the controller node: the start controller computed_force, the
    ``controllers`` parameter preloaded."""

    def __init__(self, context, overrides):
        super().__init__("controller", context=context, parameter_overrides=overrides)
        listed = declare(self, "controllers", "", "preloaded controllers")
        model = load_model("platform3", dt=1e-3)
        self.manager = ControllerManager(model, 1e-3, calibration=calibrate(model))
        self.served = ManagerServices(self, self.manager, "computed_force")
        self.law = self.served.setup("", listed)
        self.manager.inputs = self.manager.needed_inputs()


@pytest.fixture
def served(ros):
    node, executor = ros
    overrides = [Parameter("controllers", value="soft, velocity"), Parameter("soft.type", value="velocity"),
                 Parameter("soft.gains.Kp", value=5.0)]
    manager = ManagerNode(node.context, overrides)
    executor.add_node(manager)
    yield node, executor, manager
    executor.remove_node(manager)
    manager.destroy_node()


def call(node, executor, srv, service, **fields):
    client = node.create_client(srv, f"/controller/{service}")
    assert spin_until(executor, client.service_is_ready, 30), f"no /controller/{service}"
    future = client.call_async(srv.Request(**fields))
    assert spin_until(executor, future.done, 30), f"{service} not answered"
    return future.result()


def listed(node, executor):
    return {c.name: (c.state, c.type, list(c.claimed_interfaces))
            for c in call(node, executor, ListControllers, "list_controllers").controller}


def test_services_list_load_configure_switch_unload(served):
    node, executor, manager = served
    states = listed(node, executor)
    valves = [f"{n}/valve_command" for n in manager.manager.model.hyd.names]
    assert states == {"computed_force": ("active", "hydro_control/computed_force", valves),
                      "soft": ("inactive", "hydro_control/velocity", []),
                      "velocity": ("inactive", "hydro_control/velocity", [])}
    assert manager.manager.loaded["soft"].controller.gains["Kp"] == 5.0          # the override at start
    assert manager.manager.loaded["velocity"].controller.gains["Kp"] == 20.0     # its file's
    # STRICT with a bad entry: nothing switched, the reason in the message
    r = call(node, executor, SwitchController, "switch_controller", activate_controllers=["soft", "nope"],
             deactivate_controllers=["computed_force"], strictness=SwitchController.Request.STRICT)
    assert not r.ok and "'nope'" in r.message
    assert listed(node, executor)["computed_force"][0] == "active"
    r = call(node, executor, SwitchController, "switch_controller", activate_controllers=["soft"],
             deactivate_controllers=["computed_force"], strictness=SwitchController.Request.STRICT)
    assert r.ok, r.message
    states = listed(node, executor)
    assert states["soft"] == ("active", "hydro_control/velocity", valves) and states["computed_force"][0] == "inactive"
    # refused: unload the active one, unload the node's own controller, load an unknown type,
    # configure what is not loaded; a controller that reads joint_states (not subscribed here)
    assert not call(node, executor, UnloadController, "unload_controller", name="soft").ok
    assert not call(node, executor, UnloadController, "unload_controller", name="computed_force").ok
    assert not call(node, executor, LoadController, "load_controller", name="nonsense").ok
    assert not call(node, executor, ConfigureController, "configure_controller", name="nonsense").ok
    assert not call(node, executor, LoadController, "load_controller", name="backstepping").ok
    # unload an inactive one: its gains parameters go; load + configure again: back, with the start override
    assert call(node, executor, UnloadController, "unload_controller", name="velocity").ok
    assert not manager.has_parameter("velocity.gains.Kp")
    assert call(node, executor, LoadController, "load_controller", name="velocity").ok
    assert listed(node, executor)["velocity"][0] == "unconfigured"
    assert call(node, executor, ConfigureController, "configure_controller", name="velocity").ok
    assert manager.get_parameter("velocity.gains.Kp").value == 20.0
    assert listed(node, executor)["velocity"][0] == "inactive"


def test_gains_of_a_loaded_controller_are_parameters(served):
    node, executor, manager = served
    soft = manager.manager.loaded["soft"].controller
    assert manager.get_parameter("soft.gains.Kp").value == 5.0
    bad = manager.set_parameters([Parameter("soft.gains.Kp", value=-1.0)])[0]
    assert not bad.successful and "soft.gains.Kp" in bad.reason and "[0, 1000]" in bad.reason
    bad = manager.set_parameters([Parameter("soft.gains.Kp", value="abc")])[0]
    assert not bad.successful and "Kp" in bad.reason
    assert soft.gains["Kp"] == 5.0 and manager.get_parameter("soft.gains.Kp").value == 5.0
    assert manager.set_parameters([Parameter("soft.gains.Kp", value=7.5)])[0].successful
    assert soft.gains["Kp"] == 7.5
    k1 = manager.get_parameter("soft.gains.k1").value                 # calibrated: one per actuator
    assert np.allclose(k1, soft.gains["k1"]) and len(k1) == 3
    # a reconfigure keeps the parameters' values (they are what the law uses)
    assert call(node, executor, ConfigureController, "configure_controller", name="soft").ok
    assert manager.manager.loaded["soft"].controller.gains["Kp"] == 7.5
