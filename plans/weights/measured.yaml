# Measured weights (foon-drake measure): every unit planned alone on the YuMi.
# W_SR = 1 with a valid trajectory, 0.01 without; W_e from the time-optimal duration
# (docs/motion.md, foon_drake/measure/units.py).
description: 'measured by foon-drake measure: W_SR 1 / 0.01, W_e = exp(-T / tau), tau = T_ref / ln(1 / 0.95) (T_ref = 2.978 s, the fastest pick-and-place)'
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
  efficiency: 0.946
  note: T = 3.223 s
- unit: O1,O2@G4 -[move O1,O2 G4->G5]-> O1,O2@G5
  success_rate: 1.0
  efficiency: 0.9467
  note: T = 3.181 s
- unit: O1@G5 + O2,O3@G8 -[move O2,O3 G8->G5 onto O1]-> O1,O2,O3@G5
  success_rate: 1.0
  efficiency: 0.9444
  note: T = 3.323 s
- unit: O3@G8 -[move O3 G8->G7]-> O3@G7
  success_rate: 1.0
  efficiency: 0.9416
  note: T = 3.493 s
- unit: O3@G9 -[move O3 G9->G1]-> O3@G1
  success_rate: 1.0
  efficiency: 0.9423
  note: T = 3.449 s
- unit: O3,O3@G1 -[move_top O3 G1->G7]-> O3@G1 + O3@G7
  success_rate: 1.0
  efficiency: 0.9446
  note: T = 3.311 s
- unit: O1@stock -[pick_place O1 stock->G1]-> O1@G1
  success_rate: 1.0
  efficiency: 0.95
  note: T = 2.978 s
- unit: O1@stock -[pick_place O1 stock->G4]-> O1@G4
  success_rate: 1.0
  efficiency: 0.947
  note: T = 3.159 s
- unit: O1@stock -[pick_place O1 stock->G5]-> O1@G5
  success_rate: 1.0
  efficiency: 0.9459
  note: T = 3.226 s
- unit: O1@stock + O2@G5 -[pick_place O1 stock->G5 onto O2]-> O2,O1@G5
  success_rate: 1.0
  efficiency: 0.9466
  note: T = 3.187 s
- unit: O1@G1 + O2@stock -[pick_place O2 stock->G1 onto O1]-> O1,O2@G1
  success_rate: 1.0
  efficiency: 0.9494
  note: T = 3.012 s
- unit: O1@G4 + O2@stock -[pick_place O2 stock->G4 onto O1]-> O1,O2@G4
  success_rate: 1.0
  efficiency: 0.9469
  note: T = 3.170 s
- unit: O2@stock -[pick_place O2 stock->G5]-> O2@G5
  success_rate: 1.0
  efficiency: 0.9456
  note: T = 3.249 s
- unit: O1@G5 + O2@stock -[pick_place O2 stock->G5 onto O1]-> O1,O2@G5
  success_rate: 1.0
  efficiency: 0.9462
  note: T = 3.209 s
- unit: O2@stock + O3@G8 -[pick_place O2 stock->G8 onto O3]-> O3,O2@G8
  success_rate: 1.0
  efficiency: 0.944
  note: T = 3.349 s
- unit: O3@stock -[pick_place O3 stock->G1]-> O3@G1
  success_rate: 1.0
  efficiency: 0.9492
  note: T = 3.026 s
- unit: O3@G1 + O3@stock -[pick_place O3 stock->G1 onto O3]-> O3,O3@G1
  success_rate: 1.0
  efficiency: 0.9496
  note: T = 3.001 s
- unit: O1,O2@G5 + O3@stock -[pick_place O3 stock->G5 onto O1,O2]-> O1,O2,O3@G5
  success_rate: 1.0
  efficiency: 0.9466
  note: T = 3.185 s
- unit: O3@stock -[pick_place O3 stock->G7]-> O3@G7
  success_rate: 1.0
  efficiency: 0.9449
  note: T = 3.289 s
- unit: O3@stock -[pick_place O3 stock->G8]-> O3@G8
  success_rate: 1.0
  efficiency: 0.9427
  note: T = 3.425 s
- unit: O3@stock -[pick_place O3 stock->G9]-> O3@G9
  success_rate: 1.0
  efficiency: 0.9455
  note: T = 3.255 s
- unit: O2,O1@G5 -[switch O2,O1 at G5]-> O1,O2@G5
  success_rate: 1.0
  efficiency: 0.8633
  note: T = 8.533 s
- unit: O3,O2@G8 -[switch O3,O2 at G8]-> O2,O3@G8
  success_rate: 1.0
  efficiency: 0.8546
  note: T = 9.119 s
