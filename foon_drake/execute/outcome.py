"""What the blocks should look like, step by step, and the check of a simulated result.

Block identity follows the grasps: the block that starts in stock slot k is body
``block_kk_Oj``; a grasp from a slot takes that block, a grasp from a cell takes the top of
that cell's stack.  The expected pose after a grasp opens is the block's place in its stack
(``block_pose_in_cell``); orientations are compared modulo the block's own symmetry (a cube
put down turned by 90 degrees is in place).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from foon_drake.errors import InputError
from foon_drake.timed.reader import TimedPlanFile
from foon_drake.timed.results import GraspEvent
from foon_drake.workcell.blocks import (
    PlacedBlock,
    block_pose_in_cell,
    block_pose_in_slot,
    stock_blocks,
)
from foon_drake.workcell.layout import Workcell


@dataclass(frozen=True)
class Place:
    """Where a block should be: a stock slot or a cell and stack level."""

    block: str
    part: str
    where: str  # "slot 3" or "G5 level 2"
    pose: RigidTransform
    moved: bool  # True if some grasp moved it
    step: int | None  # index of the step that last moved it (None: stock)


@dataclass(frozen=True)
class PartResult:
    """One block's check."""

    block: str
    part: str
    where: str
    goal_part: bool  # moved by the plan (else: a stock part that must stay)
    position_error_mm: float
    angle_error_deg: float
    on_bench: bool
    ok: bool
    step: str | None  # the step that placed it, or None

    def to_json(self) -> dict:
        return asdict(self)


@dataclass
class Outcome:
    goal_reached: bool
    reason: str  # one line; "" when the goal is reached
    parts: list[PartResult]

    def to_json(self) -> dict:
        return {
            "goal_reached": self.goal_reached,
            "reason": self.reason,
            "parts": [p.to_json() for p in self.parts],
        }


def block_names(layout: Workcell) -> dict[int, str]:
    return {s.index: s.block_name for s in layout.stock}


def initial_cell_blocks(layout: Workcell, timed: TimedPlanFile) -> list[PlacedBlock]:
    """The blocks standing in the grid at the start (``timed.initial_cells``, a unit measured
    alone): body ``block_<cell>_L<level>_<part>`` at its place in the stack."""
    out = []
    for cell, parts in sorted(timed.initial_cells.items()):
        for i, part in enumerate(parts):
            try:
                pose = block_pose_in_cell(layout, cell, i + 1, part, below=list(parts[:i]))
            except (KeyError, ValueError) as exc:
                raise InputError(str(exc), timed.source, f"initial_cells.{cell}") from None
            out.append(PlacedBlock(f"block_{cell}_L{i + 1}_{part}", part, pose))
    return out


def initial_blocks(layout: Workcell, timed: TimedPlanFile) -> list[PlacedBlock]:
    """Every block at the start: the stock in its slots, then the initial stacks."""
    return stock_blocks(layout) + initial_cell_blocks(layout, timed)


def check_stock(layout: Workcell, timed: TimedPlanFile) -> None:
    """The plan's initial stock must be the workcell's."""
    have = {s.index: s.part for s in layout.stock}
    if timed.initial_stock and timed.initial_stock != have:
        diff = sorted(
            k
            for k in set(have) | set(timed.initial_stock)
            if have.get(k) != timed.initial_stock.get(k)
        )
        raise InputError(
            f"initial_stock differs from the workcell {layout.source} at slot(s) {diff}",
            timed.source,
            "initial_stock",
        )


def _events(timed: TimedPlanFile) -> list[tuple[float, int, GraspEvent]]:
    """Take (kind 0, at t_close) and place (kind 1, at t_open) events in time order; two
    grasps may overlap (a switch: one arm holds a block while the other lifts the next)."""
    ev = [(g.t_close, 0, g) for g in timed.grasps] + [(g.t_open, 1, g) for g in timed.grasps]
    return sorted(ev, key=lambda e: (e[0], e[1]))


