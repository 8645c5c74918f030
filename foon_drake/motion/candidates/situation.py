"""The situation of the workspace: which blocks stand where, and planning scenes for it.

:class:`WorldState` is plain data: the parts still in stock (slot -> part), the
stacks in the grid cells (bottom first) and the robot's joint positions.  Each step is planned
in the state the steps before it left.  :class:`PlanningWorld` is a Drake planning scene for
one situation (obstacles welded, held blocks welded in a gripper, fingers at an opening) with
the contexts and geometry look-ups that the optimiser and the checks need; scenes are cached
by their contents because many candidates share them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from foon_drake.motion.stage_clock import timed
from foon_drake.workcell.blocks import (
    PlacedBlock,
    block_pose_in_cell,
    block_pose_in_slot,
    cell_block_name,
    slot_block_name,
)
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.scene import Scene, build_planning_scene


@dataclass
class WorldState:
    """Blocks in stock and in the grid, and the robot's 14 arm joint positions."""

    stock: dict[int, str]
    cells: dict[str, list[str]]
    q: np.ndarray
    # blocks that may stand elsewhere while a step runs in a two-arm schedule (obstacles
    # only; foon_drake.motion.schedule.options)
    extra: tuple[PlacedBlock, ...] = ()

    @classmethod
    def initial(cls, layout: Workcell, q_home: np.ndarray, cells=None) -> WorldState:
        return cls(
            {s.index: s.part for s in layout.stock},
            {c: list(p) for c, p in (cells or {}).items() if p},
            np.asarray(q_home, float).copy(),
        )

    def copy(self) -> WorldState:
        return WorldState(
            dict(self.stock), {c: list(p) for c, p in self.cells.items()}, self.q.copy(), self.extra
        )

    def blocks(
        self,
        layout: Workcell,
        *,
        without_slot: int | None = None,
        without_cell: tuple[str, int] | None = None,
    ):
        """The standing blocks as welded obstacles (PlacedBlock), optionally leaving out the
        one taken from ``without_slot`` or everything at and above ``without_cell`` (cell,
        level)."""
        out = []
        for slot, part in sorted(self.stock.items()):
            if slot != without_slot:
                out.append(
                    PlacedBlock(slot_block_name(slot, part), part, block_pose_in_slot(layout, slot))
                )
        for cell, parts in sorted(self.cells.items()):
            for i, part in enumerate(parts):
                level = i + 1
                if without_cell and without_cell[0] == cell and level >= without_cell[1]:
                    continue
                pose = block_pose_in_cell(layout, cell, level, part, below=list(parts[:i]))
                out.append(PlacedBlock(cell_block_name(cell, level, part), part, pose))
        return out + list(self.extra)


def _pose_key(pose) -> tuple:
    return tuple(float(x) for x in np.round(pose.GetAsMatrix34().reshape(-1), 6))


def world_key(
    obstacles: Sequence,
    held: Mapping[str, Sequence[str]] | None = None,
    finger_opening: Mapping[str, float] | None = None,
) -> tuple:
    """What a planning world is made of: the blocks standing (name, part, pose to 1 um), the
    parts each arm holds, the finger openings; equal keys, the same scene."""
    return (
        tuple(sorted((b.name, b.part, _pose_key(b.pose)) for b in obstacles)),
        tuple(sorted((str(a), tuple(p)) for a, p in (held or {}).items() if p)),
        tuple(sorted((str(a), round(v, 6)) for a, v in (finger_opening or {}).items())),
    )


@dataclass
class PlanningWorld:
    """A planning scene and what queries on it need."""

    scene: Scene
    context: object  # diagram context
    plant_context: object
    geometry_names: dict[int, str] = field(default_factory=dict)  # GeometryId value -> body

    @property
    def plant(self):
        return self.scene.plant

    def set_q(self, q: np.ndarray) -> None:
        self.plant.SetPositions(self.plant_context, q)

    def distances(self, q: np.ndarray, cap: float) -> list[tuple[float, str, str]]:
        """Signed distances below ``cap`` of every unfiltered geometry pair, with body names."""
        self.set_q(q)
        query = self.plant.get_geometry_query_input_port().Eval(self.plant_context)
        out = []
        for p in query.ComputeSignedDistancePairwiseClosestPoints(cap):
            out.append(
                (
                    float(p.distance),
                    self.geometry_names.get(p.id_A.get_value(), "?"),
                    self.geometry_names.get(p.id_B.get_value(), "?"),
                )
            )
        return out

    def tcp_position(self, arm: str, q: np.ndarray) -> np.ndarray:
        self.set_q(q)
        return self.scene.tcp_frame(arm).CalcPoseInWorld(self.plant_context).translation()


class SceneCache:
    """Planning worlds keyed by their contents (obstacles, held parts, finger openings)."""

    def __init__(self, layout: Workcell, max_size: int = 48):
        self.layout = layout
        self.max_size = max_size
        self._worlds: dict[tuple, PlanningWorld] = {}
        self.built = 0

    def get(
        self,
        obstacles: Sequence,
        held: Mapping[str, Sequence[str]] | None = None,
        finger_opening: Mapping[str, float] | None = None,
    ) -> PlanningWorld:
        held = {a: list(p) for a, p in (held or {}).items() if p}
        opening = dict(finger_opening or {})
        key = world_key(obstacles, held, opening)
        world = self._worlds.get(key)
        if world is None:
            world = build_world(self.layout, obstacles, held, opening)
            self.built += 1
            if len(self._worlds) >= self.max_size:
                self._worlds.pop(next(iter(self._worlds)))
            self._worlds[key] = world
        return world


@timed("scenes")
def build_world(
    layout: Workcell,
    obstacles: Sequence,
    held: Mapping[str, Sequence[str]] | None,
    finger_opening: Mapping[str, float] | None,
) -> PlanningWorld:
    scene = build_planning_scene(
        layout, obstacles=list(obstacles), held=held or None, finger_opening=finger_opening or None
    )
    context = scene.diagram.CreateDefaultContext()
    plant_context = scene.plant.GetMyMutableContextFromRoot(context)
    inspector = scene.scene_graph.model_inspector()
    names = {}
    for gid in inspector.GetAllGeometryIds():
        frame = inspector.GetFrameId(gid)
        body = scene.plant.GetBodyFromFrameId(frame)
        names[gid.get_value()] = body.name() if body is not None else "?"
    return PlanningWorld(scene, context, plant_context, names)
