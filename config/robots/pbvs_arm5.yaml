# pbvs_arm5 — seed 003: 5-DOF articulated hydraulic arm (swing, big arm, small arm, wrist, gripper).
# The seed's D-H table (its Table 1) was lost; this D-H table is chosen so that the forward
# kinematics are exactly the seed's eq. 25:
#   x = (a1 + a2 C2 + a3 C23 + a4 C234) S1,  y = (…) C1,  z = a2 S2 + a3 S23 + a4 S234
# (q1 measured from the y axis towards x: theta1 = π/2 − q1, hence direction −1 and offset π/2;
# the wrist row has alpha = π/2 and offset π/2 so that joint 5, the gripper roll, turns about the
# pointing direction and d5 = a4 is the wrist-to-gripper length).  Units: SI.
# ASSUMED: a1 = 0.12, a2 = 0.65, a3 = 0.55, a4 = 0.20 m; masses and inertias.
# URDF generated: `python tools/gen_urdf.py pbvs_arm5`.
name: pbvs_arm5
source: "seed 003 (PBVS for a multi-joint hydraulic manipulator), eq. 1, 25; D-H values assumed"
urdf: pbvs_arm5.urdf
base_link: base_link
ee_frame: ee
gravity: [0.0, 0.0, -9.81]
kinematics:
  convention: dh
  joint_names: [swing, big_arm, small_arm, wrist, gripper]
  dh:
    a: [0.12, 0.65, 0.55, 0.0, 0.0]
    alpha: [1.5707963267948966, 0.0, 0.0, 1.5707963267948966, 0.0]
    d: [0.0, 0.0, 0.0, 0.0, 0.20]
    theta_offset: [1.5707963267948966, 0.0, 0.0, 1.5707963267948966, 0.0]
    direction: [-1.0, 1.0, 1.0, 1.0, 1.0]
  limits:
    position: [[-2.6, 2.6], [-1.2, 1.5], [-2.6, 0.1], [-2.6, 2.6], [-3.1, 3.1]]
    velocity: [1.0, 1.0, 1.0, 1.5, 2.0]
    effort: [3000.0, 6000.0, 4000.0, 1000.0, 200.0]
links:   # com and primitive axes in D-H frame i (ASSUMED)
  - {name: swing_link, mass: 8.0, com: [-0.06, 0.0, 0.0], cylinder: {radius: 0.08, length: 0.15, axis: y}}
  - {name: big_arm_link, mass: 10.0, com: [-0.325, 0.0, 0.0], cylinder: {radius: 0.05, length: 0.65, axis: x}}
  - {name: small_arm_link, mass: 6.0, com: [-0.275, 0.0, 0.0], cylinder: {radius: 0.04, length: 0.55, axis: x}}
  - {name: wrist_link, mass: 2.0, com: [0.0, 0.0, 0.05], cylinder: {radius: 0.04, length: 0.10, axis: z}}
  - {name: gripper_link, mass: 1.5, com: [0.0, 0.0, -0.08], box: {size: [0.10, 0.06, 0.16]}}
actuators:   # swing motor, two boom cylinders on linkages (geometry ASSUMED), wrist and gripper motors
  - {joint: swing, name: S1, type: swing_motor, transmission: {type: direct}}
  - {joint: big_arm, name: C2, type: cylinder,
     transmission: {type: linkage, a: 0.15, b: 0.35, phi0: 1.5707963267948966}}
  - {joint: small_arm, name: C3, type: cylinder,
     transmission: {type: linkage, a: 0.12, b: 0.30, phi0: 2.75}}
  - {joint: wrist, name: W4, type: swing_motor, transmission: {type: direct}}
  - {joint: gripper, name: G5, type: swing_motor, transmission: {type: direct}}
# Hydraulic actuators (hydro_sim), ASSUMED for a 5-DOF laboratory arm at 100 bar (the seed gives
# only ±10 V valves): x = l − retracted_length on the two boom cylinders, motors direct. Dead and
# motor chamber volumes include about 1 m of 10 mm hose per port (≈ 80 cm³).
hydraulics:
  fluid: {bulk_modulus: 1.4e9, tank_pressure: 1.0e5, laminar_transition: 1.0e5}   # laminar below 1 bar (1 % of P_s)
  supply: {type: constant, pressure: 1.0e7}
  actuators:
    S1: {type: motor, displacement_cm3_rev: 50.0, volume_a: 2.5e-4, volume_b: 2.5e-4,
         friction: {coulomb: 2.0, viscous: 1.0},
         valve: {rated_flow: 1.7e-4, rated_pressure_drop: 3.5e6, dynamics: {order: 2, omega_n: 400.0, zeta: 0.7}}}
    C2: {type: cylinder, bore: 0.04, rod: 0.022, stroke: 0.30, retracted_length: 0.21,
         dead_volume_a: 8.0e-5, dead_volume_b: 8.0e-5,
         friction: {coulomb: 50.0, viscous: 500.0},
         valve: {rated_flow: 2.5e-4, rated_pressure_drop: 3.5e6, dynamics: {order: 2, omega_n: 400.0, zeta: 0.7}}}
    C3: {type: cylinder, bore: 0.04, rod: 0.022, stroke: 0.24, retracted_length: 0.18,
         dead_volume_a: 8.0e-5, dead_volume_b: 8.0e-5,
         friction: {coulomb: 50.0, viscous: 500.0},
         valve: {rated_flow: 2.5e-4, rated_pressure_drop: 3.5e6, dynamics: {order: 2, omega_n: 400.0, zeta: 0.7}}}
    W4: {type: motor, displacement_cm3_rev: 20.0, volume_a: 1.2e-4, volume_b: 1.2e-4,
         friction: {coulomb: 1.0, viscous: 0.5},
         valve: {rated_flow: 8.0e-5, rated_pressure_drop: 3.5e6, dynamics: {order: 2, omega_n: 400.0, zeta: 0.7}}}
    G5: {type: motor, displacement_cm3_rev: 10.0, volume_a: 1.0e-4, volume_b: 1.0e-4,
         friction: {coulomb: 0.5, viscous: 0.2},
         valve: {rated_flow: 4.0e-5, rated_pressure_drop: 3.5e6, dynamics: {order: 2, omega_n: 400.0, zeta: 0.7}}}
# Sensors (hydro_sim.sensors; `ideal` built in). `rig`: seed 003's platform (§5: "joint angle
# sensors, high-performance servo valve, high precision pressure sensors", a Quanser acquisition
# card). ASSUMED (the seed gives no numbers): 16-bit conversion of the joint angles over a turn
# (95.9 µrad), 10 µm on the cylinders, 0.2 bar pressure noise, the card's 16-bit D/A over ±10 V
# (0.31 mV), no velocity sensors, one 1 ms step of delay on the measurements.
sensors:
  rig:
    source: "seed 003 §5 (joint angle and pressure sensors, Quanser card); resolutions and noise ASSUMED"
    revolute: {resolution: 9.587e-5}
    motor: {resolution: 9.587e-5}
    cylinder: {resolution: 1.0e-5}
    joint_velocity: {measured: false}
    actuator_velocity: {measured: false}
    pressure: {noise: 2.0e+4}
    valve: {resolution: 3.05e-4}
    measurement_delay: 1