def _replay(layout: Workcell, timed: TimedPlanFile, t: float = math.inf):
    """Replay the grasp events up to ``t``: (places, carried blocks per grasp)."""
    names = block_names(layout)
    places = {
        name: Place(
            name, layout.slot(i).part, f"slot {i}", block_pose_in_slot(layout, i), False, None
        )
        for i, name in names.items()
    }
    in_slot = dict(names)
    stacks: dict[str, list[str]] = {}
    for b in initial_cell_blocks(layout, timed):
        cell, level = b.name.split("_")[1], int(b.name.split("_")[2][1:])
        places[b.name] = Place(b.name, b.part, f"{cell} level {level}", b.pose, False, None)
        stacks.setdefault(cell, []).append(b.name)
    hands: dict[GraspEvent, list[str]] = {}
    for time, kind, g in _events(timed):
        if time > t + 1e-9:
            break
        where = f"steps[{g.step}].grasps"
        if kind == 0:
            carried = _take(g, in_slot, stacks, timed.source)
            types = [places[b].part for b in carried]
            if types != [g.part, *g.riders]:
                raise InputError(
                    f"grasp takes {types} ({', '.join(carried)}), not {[g.part, *g.riders]}",
                    timed.source,
                    where,
                )
            hands[g] = carried
            continue
        stack = stacks.setdefault(g.to_cell, [])
        if g.to_level != len(stack) + 1:
            raise InputError(
                f"{g.to_cell} has {len(stack)} block(s): cannot place at level {g.to_level}",
                timed.source,
                where,
            )
        for block in hands[g]:
            part = places[block].part
            below = [places[b].part for b in stack]
            level = len(stack) + 1
            try:
                pose = block_pose_in_cell(layout, g.to_cell, level, part, below=below)
            except (KeyError, ValueError) as exc:
                raise InputError(str(exc), timed.source, where) from None
            stack.append(block)
            places[block] = Place(block, part, f"{g.to_cell} level {level}", pose, True, g.step)
    return places, hands


def places_after(layout: Workcell, timed: TimedPlanFile, t: float = math.inf) -> dict[str, Place]:
    """Expected place of every block once every grasp event up to time ``t`` is done (a
    block still in a gripper keeps its previous place; callers skip held blocks)."""
    return _replay(layout, timed, t)[0]


def _take(
    g: GraspEvent, in_slot: dict[int, str], stacks: dict[str, list[str]], source: str
) -> list[str]:
    """The blocks a grasp lifts (the grasped one first, then those standing on it)."""
    where = f"steps[{g.step}].grasps"
    if g.from_slot is not None:
        if g.from_slot not in in_slot:
            raise InputError(f"stock slot {g.from_slot} is empty", source, where)
        return [in_slot.pop(g.from_slot)]
    stack = stacks.get(g.from_cell or "", [])
    level = g.from_level or 0
    if not 1 <= level <= len(stack) or len(stack) - level != len(g.riders):
        raise InputError(
            f"{g.from_cell} holds {len(stack)} block(s): cannot lift level {level} with "
            f"{len(g.riders)} on top",
            source,
            where,
        )
    carried = stack[level - 1 :]
    del stack[level - 1 :]
    return carried


def carried_blocks(layout: Workcell, timed: TimedPlanFile) -> dict[GraspEvent, list[str]]:
    """For every grasp the blocks it lifts, the grasped one first."""
    return _replay(layout, timed)[1]


def grasped_block(layout: Workcell, timed: TimedPlanFile, grasp: GraspEvent) -> str:
    """The block body that ``grasp`` holds between its fingers."""
    return carried_blocks(layout, timed)[grasp][0]


