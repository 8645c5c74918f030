# Stacking task (paper Fig. 2c): a three-level stack O3O2O1 at G5 (O1 at the bottom).
task: stacking
goal: {G5: [O1, O2, O3]}
