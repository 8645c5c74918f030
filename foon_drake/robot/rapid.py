"""TIMED.json -> RAPID: one module per arm's motion task (docs/robot.md, "RAPID").

Each arm's trajectory is cut into *motions* (between rests) and each motion into ``MoveAbsJ``
joint targets: via points chosen so that every sample of the plan lies within
``via_tolerance_deg`` of the straight joint-space line between two via points (RAPID
interpolates the joints that way), each move taking its planned time (``\\T``), ``fine`` where
the arm comes to rest and a small zone between. At rests the SmartGripper closes
(``g_GripIn``) or opens (``g_MoveTo``) where the plan's fingers do, and ``WaitTime`` keeps the
plan's timing. Wherever the two-arm schedule hands a cell's column from one arm to the other
(:mod:`foon_drake.robot.cells`), both tasks meet at a ``WaitSyncTask`` at the same plan time:
the identifiers come in time order in both modules, so the pairs match and cannot deadlock.

The ABB axis order (``rax_1..rax_6``, ``eax_a`` = axis 7) is :mod:`foon_drake.robot.tracks`'.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from foon_drake.robot.cells import HandOver
from foon_drake.robot.config import RapidSettings
from foon_drake.robot.tracks import DEGREE, MOTION_TASK, ArmTrack, GripperEvent, abb_order
from foon_drake.workcell.model import ARMS, Arm

MODULE_NAME = {Arm.LEFT: "FoonPlan_L", Arm.RIGHT: "FoonPlan_R"}
TOOL_NAME = {Arm.LEFT: "tFoonGripperL", Arm.RIGHT: "tFoonGripperR"}
# ABB's tooldata of the servo SmartGripper (docs/robot.md, "RAPID"): TCP 114.2 mm along the
# flange's z, 0.215 kg, centre of gravity and inertia of the servo module
TOOL_DATA = (
    "[TRUE,[[0,0,114.2],[1,0,0,0]],[0.215,[8.7,12.3,49.2],[1,0,0,0],0.00021,0.00024,0.00009]]"
)
TASKS = "foon_tasks"
MIN_WAIT = 5e-5  # s: the module states times to 1e-4 s; shorter differences are rounding


@dataclass(frozen=True)
class Move:
    """``MoveAbsJ`` to ``q`` (URDF order) reaching it at plan time ``t`` after ``duration``."""

    t: float
    q: np.ndarray
    duration: float
    fine: bool


@dataclass(frozen=True)
class Wait:
    duration: float


@dataclass(frozen=True)
class Gripper:
    event: GripperEvent  # its ``done``: when the fingers are there (the grip segment's end)


@dataclass(frozen=True)
class Sync:
    index: int  # from 1, the same in both modules
    hand_over: HandOver


@dataclass
class ArmProgram:
    """One arm's instructions in order, from the plan's first sample (``start``) on."""

    arm: Arm
    start: np.ndarray  # (7,) URDF order
    start_jaw: float  # m
    items: list = field(default_factory=list)

    @property
    def moves(self) -> list[Move]:
        return [i for i in self.items if isinstance(i, Move)]


def via_points(t: np.ndarray, q: np.ndarray, tolerance: float, forced=()) -> list[int]:
    """Indices into the path ``(t, q)`` from its first to its last point such that every
    point between two consecutive ones lies within ``tolerance`` (rad, every joint) of the
    line between them, interpolated in time; ``forced`` indices are always included."""
    last = len(t) - 1
    keep = {0, last, *(i for i in forced if 0 < i < last)}
    stack = sorted(keep)
    pairs = list(itertools.pairwise(stack))
    while pairs:
        a, b = pairs.pop()
        if b - a < 2:
            continue
        tt, qq = t[a : b + 1], q[a : b + 1]
        w = ((tt - tt[0]) / (tt[-1] - tt[0]))[:, None]
        error = np.abs(qq - (qq[0] + w * (qq[-1] - qq[0]))).max(axis=1)
        k = int(np.argmax(error))
        if error[k] > tolerance:
            keep.add(a + k)
            pairs += [(a, a + k), (a + k, b)]
    return sorted(keep)


def motion_path(track: ArmTrack, motion) -> tuple[np.ndarray, np.ndarray]:
    """The path of one motion: its exact start and end times (the plan's segment
    boundaries, between samples) with the rest positions there (the last sample before and
    the first after), and every sample in between."""
    t = track.t
    inside = np.flatnonzero((t > motion.t0 + 1e-9) & (t < motion.t1 - 1e-9))
    before = max(int(np.searchsorted(t, motion.t0 + 1e-9)) - 1, 0)
    after = min(int(np.searchsorted(t, motion.t1 - 1e-9)), len(t) - 1)
    times = np.concatenate([[motion.t0], t[inside], [motion.t1]])
    q = np.vstack([track.q[before], track.q[inside], track.q[after]])
    return times, q


def arm_program(track: ArmTrack, syncs: list[Sync], settings: RapidSettings) -> ArmProgram:
    """The instructions of one arm (module docstring)."""
    tol = settings.via_tolerance_deg * DEGREE
    stations: list[tuple[float, int, object]] = []  # (time, order at a tie, item)
    for m in track.motions():
        times, q = motion_path(track, m)
        inner = {
            int(np.argmin(np.abs(times - s.hand_over.t)))
            for s in syncs
            if m.t0 < s.hand_over.t < m.t1
        }
        vias = via_points(times, q, tol, inner)
        for a, b in itertools.pairwise(vias):
            fine = b == len(times) - 1 or b in inner
            # times as the module states them (1e-4 s), so the moves add up to the plan's
            duration = round(float(times[b]), 4) - round(float(times[a]), 4)
            stations.append((float(times[b]), 0, Move(float(times[b]), q[b], duration, fine)))
    for s in syncs:
        stations.append((s.hand_over.t, 1, s))
    for e in track.events:
        stations.append((e.t, 2, Gripper(e)))
    stations.sort(key=lambda x: (x[0], x[1]))
    program = ArmProgram(track.arm, track.q[0].copy(), float(2 * track.finger[0]))
    # every time rounded as the module states it (1e-4 s), so waits and moves add up exactly
    cursor = 0.0
    for when, _, item in stations:
        end = round(when, 4)
        begin = round(end - item.duration, 4) if isinstance(item, Move) else end
        if begin - cursor > MIN_WAIT:
            program.items.append(Wait(round(begin - cursor, 4)))
        program.items.append(item)
        cursor = max(cursor, round(item.event.done, 4) if isinstance(item, Gripper) else end)
    if round(track.duration, 4) - cursor > MIN_WAIT:
        program.items.append(Wait(round(round(track.duration, 4) - cursor, 4)))
    return program


def programs(
    tracks: dict[Arm, ArmTrack], hand_overs: list[HandOver], settings: RapidSettings
) -> dict[Arm, ArmProgram]:
    syncs = [Sync(k + 1, h) for k, h in enumerate(sorted(hand_overs, key=lambda h: h.t))]
    return {arm: arm_program(tracks[arm], syncs, settings) for arm in ARMS}


def _jointtarget(q_urdf: np.ndarray) -> str:
    a = abb_order(q_urdf) / DEGREE
    robax = ",".join(f"{v:.4f}" for v in a[:6])
    return f"[[{robax}],[{a[6]:.4f},9E9,9E9,9E9,9E9,9E9]]"


def module_text(
    program: ArmProgram, syncs: int, settings: RapidSettings, source: str, task: str
) -> str:
    """The RAPID module of one arm's program."""
    arm = program.arm
    tool = TOOL_NAME[arm]
    moves = program.moves
    lines = [
        f"MODULE {MODULE_NAME[arm]}",
        f"  ! foon-drake: task {task!s} from {Path(source).name} for {MOTION_TASK[arm]}"
        " (docs/robot.md).",
        "  ! MoveAbsJ targets in degrees: [[axes 1-6],[axis 7 = eax_a, ...]]; \\T is each",
        "  ! move's planned time; WaitSyncTask where the other arm hands a cell over.",
        f"  PERS tooldata {tool} := {TOOL_DATA};",
        f'  TASK PERS tasks {TASKS}{{2}} := [["T_ROB_L"],["T_ROB_R"]];',
        f"  CONST jointtarget jt_start := {_jointtarget(program.start)};",
    ]
    lines += [f"  VAR syncident sync_{k:03d};" for k in range(syncs + 1)]
    lines += [
        f"  CONST jointtarget jt_{k:04d} := {_jointtarget(m.q)};" for k, m in enumerate(moves, 1)
    ]
    lines += [
        "",
        "  PROC foon_plan()",
        "    ! to the plan's first sample at low speed, fingers to their opening, then both",
        "    ! tasks start the plan together",
        f"    MoveAbsJ jt_start \\NoEOffs, v100, fine, {tool};",
        f"    g_MoveTo {program.start_jaw * 1000:.2f};",
        f"    WaitSyncTask \\InPos, sync_000, {TASKS};",
    ]
    k = 0
    for item in program.items:
        if isinstance(item, Move):
            k += 1
            zone = "fine" if item.fine else settings.zone
            lines.append(
                f"    MoveAbsJ jt_{k:04d} \\NoEOffs, vmax \\T:={item.duration:.4f}, {zone}, {tool};"
            )
        elif isinstance(item, Wait):
            lines.append(f"    WaitTime \\InPos, {item.duration:.4f};")
        elif isinstance(item, Gripper):
            e = item.event
            lines.append(f"    ! step {e.step}: {e.kind} {e.part}")
            if e.kind == "grip":
                force, jaw = f"{settings.grip_force:g}", f"{e.jaw * 1000:.2f}"
                lines.append(f"    g_GripIn \\holdForce:={force} \\targetPos:={jaw};")
            else:
                lines.append(f"    g_MoveTo {e.jaw * 1000:.2f};")
        elif isinstance(item, Sync):
            h = item.hand_over
            lines.append(
                f"    ! {h.cell}: {h.first.word} arm out at {h.left:.2f} s, "
                f"{h.second.word} arm in at {h.enters:.2f} s"
            )
            lines.append(f"    WaitSyncTask \\InPos, sync_{item.index:03d}, {TASKS};")
    lines += ["  ENDPROC", "ENDMODULE", ""]
    return "\n".join(lines)
