"""state_publisher — what robot_state_publisher does for RViz and Foxglove (it is not on PyPI): the
robot's ``/tf`` from its URDF and ``joint_states``, ``/tf_static`` for the fixed joints.

Parameters: ``robot`` (config/robots name or YAML path; its URDF is read through hydro_common.paths
and generated from the YAML as the model is, so a launch file passes a name and imports nothing),
``robot_description`` (URDF text; when given it is used instead of ``robot``), ``frame_prefix``
(prepended to every frame name, as robot_state_publisher's), ``use_sim_time`` (rclpy's own).

Every ``joint_states`` message gives one ``/tf`` message (tf2_msgs/TFMessage) with the transform
parent_link → child_link of each movable joint (mimic joints included), stamped with the message's
stamp; a malformed one (a joint missing, a position count that disagrees, a non-finite position) is
refused and counted with its reason (logged at most once a second, on ``/diagnostics``). The fixed
joints go out once on ``/tf_static``: reliable, transient local, depth 1, as tf2_ros'
StaticTransformBroadcaster publishes them (a late subscriber still gets them). ``/tf`` and
``/tf_static`` are absolute names, as tf2_ros' broadcasters use: a namespace does not move them.
The transforms are hydro_dynamics.tf_tree's (Pinocchio on the URDF).
"""
from __future__ import annotations

import sys

from geometry_msgs.msg import TransformStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from hydro_common.errors import ModelError
from hydro_common.node import Health, declare, run_node
from hydro_common.paths import read_description
from hydro_dynamics.robot import robot_urdf
from hydro_dynamics.tf_tree import TfTree

#: tf2_ros' DynamicBroadcasterQoS and StaticBroadcasterQoS
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
TF_STATIC_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def robot_description(robot: str) -> str:
    """The URDF text of a config/robots name or YAML path (ValueError: a robot without one)."""
    path, desc = read_description(robot)
    if "urdf" not in desc or "kinematics" not in desc:
        raise ModelError(f"robot {robot!r}: no URDF (a platform or bench description), no TF to publish")
    return robot_urdf(desc, path.parent, path)[1]


def transform_message(t, stamp, prefix: str) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = prefix + t.parent
    msg.child_frame_id = prefix + t.child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = t.translation
    r = msg.transform.rotation
    r.x, r.y, r.z, r.w = t.rotation
    return msg


class StatePublisherNode(Node):
    def __init__(self):
        super().__init__("state_publisher")
        robot = declare(self, "robot", "hdhsm7", "config/robots name or YAML path (start only)")
        text = declare(self, "robot_description", "", "URDF text; used instead of 'robot' when given (start only)")
        self.prefix = declare(self, "frame_prefix", "", "prepended to every frame name (start only)")
        self.tree = TfTree(text or robot_description(robot))
        self.health = Health(self)
        self.pub = self.health.publisher(TFMessage, "/tf", TF_QOS)     # (a publish Ctrl-C interrupts: a clean stop)
        self.pub_static = self.health.publisher(TFMessage, "/tf_static", TF_STATIC_QOS)
        now = self.get_clock().now().to_msg()
        self.pub_static.publish(TFMessage(transforms=[transform_message(t, now, self.prefix) for t in self.tree.fixed]))
        self.create_subscription(JointState, "joint_states", self._on_joints,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        source = "robot_description" if text else repr(robot)
        self.get_logger().info(f"{source}: {len(self.tree.movable)} movable joints on /tf per joint_states, "
                               f"{len(self.tree.fixed)} fixed on /tf_static")

    def _on_joints(self, msg):
        try:
            q = self.tree.read(msg.name, msg.position)
        except ValueError as exc:
            self.health.count("joint_states rejected", str(exc))
            return
        stamp = msg.header.stamp
        self.pub.publish(TFMessage(transforms=[transform_message(t, stamp, self.prefix) for t in self.tree.moving(q)]))


def main(args=None):
    return run_node(StatePublisherNode, "state_publisher", args)


if __name__ == "__main__":
    sys.exit(main())
