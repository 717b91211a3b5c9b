"""robot_state_publisher for a hydro robot (the ROS 2 route: /tf and the model for rviz2) — written by
hand, not generated from a scenario.

ros2 launch hydro_bringup view.launch.py robot:=hdhsm7 [use_sim_time:=true]

Start it beside a plant (e.g. ``ros2 launch hydro_bringup hdhsm7_open_loop.launch.py``): it reads
``joint_states`` and publishes ``/tf``, ``/tf_static`` and ``robot_description`` from the robot's URDF
(config/robots, found through the ament index by hydro_common.paths — the same text the plant
publishes). ``use_sim_time:=true`` with a lockstep plant, which publishes ``clock``.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from hydro_common.paths import read_description


def _robot_state_publisher(context):
    robot = LaunchConfiguration("robot").perform(context)
    path, desc = read_description(robot)
    if "urdf" not in desc:
        raise RuntimeError(f"{robot}: no URDF (a platform or bench description), nothing to publish")
    urdf = (path.parent / desc["urdf"]).read_text()
    sim_time = LaunchConfiguration("use_sim_time").perform(context).lower() in ("true", "1")
    return [Node(package="robot_state_publisher", executable="robot_state_publisher",
                 name="robot_state_publisher",
                 parameters=[{"robot_description": urdf, "use_sim_time": sim_time}], output="screen")]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("robot", default_value="hdhsm7", description="config/robots name or YAML path"),
        DeclareLaunchArgument("use_sim_time", default_value="false", description="true with a lockstep plant"),
        OpaqueFunction(function=_robot_state_publisher),
    ])