def _symmetries(size: Sequence[float]) -> list[np.ndarray]:
    """Rotations that map a box of ``size`` onto itself."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3))
            for i, (j, s) in enumerate(zip(perm, signs, strict=True)):
                m[i, j] = s
            if np.linalg.det(m) > 0 and all(abs(size[i] - size[perm[i]]) < 1e-9 for i in range(3)):
                out.append(m)
    return out


def pose_error(
    x_goal: RigidTransform, x: RigidTransform, size: Sequence[float]
) -> tuple[float, float]:
    """(position error m, angle error rad) modulo the box's symmetry."""
    dp = float(np.linalg.norm(x.translation() - x_goal.translation()))
    r_rel = x_goal.rotation().inverse() @ x.rotation()
    angle = min(RotationMatrix(r_rel.matrix() @ s).ToAngleAxis().angle() for s in _symmetries(size))
    return dp, float(angle)


def on_bench(layout: Workcell, x: RigidTransform) -> bool:
    p = x.translation()
    return bool(layout.workbench.contains(p[0], p[1]) and p[2] > layout.bench_top)


def check_poses(
    layout: Workcell,
    timed: TimedPlanFile,
    poses: Mapping[str, RigidTransform],
    places: Mapping[str, Place],
    *,
    position_tolerance: float,
    angle_tolerance: float,
    stock_tolerance: float,
    stock_angle_tolerance: float,
    skip: Sequence[str] = (),
) -> list[PartResult]:
    """Compare every block's pose with its expected place."""
    out = []
    for name, place in places.items():
        if name in skip:
            continue
        size = layout.part_type(place.part).size
        dp, da = pose_error(place.pose, poses[name], size)
        bench = on_bench(layout, poses[name])
        ptol, atol = (
            (position_tolerance, angle_tolerance)
            if place.moved
            else (stock_tolerance, stock_angle_tolerance)
        )
        ok = bench and dp <= ptol and da <= atol
        step = timed.steps[place.step].label() if place.step is not None else None
        out.append(
            PartResult(
                name,
                place.part,
                place.where,
                place.moved,
                round(dp * 1000, 3),
                round(math.degrees(da), 3),
                bench,
                ok,
                step,
            )
        )
    return out


def observed_grid(
    layout: Workcell, poses: Mapping[str, RigidTransform], parts: Mapping[str, str]
) -> dict[str, tuple[str, ...]]:
    """The grid as the simulation left it: for every cell, the parts whose centre stands
    within a quarter block width of the cell centre, bottom to top (``parts``: block ->
    part type)."""
    out: dict[str, list[tuple[float, str]]] = {}
    for block, pose in poses.items():
        p = pose.translation()
        width = layout.part_type(parts[block]).size[0]
        for cell in layout.grid.cells:
            if math.hypot(p[0] - cell.xy[0], p[1] - cell.xy[1]) <= width / 4:
                out.setdefault(cell.name, []).append((float(p[2]), parts[block]))
    return {c: tuple(part for _z, part in sorted(v)) for c, v in sorted(out.items())}


def goal_mismatch(goal: Mapping[str, Sequence[str]], grid: Mapping[str, Sequence[str]]) -> str:
    """ "" when ``grid`` is exactly ``goal``; else one line naming the first cell that differs."""
    for cell in sorted(set(goal) | set(grid)):
        want, have = tuple(goal.get(cell, ())), tuple(grid.get(cell, ()))
        if want != have:
            held = ",".join(have) if have else "nothing"
            wanted = ",".join(want) if want else "empty"
            return f"the task's goal is not built at {cell}: it holds {held}, the goal: {wanted}"
    return ""


def describe(result: PartResult) -> str:
    """One line naming the part, where it should be and how far off it is."""
    if not result.on_bench:
        return f"{result.part} ({result.block}) fell off the bench"
    off = f"{result.position_error_mm:.1f} mm / {result.angle_error_deg:.1f} deg"
    if result.goal_part:
        return f"{result.part} ({result.block}) is {off} away from {result.where}"
    return f"{result.part} ({result.block}) moved {off} from {result.where}"
