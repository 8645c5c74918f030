# A stacking demonstration that is not one of the paper's (benchmarks/measure.py): O1 and O2
# stacked at G5, the top one moved to G3, O3 put on it there. Merged into the paper's
# universal FOON it adds 2 units (the move_top G5->G3 and O3 onto O2 at G3).
task: stacking
goal: {G5: [O1], G3: [O2, O3]}
steps:
  - {action: pick_place, part: O1, to: G5}
  - {action: pick_place, part: O2, to: G5}
  - {action: move_top, from: G5, to: G3}
  - {action: pick_place, part: O3, to: G3}
