# Shape constructing, second non-expert demonstration (paper Fig. 7): the component O2O1 is
# built at G4 and moved to G5 at the end.
task: shape
goal: {G1: [O3], G5: [O1, O2], G7: [O3]}
steps:
  - {action: pick_place, part: O3, to: G1}
  - {action: pick_place, part: O1, to: G4}
  - {action: pick_place, part: O2, to: G4}
  - {action: pick_place, part: O3, to: G7}
  - {action: move, from: G4, to: G5}
