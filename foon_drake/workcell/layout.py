"""The workcell as data: ``plans/workcell.yaml`` loaded into frozen dataclasses.

Pure Python (no Drake import).  Conventions (SI units throughout):

* world frame: origin on the floor below the YuMi; x points from the robot towards the human
  across the bench, y to the robot's left, z up;
* the 3x3 grid is numbered G1 G2 G3 on the row nearest the robot, G4 G5 G6 in the middle
  row and G7 G8 G9 on the row farthest from it; within a row the numbers grow from the
  robot's right (-y) to its left (+y).  Seen by the human facing the robot this reads like
  a page (G1 top left).  G2, G5, G8 lie on the robot's centre plane y = 0;
* stack level 1 is a block standing on the bench, level 2 on one block, level 3 on two.

The dataclasses are the file's schema, read by the one settings loader
(:mod:`foon_drake.settings`, docs/inputs.md "Settings files"): every error in the file raises
:class:`~foon_drake.errors.InputError` naming the file and the key ("stock[3].part"), with a
one-line message.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from foon_drake.foon.model import PART_NAME, Vocabulary
from foon_drake.limits import MAX_STACK_HEIGHT, MAX_STOCK_SLOTS
from foon_drake.paths import plans_dir
from foon_drake.readers import parse_yaml, read_text
from foon_drake.settings import SettingError, setting, settings_from
from foon_drake.workcell.model import Arm

DEFAULT_LAYOUT = plans_dir() / "workcell.yaml"
GRID_ROWS = 3
GRID_COLS = 3
MAX_GRID_SIDE = 10  # rows or columns of a grid (cells G1 .. G100)
MAX_LEVEL = MAX_STACK_HEIGHT  # stack levels 1-3 (foon_drake/limits.py)

# Gripper facts (models/yumi): two fingers of 0..25 mm stroke each, so the jaw opens 50 mm.
GRIPPER_MAX_OPENING = 0.050
# A block must leave at least this gap on each side of the open jaw.
GRIPPER_SIDE_CLEARANCE = 0.005
MAX_BLOCK_WIDTH = GRIPPER_MAX_OPENING - 2 * GRIPPER_SIDE_CLEARANCE

# Footprint of the YuMi's foot in its own frame (x_min, x_max, y_min, y_max), from the model.
ROBOT_FOOTPRINT = (-0.26, 0.14, -0.22, 0.22)

Colour = tuple[float, float, float, float]
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
DEG = math.pi / 180  # the file's degrees to the dataclasses' radians (as math.radians)


@dataclass(frozen=True)
class Workbench:
    """The bench top: a box ``size`` (x, y, thickness) whose top face is at ``top_height``."""

    size: Vec3 = setting(length=3)
    top_height: float = setting()
    centre_xy: Vec2 = setting(length=2, lo=None)
    colour: Colour = setting(length=4, lo=0.0, open_lo=False, hi=1.0)  # RGBA

    def contains(self, x: float, y: float, half_x: float = 0.0, half_y: float = 0.0) -> bool:
        """True if the rectangle centred at (x, y) lies on the bench top."""
        cx, cy = self.centre_xy
        return (
            abs(x - cx) + half_x <= self.size[0] / 2 + 1e-12
            and abs(y - cy) + half_y <= self.size[1] / 2 + 1e-12
        )


@dataclass(frozen=True)
class HomePose:
    """ABB's home (sync) pose: 7 joint angles (rad, URDF order) of each arm."""

    r: tuple[float, ...] = setting(length=7, lo=None, scale=DEG)
    l: tuple[float, ...] = setting(length=7, lo=None, scale=DEG)  # noqa: E741 (the arm's name)

    def __getitem__(self, arm: str) -> tuple[float, ...]:
        return self.r if arm == Arm.RIGHT else self.l


@dataclass(frozen=True)
class RobotPlacement:
    """Where the YuMi's ``yumi_body`` frame stands, and its home (ABB sync) pose."""

    model_url: str = setting(key="model")
    base_xyz: Vec3 = setting(length=3, lo=None)
    base_yaw: float = setting(key="base_yaw_deg", lo=None, scale=DEG)
    home: HomePose = setting(key="home_deg")
    # travel of each finger at home (m), 0 = closed, at most half the jaw's opening
    home_finger_opening: float = setting(lo=0.0, open_lo=False, hi=0.025)

    def validate(self) -> None:
        if not self.model_url.startswith("package://foon_drake_yumi/"):
            raise SettingError("model", "the model must come from package://foon_drake_yumi/")


