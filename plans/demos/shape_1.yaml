# Shape constructing, first non-expert demonstration (paper Fig. 5): two O3 are stacked at G1
# by mistake; the top one is moved to G7 at the end.
task: shape
goal: {G1: [O3], G5: [O1, O2], G7: [O3]}
steps:
  - {action: pick_place, part: O3, to: G1}
  - {action: pick_place, part: O3, to: G1}
  - {action: pick_place, part: O1, to: G5}
  - {action: pick_place, part: O2, to: G5}
  - {action: move_top, from: G1, to: G7}
