"""state_publisher (hydro_bringup, robot_state_publisher's job) as a process beside a realtime
plant: the /tf it publishes for a joint_states message equals hydro_dynamics.tf_tree at that
message's positions (stamp for stamp), /tf_static reaches a subscriber that joins late (transient
local) with the fixed joints, and a malformed joint_states is refused with its reason in the log."""
import time

import numpy as np
import pytest

from conftest import spin_until
from hydro_dynamics.robot import load_robot
from hydro_dynamics.tf_tree import TfTree

pytestmark = [pytest.mark.dds, pytest.mark.timeout(180)]


def _matrix(ts):
    x, y, z, w = (ts.transform.rotation.x, ts.transform.rotation.y, ts.transform.rotation.z, ts.transform.rotation.w)
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z
    return T


def test_tf_of_a_running_plant_equals_the_tree(launch, ros):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from tf2_msgs.msg import TFMessage

    robot = load_robot("pbvs_arm5")
    tree = TfTree(robot.urdf_text)
    # a realtime plant at 200 Hz, its valves driven by 2 Hz sines
    launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime", "-p", "rate:=200.0",
           "-p", "initial_positions:=[0.3, 0.9, -1.8, -0.4, 0.2]")
    launch("hydro_bringup", "valve_signal_node", "-p", "signal:=sine", "-p", "frequency:=2.0", "-p", "amplitude:=[3.0]")
    publisher = launch("hydro_bringup", "state_publisher", "-p", "robot:=pbvs_arm5", "-p", "frame_prefix:=arm/")
    publisher.wait_for_output(lambda t: "/tf_static" in t, 120, "its start line")
    node, executor = ros
    joints, tfs = {}, []

    def on_joints(msg):
        joints[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = (list(msg.name), list(msg.position))

    node.create_subscription(JointState, "joint_states", on_joints, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(TFMessage, "/tf", tfs.append, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))

    def matched():
        """50 /tf messages of a stamp seen on joint_states, the arm moving between them (the valve
        signal may start after the first ones)."""
        stamps = {(m.transforms[0].header.stamp.sec, m.transforms[0].header.stamp.nanosec) for m in tfs}
        both = stamps & joints.keys()
        return len(both) >= 50 and np.ptp([joints[k][1] for k in both], axis=0).max() > 1e-3

    assert spin_until(executor, matched, 90), f"{len(tfs)} /tf and {len(joints)} joint_states in 90 s"
    worst, compared, moved = 0.0, 0, []
    for msg in tfs:
        key = (msg.transforms[0].header.stamp.sec, msg.transforms[0].header.stamp.nanosec)
        if key not in joints:
            continue
        q = tree.read(*joints[key])
        moved.append(q)
        expected = tree.moving(q)
        assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == \
            [("arm/" + e.parent, "arm/" + e.child) for e in expected]
        assert all((t.header.stamp.sec, t.header.stamp.nanosec) == key for t in msg.transforms)
        worst = max(worst, max(np.abs(_matrix(t) - e.matrix).max() for t, e in zip(msg.transforms, expected)))
        compared += 1
    assert compared >= 50 and worst <= 1e-12, (compared, worst)     # (the quaternion's round-off only)
    assert np.ptp(np.array(moved), axis=0).max() > 1e-3              # the arm moved meanwhile

    # /tf_static: a subscriber joining now still gets the fixed joint (transient local, depth 1)
    static = []
    node.create_subscription(TFMessage, "/tf_static", static.append, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert spin_until(executor, lambda: static, 30), "no /tf_static"
    [fixed] = static[0].transforms
    assert (fixed.header.frame_id, fixed.child_frame_id) == ("arm/gripper_link", "arm/ee")
    np.testing.assert_allclose(_matrix(fixed), tree.fixed[0].matrix, atol=1e-15)
    [info] = node.get_publishers_info_by_topic("/tf_static")
    assert info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL     # (discovery carries no depth)
    assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE


def test_malformed_joint_states_are_refused_with_the_reason(launch, ros):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from tf2_msgs.msg import TFMessage

    publisher = launch("hydro_bringup", "state_publisher", "-p", "robot:=ur5")
    publisher.wait_for_output(lambda t: "/tf_static" in t, 120, "its start line")
    node, executor = ros
    tfs = []
    node.create_subscription(TFMessage, "/tf", tfs.append, 10)
    pub = node.create_publisher(JointState, "joint_states", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 60)
    names = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
    pub.publish(JointState(name=names[:5], position=[0.0] * 5))
    publisher.wait_for_output(lambda t: "joint_states rejected" in t, 30, "the rejection")
    assert "missing ['wrist_3_joint']" in publisher.log()
    time.sleep(1.1)                      # the next kind of rejection logs after the throttle's second
    pub.publish(JointState(name=names, position=[0.0, float("nan"), 0, 0, 0, 0]))
    publisher.wait_for_output(lambda t: "non-finite position nan (shoulder_lift_joint)" in t, 30, "the NaN rejection")
    pub.publish(JointState(name=names, position=[0.1] * 6))         # a good one is published (only it:
    assert spin_until(executor, lambda: tfs, 30), "no /tf for a good joint_states"
    assert len(tfs) == 1 and len(tfs[0].transforms) == 6            # in order after the bad ones)


def test_a_robot_without_urdf_is_refused_in_one_line(launch):
    publisher = launch("hydro_bringup", "state_publisher", "-p", "robot:=platform3")
    assert publisher.wait_exit(120) == 2
    log = publisher.log()
    assert "robot 'platform3': no URDF" in log and "Traceback" not in log