@dataclass(frozen=True)
class PartType:
    """A block type (O1 .. O5): a box ``size`` (x, y, z), its mass, colour and label."""

    name: str = setting(from_key=True)
    size: Vec3 = setting(length=3)
    mass: float = setting()
    colour: Colour = setting(length=4, lo=0.0, open_lo=False, hi=1.0)  # RGBA
    label: str = setting()  # the text printed on the block (shown as pips in Meshcat)
    pips: int = setting(lo=0, open_lo=False, hi=9)  # dots on the top face showing the label
    friction: float = setting(0.8)

    def validate(self) -> None:
        if not PART_NAME.match(self.name):
            raise SettingError(
                "", f"part type {self.name!r}: a name is letters, digits and '_' (not first)"
            )
        if min(self.size[0], self.size[1]) > MAX_BLOCK_WIDTH + 1e-12:
            raise SettingError(
                "size",
                f"block too wide for the gripper: {1000 * min(self.size[:2]):.1f} mm, the jaw "
                f"opens {1000 * GRIPPER_MAX_OPENING:.0f} mm and needs "
                f"{1000 * GRIPPER_SIDE_CLEARANCE:.0f} mm each side (max "
                f"{1000 * MAX_BLOCK_WIDTH:.0f} mm)",
            )


@dataclass(frozen=True)
class Cell:
    """One grid cell; ``xy`` is its centre on the bench top (world frame)."""

    name: str  # "G1" .. "G9"
    row: int  # 1 = nearest the robot
    col: int  # 1 = robot's right (-y)
    xy: Vec2

    @property
    def frame_name(self) -> str:
        return f"cell_{self.name}"


@dataclass(frozen=True)
class Grid:
    """The assembly grid: ``rows`` x ``columns`` cells (the paper's 3x3 by default) around
    its centre (G5 of the paper's), the cells' pitch and the colour of its lines."""

    centre_xy: Vec2 = setting(length=2, lo=None)
    pitch: float = setting()
    line_colour: Colour = setting(length=4, lo=0.0, open_lo=False, hi=1.0)  # RGBA
    numbering: str | None = setting(None)  # a note for the reader of the file
    rows: int = setting(GRID_ROWS, lo=1, open_lo=False, hi=MAX_GRID_SIDE)  # along x
    columns: int = setting(GRID_COLS, lo=1, open_lo=False, hi=MAX_GRID_SIDE)  # along y

    @cached_property
    def cells(self) -> tuple[Cell, ...]:
        """G1 .. Gn: row 1 nearest the robot (smallest x), col 1 on its right (-y), numbered
        row by row."""
        cx, cy = self.centre_xy
        mid_row, mid_col = (self.rows + 1) / 2, (self.columns + 1) / 2
        return tuple(
            Cell(
                f"G{(row - 1) * self.columns + col}",
                row,
                col,
                (cx + (row - mid_row) * self.pitch, cy + (col - mid_col) * self.pitch),
            )
            for row in range(1, self.rows + 1)
            for col in range(1, self.columns + 1)
        )

    def half_extents(self) -> Vec2:
        """Half the grid's size along x (rows) and y (columns)."""
        return (self.rows * self.pitch / 2, self.columns * self.pitch / 2)

    def half_extent(self) -> float:
        """The larger half size (a square around the grid's centre holding it)."""
        return max(self.half_extents())


@dataclass(frozen=True)
class StockSlot:
    """A place in the stock zone and the part type that stands there at the start."""

    index: int = setting(key="slot", lo=1, open_lo=False)  # 1 .. 12
    xy: Vec2 = setting(length=2, lo=None)
    part: str = setting()
    arm: Arm = setting()  # the nearer arm, which picks from this slot
    yaw: float = setting(0.0, key="yaw_deg", lo=None, scale=DEG)

    @property
    def name(self) -> str:
        return f"slot_{self.index}"

    @property
    def frame_name(self) -> str:
        return self.name

    @property
    def block_name(self) -> str:
        """Name of the block body (and model instance) that starts in this slot."""
        return f"block_{self.index:02d}_{self.part}"


