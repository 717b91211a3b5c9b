# velocity control (thesis eq. 2.61 with u = k1·ẋ_p^d): hydro_control.computed_force.VelocityControl
# Units SI: k1 in V/(m/s) (the thesis' V/(mm/s) × 1000), Kp in 1/s. k1 'calibrate': identified when the
# controller starts, on its nominal model (the robot's description, not the simulated machine), by
# hydro_control.calibration (no-load velocity vs valve volts; `hydro calibrate ROBOT`: on the machine),
# never the thesis' number.
gains:
  k1: calibrate        # one per actuator after calibration (thesis rig: 20.6, 19.1, 20.2 V/(m/s))
  Kp: 20.0             # thesis §4.2, eq. 4.2
