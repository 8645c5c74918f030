"""The workcell as data: ``plans/workcell.yaml`` loaded into frozen dataclasses.

Pure Python (no Drake import).  Conventions (SI units throughout):

* world frame: origin on the floor below the YuMi; x points from the robot towards the human
  across the bench, y to the robot's left, z up;
* the 3x3 grid is numbered G1 G2 G3 on the row nearest the robot, G4 G5 G6 in the middle
  row and G7 G8 G9 on the row farthest from it; within a row the numbers grow from the
  robot's right (-y) to its left (+y).  Seen by the human facing the robot this reads like
  a page (G1 top left).  G2, G5, G8 lie on the robot's centre plane y = 0;
* stack level 1 is a block standing on the bench, level 2 on one block, level 3 on two.

Every error in the file raises :class:`~foon_drake.errors.InputError` naming the file and the
key ("stock[3].part"), with a one-line message.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from foon_drake.errors import InputError
from foon_drake.limits import MAX_STACK_HEIGHT, MAX_STOCK_SLOTS
from foon_drake.paths import plans_dir
from foon_drake.readers import parse_yaml, read_text
from foon_drake.workcell.model import ARMS, Arm

DEFAULT_LAYOUT = plans_dir() / "workcell.yaml"
GRID_ROWS = 3
GRID_COLS = 3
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


@dataclass(frozen=True)
class Workbench:
    """The bench top: a box ``size`` (x, y, thickness) whose top face is at ``top_height``."""

    size: Vec3
    top_height: float
    centre_xy: Vec2
    colour: Colour

    def contains(self, x: float, y: float, half_x: float = 0.0, half_y: float = 0.0) -> bool:
        """True if the rectangle centred at (x, y) lies on the bench top."""
        cx, cy = self.centre_xy
        return (
            abs(x - cx) + half_x <= self.size[0] / 2 + 1e-12
            and abs(y - cy) + half_y <= self.size[1] / 2 + 1e-12
        )


@dataclass(frozen=True)
class RobotPlacement:
    """Where the YuMi's ``yumi_body`` frame stands, and its home (ABB sync) pose."""

    model_url: str
    base_xyz: Vec3
    base_yaw: float
    home: Mapping[str, tuple[float, ...]]  # arm -> 7 joint angles (rad), URDF order
    home_finger_opening: float  # travel of each finger at home (m), 0 = closed


@dataclass(frozen=True)
class PartType:
    """A block type (O1 .. O5): a box ``size`` (x, y, z), its mass, colour and label."""

    name: str
    size: Vec3
    mass: float
    colour: Colour
    label: str  # the text printed on the block (shown as pips in Meshcat)
    pips: int  # number of dots on the top face that make the label visible
    friction: float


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
    centre_xy: Vec2
    pitch: float
    line_colour: Colour
    cells: tuple[Cell, ...]

    def half_extent(self) -> float:
        return 1.5 * self.pitch


@dataclass(frozen=True)
class StockSlot:
    """A place in the stock zone and the part type that stands there at the start."""

    index: int  # 1 .. 12
    xy: Vec2
    yaw: float
    part: str
    arm: Arm  # the nearer arm, which picks from this slot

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

    tip_clearance: float  # fingertips stay this far above the surface under the block
    housing_clearance: float  # gripper housing stays this far above the block top
    approach_height: float  # pre-grasp: TCP this far above the grasp, straight up
    yaws: tuple[float, ...]  # candidate yaws (rad) relative to the block's yaw


@dataclass(frozen=True)
class Clearance:
    """The one clearance of the workcell (docs/motion.md, "One clearance").

    Every pair of bodies that is not in contact by design keeps more than ``check`` in every
    dense check of a trajectory, endpoints included.  IK poses keep ``check + ik_margin``,
    so a pose the IK accepts can never be rejected by the check; the optimiser aims at
    ``check`` plus its own margin (plans/motion.yaml, ``trajopt.clearance_margin``).
    """

    check: float  # m
    ik_margin: float  # m

    @property
    def ik(self) -> float:
        """What IK requires: strictly above what the check requires."""
        return self.check + self.ik_margin


