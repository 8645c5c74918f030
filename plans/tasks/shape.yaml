# Shape constructing task (paper Fig. 2d): O3 at G1 and at G7, O2 on O1 at G5.
task: shape
goal: {G1: [O3], G5: [O1, O2], G7: [O3]}
