# The thesis' platform (seed 001) under computed-force control (eq. 2.60–2.63, k1/k2 calibrated at
# start on the controller node's nominal model: `calibrate` in config/controllers/computed_force.yaml;
# the plant here has no mismatch, so model and machine agree) on trajectory T2, lockstep at 1 kHz: plant, trajectory, inverse-dynamics
# feedforward and controller as four processes (docs/topics.md: stamped reference and feedforward).
name: platform3_closed_loop
description: "platform3 (thesis rig, 38.5 kg load) under computed-force control on T2"
duration: 5.0
nodes:
  - name: plant
    package: hydro_sim
    executable: plant_node
    parameters: {robot: platform3, mode: lockstep, rate: 1000.0, initial_positions: [0.6, 0.0, 0.0],
                 lockstep_timeout: 30.0}   # the first run compiles the nodes' kernels
  - name: trajectory
    package: hydro_control
    executable: trajectory_node
    parameters: {robot: platform3, trajectory: T2, rate: 1000.0}
  - name: feedforward
    package: hydro_control
    executable: feedforward_node
    parameters: {robot: platform3}
  - name: controller
    package: hydro_control
    executable: controller_node
    parameters: {robot: platform3, controller: computed_force, rate: 1000.0}
