# Seed 003's visual servoing, the whole loop as four processes in lockstep at 1 kHz (docs/topics.md
# "Camera and PBVS"): the pbvs_arm5 plant, the eye-in-hand RGB-D camera (20 Hz, a frame every 50
# steps from that step's state), the PBVS node (ArUco → velocity-limited interpolation →
# well-constrained IK → B-spline) and the backstepping controller. The target (an ArUco marker,
# config/vision/pbvs_arm5.yaml) runs working condition I's circle for 10 s, then rests (motion
# wc1_continuous: eq. 49 with sine and cosine exchanged, so no jump at 10 s); the arm
# starts 0.2 m from its goal 0.5 m above the target. The camera images are not recorded
# (≈ 40 MB/s); everything else is.
name: pbvs_arm5_closed_loop
description: "pbvs_arm5: camera → PBVS → backstepping → hydraulic plant, target on seed 003's circle"
duration: 12.0
record_exclude: ["^/camera/(image_raw|depth/image_raw)$"]
nodes:
  - name: plant
    package: hydro_sim
    executable: plant_node
    parameters: {robot: pbvs_arm5, mode: lockstep, rate: 1000.0, lockstep_timeout: 30.0,
                 initial_positions: [0.362544, 1.157426, -2.278247, -0.449975, 0.0]}
  - name: camera
    package: hydro_sim
    executable: camera_node
    parameters: {config: pbvs_arm5, motion: wc1_continuous, rate: 1000.0}
  - name: pbvs
    package: hydro_vision
    executable: pbvs_node
    parameters: {config: pbvs_arm5, planner: bspline, rate: 1000.0, mode: lockstep}
  - name: controller
    package: hydro_control
    executable: controller_node
    parameters: {robot: pbvs_arm5, controller: backstepping, rate: 1000.0, mode: lockstep}
