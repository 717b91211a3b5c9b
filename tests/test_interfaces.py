"""The ROS interface packages make venv builds (ros2_ws/build_interfaces.py): control_msgs'
FollowJointTrajectory, JointTolerance, JointComponentTolerance, JointTrajectoryControllerState,
tf2_msgs' TFMessage and controller_manager_msgs' controller-manager services import, have upstream's
fields, and carry upstream's type hashes — so MoveIt, ros2cli and RViz/Foxglove see the real types —
and an action goal goes across two processes."""
import ctypes
from pathlib import Path

import pytest

from conftest import PREFIX, spin_until

from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointComponentTolerance, JointTolerance, JointTrajectoryControllerState
from controller_manager_msgs.msg import ChainConnection, ControllerState
from controller_manager_msgs.srv import SwitchController
from tf2_msgs.msg import TFMessage

SERVER = Path(__file__).parent / "nodes" / "fjt_server.py"

# Upstream's type hashes (Jazzy): an external reference, not our build's output.
# - FollowJointTrajectory and its parts, JointTolerance, JointComponentTolerance: rosidl_generator_c's
#   output of an upstream control_msgs build (jazzy), committed in the public repository saahu27/aprs
#   (aprs_ws/build/control_msgs/rosidl_generator_c/control_msgs/{action,msg}/detail/*__description.c
#   and *__struct.h).
# - JointTrajectoryControllerState: the jazzy definition with speed_scaling_factor (control_msgs 5.3.0
#   and later; the build above predates it), hashed with rosbags' independent RIHS01 implementation
#   (rosbags 0.11.9, Typestore.hash_rihs01) from the upstream .msg of ros-controls/control_msgs
#   (branch jazzy). rosbags gives exactly the published hashes above from their upstream definitions,
#   and the published pre-5.3 state hash RIHS01_6cb9ac08… from the pre-5.3 definition.
# - controller_manager_msgs (ros-controls/ros2_control, branch jazzy, 4.46.0): rosbags' RIHS01 of the
#   upstream .msg/.srv files — a service's Request, Response, Event (service_msgs/ServiceEventInfo info,
#   Request[<=1] request, Response[<=1] response) and the service type (request_message,
#   response_message, event_message) registered as messages under their srv names, and ServiceEventInfo
#   with client_gid uint8[16] (rosidl's reading of the msg alias char; rosbags' typestore keeps char).
#   SwitchController's four hashes equal rosidl_generator_c's output of upstream jazzy builds committed
#   in the public repositories dhruvigoradia/ros2-warehouse-robot and nicklaus88/franka-sim
#   (build/controller_manager_msgs/rosidl_generator_c/.../srv/detail/switch_controller__description.c).
# - TFMessage: rosbags' Jazzy typestore, equal to what `ros2 topic info -v /tf` shows for
#   robot_state_publisher in public notes (and in many rmw_zenoh key expressions).
UPSTREAM = {
    "control_msgs/action/FollowJointTrajectory":
        "RIHS01_738ebcb7a2d7cfa42f9f1001cc99ce3a4383d1cfe508015d9be8485e4b1c66f6",
    "control_msgs/action/FollowJointTrajectory_Goal":
        "RIHS01_8a9060704b269608f5a340934cc26e66869dd14bdac29e2e7fd9ec8b9882d205",
    "control_msgs/action/FollowJointTrajectory_Result":
        "RIHS01_8002e99ed2c14c6faa522f2a93c26d744c5982f254f9e98ff9c6f19789bdb220",
    "control_msgs/action/FollowJointTrajectory_Feedback":
        "RIHS01_3fd0aaecf71725121ae1ff7f01098a5e0da581e672be18a6b2c286cb43d96b49",
    "control_msgs/action/FollowJointTrajectory_SendGoal":
        "RIHS01_b13789dddc325a7a962825c45e28c77d37237ec129dd0c34dc5994562938c57f",
    "control_msgs/action/FollowJointTrajectory_GetResult":
        "RIHS01_e3ceb38e3e1867c8dc0f46014df26e90eb93422f27e9e97f936e07f94be4bc8b",
    "control_msgs/action/FollowJointTrajectory_FeedbackMessage":
        "RIHS01_80398fcb9674a79081a9906e2ccf0c804dd7cb15e22e362e606ee87186beab71",
    "control_msgs/msg/JointTolerance":
        "RIHS01_c254f9cece0f3b733017b6990fd46d1326e25242d6b8844398c97d9a88e7d648",
    "control_msgs/msg/JointComponentTolerance":
        "RIHS01_739ea7566931944d33830fa10f1bf5e7a7fbdc3172bce7a7eaac642bd6e3ffa4",
    "control_msgs/msg/JointTrajectoryControllerState":
        "RIHS01_51d8dd89cc624cbe9daaeeb4d80d6de9b86168ffdc3be41fefc0953e3c26e480",
    "controller_manager_msgs/msg/ChainConnection":
        "RIHS01_2daecd1da4b171f48b291c79747657a651eb1ab8821b68e38b1c88c736bba91c",
    "controller_manager_msgs/msg/ControllerState":
        "RIHS01_9a8780ab9814b6032978a07c6c7033cf1a7894ac8d948a6fb72afea07b04cc83",
    "controller_manager_msgs/srv/ConfigureController":
        "RIHS01_b5de498113f4eabc7b932e019ca0498d67304b1ca465fe8a426ea89644865ff9",
    "controller_manager_msgs/srv/ListControllers":
        "RIHS01_4f8e36bb1fa5afdeba45c2d56ae6a2097b1493a253f961dd6290c085033bd189",
    "controller_manager_msgs/srv/LoadController":
        "RIHS01_e37f7596c50c88cf8cb7a10cd376ff7579850cc63b5e787e9c8f11981f9ab4d2",
    "controller_manager_msgs/srv/SwitchController":
        "RIHS01_d4ad10aa5da7808bc522d55d4123d8ef79de73d049d165639d7663ac37cc9895",
    "controller_manager_msgs/srv/SwitchController_Event":
        "RIHS01_4b6895b5e983daaa9f3fc5adbf26b42a4d0780ece941ac4ca5864c33063cc99d",
    "controller_manager_msgs/srv/SwitchController_Request":
        "RIHS01_d258d35c1ce6d7469e0155900202519be21f82c2641393540babd728a09cfa50",
    "controller_manager_msgs/srv/SwitchController_Response":
        "RIHS01_b7e90d1a67a2e4e3da7064ffb328cfe3111147a1a55cafaafd73b1d66681a251",
    "controller_manager_msgs/srv/UnloadController":
        "RIHS01_4055728e84c041348648d7f808c6681562000e3a9ce9fbb42c3350df25773f16",
    "tf2_msgs/msg/TFMessage":
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
}

