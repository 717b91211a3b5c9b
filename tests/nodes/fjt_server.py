"""Test-only FollowJointTrajectory server (separate process) for tests/test_interfaces.py: the built
control_msgs and tf2_msgs interfaces across processes, not hydro's trajectory controller.

A goal naming exactly --joints is followed point by point: one feedback per point (desired = the
point, actual = the point with every position + 0.001), then SUCCESSFUL with an error_string that
restates what arrived (points, last positions, goal_time_tolerance, first path tolerance). Any other
joint list is aborted with INVALID_JOINTS naming both lists. /tf carries one transform world -> tool.
Prints 'ready' once the server and the publisher exist."""
import argparse
import sys

import rclpy
from control_msgs.action import FollowJointTrajectory
from geometry_msgs.msg import TransformStamped
from rclpy.action import ActionServer
from rclpy.node import Node
from tf2_msgs.msg import TFMessage
from trajectory_msgs.msg import JointTrajectoryPoint

from hydro_common.node import spin_node


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--joints", nargs="+", required=True)
    args, ros_args = parser.parse_known_args()
    rclpy.init(args=ros_args)
    node = Node("test_fjt_server")

    def execute(goal_handle):
        goal = goal_handle.request
        result = FollowJointTrajectory.Result()
        names = list(goal.trajectory.joint_names)
        if names != args.joints:
            goal_handle.abort()
            result.error_code = FollowJointTrajectory.Result.INVALID_JOINTS
            result.error_string = f"expected joints {args.joints}, got {names}"
            return result
        for point in goal.trajectory.points:
            feedback = FollowJointTrajectory.Feedback(joint_names=names, desired=point)
            feedback.actual = JointTrajectoryPoint(positions=[p + 0.001 for p in point.positions],
                                                   time_from_start=point.time_from_start)
            goal_handle.publish_feedback(feedback)
        goal_handle.succeed()
        last = list(goal.trajectory.points[-1].positions) if goal.trajectory.points else []
        tol = goal.path_tolerance[0] if goal.path_tolerance else None
        result.error_code = FollowJointTrajectory.Result.SUCCESSFUL
        result.error_string = (f"points={len(goal.trajectory.points)} last={last} "
                               f"goal_time_tolerance={goal.goal_time_tolerance.sec}.{goal.goal_time_tolerance.nanosec:09d} "
                               f"path_tolerance={(tol.name, tol.position) if tol else None}")
        return result

    ActionServer(node, FollowJointTrajectory, "follow_joint_trajectory", execute)
    tf_pub = node.create_publisher(TFMessage, "/tf", 10)
    transform = TransformStamped(child_frame_id="tool")
    transform.header.frame_id = "world"
    transform.transform.translation.x, transform.transform.translation.y = 0.5, -0.25
    node.create_timer(0.1, lambda: tf_pub.publish(TFMessage(transforms=[transform])))
    print("ready", flush=True)
    try:
        spin_node(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
