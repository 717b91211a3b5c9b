"""pbvs_arm5: camera → PBVS → backstepping → hydraulic plant, target on seed 003's circle — generated from config/scenarios/pbvs_arm5_closed_loop.yaml by tools/gen_launch.py.

ros2 launch hydro_bringup pbvs_arm5_closed_loop.launch.py [NAME:=VALUE ...]   (--show-args: the arguments)

Arguments (default: the scenario's): robot, controller, gains, namespace, use_sim_time, record, bag, tf.
Nothing of hydro is imported here: the nodes read their configuration themselves, and the recorder
is the `hydro` executable. The recorder starts first, but the plant is not held for it as `hydro
launch --record` holds it (paused until the recorder has matched every topic), so a bag may lack
the first steps.
"""
import time

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, ExecuteProcess, LogInfo, RegisterEventHandler, TimerAction
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessStart
from launch.events import Shutdown, matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node, PushRosNamespace
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from launch_ros.substitutions import ExecutableInPackage
from lifecycle_msgs.msg import Transition


def managed(node, name):
    """``node`` (a LifecycleNode started with autostart false, named ``name``) configured when its
    process starts and activated once it is inactive (launch_ros' lifecycle example)."""
    def change(transition):
        return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node), transition_id=transition))
    return [RegisterEventHandler(OnStateTransition(target_lifecycle_node=node, goal_state='inactive',
                                                   entities=[change(Transition.TRANSITION_ACTIVATE)])),
            # a configure that fails (its reason is in the node's log) ends the launch, as hydro launch does:
            # the loop cannot run without the node
            RegisterEventHandler(OnStateTransition(
                target_lifecycle_node=node, start_state='configuring', goal_state='unconfigured',
                # (after a second: the configure's answer, still on its way to launch_ros, is taken first)
                entities=[TimerAction(period=1.0, actions=[
                    LogInfo(msg=f'{name}: configure failed (its log says why): stopping the launch'),
                    EmitEvent(event=Shutdown(reason=f'{name}: configure failed (its log says why)'))])])),
            RegisterEventHandler(OnProcessStart(target_action=node, on_start=[change(Transition.TRANSITION_CONFIGURE)])),
            node]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('robot', default_value='pbvs_arm5',
                              description='config/robots name or YAML path of every node that takes a robot'),
        DeclareLaunchArgument('controller', default_value='backstepping',
                              description="the controller node's law (hydro_control.registry name)"),
        DeclareLaunchArgument('gains', default_value='',
                              description="the controller's gains_file (path or config/controllers name; '' = its default file)"),
        DeclareLaunchArgument('namespace', default_value='',
                              description='ROS namespace of every node'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description="the nodes but the plant (the clock's source) on the plant's /clock"),
        DeclareLaunchArgument('record', default_value='false',
                              description="true: also record every topic with `hydro bag record -a` into 'bag'"),
        DeclareLaunchArgument('bag', default_value=time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S'),
                              description="the recording's folder (created; must not exist)"),
        DeclareLaunchArgument('tf', default_value='true',
                              description="start hydro_bringup's state_publisher: /tf and /tf_static of the robot"),
        PushRosNamespace(LaunchConfiguration('namespace')),
        ExecuteProcess(cmd=[ExecutableInPackage('hydro', 'hydro_bringup'), 'bag', 'record', '-o',
                            LaunchConfiguration('bag'), '-a', '-x', '^/camera/(image_raw|depth/image_raw)$'],
                       output='screen', condition=IfCondition(LaunchConfiguration('record'))),
        *managed(LifecycleNode(package='hydro_sim',
                               executable='plant_node',
                               name='plant',
                               namespace='',
                               parameters=[{'robot': LaunchConfiguration('robot'),
                                            'mode': 'lockstep',
                                            'rate': 1000.0,
                                            'lockstep_timeout': 30.0,
                                            'initial_positions': [0.362544, 1.157426, -2.278247, -0.449975, 0.0],
                                            'autostart': False}],
                               output='screen'), 'plant'),
        Node(package='hydro_sim',
             executable='camera_node',
             name='camera',
             parameters=[{'config': 'pbvs_arm5',
                          'motion': 'wc1_continuous',
                          'rate': 1000.0,
                          'use_sim_time': LaunchConfiguration('use_sim_time')}],
             remappings=[('/clock', 'clock')],
             output='screen'),
        *managed(LifecycleNode(package='hydro_vision',
                               executable='pbvs_node',
                               name='pbvs',
                               namespace='',
                               parameters=[{'config': 'pbvs_arm5',
                                            'planner': 'bspline',
                                            'rate': 1000.0,
                                            'mode': 'lockstep',
                                            'use_sim_time': LaunchConfiguration('use_sim_time'),
                                            'autostart': False}],
                               remappings=[('/clock', 'clock')],
                               output='screen'), 'pbvs'),
        *managed(LifecycleNode(package='hydro_control',
                               executable='controller_node',
                               name='controller',
                               namespace='',
                               parameters=[{'robot': LaunchConfiguration('robot'),
                                            'controller': LaunchConfiguration('controller'),
                                            'rate': 1000.0,
                                            'mode': 'lockstep',
                                            'gains_file': LaunchConfiguration('gains'),
                                            'use_sim_time': LaunchConfiguration('use_sim_time'),
                                            'autostart': False}],
                               remappings=[('/clock', 'clock')],
                               output='screen'), 'controller'),
        Node(package='hydro_bringup',
             executable='state_publisher',
             name='state_publisher',
             parameters=[{'robot': LaunchConfiguration('robot'), 'use_sim_time': LaunchConfiguration('use_sim_time')}],
             remappings=[('/clock', 'clock')],
             condition=IfCondition(LaunchConfiguration('tf')),
             output='screen'),
    ])
