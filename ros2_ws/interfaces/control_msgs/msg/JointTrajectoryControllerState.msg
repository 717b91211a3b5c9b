# control_msgs/msg/JointTrajectoryControllerState as in ros-controls/control_msgs (jazzy, 5.3 and
# later, with speed_scaling_factor): the state a joint trajectory controller publishes.
# header.stamp: the controller's update time
std_msgs/Header header

string[] joint_names
trajectory_msgs/JointTrajectoryPoint reference   # the setpoint (desired state)
trajectory_msgs/JointTrajectoryPoint feedback    # the latest measurement
trajectory_msgs/JointTrajectoryPoint error       # reference - feedback
trajectory_msgs/JointTrajectoryPoint output      # the controller's output

string[] multi_dof_joint_names
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_reference
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_feedback
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_error
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_output
# the speed scaling the trajectory is executed with
float64 speed_scaling_factor
