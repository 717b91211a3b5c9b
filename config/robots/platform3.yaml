# platform3 — seed 001 (thesis, NCTU): 3-DOF hydraulic parallel platform, pose q = (z, α, β),
# W_R_P = R_y(β)·R_x(α) (eq. 2.8); a triangular support locks x, y and the rotation about z.
# Units: SI (the thesis' mm converted here). Loaded by hydro_dynamics.parallel.load_platform.
#
# From Table 4.3: piston 6.5 kg, cylinder 7.3 kg, platform 8.5 kg with I_xx, I_yy, I_zz
# 0.4538, 0.7938, 1.2467 kg·m², platform and base joint circles Ø800 mm with joints 120° apart,
# payload 38.5 kg. From the text of §4.1: stroke 400 mm, 500 mm cylinder length at the start
# (= fully retracted here), supply 10 bar, valves ±10 V.
# ASSUMED (lost from Tables 2.1/2.2/4.3 or never given): the angular position of joint 1 (90°),
# base joints in the z = 0 plane directly below the platform joints, the leg parts' centres of mass
# and transverse inertias (slender bodies: no spin inertia, so the universal joints carry no
# reaction moment), the payload's centre of mass and box inertia.
type: parallel_platform
name: platform3
source: "seed 001 (thesis) ch. 2, §4.1 and Table 4.3"
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 8.5
  com: [0.0, 0.0, 0.0]                 # the frame P sits at the platform's mass centre (thesis §2.1)
  inertia: [[0.4538, 0.0, 0.0], [0.0, 0.7938, 0.0], [0.0, 0.0, 1.2467]]
  joint_radius: 0.4                    # Ø800 mm
base:
  joint_radius: 0.4                    # Ø800 mm, in the plane z = 0 (ASSUMED)
joint_angles_deg: [90.0, 210.0, 330.0] # 120° apart; first one ASSUMED
legs:
  min_length: 0.5                      # 500 mm at the start, fully retracted (ASSUMED to be the minimum)
  stroke: 0.4                          # max length 0.9 m
  cylinder: {mass: 7.3, com_from_base: 0.25, inertia_transverse: 0.16}     # lower part; com and inertia ASSUMED
  piston: {mass: 6.5, com_from_platform: 0.30, inertia_transverse: 0.20}   # upper part; com and inertia ASSUMED
payload:
  mass: 38.5
  com: [0.0, 0.0, 0.10]                # ASSUMED: 0.10 m above the platform's mass centre
  box: {size: [0.30, 0.30, 0.20]}      # ASSUMED inertia of a solid box
# Hydraulic legs (hydro_sim): thesis rig — 10 bar supply, ±10 V valves with 100 Hz bandwidth
# (first order, τ = 1/(2π·100 Hz)); bore/rod from `hydro-size platform3 all --supply-pressure 10bar`
# rounded up; valve flow, dead volumes and friction ASSUMED. x_i = l_i − 0.5 m (retracted length).
hydraulics:
  fluid: {bulk_modulus: 1.2e9, tank_pressure: 1.0e5, laminar_transition: 5.0e4}
  supply: {type: constant, pressure: 1.1e6}
  actuators:
    leg1: &leg
      type: cylinder
      bore: 0.032
      rod: 0.018
      stroke: 0.4
      retracted_length: 0.5
      dead_volume_a: 2.0e-4      # includes the hoses
      dead_volume_b: 2.0e-4
      leakage: {internal: 1.0e-12}
      friction: {coulomb: 20.0, static: 30.0, stribeck_velocity: 0.005, viscous: 200.0}
      end_stop: {enabled: true}              # rigid, inelastic (hydro_sim.actuator docstring)
      valve: {rated_flow: 1.0e-4, rated_pressure_drop: 3.5e5, input_range: 10.0,
              dynamics: {order: 1, time_constant: 0.0016}}
    leg2: *leg
    leg3: *leg
# Sensors (hydro_sim.sensors; `ideal`, the exact plant outputs, is built in). `rig`: the thesis rig
# of §4.1 — piston lengths from potentiometer scales read by a PCI-9111 A/D card, the valves driven
# by an ACL-6128 D/A card, controller sampling 10 ms (the experiments' `every`), no velocity, pressure
# or spool sensors (velocities are estimated from the lengths: hydro_control.estimation).
# ASSUMED (the thesis gives no numbers): 12-bit conversion over the 400 mm stroke (0.0977 mm per
# count), 0.05 mm of potentiometer noise, the D/A's 12 bits over ±10 V (4.88 mV), one 1 ms step of
# conversion and computation delay before the valves; the pose (z, α, β) — forward kinematics of the
# lengths on the rig — read with the same resolution in z and 0.12 mrad noise in α, β.
sensors:
  rig:
    source: "seed 001 §4.1 (potentiometers, PCI-9111 A/D, ACL-6128 D/A); resolutions and noise ASSUMED"
    cylinder: {resolution: 9.77e-5, noise: 5.0e-5}
    prismatic: {resolution: 9.77e-5, noise: 5.0e-5}
    revolute: {noise: 1.2e-4}
    joint_velocity: {measured: false}
    actuator_velocity: {measured: false}
    pressure: {measured: false}
    spool_measured: false
    valve: {resolution: 4.88e-3}
    actuation_delay: 1
