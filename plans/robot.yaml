# The real-robot routes of a TIMED.json (foon_drake/robot/, docs/robot.md).

rapid:
  # A RAPID move interpolates the joints along a straight line between its via points: the
  # via points are chosen so every sample of the plan lies within this of that line.
  via_tolerance_deg: 0.5
  zone: z1                 # zonedata between via points of one motion (fine at rests)
  grip_force: 15.0         # N, g_GripIn's holdForce (the SmartGripper holds at most 20 N)

egm:
  cycle: 0.004             # s, the controller's EGM cycle (250 Hz)
  start_tolerance_deg: 0.5 # refuse to start when any axis is further from the first sample
  feedback_timeout: 0.1    # s without a robot message: stop, send nothing more
  connect_timeout: 10.0    # s to wait for the robot's first message
  stop_ramp: 0.3           # s: on Ctrl-C the plan's clock slows to rest over this, then stops

ros2:
  # abb_ros2's IRB 14000 description names the joints <prefix>robl_joint_1..7 (ABB axes)
  joint_prefix: null       # e.g. yumi_
  left_controller: left_arm_controller
  right_controller: right_arm_controller
  left_gripper: left_gripper_controller
  right_gripper: right_gripper_controller
