# Shape constructing, third non-expert demonstration (paper Fig. 8): both O3 are first placed
# at G9 and G8, then moved to G1 and G7; O1 and O2 are stacked at G5.
task: shape
goal: {G1: [O3], G5: [O1, O2], G7: [O3]}
steps:
  - {action: pick_place, part: O3, to: G9}
  - {action: pick_place, part: O3, to: G8}
  - {action: move, from: G9, to: G1}
  - {action: move, from: G8, to: G7}
  - {action: pick_place, part: O1, to: G5}
  - {action: pick_place, part: O2, to: G5}
