"""pbvs_arm5: camera → PBVS → backstepping → hydraulic plant, target on seed 003's circle — generated from config/scenarios/pbvs_arm5_closed_loop.yaml by tools/gen_launch.py.

ros2 launch hydro_bringup pbvs_arm5_closed_loop.launch.py
"""
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    return LaunchDescription([
        Node(package='hydro_sim',
             executable='plant_node',
             name='plant',
             parameters=[{'robot': 'pbvs_arm5',
 'mode': 'lockstep',
 'rate': 1000.0,
 'lockstep_timeout': 30.0,
 'initial_positions': [0.362544, 1.157426, -2.278247, -0.449975, 0.0]}],
             output='screen'),
        Node(package='hydro_sim',
             executable='camera_node',
             name='camera',
             parameters=[{'config': 'pbvs_arm5', 'motion': 'wc1_continuous', 'rate': 1000.0}],
             output='screen'),
        Node(package='hydro_vision',
             executable='pbvs_node',
             name='pbvs',
             parameters=[{'config': 'pbvs_arm5',
 'planner': 'bspline',
 'rate': 1000.0,
 'mode': 'lockstep'}],
             output='screen'),
        Node(package='hydro_control',
             executable='controller_node',
             name='controller',
             parameters=[{'robot': 'pbvs_arm5',
 'controller': 'backstepping',
 'rate': 1000.0,
 'mode': 'lockstep'}],
             output='screen'),
    ])
