# A demonstration in the second workcell (plans/workcell_bricks.yaml, issue 28): a brick on a
# plate at G6 and a brick on a plate at G11; the blue brick is first put on the green plate by
# mistake, moved aside to G10 and at the end onto the yellow plate.
task: bricks
goal: {G6: [green_plate, red], G11: [yellow_plate, blue]}
steps:
  - {action: pick_place, part: green_plate, to: G6}
  - {action: pick_place, part: blue, to: G6}
  - {action: move_top, from: G6, to: G10}
  - {action: pick_place, part: red, to: G6}
  - {action: pick_place, part: yellow_plate, to: G11}
  - {action: move, from: G10, to: G11}
