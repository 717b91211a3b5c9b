# hdhsm7 — seed 000: 7-DOF heavy-duty hydraulic serial manipulator (HDHSM), NERM vs Lagrange.
# Units: SI (m, kg, kg·m², rad). Table 5 inertias are entered in kg·mm² exactly as printed
# (key inertia_kgmm2, converted ×1e-6 by the URDF generator). The URDF beside this file is
# generated from it: `python tools/gen_urdf.py hdhsm7` — do not edit the URDF by hand.
#
# ASSUMED (the seed gives no masses for L1–L7 and no link vectors — its Tables 1, 3, 4 were lost):
# masses and joint-to-joint vectors below are chosen for a crane-like arm carrying the 3000 kg
# load, each mass consistent with its Table 5 tensor: the tensor's second moments ∫x²dm, ∫y²dm,
# ∫z²dm (hydro_dynamics.inertia.second_moments) divided by the mass give the box dimensions
# √(12·s/m) quoted per link, which match the link vectors chosen.
#
# CORRECTED: Table 5 L2 I_zz = 1003196 kg·mm² is not a physical tensor — its second moment
# ∫x²dm = (I_yy + I_zz − I_xx)/2 would be −5.13e6 kg·mm² (negative), i.e. the principal moments
# violate the triangle inequality; the loader rejects it (tests/test_inertia.py). A digit was most
# likely lost. We keep I_xx, I_yy and the products and choose I_zz = 22 648 000 kg·mm² so that
# the main arm has the same section-to-length proportion as the telescopic arm L3 nested in it:
# (∫x² + ∫y²)/∫z² = 0.0617 for L3 (from its own Table 5 tensor), which gives
# I_zz = 0.0617·(I_xx + I_yy)/(2 + 0.0617) = 2.2648e7 kg·mm². The result is a valid tensor
# (principal moments 2.17e7, 3.74e8, 3.84e8; ∫x², ∫y², ∫z² = 5.7e6, 1.7e7, 3.67e8).
name: hdhsm7
source: "seed 000 (Inverse dynamic modelling of a 7-DOF heavy-duty hydraulic manipulator), Tables 1, 2, 5"
urdf: hdhsm7.urdf
base_link: L0
ee_frame: L8
gravity: [0.0, -9.81, 0.0]     # y is up (seed 000 eq. 17 uses the y component of each centroid)
kinematics:
  convention: joints            # all local frames start parallel to the inertial frame
  joints:
    - {name: H1, type: revolute,  axis: [0, 1, 0], origin: [0.0, 3.0, 0.0]}   # slewing ring on a 3 m pedestal (assumed)
    - {name: H2, type: revolute,  axis: [-1, 0, 0], origin: [0.0, 0.7, 0.3]}  # boom pivot (assumed); −X: q2 > 0 raises the boom
    - {name: H3, type: prismatic, axis: [0, 0, 1], origin: [0.0, 0.0, 0.8]}   # telescopic arm seat in main arm (assumed)
    - {name: H4, type: revolute,  axis: [0, 1, 0], origin: [0.0, 0.0, 3.6]}   # end of telescopic arm (assumed)
    - {name: H5, type: prismatic, axis: [0, 0, 1], origin: [0.0, 0.0, 0.4]}   # (assumed)
    - {name: H6, type: revolute,  axis: [0, 0, 1], origin: [0.0, 0.0, 0.85]}  # (assumed)
    - {name: H7, type: revolute,  axis: [1, 0, 0], origin: [0.0, 0.0, 1.0]}   # (assumed)
  limits:
    position: [[-3.2, 3.2], [-1.2, 0.6], [-0.1, 1.5], [-1.6, 1.6], [-0.3, 0.3], [-3.2, 3.2], [-1.6, 1.6]]
    velocity: [1.0, 0.5, 0.5, 1.0, 0.3, 1.0, 1.0]
    effort: [2.0e6, 1.0e6, 5.0e5, 1.0e5, 1.0e5, 1.0e5, 1.0e5]