@dataclass(frozen=True)
class GraspSettings:
    """How top-down grasps are made (see :mod:`foon_drake.workcell.grasps`)."""

    tip_clearance: float = setting()  # fingertips stay this far above the surface below
    housing_clearance: float = setting()  # gripper housing stays this far above the block top
    approach_height: float = setting()  # pre-grasp: TCP this far above the grasp, straight up
    yaws: tuple[float, ...] = setting(key="yaws_deg", lo=None, scale=DEG)  # rad, of the block

    def validate(self) -> None:
        if not self.yaws:
            raise SettingError("yaws_deg", "expected a non-empty list of angles")


@dataclass(frozen=True)
class Clearance:
    """The one clearance of the workcell (docs/motion.md, "One clearance").

    Every pair of bodies that is not in contact by design keeps more than ``check`` in every
    dense check of a trajectory, endpoints included.  IK poses keep ``check + ik_margin``,
    so a pose the IK accepts can never be rejected by the check; the optimiser aims at
    ``check`` plus its own margin (plans/motion.yaml, ``trajopt.clearance_margin``).
    """

    check: float = setting()  # m
    ik_margin: float = setting()  # m

    @property
    def ik(self) -> float:
        """What IK requires: strictly above what the check requires."""
        return self.check + self.ik_margin


@dataclass(frozen=True)
class Workcell:
    """Everything in ``plans/workcell.yaml``; ``source`` names the file it was read from."""

    workbench: Workbench
    robot: RobotPlacement
    grid: Grid
    part_types: Mapping[str, PartType]
    stock: tuple[StockSlot, ...]
    grasp: GraspSettings
    clearance: Clearance
    units: str = setting("SI", choices=("SI",))
    source: str = setting("<string>", internal=True)

    @property
    def bench_top(self) -> float:
        return self.workbench.top_height

    def cell(self, name: str) -> Cell:
        for c in self.grid.cells:
            if c.name == name:
                return c
        raise KeyError(f"no grid cell {name!r} (cells are G1 .. G{len(self.grid.cells)})")

    @cached_property
    def vocabulary(self) -> Vocabulary:
        """The names the task level accepts in this workcell: its part types and cells."""
        return Vocabulary(
            tuple(self.part_types),
            tuple(c.name for c in self.grid.cells),
            MAX_LEVEL,
            self.source,
        )

    def slot(self, index: int) -> StockSlot:
        for s in self.stock:
            if s.index == index:
                return s
        raise KeyError(f"no stock slot {index!r}")

    def part_type(self, name: str) -> PartType:
        try:
            return self.part_types[name]
        except KeyError:
            raise KeyError(f"no part type {name!r}") from None

    def level_height(self, level: int, below: Sequence[str]) -> float:
        """Height above the bench of the bottom of a block at ``level`` on ``below`` blocks."""
        if not 1 <= level <= MAX_LEVEL:
            raise ValueError(f"stack level must be 1..{MAX_LEVEL}, not {level}")
        if len(below) != level - 1:
            raise ValueError(f"level {level} stands on {level - 1} blocks, not {len(below)}")
        return sum(self.part_type(p).size[2] for p in below)

    def validate(self) -> None:
        """The rules across sections: the stock's parts exist, nothing overlaps."""
        if not self.part_types:
            raise SettingError("part_types", "expected a mapping of part types")
        _check_stock(self)
        _check_geometry(self)


# --------------------------------------------------------------------------------------------
# Loading and validation.


def load_layout(path: str | Path = DEFAULT_LAYOUT) -> Workcell:
    """Read and validate a workcell file."""
    return parse_layout(read_text(path, "workcell file"), source=str(path))


def parse_layout(text: str, source: str = "<string>") -> Workcell:
    """Parse and validate workcell YAML ``text``; ``source`` names it in errors."""
    tree, _ = parse_yaml(text, source)
    return dataclasses.replace(settings_from(Workcell, tree, source), source=source)