@dataclass(frozen=True)
class Workcell:
    """Everything in ``plans/workcell.yaml``."""

    source: str
    workbench: Workbench
    robot: RobotPlacement
    grid: Grid
    part_types: Mapping[str, PartType]
    stock: tuple[StockSlot, ...]
    grasp: GraspSettings
    clearance: Clearance

    @property
    def bench_top(self) -> float:
        return self.workbench.top_height

    def cell(self, name: str) -> Cell:
        for c in self.grid.cells:
            if c.name == name:
                return c
        raise KeyError(f"no grid cell {name!r} (cells are G1 .. G9)")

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


# --------------------------------------------------------------------------------------------
# Loading and validation.


class _Reader:
    """Typed access to the YAML tree that names the file and key on every error."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, message: str) -> InputError:
        return InputError(message, source=self.source, location=key)

    def mapping(self, node: Any, key: str, required: Sequence[str], optional=()) -> dict:
        if not isinstance(node, dict):
            raise self.fail(key or "<top>", "expected a mapping")
        for name in required:
            if name not in node:
                raise self.fail(_join(key, name), "missing key")
        allowed = set(required) | set(optional)
        for name in node:
            if name not in allowed:
                raise self.fail(_join(key, str(name)), "unknown key")
        return node

    def number(self, node: Any, key: str, positive: bool = False) -> float:
        if isinstance(node, bool) or not isinstance(node, int | float):
            raise self.fail(key, f"expected a number, got {node!r}")
        value = float(node)
        if not math.isfinite(value):
            raise self.fail(key, "expected a finite number")
        if positive and value <= 0:
            raise self.fail(key, f"must be positive, got {value:g}")
        return value

    def vector(self, node: Any, key: str, n: int, positive: bool = False) -> tuple[float, ...]:
        if not isinstance(node, list) or len(node) != n:
            raise self.fail(key, f"expected a list of {n} numbers, got {node!r}")
        return tuple(self.number(v, f"{key}[{i}]", positive) for i, v in enumerate(node))

    def colour(self, node: Any, key: str) -> Colour:
        values = self.vector(node, key, 4)
        if any(not 0.0 <= v <= 1.0 for v in values):
            raise self.fail(key, "colour components must be in [0, 1]")
        return values  # type: ignore[return-value]

    def string(self, node: Any, key: str) -> str:
        if not isinstance(node, str) or not node:
            raise self.fail(key, f"expected a non-empty string, got {node!r}")
        return node


def _join(key: str, name: str) -> str:
    return f"{key}.{name}" if key else name


def load_layout(path: str | Path = DEFAULT_LAYOUT) -> Workcell:
    """Read and validate a workcell file."""
    return parse_layout(read_text(path, "workcell file"), source=str(path))


def parse_layout(text: str, source: str = "<string>") -> Workcell:
    """Parse and validate workcell YAML ``text``; ``source`` names it in errors."""
    tree, _ = parse_yaml(text, source)
    r = _Reader(source)
    top = r.mapping(
        tree,
        "",
        ["workbench", "robot", "grid", "part_types", "stock", "grasp", "clearance"],
        ["units"],
    )
    bench = _workbench(r, top["workbench"])
    robot = _robot(r, top["robot"])
    parts = _part_types(r, top["part_types"])
    grid = _grid(r, top["grid"])
    stock = _stock(r, top["stock"], parts)
    grasp = _grasp(r, top["grasp"])
    clearance = _clearance(r, top["clearance"])
    cell = Workcell(source, bench, robot, grid, parts, stock, grasp, clearance)
    _check_geometry(r, cell)
    return cell


def _workbench(r: _Reader, node: Any) -> Workbench:
    n = r.mapping(node, "workbench", ["size", "top_height", "centre_xy", "colour"])
    return Workbench(
        size=r.vector(n["size"], "workbench.size", 3, positive=True),  # type: ignore[arg-type]
        top_height=r.number(n["top_height"], "workbench.top_height", positive=True),
        centre_xy=r.vector(n["centre_xy"], "workbench.centre_xy", 2),  # type: ignore[arg-type]
        colour=r.colour(n["colour"], "workbench.colour"),
    )


def _robot(r: _Reader, node: Any) -> RobotPlacement:
    n = r.mapping(
        node, "robot", ["model", "base_xyz", "base_yaw_deg", "home_deg", "home_finger_opening"]
    )
    home_node = r.mapping(n["home_deg"], "robot.home_deg", list(ARMS))
    home = {
        arm: tuple(math.radians(v) for v in r.vector(home_node[arm], f"robot.home_deg.{arm}", 7))
        for arm in ARMS
    }
    opening = r.number(n["home_finger_opening"], "robot.home_finger_opening")
    if not 0.0 <= opening <= GRIPPER_MAX_OPENING / 2:
        raise r.fail("robot.home_finger_opening", "finger travel must be in [0, 0.025] m")
    url = r.string(n["model"], "robot.model")
    if not url.startswith("package://foon_drake_yumi/"):
        raise r.fail("robot.model", "the model must come from package://foon_drake_yumi/")
    return RobotPlacement(
        model_url=url,
        base_xyz=r.vector(n["base_xyz"], "robot.base_xyz", 3),  # type: ignore[arg-type]
        base_yaw=math.radians(r.number(n["base_yaw_deg"], "robot.base_yaw_deg")),
        home=home,
        home_finger_opening=opening,
    )


def _part_types(r: _Reader, node: Any) -> dict[str, PartType]:
    if not isinstance(node, dict) or not node:
        raise r.fail("part_types", "expected a mapping of part types")
    out: dict[str, PartType] = {}
    for name, spec in node.items():
        key = f"part_types.{name}"
        if not isinstance(name, str) or not name:
            raise r.fail(key, "part type names must be strings")
        n = r.mapping(spec, key, ["size", "mass", "colour", "label", "pips"], ["friction"])
        size = r.vector(n["size"], f"{key}.size", 3, positive=True)
        if min(size[0], size[1]) > MAX_BLOCK_WIDTH + 1e-12:
            raise r.fail(
                f"{key}.size",
                f"block too wide for the gripper: {1000 * min(size[:2]):.1f} mm, the jaw opens "
                f"{1000 * GRIPPER_MAX_OPENING:.0f} mm and needs "
                f"{1000 * GRIPPER_SIDE_CLEARANCE:.0f} mm each side (max "
                f"{1000 * MAX_BLOCK_WIDTH:.0f} mm)",
            )
        pips = n["pips"]
        if isinstance(pips, bool) or not isinstance(pips, int) or not 0 <= pips <= 9:
            raise r.fail(f"{key}.pips", f"expected an integer 0..9, got {pips!r}")
        label = n["label"]
        if isinstance(label, int) and not isinstance(label, bool):
            label = str(label)
        out[name] = PartType(
            name=name,
            size=size,  # type: ignore[arg-type]
            mass=r.number(n["mass"], f"{key}.mass", positive=True),
            colour=r.colour(n["colour"], f"{key}.colour"),
            label=r.string(label, f"{key}.label"),
            pips=pips,
            friction=r.number(n.get("friction", 0.8), f"{key}.friction", positive=True),
        )
    return out


def _grid(r: _Reader, node: Any) -> Grid:
    n = r.mapping(node, "grid", ["centre_xy", "pitch", "line_colour"], ["numbering"])
    cx, cy = r.vector(n["centre_xy"], "grid.centre_xy", 2)
    pitch = r.number(n["pitch"], "grid.pitch", positive=True)
    cells = []
    for row in range(1, GRID_ROWS + 1):
        for col in range(1, GRID_COLS + 1):
            name = f"G{(row - 1) * GRID_COLS + col}"
            # row 1 nearest the robot (smallest x); col 1 on the robot's right (-y).
            xy = (cx + (row - 2) * pitch, cy + (col - 2) * pitch)
            cells.append(Cell(name, row, col, xy))
    return Grid((cx, cy), pitch, r.colour(n["line_colour"], "grid.line_colour"), tuple(cells))


def _stock(r: _Reader, node: Any, parts: Mapping[str, PartType]) -> tuple[StockSlot, ...]:
    if not isinstance(node, list) or not node:
        raise r.fail("stock", "expected a list of slots")
    if len(node) > MAX_STOCK_SLOTS:
        raise r.fail("stock", f"{len(node)} slots; a layout has at most {MAX_STOCK_SLOTS}")
    slots: list[StockSlot] = []
    for i, spec in enumerate(node):
        key = f"stock[{i}]"
        n = r.mapping(spec, key, ["slot", "xy", "part", "arm"], ["yaw_deg"])
        index = n["slot"]
        if isinstance(index, bool) or not isinstance(index, int) or index < 1:
            raise r.fail(f"{key}.slot", f"expected a positive integer, got {index!r}")
        if any(s.index == index for s in slots):
            raise r.fail(f"{key}.slot", f"slot {index} defined twice")
        part = r.string(n["part"], f"{key}.part")
        if part not in parts:
            known = ", ".join(sorted(parts))
            raise r.fail(f"{key}.part", f"unknown part type {part!r} (known: {known})")
        arm = n["arm"]
        if arm not in ARMS:
            raise r.fail(f"{key}.arm", f"expected 'r' or 'l', got {arm!r}")
        slots.append(
            StockSlot(
                index=index,
                xy=r.vector(n["xy"], f"{key}.xy", 2),  # type: ignore[arg-type]
                yaw=math.radians(r.number(n.get("yaw_deg", 0.0), f"{key}.yaw_deg")),
                part=part,
                arm=Arm(arm),
            )
        )
    return tuple(slots)


def _grasp(r: _Reader, node: Any) -> GraspSettings:
    n = r.mapping(
        node, "grasp", ["tip_clearance", "housing_clearance", "approach_height", "yaws_deg"]
    )
    yaws = n["yaws_deg"]
    if not isinstance(yaws, list) or not yaws:
        raise r.fail("grasp.yaws_deg", "expected a non-empty list of angles")
    return GraspSettings(
        tip_clearance=r.number(n["tip_clearance"], "grasp.tip_clearance", positive=True),
        housing_clearance=r.number(
            n["housing_clearance"], "grasp.housing_clearance", positive=True
        ),
        approach_height=r.number(n["approach_height"], "grasp.approach_height", positive=True),
        yaws=tuple(math.radians(r.number(v, f"grasp.yaws_deg[{i}]")) for i, v in enumerate(yaws)),
    )


def _clearance(r: _Reader, node: Any) -> Clearance:
    n = r.mapping(node, "clearance", ["check", "ik_margin"])
    return Clearance(
        check=r.number(n["check"], "clearance.check", positive=True),
        ik_margin=r.number(n["ik_margin"], "clearance.ik_margin", positive=True),
    )


def _footprint(part: PartType, yaw: float) -> Vec2:
    """Half extents in x and y of a block's footprint rotated by ``yaw``."""
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    hx, hy = part.size[0] / 2, part.size[1] / 2
    return (c * hx + s * hy, s * hx + c * hy)


