# The workcell of the paper's experiments (section V.A): an ABB YuMi facing a workbench, a
# stock zone with 12 parts (types O1 .. O5) and a 3x3 assembly grid G1 .. G9.
# Loaded by foon_drake/workcell/layout.py; the scene is built by foon_drake/workcell/scene.py.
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

# The 3x3 grid: G1 G2 G3 is the row nearest the robot, G7 G8 G9 the farthest; in each row the
# numbers grow from the robot's right (-y) to its left (+y).  G5 is the centre, on the
# robot's centre plane y = 0 (with G2 and G8).
grid:
  centre_xy: [0.40, 0.0]        # G5
  pitch: 0.08                   # centre-to-centre distance of neighbouring cells
  line_colour: [0.15, 0.15, 0.15, 1.0]
  numbering: "row 1 (G1-G3) nearest the robot; G1 on the robot's right"

# Blocks: 25 mm cubes, 50 g each (the contact settings of docs/execution.md).  The
# jaw opens 39 mm at home (7 mm each side).  25 mm lets the 40 mm fingers reach under a part
# standing on the grasped one, so a component (e.g. O2 on O1) can be moved as the paper's robot
# did; with 36 mm cubes it cannot (plans/workcell_36mm.yaml).  ``pips`` dots on the top face
# make the label visible in Meshcat; the label is the number printed on the real blocks.
part_types:
  O1: {size: [0.025, 0.025, 0.025], mass: 0.050, colour: [0.85, 0.15, 0.15, 1.0], label: "1", pips: 1}
  O2: {size: [0.025, 0.025, 0.025], mass: 0.050, colour: [0.15, 0.40, 0.85, 1.0], label: "2", pips: 2}
  O3: {size: [0.025, 0.025, 0.025], mass: 0.050, colour: [0.15, 0.65, 0.25, 1.0], label: "3", pips: 3}
  O4: {size: [0.025, 0.025, 0.025], mass: 0.050, colour: [0.95, 0.60, 0.10, 1.0], label: "4", pips: 4}
  O5: {size: [0.025, 0.025, 0.025], mass: 0.050, colour: [0.55, 0.25, 0.70, 1.0], label: "5", pips: 5}

# The stock zone: two rows of three slots on each side of the grid (70 mm apart), slots 1-6 on
# the robot's right (picked by the right arm), 7-12 on its left (left arm).  Each side holds
# O1, O2 and two O3, so either arm alone has the parts of the stacking task (O1, O2, O3) and
# of the shape task (two O3, O1, O2); O4 and O5 are distractors.
stock:
  - {slot: 1, xy: [0.33, -0.20], part: O1, arm: r}
  - {slot: 2, xy: [0.40, -0.20], part: O2, arm: r}
  - {slot: 3, xy: [0.47, -0.20], part: O3, arm: r}
  - {slot: 4, xy: [0.33, -0.27], part: O3, arm: r}
  - {slot: 5, xy: [0.40, -0.27], part: O4, arm: r}
  - {slot: 6, xy: [0.47, -0.27], part: O1, arm: r}
  - {slot: 7, xy: [0.33, 0.20], part: O1, arm: l}
  - {slot: 8, xy: [0.40, 0.20], part: O2, arm: l}
  - {slot: 9, xy: [0.47, 0.20], part: O3, arm: l}
  - {slot: 10, xy: [0.33, 0.27], part: O3, arm: l}
  - {slot: 11, xy: [0.40, 0.27], part: O5, arm: l}
  - {slot: 12, xy: [0.47, 0.27], part: O2, arm: l}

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