def _check_stock(cell: Workcell) -> None:
    if not cell.stock:
        raise SettingError("stock", "expected a list of slots")
    if len(cell.stock) > MAX_STOCK_SLOTS:
        raise SettingError(
            "stock", f"{len(cell.stock)} slots; a layout has at most {MAX_STOCK_SLOTS}"
        )
    seen: set[int] = set()
    for i, slot in enumerate(cell.stock):
        if slot.index in seen:
            raise SettingError(f"stock[{i}].slot", f"slot {slot.index} defined twice")
        seen.add(slot.index)
        if slot.part not in cell.part_types:
            known = ", ".join(sorted(cell.part_types))
            raise SettingError(
                f"stock[{i}].part", f"unknown part type {slot.part!r} (known: {known})"
            )


def _footprint(part: PartType, yaw: float) -> Vec2:
    """Half extents in x and y of a block's footprint rotated by ``yaw``."""
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    hx, hy = part.size[0] / 2, part.size[1] / 2
    return (c * hx + s * hy, s * hx + c * hy)


def _check_geometry(cell: Workcell) -> None:
    bench, grid = cell.workbench, cell.grid
    half_x, half_y = grid.half_extents()
    if not bench.contains(*grid.centre_xy, half_x, half_y):
        raise SettingError("grid", f"the {grid.rows}x{grid.columns} grid does not fit on the bench")
    rx, ry, _ = cell.robot.base_xyz
    yaw = cell.robot.base_yaw

    def in_robot_foot(x: float, y: float, hx: float, hy: float) -> bool:
        # Conservative: test the rectangle's bounding circle against the foot in robot frame.
        dx, dy = x - rx, y - ry
        lx = math.cos(yaw) * dx + math.sin(yaw) * dy
        ly = -math.sin(yaw) * dx + math.cos(yaw) * dy
        rad = math.hypot(hx, hy)
        x0, x1, y0, y1 = ROBOT_FOOTPRINT
        return x0 - rad < lx < x1 + rad and y0 - rad < ly < y1 + rad

    if in_robot_foot(*grid.centre_xy, half_x, half_y):
        raise SettingError("grid", "the grid overlaps the robot's foot")
    boxes: list[tuple[int, float, float, float, float]] = []
    for i, slot in enumerate(cell.stock):
        key = f"stock[{i}].xy"
        hx, hy = _footprint(cell.part_types[slot.part], slot.yaw)
        x, y = slot.xy
        if not bench.contains(x, y, hx, hy):
            raise SettingError(key, f"slot {slot.index} at ({x:g}, {y:g}) is outside the bench")
        if in_robot_foot(x, y, hx, hy):
            raise SettingError(key, f"slot {slot.index} overlaps the robot's foot")
        gx, gy = grid.centre_xy
        if abs(x - gx) < half_x + hx and abs(y - gy) < half_y + hy:
            raise SettingError(key, f"slot {slot.index} overlaps the assembly grid")
        for j, ox, oy, ohx, ohy in boxes:
            if abs(x - ox) < hx + ohx and abs(y - oy) < hy + ohy:
                raise SettingError(key, f"slot {slot.index} overlaps slot {cell.stock[j].index}")
        boxes.append((i, x, y, hx, hy))
    biggest = max(max(p.size[0], p.size[1]) for p in cell.part_types.values())
    if grid.pitch < biggest:
        raise SettingError("grid.pitch", "cells are smaller than the largest block")


def column_top(layout: Workcell) -> float:
    """The top of the columns above the cells that one arm serves at a time: the highest
    stack the grid allows plus the approach height plus 1 cm (docs/motion.md, "Two-arm
    schedule")."""
    tallest = max(t.size[2] for t in layout.part_types.values())
    return layout.bench_top + MAX_LEVEL * tallest + layout.grasp.approach_height + 0.01


def in_column(layout: Workcell, cell: str, p: Sequence[float], top: float) -> bool:
    """Whether a TCP position is in the column above ``cell`` that one arm serves at a time:
    within half a grid pitch of its centre and below ``top`` (:func:`column_top`: the
    highest stack top plus the approach height plus 1 cm)."""
    c = layout.cell(cell)
    half = layout.grid.pitch / 2
    return abs(p[0] - c.xy[0]) < half and abs(p[1] - c.xy[1]) < half and p[2] < top
