# A second workcell (issue 28): the same YuMi and bench, a 4x4 grid of 65 mm cells, and four
# part types of two sizes - 25 mm bricks and 30 x 30 x 15 mm plates - in a stock of 12 slots.
# Loaded by foon_drake/workcell/layout.py like plans/workcell.yaml; the task level takes its
# names from here (learn, plan, run ... --layout plans/workcell_bricks.yaml).
#
# World frame: origin on the floor below the YuMi; x from the robot towards the human across
# the bench, y to the robot's left, z up.  SI units (m, kg); angles in degrees where the key
# says _deg.

units: SI

workbench:
  size: [1.00, 1.20, 0.04]      # x (depth), y (width), thickness of the top
  top_height: 0.75              # the bench top face, above the floor
  centre_xy: [0.20, 0.0]        # the bench spans x = -0.30 .. 0.70, y = -0.60 .. 0.60
  colour: [0.72, 0.60, 0.45, 1.0]

robot:
  model: package://foon_drake_yumi/yumi.urdf
  base_xyz: [0.0, 0.0, 0.75]    # yumi_body origin (bottom centre of the foot) on the bench top
  base_yaw_deg: 0.0             # facing +x, towards the grid and the human
  # ABB's home/sync pose [ax1, ax2, ax7, ax3, ax4, ax5, ax6] (URDF joint order), degrees.
  home_deg:
    r: [0, -130, -135, 30, 0, 40, 0]
    l: [0, -130, 135, 30, 0, 40, 0]
  home_finger_opening: 0.0195   # each finger 19.5 mm open at home: jaw 39 mm, 7 mm each side of a block

# The 4x4 grid: G1 G2 G3 G4 is the row nearest the robot, G13 .. G16 the farthest; in each row
# the numbers grow from the robot's right (-y) to its left (+y).  Centred on x = 0.40, y = 0
# (between G6, G7, G10 and G11).
grid:
  centre_xy: [0.40, 0.0]
  pitch: 0.065                  # centre-to-centre distance of neighbouring cells
  rows: 4
  columns: 4
  line_colour: [0.15, 0.15, 0.15, 1.0]
  numbering: "row 1 (G1-G4) nearest the robot; G1 on the robot's right"

# Bricks: 25 mm cubes of 50 g; plates: 30 x 30 x 15 mm, 35 g (the jaw opens 39 mm at home:
# 4.5 mm each side of a plate).
part_types:
  red: {size: [0.025, 0.025, 0.025], mass: 0.050, colour: [0.85, 0.15, 0.15, 1.0], label: "r", pips: 1}
  blue: {size: [0.025, 0.025, 0.025], mass: 0.050, colour: [0.15, 0.40, 0.85, 1.0], label: "b", pips: 2}
  green_plate: {size: [0.030, 0.030, 0.015], mass: 0.035, colour: [0.15, 0.65, 0.25, 1.0], label: "g", pips: 3}
  yellow_plate: {size: [0.030, 0.030, 0.015], mass: 0.035, colour: [0.95, 0.80, 0.10, 1.0], label: "y", pips: 4}

# The stock: two rows of three slots on each side of the grid (70 mm apart), slots 1-6 on the
# robot's right (right arm), 7-12 on its left (left arm); each side holds every type.
stock:
  - {slot: 1, xy: [0.33, -0.20], part: red, arm: r}
  - {slot: 2, xy: [0.40, -0.20], part: blue, arm: r}
  - {slot: 3, xy: [0.47, -0.20], part: green_plate, arm: r}
  - {slot: 4, xy: [0.33, -0.27], part: yellow_plate, arm: r}
  - {slot: 5, xy: [0.40, -0.27], part: red, arm: r}
  - {slot: 6, xy: [0.47, -0.27], part: green_plate, arm: r}
  - {slot: 7, xy: [0.33, 0.20], part: red, arm: l}
  - {slot: 8, xy: [0.40, 0.20], part: blue, arm: l}
  - {slot: 9, xy: [0.47, 0.20], part: green_plate, arm: l}
  - {slot: 10, xy: [0.33, 0.27], part: yellow_plate, arm: l}
  - {slot: 11, xy: [0.40, 0.27], part: blue, arm: l}
  - {slot: 12, xy: [0.47, 0.27], part: yellow_plate, arm: l}

# The one clearance (docs/motion.md, "One clearance"): every pair of bodies not in contact by
# design keeps more than `check` in every dense check, endpoints included; IK poses keep
# check + ik_margin, so a pose IK accepts is never rejected by the check.
clearance:
  check: 0.002                  # m (a margin for the simulator)
  ik_margin: 0.001              # m

# Top-down grasps (foon_drake/workcell/grasps.py).  The TCP is between the fingertips; it goes
# to min(block height - tip_clearance, finger length - housing_clearance) below the block top.
grasp:
  tip_clearance: 0.006          # fingertips 6 mm above the bench or the block below
  housing_clearance: 0.004      # gripper housing at least 4 mm above the block top
  approach_height: 0.06         # pre-grasp / retreat pose 60 mm straight above the grasp
  yaws_deg: [0, 90, 180, 270]   # jaw direction relative to the block's x axis
