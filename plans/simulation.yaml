# Physics simulation of a timed plan (foon_drake/execute/).  Settings measured to grasp and
# stack blocks by friction (docs/execution.md).
# SI units.
plant:
  time_step: 0.002                    # s; 1-2 ms work for hydroelastic grasps
  contact_model: hydroelastic_with_fallback
  discrete_contact_approximation: lagged
  sap_near_rigid_threshold: 0.1       # 0-0.3 (the default 1.0 lets pads sink into light blocks)
  relaxation_time: 0.01               # s, SAP relaxation of the bodies' contact (default 0.1 drags)

control:
  # Joint-space tracking by the plant's own PD-controlled actuators (implicit in SAP), with
  # an inverse-dynamics feed-forward computed along the desired trajectory.
  arm_kp: [4000, 4000, 2500, 2500, 800, 800, 400]    # N m/rad, joints 1, 2, 7, 3, 4, 5, 6
  arm_kd: [120, 120, 80, 80, 20, 20, 8]              # N m s/rad
  finger_kp: 2000.0                   # N/m
  finger_kd: 20.0                     # N s/m
  # While a grasp is closed the finger target is this far inside the trajectory's position,
  # so the fingers press on the block (force = kp * squeeze, clipped at the 20 N actuator).
  grip_squeeze: 0.012                 # m
  squeeze_ramp: 0.05                  # s, ramp of the squeeze at close and open
  settle_time: 0.5                    # s simulated after the last step before the check

recording:
  publish_rate: 30.0                  # Hz of the Meshcat recording (and kinematic playback)
  camera_position: [1.05, -0.62, 1.28]
  camera_target: [0.30, 0.0, 0.80]

outcome:
  position_tolerance: 0.005           # m, goal part to its place in the stack
  angle_tolerance_deg: 5.0            # goal part orientation (modulo the block's symmetry)
  stock_tolerance: 0.005              # m, parts that no step moves must stay in their slot
  stock_angle_tolerance_deg: 5.0
  held_tolerance: 0.010               # m, a grasped block mid-carry must be this near its grasp