links:   # com in the joint frame of the link; masses ASSUMED (box dimensions √(12 s/m) in comments)
  - {name: L1, mass: 1500.0, com: [0.0, 0.3, 0.0],    # 0.92 × 0.51 × 0.63 m turntable
     inertia_kgmm2: [[81970012, 168721, 136758], [168721, 154601128, 17265718], [136758, 17265718, 137858853]]}
  - {name: L2, mass: 500.0, com: [0.0, 0.0, 1.5],     # 0.37 × 0.64 × 2.97 m main arm; I_zz CORRECTED (see top)
     inertia_kgmm2: [[383999575, -551264, -1118399], [-551264, 372730060, -17862267], [-1118399, -17862267, 22648000]]}
  - {name: L3, mass: 500.0, com: [0.0, 0.0, 1.8],     # 0.55 × 0.70 × 3.58 m telescopic arm
     inertia_kgmm2: [[554494053, 13644, -370688], [13644, 546555326, 8958201], [-370688, 8958201, 32952866]]}
  - {name: L4, mass: 80.0, com: [0.0, 0.0, 0.2],      # 0.37 × 0.10 × 0.40 m flat swing wrist
     inertia_kgmm2: [[1114339, 2.7, 11.48], [2.7, 1976053, -32846], [11.48, -32846, 992094]]}
  - {name: L5, mass: 150.0, com: [0.0, 0.0, 0.42],    # 0.49 × 0.51 × 0.85 m telescopic wrist
     inertia_kgmm2: [[12277442, 546, -72.18], [546, 12004158, 304380], [-72.18, 304380, 6194997]]}
  - {name: L6, mass: 200.0, com: [0.0, 0.0, 0.5],     # 0.54 × 0.37 × 1.05 m rotary wrist
     inertia_kgmm2: [[20724023, 39268, 267473], [39268, 23230090, -2066822], [267473, -2066822, 7062286]]}
  - {name: L7, mass: 250.0, com: [0.0, 0.0, 0.25],    # 1.43 × 0.24 × 0.51 m pitching wrist (yoke along x)
     inertia_kgmm2: [[6734113, -2511, 1271], [-2511, 47845059, -416182], [1271, -416182, 43595194]]}
fixed_links:
  - {name: L8, parent: L7, origin: [0.0, 0.0, 0.6], mass: 3000.0, com: [0.0, 0.0, 0.0],   # the load (Table 5)
     inertia_kgmm2: [[245022050, 0, 0], [0, 274624714, 0], [0, 0, 274624714]]}
actuators:   # per joint; transmission: effort at the joint = ratio(q) · actuator effort
  - {joint: H1, name: D1, type: motor, transmission: {type: reducer, ratio: 120.0}}   # slewing reducer, ratio ASSUMED
  # triangle linkage (seed 000 eq. 14–15, docs/EQUATIONS.md), geometry ASSUMED. With H2 about −X, extending D2 opens phi and
  # raises the boom, so the cylinder pushes (positive thrust) to hold the load, as on a crane.
  - {joint: H2, name: D2, type: cylinder,
     transmission: {type: linkage, a: 0.9, b: 1.4, phi0: 1.2217304763960306}}          # phi0 = 70°
  - {joint: H3, name: D3, type: cylinder, transmission: {type: direct}}
  - {joint: H4, name: D4, type: swing_motor, transmission: {type: direct}}
  - {joint: H5, name: D5, type: cylinder, transmission: {type: direct}}
  - {joint: H6, name: D6, type: swing_motor, transmission: {type: direct}}
  - {joint: H7, name: D7, type: swing_motor, transmission: {type: direct}}
# seed 000 Table 2: every drive STEP(t, 0, 0, 5, h1), simulated 0–6 s. Joint 2 is driven by the
# stroke of cylinder D2 (length change from its length at q = 0, m), the others directly (rad, m).
drives:
  seed000:
    t0: 0.0
    t1: 5.0
    duration: 6.0
    h1: {H1: 2.093, D2: -0.5, H3: 1.0, H4: -1.047, H5: -0.05, H6: -1.047, H7: -1.047}
