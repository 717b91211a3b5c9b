"""hdhsm7 hydraulic plant (seed 000 arm, 250 bar power unit) with 0.5 Hz valve sines — generated from config/scenarios/hdhsm7_open_loop.yaml by tools/gen_launch.py.

ros2 launch hydro_bringup hdhsm7_open_loop.launch.py [NAME:=VALUE ...]   (--show-args: the arguments)

Arguments (default: the scenario's): robot, namespace, use_sim_time, record, bag, tf.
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
        DeclareLaunchArgument('robot', default_value='hdhsm7',
                              description='config/robots name or YAML path of every node that takes a robot'),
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
                            LaunchConfiguration('bag'), '-a'],
                       output='screen', condition=IfCondition(LaunchConfiguration('record'))),
        *managed(LifecycleNode(package='hydro_sim',
                               executable='plant_node',
                               name='plant',
                               namespace='',
                               parameters=[{'robot': LaunchConfiguration('robot'),
                                            'mode': 'lockstep',
                                            'rate': 1000.0,
                                            'autostart': False}],
                               output='screen'), 'plant'),
        Node(package='hydro_bringup',
             executable='valve_signal_node',
             name='valve_signal',
             parameters=[{'signal': 'sine',
                          'frequency': 0.5,
                          'amplitude': [1.0, 2.0, 2.0, 1.0, 2.0, 2.0, 2.0],
                          'use_sim_time': LaunchConfiguration('use_sim_time')}],
             remappings=[('/clock', 'clock')],
             output='screen'),
        Node(package='hydro_bringup',
             executable='state_publisher',
             name='state_publisher',
             parameters=[{'robot': LaunchConfiguration('robot'), 'use_sim_time': LaunchConfiguration('use_sim_time')}],
             remappings=[('/clock', 'clock')],
             condition=IfCondition(LaunchConfiguration('tf')),
             output='screen'),
    ])