# Upstream's fields (ros-controls/control_msgs and ros2/geometry2, jazzy), as rosidl_generator_py
# reports them.
POINT, MDOF_POINT = "trajectory_msgs/JointTrajectoryPoint", "trajectory_msgs/MultiDOFJointTrajectoryPoint"
FIELDS = {
    FollowJointTrajectory.Goal: {
        "trajectory": "trajectory_msgs/JointTrajectory",
        "multi_dof_trajectory": "trajectory_msgs/MultiDOFJointTrajectory",
        "path_tolerance": "sequence<control_msgs/JointTolerance>",
        "component_path_tolerance": "sequence<control_msgs/JointComponentTolerance>",
        "goal_tolerance": "sequence<control_msgs/JointTolerance>",
        "component_goal_tolerance": "sequence<control_msgs/JointComponentTolerance>",
        "goal_time_tolerance": "builtin_interfaces/Duration"},
    FollowJointTrajectory.Result: {"error_code": "int32", "error_string": "string"},
    FollowJointTrajectory.Feedback: {
        "header": "std_msgs/Header", "joint_names": "sequence<string>",
        "desired": POINT, "actual": POINT, "error": POINT,
        "multi_dof_joint_names": "sequence<string>",
        "multi_dof_desired": MDOF_POINT, "multi_dof_actual": MDOF_POINT, "multi_dof_error": MDOF_POINT},
    JointTolerance: {"name": "string", "position": "double", "velocity": "double", "acceleration": "double"},
    JointComponentTolerance: {"joint_name": "string", "component": "uint16", "position": "double",
                              "velocity": "double", "acceleration": "double"},
    JointTrajectoryControllerState: {
        "header": "std_msgs/Header", "joint_names": "sequence<string>",
        "reference": POINT, "feedback": POINT, "error": POINT, "output": POINT,
        "multi_dof_joint_names": "sequence<string>",
        "multi_dof_reference": MDOF_POINT, "multi_dof_feedback": MDOF_POINT, "multi_dof_error": MDOF_POINT,
        "multi_dof_output": MDOF_POINT, "speed_scaling_factor": "double"},
    TFMessage: {"transforms": "sequence<geometry_msgs/TransformStamped>"},
    ControllerState: {
        "name": "string", "state": "string", "type": "string", "is_async": "boolean", "update_rate": "uint16",
        "claimed_interfaces": "sequence<string>", "required_command_interfaces": "sequence<string>",
        "required_state_interfaces": "sequence<string>", "is_chainable": "boolean", "is_chained": "boolean",
        "exported_state_interfaces": "sequence<string>", "reference_interfaces": "sequence<string>",
        "chain_connections": "sequence<controller_manager_msgs/ChainConnection>"},
    ChainConnection: {"name": "string", "reference_interfaces": "sequence<string>"},
    SwitchController.Request: {
        "activate_controllers": "sequence<string>", "deactivate_controllers": "sequence<string>",
        "strictness": "int32", "activate_asap": "boolean", "timeout": "builtin_interfaces/Duration"},
    SwitchController.Response: {"ok": "boolean", "message": "string"},
}


