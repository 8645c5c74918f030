"""An independent, time-resolved clearance check of a TIMED.json (docs/execution.md).

The motion level checks every segment densely in its own planning scene, with the other arm
standing still.  This module recomputes, from the output file alone, that no sample of the
executed plan brings two bodies closer than the workcell's one clearance
(``layout.clearance.check``), with both arms moving as the file says.

The replay is kinematic and built only from the file and the workcell model: one continuous
plant from :func:`foon_drake.workcell.scene.add_workcell` (the YuMi with free fingers, the
bench, the 12 stock blocks as free bodies).  At every sample both arms and all four finger
joints take the file's positions (linear between samples when ``rate_hz`` asks for more);
every block stands at its place (``execute/outcome.py``: its stock slot until a grasp takes
it, its place in a stack after the grasp that put it there opens) except while a grasp
holds it (``t_closed`` .. ``t_open``), when it is fixed to the gripper's TCP at the relative
pose it had when the fingers closed; the blocks riding on it (a carried component) move
with it.  Nothing of the planner's scenes or bookkeeping is used.

Each sample's signed distances (``ComputeSignedDistancePairwiseClosestPoints(cap)``) are
sorted into classes:

* ``arm-arm``: the right arm, its gripper and what it holds against the same on the left;
* ``arm-environment``: an arm, its gripper or what it holds against the bench, the robot's
  body (torso) and the standing blocks;
* ``self``: one arm (with its gripper and what it holds) against itself (pairs the plant
  does not filter: adjacent links are filtered by Drake);
* ``contact``: pairs in contact by design, judged with the contact tolerance (a penetration
  of at most ``contact_tolerance``) and only while by design: a carried block against the
  block or bench it is picked from (put on) while its centre is within
  ``grasp.approach_height`` of its rest pose there.

Left out, by design: the fingers of a gripper against the blocks its grasp takes, from
``t_close`` to ``t_opened`` (standing, held by it, or still in the other gripper: a
handover); the two fingers of one gripper against each other; the blocks carried by one
grasp against each other; pairs of which neither body moves (blocks standing on blocks or
on the bench, the bench and the robot's body).  Every other pair must keep more
than ``layout.clearance.check``; distances above ``cap`` are not computed.
"""

from __future__ import annotations

import bisect
import math
import re
import time
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, Role
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from foon_drake.errors import InputError
from foon_drake.execute.clearance_report import (
    ARM_ARM,
    ARM_ENV,
    CLASSES,
    CONTACT,
    SELF,
    ClearanceReport,
    PairMinimum,
    Violation,
)
from foon_drake.execute.outcome import (
    Place,
    carried_blocks,
    check_stock,
    initial_blocks,
    places_after,
)
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.timed.reader import TimedPlanFile
from foon_drake.timed.results import GraspEvent
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import ARMS, finger_joint_names, tcp_frame_name
from foon_drake.workcell.scene import add_workcell

DEFAULT_CAP = 0.5  # m: large enough that the arms' distance to each other is measured
BENCH = "workbench"
ROBOT_BODY = "yumi_body"
MAX_CHECK_SAMPLES = 2_000_000  # samples at most (rate_hz times the duration)
_ARM_BODY = re.compile(r"^(?:yumi_link_\d_(?P<a>[rl])|gripper_(?P<b>[rl])_(?P<part>\w+))$")


@dataclass(frozen=True)
class _Carry:
    """One block carried by one grasp from ``t_grip`` to ``t_open``."""

    grasp: GraspEvent
    block: str
    group: tuple[str, ...]  # every block the grasp carries (the grasped one first)
    x_tb: RigidTransform  # the block in the TCP frame, frozen when the fingers closed
    supports: tuple[tuple[str, RigidTransform], ...]  # (support body, rest pose there)

    @property
    def t_grip(self) -> float:
        return self.grasp.t_grip


