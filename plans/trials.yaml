# Randomised conditions of `foon-drake measure --trials N` (foon_drake/measure/randomisation.py,
# docs/trials.md).  Every trial of a unit executes the unit's chosen trajectory, planned for
# the nominal world, in the physics simulation of a world drawn from these distributions.
# A distribution is {distribution: uniform, half_width: x} (uniform on [-x, x]),
# {distribution: normal, sigma: x} (cut at 3 sigma) or {distribution: none}.
# Trial i of a unit draws from numpy SeedSequence([seed, sha256(unit label), i]).
description: a few mm and degrees of part pose error, +-20 % friction and mass, arm tracking
seed: 0                       # the default seed; `measure --seed S` overrides it

pose:                         # every block (stock and initial stacks) as placed, not as planned
  position_mm: {distribution: uniform, half_width: 2.0}   # x and y each, mm
  yaw_deg: {distribution: uniform, half_width: 3.0}       # about z, degrees

blocks:                       # per block, relative: the factor is 1 + the draw
  friction: {distribution: uniform, half_width: 0.2}      # Coulomb friction 0.8 -> 0.64..0.96
  mass: {distribution: uniform, half_width: 0.2}          # 50 g -> 40..60 g

arms:                         # tracking error of the arms
  joint_offset_deg: {distribution: normal, sigma: 0.03}   # per joint: calibration offset, deg
  gain: {distribution: uniform, half_width: 0.2}          # per arm: PD gains kp, kd x factor
