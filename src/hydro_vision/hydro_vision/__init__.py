"""hydro_vision — position-based visual servoing of seed 003 (no rclpy outside its nodes): the
velocity-limited interpolation and goal offset (``interpolation``, eq. 23–24), the well-constrained
IK of pbvs_arm5 with its closed-form kinematics (``ik``, eq. 25–26), the real-time uniform B-spline
planner (``bspline``, eq. 27–29), the interaction-matrix baseline (``baseline``, eq. 48) and the
pipeline the PBVS node and the experiments call (``pbvs``: ``PbvsPlanner``, ``BaselinePlanner``)."""
