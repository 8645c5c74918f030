"""From TIMED.json to a real YuMi (docs/robot.md): RAPID modules, EGM joint streaming with a
robot emulator for tests, and ROS 2 ``JointTrajectory`` bags.

Every route reads the plan only through :func:`foon_drake.timed.reader.load_timed` (the
validated file) and :mod:`foon_drake.robot.tracks` (each arm's joints, fingers and gripper
events, in ABB's axis order where a controller wants it).
"""
