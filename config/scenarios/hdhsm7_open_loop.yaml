# hdhsm7 plant in lockstep at 1 kHz driven by open-loop valve sines, one per actuator (no
# controller: the plant alone; the closed loops are platform3_closed_loop and pbvs_arm5_closed_loop).
name: hdhsm7_open_loop
description: "hdhsm7 hydraulic plant (seed 000 arm, 250 bar power unit) with 0.5 Hz valve sines"
duration: 5.0
nodes:
  - name: plant
    package: hydro_sim
    executable: plant_node
    parameters: {robot: hdhsm7, mode: lockstep, rate: 1000.0}
  - name: valve_signal
    package: hydro_bringup
    executable: valve_signal_node
    parameters: {signal: sine, frequency: 0.5, amplitude: [1.0, 2.0, 2.0, 1.0, 2.0, 2.0, 2.0]}
