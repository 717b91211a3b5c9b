"""The robot's /tf and /tf_static for rviz2 and Foxglove (the ROS 2 route) — hydro_bringup's
state_publisher in robot_state_publisher's place; written by hand, not generated from a scenario.

ros2 launch hydro_bringup view.launch.py robot:=hdhsm7 [use_sim_time:=true] [frame_prefix:=arm/]

Start it beside a plant (e.g. ``ros2 launch hydro_bringup hdhsm7_open_loop.launch.py``): it reads
``joint_states`` and publishes ``/tf`` (per joint_states, its stamp) and ``/tf_static`` from the
robot's URDF, which the node finds itself from the robot's name (config/robots through the ament
index — the text the plant latches on ``robot_description``), so this file imports nothing of
hydro. ``use_sim_time:=true`` with a lockstep plant, which publishes ``clock``. A robot without a
URDF (platform3, hydroid_bench) is refused by the node in one line.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("robot", default_value="hdhsm7", description="config/robots name or YAML path"),
        DeclareLaunchArgument("use_sim_time", default_value="false", description="true with a lockstep plant"),
        DeclareLaunchArgument("frame_prefix", default_value="", description="prepended to every TF frame name"),
        Node(package="hydro_bringup", executable="state_publisher", name="state_publisher",
             parameters=[{"robot": LaunchConfiguration("robot"),
                          "use_sim_time": LaunchConfiguration("use_sim_time"),
                          "frame_prefix": LaunchConfiguration("frame_prefix")}],
             output="screen"),
    ])
