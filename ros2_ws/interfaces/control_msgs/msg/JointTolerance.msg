# control_msgs/msg/JointTolerance as in ros-controls/control_msgs (jazzy).
# How far a joint may deviate from its setpoint: 0 = unspecified (the server's default),
# -1 = no limit.
string name
float64 position      # rad or m (revolute or prismatic joint)
float64 velocity      # rad/s or m/s
float64 acceleration  # rad/s^2 or m/s^2
