# Eye-in-hand RGB-D camera, ArUco target and PBVS planner of pbvs_arm5 (seed 003 §2.1, §3, §5).
# One file read by the simulated camera (hydro_sim.camera, camera_node), the PBVS pipeline
# (hydro_vision) and the PBVS experiments. Units: SI (m, s, rad, px).
robot: pbvs_arm5
camera:
  # Seed eq. 3: ⁴T_camera is a pure translation (d_cam, 0, h_cam) in DH frame 4 — the frame that
  # moves with q1 … q4 (not with the gripper roll q5) and whose z axis is the gripper's pointing
  # direction; in the URDF it is the placement of joint `gripper` in its parent. The camera's axes are
  # frame 4's (OpenCV convention: z is the optical axis), so it looks where the gripper points.
  # ASSUMED (the seed gives no values): 80 mm beside the wrist axis, 100 mm forward of the wrist.
  frame_joint: gripper
  d_cam: 0.08
  h_cam: 0.10
  width: 640
  height: 480
  fx: 615.0             # px (a RealSense D435-class colour camera at 640×480; ASSUMED)
  fy: 615.0
  cx: 319.5
  cy: 239.5
  rate: 20.0            # Hz, the seed's PBVS rate (§5.2)
  depth_range: [0.1, 4.0]   # m: outside it the depth image holds 0 (no return), as RGB-D drivers do
  # render options (all off by default): Gaussian pixel noise σ (grey levels), depth noise σ (m),
  # Gaussian blur σ (px), the probability that a frame is dropped
  pixel_noise: 0.0
  depth_noise: 0.0
  blur: 0.0
  drop_probability: 0.0
  seed: 0               # of the render noise and the dropped frames (drawn per frame index: deterministic)
  # The seed's calibration errors (§5.3, working conditions I and II): joint offsets −3°, −10°, 17°,
  # −17° on q1 … q4, and a camera pose error "over 10 mm and 10°". Not applied by the simulated
  # camera (it renders the truth); EyeInHand.from_config(..., calibration_error=True) is the
  # miscalibrated belief of the estimator. ASSUMED (the seed gives only the magnitudes): the camera
  # error 10 mm along x of the camera frame and 10° about its (1, 1, 0)/√2 axis.
  calibration_error:
    joint_offsets: [-0.05235987755982988, -0.17453292519943295, 0.29670597283903605, -0.29670597283903605]
    translation: [0.010, 0.0, 0.0]                                  # m, camera frame
    rotation: [0.12341341494884349, 0.12341341494884349, 0.0]      # rad, rotation vector (10°)
marker:
  dictionary: DICT_4X4_50     # OpenCV's predefined ArUco dictionary
  id: 7
  size: 0.10                  # m, side of the black square (what solvePnP's object points span)
  border: 0.02                # m, the white quiet border around the black square (as printed)
  yaw: 0.0                    # rad, the marker's x axis from the base's x axis (about the vertical)
  # the marker lies flat, facing up (+z of the base), its centre at the target position
target:
  # wc1: eq. 49 as printed — the circle for t ≤ hold_time, then static_position. The printed rest
  #   point is not where the circle ends (c(10 s) = [0.15, 0.65, −0.70] m): the target JUMPS by
  #   70.7 mm at t = 10 s (the seed's text treats the switch as a velocity step only).
  # wc1_continuous: sine and cosine exchanged (x = 100 + 50 sin, y = 650 + 50 cos): the circle ends at
  #   [0.10, 0.70] and rests there — the reading under which the seed's text holds.
  # wc2: eq. 50, the circle for all t plus the noise n(t) on x and y; static: static_position.
  # (hydro_dynamics.target_motion)
  motion: wc1                 # wc1 | wc1_continuous | wc2 | static (seed eq. 49, 50)
  static_position: [0.10, 0.70, -0.70]   # m, the seed's resting target (eq. 49, t > 10 s)
  circle_centre: [0.10, 0.65, -0.70]     # m, eq. 49–50
  circle_radius: 0.05                    # m
  angular_rate: 0.6283185307179586       # rad/s, 0.2π: one turn in 10 s, two in 20 s (eq. 50)
  hold_time: 10.0                        # s, wc1's switch to the rest point
  noise: 0.001                # m, wc2's positioning noise bound |n(t)| ≤ 1 mm (eq. 50)
  noise_period: 0.05          # s, a new noise sample every camera frame (uniform in ±noise, x and y independent)
  seed: 3                     # of wc2's noise (deterministic runs)
planner:
  goal_offset: [0.0, 0.0, 0.5]   # m: the gripper's goal is 0.5 m above the target (seed §5.2)
  v_max: 0.2                  # m/s, the interpolation's speed limit (eq. 24; ASSUMED, the seed gives none)
  period: 0.05                # s, T_interp = T_s of the B-spline: the vision period (20 Hz)
  lost_hold: 0.5              # s: a lost marker holds the last goal this long, then the plan comes to rest
  baseline_gain: 0.1          # λ of the interaction-matrix PBVS baseline (eq. 48)
  # keys read by hydro_vision.pbvs (defaults in brackets):
  degree: 3                   # B-spline degree: 3 = the seed's cubic (C², jerk piecewise constant), 5 = quintic (C⁴) [3]
  aim: goal                   # pitch of the IK: the gripper points from the goal (goal) or from the interpolated point (interp) towards the target [goal]
  joint_speed_fraction: 0.5   # each 20 Hz joint step is scaled so that no joint exceeds this fraction of kinematics.limits.velocity [1.0]
  baseline_law: as_written    # eq. 48 as printed, q̇ = −λ(‖e‖J)⁺e (constant speed λ), or quadratic, q̇ = −λ‖e‖J⁺e [as_written]