def _check_geometry(r: _Reader, cell: Workcell) -> None:
    bench, grid = cell.workbench, cell.grid
    half = grid.half_extent()
    if not bench.contains(*grid.centre_xy, half, half):
        raise r.fail("grid", "the 3x3 grid does not fit on the bench")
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

    if in_robot_foot(*grid.centre_xy, half, half):
        raise r.fail("grid", "the grid overlaps the robot's foot")
    boxes: list[tuple[int, float, float, float, float]] = []
    for i, slot in enumerate(cell.stock):
        key = f"stock[{i}].xy"
        hx, hy = _footprint(cell.part_types[slot.part], slot.yaw)
        x, y = slot.xy
        if not bench.contains(x, y, hx, hy):
            raise r.fail(key, f"slot {slot.index} at ({x:g}, {y:g}) is outside the bench")
        if in_robot_foot(x, y, hx, hy):
            raise r.fail(key, f"slot {slot.index} overlaps the robot's foot")
        gx, gy = grid.centre_xy
        if abs(x - gx) < half + hx and abs(y - gy) < half + hy:
            raise r.fail(key, f"slot {slot.index} overlaps the assembly grid")
        for j, ox, oy, ohx, ohy in boxes:
            if abs(x - ox) < hx + ohx and abs(y - oy) < hy + ohy:
                raise r.fail(key, f"slot {slot.index} overlaps slot {cell.stock[j].index}")
        boxes.append((i, x, y, hx, hy))
    biggest = max(max(p.size[0], p.size[1]) for p in cell.part_types.values())
    if grid.pitch < biggest:
        raise r.fail("grid.pitch", "cells are smaller than the largest block")