@pytest.mark.parametrize("cls", list(FIELDS), ids=lambda c: c.__name__)
def test_fields_are_upstreams(cls):
    assert cls.get_fields_and_field_types() == FIELDS[cls]


def test_constants_are_upstreams():
    r = FollowJointTrajectory.Result
    assert (r.SUCCESSFUL, r.INVALID_GOAL, r.INVALID_JOINTS, r.OLD_HEADER_TIMESTAMP,
            r.PATH_TOLERANCE_VIOLATED, r.GOAL_TOLERANCE_VIOLATED) == (0, -1, -2, -3, -4, -5)
    c = JointComponentTolerance
    assert (c.X_AXIS, c.Y_AXIS, c.Z_AXIS, c.TRANSLATION, c.ROTATION) == (1, 2, 3, 4, 5)
    s = SwitchController.Request
    assert (s.BEST_EFFORT, s.STRICT, s.AUTO, s.FORCE_AUTO) == (1, 2, 3, 4)


class _TypeHash(ctypes.Structure):
    _fields_ = [("version", ctypes.c_uint8), ("value", ctypes.c_uint8 * 32)]


def built_hash(type_name: str) -> str:
    """The hash the built C type support hands to the middleware: <pkg>__<kind>__<Name>__get_type_hash
    of lib<pkg>__rosidl_generator_c.so in the venv."""
    pkg, kind, name = type_name.split("/")
    lib = ctypes.CDLL(str(PREFIX / "lib" / f"lib{pkg}__rosidl_generator_c.so"))
    get = getattr(lib, f"{pkg}__{kind}__{name}__get_type_hash")
    get.restype, get.argtypes = ctypes.POINTER(_TypeHash), [ctypes.c_void_p]
    h = get(None).contents
    return f"RIHS{h.version:02d}_{bytes(h.value).hex()}"