# Hydraulic actuators (hydro_sim), sized with `hydro-size hdhsm7 seed000 --supply-pressure 250bar`
# and rounded up; valve sizes, line volumes, friction and the power unit are ASSUMED. Dead volumes
# and motor chamber volumes include the hoses between valve and actuator (several metres on a crane).
# The motors carry port relief valves at 280 bar (as slewing and swing drives do), so an overrunning
# inertia cannot push their pressures far above supply.
hydraulics:
  fluid: {bulk_modulus: 1.4e9, tank_pressure: 2.0e5, laminar_transition: 2.0e5}   # laminar below 2 bar (0.8 % of P_s)
  supply: {type: pump, pressure: 2.5e7, pump_flow: 7.5e-3, line_volume: 0.02,      # 450 L/min, 20 L line
           cracking_pressure: 2.5e7, full_open_pressure: 2.7e7, relief_flow_gain: 2.0e-6,
           relief_time_constant: 0.01}
  actuators:
    D1: {type: motor, displacement_cm3_rev: 315.0, volume_a: 0.003, volume_b: 0.003,
         leakage: {internal: 5.0e-13}, friction: {coulomb: 20.0, viscous: 5.0},
         relief: {cracking_pressure: 2.8e7, pressure_rise: 1.0e6, rated_flow: 4.2e-3},
         valve: {rated_flow: 4.2e-3, rated_pressure_drop: 3.5e6, input_range: 10.0,
                 dynamics: {order: 2, omega_n: 250.0, zeta: 0.7}}}
    D2: {type: cylinder, bore: 0.16, rod: 0.11, stroke: 0.9, retracted_length: 0.80,
         dead_volume_a: 3.0e-3, dead_volume_b: 3.0e-3, leakage: {internal: 1.0e-12},
         friction: {coulomb: 3000.0, static: 4000.0, stribeck_velocity: 0.01, viscous: 2.0e4},
         valve: {rated_flow: 2.5e-3, rated_pressure_drop: 3.5e6, input_range: 10.0,
                 dynamics: {order: 2, omega_n: 250.0, zeta: 0.7}}}
    D3: {type: cylinder, bore: 0.063, rod: 0.036, stroke: 1.6, position_at_zero: 0.1,
         dead_volume_a: 2.0e-3, dead_volume_b: 2.0e-3, leakage: {internal: 1.0e-12},
         friction: {coulomb: 800.0, viscous: 5.0e3},
         valve: {rated_flow: 1.0e-3, rated_pressure_drop: 3.5e6, input_range: 10.0,
                 dynamics: {order: 2, omega_n: 250.0, zeta: 0.7}}}
    D4: {type: motor, displacement_cm3_rev: 22000.0, volume_a: 0.006, volume_b: 0.006,
         leakage: {internal: 5.0e-13}, friction: {coulomb: 500.0, viscous: 2.0e3},
         relief: {cracking_pressure: 2.8e7, pressure_rise: 1.0e6, rated_flow: 1.7e-3},
         valve: {rated_flow: 1.7e-3, rated_pressure_drop: 3.5e6, input_range: 10.0,
                 dynamics: {order: 2, omega_n: 250.0, zeta: 0.7}}}
    D5: {type: cylinder, bore: 0.05, rod: 0.028, stroke: 0.6, position_at_zero: 0.3,
         dead_volume_a: 1.0e-3, dead_volume_b: 1.0e-3, leakage: {internal: 1.0e-12},
         friction: {coulomb: 400.0, viscous: 3.0e3},
         valve: {rated_flow: 2.0e-4, rated_pressure_drop: 3.5e6, input_range: 10.0,
                 dynamics: {order: 2, omega_n: 250.0, zeta: 0.7}}}
    D6: {type: motor, displacement_cm3_rev: 8000.0, volume_a: 0.003, volume_b: 0.003,
         leakage: {internal: 5.0e-13}, friction: {coulomb: 100.0, viscous: 500.0},
         relief: {cracking_pressure: 2.8e7, pressure_rise: 1.0e6, rated_flow: 7.0e-4},
         valve: {rated_flow: 7.0e-4, rated_pressure_drop: 3.5e6, input_range: 10.0,
                 dynamics: {order: 2, omega_n: 250.0, zeta: 0.7}}}
    D7: {type: motor, displacement_cm3_rev: 8000.0, volume_a: 0.003, volume_b: 0.003,
         leakage: {internal: 5.0e-13}, friction: {coulomb: 100.0, viscous: 500.0},
         relief: {cracking_pressure: 2.8e7, pressure_rise: 1.0e6, rated_flow: 7.0e-4},
         valve: {rated_flow: 7.0e-4, rated_pressure_drop: 3.5e6, input_range: 10.0,
                 dynamics: {order: 2, omega_n: 250.0, zeta: 0.7}}}
# Sensors (hydro_sim.sensors; `ideal`, the exact plant outputs, is built in). `rig`: what a heavy-duty
# machine of this class carries (seed 000 describes no rig; every number ASSUMED): 16-bit absolute
# encoders on the revolute joints and motors (2π/65536 = 95.9 µrad), magnetostrictive length
# transducers of 10 µm on the cylinders and telescopes, no velocity sensors (estimated from the
# positions: hydro_control.estimation), 400 bar chamber transducers with 1 bar noise and 1 kHz
# bandwidth, one 1 ms step of bus delay on the measurements.
sensors:
  rig:
    source: "ASSUMED: 16-bit encoders, 10 µm length transducers, 1 bar pressure noise, 1 ms delay"
    revolute: {resolution: 9.587e-5}
    motor: {resolution: 9.587e-5}
    prismatic: {resolution: 1.0e-5}
    cylinder: {resolution: 1.0e-5}
    joint_velocity: {measured: false}
    actuator_velocity: {measured: false}
    pressure: {noise: 1.0e+5, bandwidth: 1000.0, range: [0.0, 4.0e+7]}
    measurement_delay: 1