class _BlockSchedule:
    """Every block's pose and role at any time, from the grasps and the places alone."""

    def __init__(self, layout: Workcell, timed: TimedPlanFile, tcp_pose):
        self.layout = layout
        check_stock(layout, timed)
        carried = carried_blocks(layout, timed)  # validates the grasp sequence (InputError)
        self.place_times = sorted({-math.inf, *(g.t_open for g in timed.grasps)})
        self.snapshots = [places_after(layout, timed, t) for t in self.place_times]
        self.carries: dict[str, list[_Carry]] = {}
        self.finger_grasps: list[tuple[GraspEvent, tuple[str, ...]]] = []
        for g, blocks in carried.items():
            group = tuple(blocks)
            self.finger_grasps.append((g, group))
            x_tw = tcp_pose(g.arm, g.t_grip).inverse()
            before = self.places_at(g.t_close)
            for b in blocks:
                carry = _Carry(g, b, group, x_tw @ before[b].pose, ())
                self.carries.setdefault(b, []).append(carry)
        for cs in self.carries.values():
            cs.sort(key=lambda c: c.t_grip)
        # The grasped block rests on a support where it is taken and where it is put.
        for g, group in self.finger_grasps:
            b = group[0]
            before, after = self.places_at(g.t_close), self.places_at(g.t_open)
            supports = (
                (self.support(before, g.from_cell, g.from_level, g.t_close, timed, g), before[b]),
                (self.support(after, g.to_cell, g.to_level, g.t_open - 1e-6, timed, g), after[b]),
            )
            self.carries[b] = [
                replace(c, supports=tuple((name, p.pose) for name, p in supports))
                if c.grasp is g
                else c
                for c in self.carries[b]
            ]

    def places_at(self, t: float) -> dict[str, Place]:
        """The places after every grasp that opened at or before ``t``."""
        i = bisect.bisect_right(self.place_times, t + 1e-9) - 1
        return self.snapshots[i]

    def support(
        self,
        places: dict[str, Place],
        cell: str | None,
        level: int | None,
        t: float,
        timed: TimedPlanFile,
        g: GraspEvent,
    ) -> str:
        """The body a grasped block rests on at ``t``: the bench (a slot, level 1) or the block
        standing at ``level - 1`` of ``cell`` (a block in a gripper keeps its last place:
        it is not standing there)."""
        if cell is None or level is None or level == 1:
            return BENCH
        where = f"{cell} level {level - 1}"
        below = [n for n, p in places.items() if p.where == where and self.holder(n, t) is None]
        if len(below) != 1:
            raise InputError(
                f"no block stands at {where} under the grasped {g.part}",
                timed.source,
                f"steps[{g.step}].grasps",
            )
        return below[0]

    def holder(self, block: str, t: float) -> _Carry | None:
        """The carry holding ``block`` at ``t`` (the latest to close, if two overlap)."""
        out = None
        for c in self.carries.get(block, ()):
            if c.t_grip <= t < c.grasp.t_open:
                out = c
        return out

    def fingers_on(self, arm: str, t: float) -> set[str]:
        """Blocks the fingers of ``arm`` are closing on, holding or opening from at ``t``."""
        out: set[str] = set()
        for g, group in self.finger_grasps:
            end = g.t_opened if g.t_opened is not None else g.t_open
            if g.arm == arm and g.t_close <= t <= end:
                out.update(group)
        return out


# --------------------------------------------------------------------------------------------
# The scene.


class _Scene:
    """One continuous plant (workcell model: YuMi, bench, free blocks) and its queries."""

    def __init__(self, layout: Workcell, timed: TimedPlanFile):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        self.models = add_workcell(
            plant, layout, contact=False, blocks=initial_blocks(layout, timed)
        )
        plant.Finalize()
        self.plant, self.scene_graph = plant, scene_graph
        inspector = scene_graph.model_inspector()
        self.names: dict[int, str] = {}
        static = []
        for gid in inspector.GetAllGeometryIds(Role.kProximity):
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
            self.names[gid.get_value()] = body.name()
            if body.name() in (BENCH, ROBOT_BODY):
                static.append(gid)
        # The bench and the robot's body never move: their pair is of no interest.
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(GeometrySet(static))
        )
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        yumi = self.models.yumi
        self.columns = []  # (file column, plant position index)
        for k, name in enumerate(timed.joint_names):
            self.columns.append((k, plant.GetJointByName(name, yumi).position_start()))
        for arm in ARMS:  # the mimic finger follows the master if the file leaves it out
            master, mimic = finger_joint_names(arm)
            if mimic not in timed.joint_names:
                index = plant.GetJointByName(mimic, yumi).position_start()
                self.columns.append((timed.joint_names.index(master), index))
        self.file_cols = np.array([c for c, _ in self.columns], dtype=int)
        self.plant_idx = np.array([i for _, i in self.columns], dtype=int)
        self.q0 = plant.GetPositions(self.plant_context)
        self.tcp = {arm: plant.GetFrameByName(tcp_frame_name(arm), yumi) for arm in ARMS}
        self.block_bodies = {
            name: plant.GetBodyByName(name, instance)
            for name, instance in self.models.blocks.items()
        }

    def set_robot(self, row: np.ndarray) -> None:
        q = self.q0.copy()
        q[self.plant_idx] = row[self.file_cols]
        self.plant.SetPositions(self.plant_context, q)

    def tcp_pose(self, arm: str) -> RigidTransform:
        return self.tcp[arm].CalcPoseInWorld(self.plant_context)

    def set_block(self, name: str, pose: RigidTransform) -> None:
        self.plant.SetFreeBodyPose(self.plant_context, self.block_bodies[name], pose)

    def distances(self, cap: float) -> Iterable[tuple[float, str, str]]:
        query = self.plant.get_geometry_query_input_port().Eval(self.plant_context)
        for p in query.ComputeSignedDistancePairwiseClosestPoints(cap):
            yield (
                float(p.distance),
                self.names[p.id_A.get_value()],
                self.names[p.id_B.get_value()],
            )


