# Stacking, third non-expert demonstration (paper Fig. 6): O3 and O2 are stacked at G8 in the
# wrong order, switched, and the component O3O2 is moved onto O1 at G5.
task: stacking
goal: {G5: [O1, O2, O3]}
steps:
  - {action: pick_place, part: O3, to: G8}
  - {action: pick_place, part: O2, to: G8}
  - {action: switch, at: G8}
  - {action: pick_place, part: O1, to: G5}
  - {action: move, from: G8, to: G5}
