# Measured weights (foon-drake measure): every unit planned alone on the YuMi.
# W_SR = 1 with a valid trajectory, 0.01 without; W_e from the time-optimal duration
# (docs/motion.md, foon_drake/motion/measure.py).
description: 'measured by foon-drake measure: W_SR 1 / 0.01, W_e = exp(-T / tau), tau = T_ref / ln(1 / 0.95) (T_ref = 2.945 s, the fastest pick-and-place)'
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
  success_rate: 1.0
  efficiency: 0.9456
  note: T = 3.212 s
- unit: O1,O2@G4 -[move O1,O2 G4->G5]-> O1,O2@G5
  success_rate: 1.0
  efficiency: 0.9464
  note: T = 3.163 s
- unit: O1@G5 + O2,O3@G8 -[move O2,O3 G8->G5 onto O1]-> O1,O2,O3@G5
  success_rate: 1.0
  efficiency: 0.944
  note: T = 3.311 s
- unit: O3@G8 -[move O3 G8->G7]-> O3@G7
  success_rate: 1.0
  efficiency: 0.9439
  note: T = 3.314 s
- unit: O3@G9 -[move O3 G9->G1]-> O3@G1
  success_rate: 1.0
  efficiency: 0.9421
  note: T = 3.425 s
- unit: O3,O3@G1 -[move_top O3 G1->G7]-> O3@G1 + O3@G7
  success_rate: 1.0
  efficiency: 0.9452
  note: T = 3.237 s
- unit: O1@stock -[pick_place O1 stock->G1]-> O1@G1
  success_rate: 1.0
  efficiency: 0.95
  note: T = 2.945 s
- unit: O1@stock -[pick_place O1 stock->G4]-> O1@G4
  success_rate: 1.0
  efficiency: 0.9469
  note: T = 3.133 s
- unit: O1@stock -[pick_place O1 stock->G5]-> O1@G5
  success_rate: 1.0
  efficiency: 0.9458
  note: T = 3.202 s
- unit: O1@stock + O2@G5 -[pick_place O1 stock->G5 onto O2]-> O2,O1@G5
  success_rate: 1.0
  efficiency: 0.9464
  note: T = 3.163 s
- unit: O1@G1 + O2@stock -[pick_place O2 stock->G1 onto O1]-> O1,O2@G1
  success_rate: 1.0
  efficiency: 0.9494
  note: T = 2.978 s
- unit: O1@G4 + O2@stock -[pick_place O2 stock->G4 onto O1]-> O1,O2@G4
  success_rate: 1.0
  efficiency: 0.9465
  note: T = 3.155 s
- unit: O2@stock -[pick_place O2 stock->G5]-> O2@G5
  success_rate: 1.0
  efficiency: 0.9452
  note: T = 3.234 s
- unit: O1@G5 + O2@stock -[pick_place O2 stock->G5 onto O1]-> O1,O2@G5
  success_rate: 1.0
  efficiency: 0.9459
  note: T = 3.195 s
- unit: O2@stock + O3@G8 -[pick_place O2 stock->G8 onto O3]-> O3,O2@G8
  success_rate: 1.0
  efficiency: 0.9436
  note: T = 3.336 s
- unit: O3@stock -[pick_place O3 stock->G1]-> O3@G1
  success_rate: 1.0
  efficiency: 0.9494
  note: T = 2.980 s
- unit: O3@G1 + O3@stock -[pick_place O3 stock->G1 onto O3]-> O3,O3@G1
  success_rate: 1.0
  efficiency: 0.95
  note: T = 2.945 s
- unit: O1,O2@G5 + O3@stock -[pick_place O3 stock->G5 onto O1,O2]-> O1,O2,O3@G5
  success_rate: 1.0
  efficiency: 0.9467
  note: T = 3.147 s
- unit: O3@stock -[pick_place O3 stock->G7]-> O3@G7
  success_rate: 1.0
  efficiency: 0.946
  note: T = 3.187 s
- unit: O3@stock -[pick_place O3 stock->G8]-> O3@G8
  success_rate: 1.0
  efficiency: 0.9433
  note: T = 3.352 s
- unit: O3@stock -[pick_place O3 stock->G9]-> O3@G9
  success_rate: 1.0
  efficiency: 0.946
  note: T = 3.189 s
- unit: O2,O1@G5 -[switch O2,O1 at G5]-> O1,O2@G5
  success_rate: 1.0
  efficiency: 0.8628
  note: T = 8.475 s
- unit: O3,O2@G8 -[switch O3,O2 at G8]-> O2,O3@G8
  success_rate: 0.01
  efficiency: 0.01
  note: 'not executable: approach: no collision-free path (clearance 2.0 mm (yumi_link_5_l / yumi_link_7_l))'