def _robot_arm(body: str) -> tuple[str | None, bool]:
    """(arm, is a finger) of a robot body; (None, False) for anything else."""
    m = _ARM_BODY.match(body)
    if m is None:
        return None, False
    arm = m.group("a") or m.group("b")
    return arm, (m.group("part") or "").startswith("finger")


# --------------------------------------------------------------------------------------------
# The check.


def sample_times(
    timed: TimedPlanFile, rate_hz: float | None, window: tuple[float, float] | None
) -> np.ndarray:
    """The file's sample times, plus a uniform grid at ``rate_hz``, within ``window``."""
    t = timed.t
    t0, t1 = float(t[0]), float(t[-1])
    if window is not None:
        t0, t1 = max(t0, window[0]), min(t1, window[1])
    if rate_hz is not None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be a positive number, not {rate_hz!r}")
        n = math.floor((t1 - t0) * rate_hz) + 1
        if n > MAX_CHECK_SAMPLES:
            raise ValueError(f"{n} samples at {rate_hz:g} Hz; at most {MAX_CHECK_SAMPLES}")
        t = np.union1d(t, t0 + np.arange(n) / rate_hz)
    return t[(t >= t0 - 1e-12) & (t <= t1 + 1e-12)]


def check_clearance(
    layout: Workcell,
    timed: TimedPlanFile,
    *,
    rate_hz: float | None = None,
    window: tuple[float, float] | None = None,
    cap: float = DEFAULT_CAP,
    contact_tolerance: float | None = None,
    clearance: float | None = None,
) -> ClearanceReport:
    """Replay ``timed`` kinematically and check every sample's signed distances (module
    docstring).  ``rate_hz`` adds samples between the file's (joints linear in time);
    ``window`` (t0, t1) checks only that time span; ``clearance`` defaults to
    ``layout.clearance.check`` and ``contact_tolerance`` to the motion settings'
    ``checks.contact_tolerance`` (the shipped plans/motion.yaml's).  Raises ``InputError``
    if the grasps do not fit the workcell."""
    wall0 = time.perf_counter()
    if contact_tolerance is None:
        from foon_drake.motion.config import ChecksConfig

        contact_tolerance = ChecksConfig().contact_tolerance  # plans/motion.yaml's
    limit = layout.clearance.check if clearance is None else clearance
    replay = _Replay(layout, timed, cap, limit, contact_tolerance)
    times = sample_times(timed, rate_hz, window)
    first: Violation | None = None
    bad_times: list[float] = []
    for t in times:
        raise_if_interrupted()
        worst = replay.sample(float(t))
        if worst is not None:
            bad_times.append(float(t))
            first = first or worst
    return ClearanceReport(
        task=timed.task,
        source=timed.source,
        clearance=limit,
        contact_tolerance=contact_tolerance,
        cap=cap,
        rate_hz=rate_hz,
        t_start=float(times[0]) if len(times) else 0.0,
        t_end=float(times[-1]) if len(times) else 0.0,
        samples=len(times),
        minima=replay.minima,
        violations=len(bad_times),
        first_violation=first,
        seconds=time.perf_counter() - wall0,
        plan_ok=timed.ok,
        violating_times=bad_times,
    )


