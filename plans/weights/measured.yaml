# Measured weights (foon-drake measure): every unit planned alone on the YuMi.
# W_SR = 1 with a valid trajectory, 0.01 without; W_e from the time-optimal duration
# (docs/motion.md, foon_drake/motion/measure.py).
description: 'measured by foon-drake measure: W_SR 1 / 0.01, W_e = exp(-T / tau), tau = T_ref / ln(1 / 0.95) (T_ref = 2.933 s, the fastest pick-and-place)'
defaults:
  pick_place_to_empty:
    success_rate: 0.95
    efficiency: 0.95
  pick_place_onto_stack:
    success_rate: 0.9
    efficiency: 0.95
  move_part_to_empty:
    success_rate: 0.95
    efficiency: 0.95
  move_part_onto_stack:
    success_rate: 0.9
    efficiency: 0.95
  move_component_to_empty:
    success_rate: 0.9
    efficiency: 0.85
  move_component_onto_stack:
    success_rate: 0.8
    efficiency: 0.75
  move_top_to_empty:
    success_rate: 0.95
    efficiency: 0.85
  move_top_onto_stack:
    success_rate: 0.9
    efficiency: 0.85
  switch:
    success_rate: 0.8
    efficiency: 0.1
overrides:
- match:
    action: pick_place
    part: O3
    to: G1
  efficiency: 0.9
- match:
    action: pick_place
    part: O3
    to: G5
  efficiency: 0.9
- match:
    action: pick_place
    part: O3
    to: G8
  efficiency: 0.9
units:
- unit: O1,O2@G1 -[move O1,O2 G1->G5]-> O1,O2@G5
  success_rate: 0.01
  efficiency: 0.01
  note: 'not executable: unreachable: a top-down grasp of the bottom part collides with the 1 part(s) on it (the gripper housing would be inside them)'
- unit: O1,O2@G4 -[move O1,O2 G4->G5]-> O1,O2@G5
  success_rate: 0.01
  efficiency: 0.01
  note: 'not executable: unreachable: a top-down grasp of the bottom part collides with the 1 part(s) on it (the gripper housing would be inside them)'
- unit: O1@G5 + O2,O3@G8 -[move O2,O3 G8->G5 onto O1]-> O1,O2,O3@G5
  success_rate: 0.01
  efficiency: 0.01
  note: 'not executable: unreachable: a top-down grasp of the bottom part collides with the 1 part(s) on it (the gripper housing would be inside them)'
- unit: O3@G8 -[move O3 G8->G7]-> O3@G7
  success_rate: 1.0
  efficiency: 0.9435
  note: T = 3.326 s
- unit: O3@G9 -[move O3 G9->G1]-> O3@G1
  success_rate: 1.0
  efficiency: 0.9419
  note: T = 3.425 s
- unit: O3,O3@G1 -[move_top O3 G1->G7]-> O3@G1 + O3@G7
  success_rate: 1.0
  efficiency: 0.945
  note: T = 3.233 s
- unit: O1@stock -[pick_place O1 stock->G1]-> O1@G1
  success_rate: 1.0
  efficiency: 0.9498
  note: T = 2.947 s
- unit: O1@stock -[pick_place O1 stock->G4]-> O1@G4
  success_rate: 1.0
  efficiency: 0.9467
  note: T = 3.134 s
- unit: O1@stock -[pick_place O1 stock->G5]-> O1@G5
  success_rate: 1.0
  efficiency: 0.9455
  note: T = 3.204 s
- unit: O1@stock + O2@G5 -[pick_place O1 stock->G5 onto O2]-> O2,O1@G5
  success_rate: 1.0
  efficiency: 0.9465
  note: T = 3.146 s
- unit: O1@G1 + O2@stock -[pick_place O2 stock->G1 onto O1]-> O1,O2@G1
  success_rate: 1.0
  efficiency: 0.9492
  note: T = 2.981 s
- unit: O1@G4 + O2@stock -[pick_place O2 stock->G4 onto O1]-> O1,O2@G4
  success_rate: 1.0
  efficiency: 0.9497
  note: T = 2.953 s
- unit: O2@stock -[pick_place O2 stock->G5]-> O2@G5
  success_rate: 1.0
  efficiency: 0.9449
  note: T = 3.237 s
- unit: O1@G5 + O2@stock -[pick_place O2 stock->G5 onto O1]-> O1,O2@G5
  success_rate: 1.0
  efficiency: 0.9459
  note: T = 3.179 s
- unit: O2@stock + O3@G8 -[pick_place O2 stock->G8 onto O3]-> O3,O2@G8
  success_rate: 1.0
  efficiency: 0.9434
  note: T = 3.330 s
- unit: O3@stock -[pick_place O3 stock->G1]-> O3@G1
  success_rate: 1.0
  efficiency: 0.9491
  note: T = 2.985 s
- unit: O3@G1 + O3@stock -[pick_place O3 stock->G1 onto O3]-> O3,O3@G1
  success_rate: 1.0
  efficiency: 0.95
  note: T = 2.933 s
- unit: O1,O2@G5 + O3@stock -[pick_place O3 stock->G5 onto O1,O2]-> O1,O2,O3@G5
  success_rate: 1.0
  efficiency: 0.9445
  note: T = 3.263 s
- unit: O3@stock -[pick_place O3 stock->G7]-> O3@G7
  success_rate: 1.0
  efficiency: 0.9432
  note: T = 3.343 s
- unit: O3@stock -[pick_place O3 stock->G8]-> O3@G8
  success_rate: 1.0
  efficiency: 0.943
  note: T = 3.357 s
- unit: O3@stock -[pick_place O3 stock->G9]-> O3@G9
  success_rate: 1.0
  efficiency: 0.9457
  note: T = 3.192 s
- unit: O2,O1@G5 -[switch O2,O1 at G5]-> O1,O2@G5
  success_rate: 1.0
  efficiency: 0.8571
  note: T = 8.816 s
- unit: O3,O2@G8 -[switch O3,O2 at G8]-> O2,O3@G8
  success_rate: 1.0
  efficiency: 0.8463
  note: T = 9.539 s
