# Stacking, second non-expert demonstration (paper Fig. 4): O2 and O1 are stacked in the
# wrong order at G5 and fixed with a dual-arm switch.
task: stacking
goal: {G5: [O1, O2, O3]}
steps:
  - {action: pick_place, part: O2, to: G5}
  - {action: pick_place, part: O1, to: G5}
  - {action: switch, at: G5}
  - {action: pick_place, part: O3, to: G5}