class _Replay:
    """The plan replayed sample by sample: both arms and fingers from the file, the blocks
    where they stand or in the gripper holding them; the least distance per pair class."""

    def __init__(self, layout: Workcell, timed: TimedPlanFile, cap, limit, contact_tolerance):
        self.timed, self.cap, self.limit = timed, cap, limit
        self.contact_tolerance = contact_tolerance
        self.approach = layout.grasp.approach_height
        self.scene = _Scene(layout, timed)
        self.schedule = _BlockSchedule(layout, timed, self.tcp_at)
        self.minima = {k: PairMinimum(cap) for k in CLASSES}
        self.robot: dict[str, tuple[str | None, bool]] = {}  # body -> (arm, finger), cached

    def row_at(self, t: float) -> np.ndarray:
        """The file's joint row at ``t`` (linear between its samples)."""
        ts, q = self.timed.t, self.timed.q
        tt = min(max(t, ts[0]), ts[-1])
        i = int(np.searchsorted(ts, tt))
        if i < len(ts) and ts[i] == tt:
            return q[i]
        a = (tt - ts[i - 1]) / (ts[i] - ts[i - 1])
        return (1 - a) * q[i - 1] + a * q[i]

    def tcp_at(self, arm: str, t: float) -> RigidTransform:
        self.scene.set_robot(self.row_at(t))
        return self.scene.tcp_pose(arm)

    def role(self, body: str, held: dict[str, _Carry]) -> tuple[str | None, bool, _Carry | None]:
        """(arm group, is a finger, carry) of a body at this sample."""
        if body not in self.robot:
            self.robot[body] = _robot_arm(body)
        arm, finger = self.robot[body]
        if arm is not None:
            return arm, finger, None
        c = held.get(body)
        return (c.grasp.arm, False, c) if c is not None else (None, False, None)

    def sample(self, t: float) -> Violation | None:
        """Pose everything at ``t``, measure every pair: the pair with the least margin
        among those that break their limit (None: all clear)."""
        scene = self.scene
        scene.set_robot(self.row_at(t))
        places = self.schedule.places_at(t)
        held: dict[str, _Carry] = {}
        poses: dict[str, RigidTransform] = {}
        tcp = {arm: scene.tcp_pose(arm) for arm in ARMS}
        for name in scene.block_bodies:
            c = self.schedule.holder(name, t)
            if c is None:
                scene.set_block(name, places[name].pose)
            else:
                held[name] = c
                poses[name] = tcp[c.grasp.arm] @ c.x_tb
                scene.set_block(name, poses[name])
        fingers_on = {arm: self.schedule.fingers_on(arm, t) for arm in ARMS}
        worst: Violation | None = None  # this sample's pair with the least margin
        for d, a, b in scene.distances(self.cap):
            rule = self._rule(a, b, held, poses, fingers_on)
            if rule is None:
                continue
            kind, need = rule
            if d < self.minima[kind].distance:
                self.minima[kind] = PairMinimum(d, t, a, b)
            bad = d < need if kind == CONTACT else d <= need
            if bad and (worst is None or d - need < worst.distance - worst.limit):
                worst = Violation(kind, t, a, b, d, need)
        return worst

    def _rule(self, a: str, b: str, held, poses, fingers_on) -> tuple[str, float] | None:
        """(pair class, the least distance it must keep) of bodies ``a`` and ``b`` at this
        sample, or None for a pair that is not checked."""
        arm_a, fin_a, carry_a = self.role(a, held)
        arm_b, fin_b, carry_b = self.role(b, held)
        if arm_a is None and arm_b is None:
            return None  # nothing of it moves: standing blocks, bench, robot body
        if (fin_a and b in fingers_on[arm_a]) or (fin_b and a in fingers_on[arm_b]):
            return None  # fingers closing on, holding or opening from their grasp's blocks
        if arm_a is not None and arm_b is not None:
            if arm_a != arm_b:
                return ARM_ARM, self.limit
            if fin_a and fin_b:
                return None  # the two fingers of one gripper
            if carry_a is not None and carry_b is not None and carry_a.group == carry_b.group:
                return None  # blocks carried together
            return SELF, self.limit
        carry, other = (carry_a, b) if arm_a is not None else (carry_b, a)
        if carry is not None:
            x = poses[carry.block].translation()
            for support, rest in carry.supports:
                if support == other and np.linalg.norm(x - rest.translation()) <= self.approach:
                    return CONTACT, -self.contact_tolerance
        return ARM_ENV, self.limit
