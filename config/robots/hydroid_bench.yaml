# hydroid_bench — seed 002 Table I: the HYDROïD electro-hydraulic servo actuator on its test bench
# (one cylinder, 20 kg moving mass, load damper c, load spring K; force measured through the spring).
# Units SI (Table I: bar → Pa). ASSUMED (not in the seed): the valve's rated flow 6.666e-5 m³/s is
# taken at 35 bar per metering edge (the usual catalogue 70 bar across the valve); dead volumes
# 10 cm³ per chamber; stroke 0.185 m (the bench's); no Coulomb friction (only μ given).
type: actuator_bench
name: hydroid_bench
source: "seed 002 (HYDROïD) Table I and §VI"
bench:
  mass: 20.0                 # m
  damping: 3000.0            # c, N·s/m (load damper)
  spring: 1000.0             # K, N/m (load spring; force sensor by Hooke's law)
  spring_zero: 0.0
  initial_position: 0.01     # m from the retracted end stop
hydraulics:
  fluid: {bulk_modulus: 1.5e9, tank_pressure: 1.0e5}        # β 1.5 GPa, P_tank 1 bar
  supply: {type: constant, pressure: 5.1e6}                 # Ps 50 bar gauge → 51 bar absolute
  actuators:
    cylinder:
      type: cylinder
      area_a: 0.0025            # A1
      area_b: 0.00125           # A2
      stroke: 0.185
      dead_volume_a: 1.0e-5
      dead_volume_b: 1.0e-5
      leakage: {internal: 1.0e-13, external: 0.0}
      friction: {viscous: 300.0}                            # μ, N·s/m
      end_stop: {enabled: true}              # rigid, inelastic (hydro_sim.actuator docstring)
      valve:
        rated_flow: 6.666e-5        # Q (rated)
        rated_pressure_drop: 3.5e6  # per edge, ASSUMED
        input_range: 15.0           # ±15 V saturation (≙ ±15 mA)
        driver_lag: 0.01            # voltage → current 1/(0.01 s + 1)
        dynamics: {order: 2, omega_n: 30.0, zeta: 0.8}      # ω_n 30 rad/s, ζ 0.8
# Sensors (hydro_sim.sensors; `ideal` built in). `rig`: seed 002's test bench (Table II, §VI): an
# ASM magnetic linear position sensor over 0–50 cm and Keller Series 4 LC pressure sensors up to
# 1000 bar, read by a 12-bit A/D board that also drives the servo valve (12-bit D/A over ±15 V);
# no velocity sensor. From the seed: ranges and the 12 bits (0.5 m/4096 = 0.122 mm, 1000 bar/4096 =
# 0.244 bar, 30 V/4096 = 7.3 mV). ASSUMED: no noise beyond the quantisation. The force loop's
# sensor is the load spring's K·(x − x₀) from the measured position (the seed's load cell is not
# modelled as its own sensor).
sensors:
  rig:
    source: "seed 002 Table II and §VI: 0–50 cm position sensor, 1000 bar pressure sensors, 12-bit A/D and D/A"
    prismatic: {resolution: 1.22e-4}
    cylinder: {resolution: 1.22e-4}
    joint_velocity: {measured: false}
    actuator_velocity: {measured: false}
    pressure: {resolution: 2.44e+4, range: [0.0, 1.0e+8]}
    valve: {resolution: 7.3e-3}
