# The task of plans/bricks/bricks_1.yaml, in plans/workcell_bricks.yaml (issue 28).
task: bricks
goal: {G6: [green_plate, red], G11: [yellow_plate, blue]}
