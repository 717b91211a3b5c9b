# Backstepping adaptive-robust control (hydro_control.backstepping, seed 003 eq. 30–47).
# `gains` applies to every robot, a robot's section under `robots` overrides it. Keys and units: the GAINS table
# of BacksteppingController (k1, k2, k3, ks3 in 1/s; k2 and ks2 multiply the joint's M_jj(q);
# disturbance_max and delta are fractions of the joint effort limit; a value or one per actuator).
# Every key is checked against that table's ranges (GainError names it); k3 + ks3 must stay below spool
# ω_n / spool_margin.
gains:
  k1: 8.0                  # 1/s: z2 = ż1 + k1·z1
  k2: 30.0                 # 1/s
  ks2: 20.0                # 1/s: slope of the tanh robust term at z2 = 0
  k3: 40.0                 # 1/s: thrust-error decay
  ks3: 0.0                 # 1/s: linear robust term of the thrust loop
  delta: 0.0               # unmodelled-disturbance bound in the robust term
  disturbance_max: 0.05    # |d̂_j| ≤ 5 % of the effort limit
  gamma_disturbance: 50.0  # 1/s²
  payload_min: 0.0         # kg, point payload at the end frame
  payload_max: 0.0         # kg (0: no payload adaptation)
  payload_initial: 0.0
  gamma_payload: 0.0
  friction_compensation: 1.0
  model_acceleration: 0.0  # differentiate F_d along q̈_r (1: along the model acceleration)
  spool_margin: 3.0
  fd_step: 1.0e-5
robots:
  pbvs_arm5:
    payload_max: 5.0         # the seed's gripper load, ASSUMED
    gamma_payload: 20.0
  hdhsm7:
    k1: 6.0
    k2: 20.0
    k3: 30.0