@pytest.mark.parametrize("type_name", list(UPSTREAM))
def test_type_hash_is_upstreams(type_name):
    assert built_hash(type_name) == UPSTREAM[type_name]


@pytest.mark.dds
def test_goal_served_and_called_across_processes(launch, ros):
    import rclpy.action
    from action_msgs.msg import GoalStatus
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectoryPoint

    server = launch.script(SERVER, "--joints", "j1", "j2")
    server.wait_for_output(lambda t: "ready" in t, 60, "ready")
    node, executor = ros
    client = rclpy.action.ActionClient(node, FollowJointTrajectory, "follow_joint_trajectory")
    tfs = []
    node.create_subscription(TFMessage, "/tf", tfs.append, 10)
    assert spin_until(executor, client.server_is_ready, 60), "no FollowJointTrajectory server in 60 s"

    def call(goal, feedbacks=0):
        """(status, result, feedback) of a goal; feedback and result travel on different topics, so
        the feedback expected may arrive after the result: waited for too (a hang guard only)."""
        feedback = []
        sent = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m.feedback))
        assert spin_until(executor, sent.done, 60), "goal not answered in 60 s"
        handle = sent.result()
        assert handle.accepted
        result = handle.get_result_async()
        assert spin_until(executor, result.done, 60), "no result in 60 s"
        spin_until(executor, lambda: len(feedback) >= feedbacks, 60)
        return result.result().status, result.result().result, feedback

    goal = FollowJointTrajectory.Goal()
    goal.trajectory.joint_names = ["j1", "j2"]
    points = [[0.1, -0.2], [0.3, 0.25], [0.5, 0.75]]
    goal.trajectory.points = [JointTrajectoryPoint(positions=p, time_from_start=Duration(sec=i + 1))
                              for i, p in enumerate(points)]
    goal.path_tolerance = [JointTolerance(name="j1", position=0.05)]
    goal.goal_time_tolerance = Duration(sec=0, nanosec=250_000_000)
    status, result, feedback = call(goal, feedbacks=1)
    assert status == GoalStatus.STATUS_SUCCEEDED
    assert result.error_code == FollowJointTrajectory.Result.SUCCESSFUL
    assert result.error_string == ("points=3 last=[0.5, 0.75] goal_time_tolerance=0.250000000 "
                                   "path_tolerance=('j1', 0.05)")
    # feedback in order; the server sends the last one just before the result, and rclpy's client
    # drops a goal's feedback once its result is in, so the tail may lose that race (never the order)
    got = [list(f.desired.positions) for f in feedback]
    assert got and got == points[:len(got)], got
    assert [list(f.actual.positions) for f in feedback] == [[p + 0.001 for p in pt] for pt in points[:len(got)]]
    assert all(list(f.joint_names) == ["j1", "j2"] for f in feedback)

    goal.trajectory.joint_names = ["j1", "j3"]
    status, result, feedback = call(goal)
    assert status == GoalStatus.STATUS_ABORTED and feedback == []
    assert result.error_code == FollowJointTrajectory.Result.INVALID_JOINTS
    assert result.error_string == "expected joints ['j1', 'j2'], got ['j1', 'j3']"

    assert spin_until(executor, lambda: tfs, 60), "no /tf message in 60 s"
    t = tfs[0].transforms[0]
    assert (t.header.frame_id, t.child_frame_id, t.transform.translation.x, t.transform.translation.y) \
        == ("world", "tool", 0.5, -0.25)
    # the hashes the other process announces on the graph are upstream's
    [tf_info] = node.get_publishers_info_by_topic("/tf")
    assert str(tf_info.topic_type_hash) == UPSTREAM["tf2_msgs/msg/TFMessage"]
    [fb_info] = node.get_publishers_info_by_topic("/follow_joint_trajectory/_action/feedback")
    assert str(fb_info.topic_type_hash) == UPSTREAM["control_msgs/action/FollowJointTrajectory_FeedbackMessage"]
