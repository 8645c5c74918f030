# Stacking, first non-expert demonstration (paper Fig. 3): the first two parts are stacked at
# the wrong cell (G1) and the component is then moved to G5.
task: stacking
goal: {G5: [O1, O2, O3]}
steps:
  - {action: pick_place, part: O1, to: G1}
  - {action: pick_place, part: O2, to: G1}
  - {action: move, from: G1, to: G5}
  - {action: pick_place, part: O3, to: G5}
