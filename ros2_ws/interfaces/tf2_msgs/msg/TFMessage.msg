# tf2_msgs/msg/TFMessage as in ros2/geometry2 (jazzy): the message of /tf and /tf_static.
geometry_msgs/TransformStamped[] transforms
