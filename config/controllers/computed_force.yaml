# computed-force control (thesis eq. 2.60–2.63, u = k1·ẋ_p^d + k2·F_L):
# hydro_control.computed_force.ComputedForceControl. Units SI: k1 V/(m/s), k2 V/N, Kp 1/s.
# 'calibrate': identified when the controller starts, on the controller's nominal model (the robot's
# description, not the simulated machine), by hydro_control.calibration (k1: no-load velocity vs valve
# volts; k2: loaded motion, eq. 4.1); `hydro calibrate ROBOT` identifies them on the machine and writes
# a gains file. Never the thesis' numbers (rig: k1 20.6/19.1/20.2 V/(m/s), k2 0.0470/0.0314/0.0314 V/N).
gains:
  k1: calibrate
  k2: calibrate
  Kp: 20.0             # thesis §4.2, eq. 4.2
