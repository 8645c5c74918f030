# Taught via-points (format: foon_drake/motion/candidates/taught.py, docs/motion.md).  A user recorded
# this configuration of the right arm: the hand high above the bench in front of the robot,
# pointing down.  Transfers of O3 to G5 by the right arm get an extra candidate through it.
taught:
  - name: high_over_grid_r
    arm: r
    joints_deg: [30, -100, -100, 30, 0, 50, 0]
    match: {action: pick_place, part: O3, to: G5}
