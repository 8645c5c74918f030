"""What the two-arm schedule needs from planning: worlds safe in any order, the options of a
step, and the cell windows and arm tracks of each option (docs/motion.md, "Two-arm
schedule").

When steps run at the same time, the blocks standing while a step runs depend on the
schedule.  Each step is therefore planned in a *conservative world*, one that contains
every block that may stand while it runs, whatever the schedule (so every arm-environment
check of the step holds in any schedule that keeps the plan's partial order):

* every stock block stays, except the one the step itself takes (a part taken already is an
  obstacle that is not there: safe);
* a cell the step touches holds exactly what the plan puts there before the step (steps
  sharing a cell keep their order and serve it one at a time);
* every other cell holds the union of every stack the plan ever builds there.

The arms are checked against each other over time by :mod:`foon_drake.motion.schedule.arm_arm`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from foon_drake.foon.order import cells_touched
from foon_drake.motion.bounds import grip_duration, rest_to_rest_time, segment_lower_bound
from foon_drake.motion.candidates.candidate import Candidate
from foon_drake.motion.candidates.ops import OpKind
from foon_drake.motion.candidates.situation import WorldState
from foon_drake.motion.candidates.steps import MotionStep
from foon_drake.motion.choice.evaluate import CandidateResult
from foon_drake.motion.continuous.links import linked_result, without_way_home
from foon_drake.motion.limits import arm_motion_limits
from foon_drake.motion.schedule.model import CellBound, Option, OptionBound, base_id, option_id
from foon_drake.workcell.blocks import PlacedBlock, block_pose_in_cell, cell_block_name
from foon_drake.workcell.layout import Workcell, column_top, in_column
from foon_drake.workcell.model import Arm, finger_limits, tcp_limits

# Rate at which option trajectories are sampled for windows and arm tracks.
TRACK_RATE_HZ = 100.0


def conservative_states(
    steps: Sequence[MotionStep],
    layout: Workcell,
    q_home: np.ndarray,
    initial_cells: Mapping[str, Sequence[str]] | None = None,
) -> list[WorldState]:
    """The world each step is planned in for a two-arm schedule (the module docstring)."""
    initial = {c: list(p) for c, p in (initial_cells or {}).items() if p}
    stacks: dict[str, list[list[str]]] = {}  # cell -> every stack the plan builds there
    for cell, parts in initial.items():
        stacks.setdefault(cell, []).append(list(parts))
    for step in steps:
        for cell, parts in step.after.as_dict().items():
            if parts and list(parts) not in stacks.setdefault(cell, []):
                stacks[cell].append(list(parts))
    stock = {s.index: s.part for s in layout.stock}
    out = []
    for step in steps:
        own = cells_touched(step.motion)
        cells = {c: list(p) for c, p in step.before.as_dict().items() if c in own and p}
        extra: dict[str, PlacedBlock] = {}
        for cell, variants in sorted(stacks.items()):
            if cell in own:
                continue
            for parts in variants:
                for i, part in enumerate(parts):
                    name = cell_block_name(cell, i + 1, part)
                    pose = block_pose_in_cell(layout, cell, i + 1, part, below=parts[:i])
                    extra.setdefault(name, PlacedBlock(name, part, pose))
        out.append(WorldState(dict(stock), cells, q_home.copy(), tuple(extra.values())))
    return out


def plan_order_constraints(steps: Sequence[MotionStep]) -> dict[int, frozenset[int]]:
    """For each step, the earlier steps sharing a grid cell with it (foon.order's rule; all
    of them, not only the direct predecessors: each pair has its own cell windows)."""
    out = {}
    for j, step in enumerate(steps):
        mine = cells_touched(step.motion)
        out[j] = frozenset(i for i in range(j) if cells_touched(steps[i].motion) & mine)
    return out


@dataclass
class ArmTrack:
    """Where one arm of an option is over the option's time: joint positions sampled at
    ``rate_hz`` and the parts its gripper holds."""

    arm: Arm
    q: np.ndarray  # (n, 7)
    held: list[tuple[float, float, tuple[str, ...]]]  # (from, to, parts), option time
    rate_hz: float

    def at(self, tau: float) -> np.ndarray:
        """Positions at option time ``tau`` (linear between samples, clipped)."""
        x = np.clip(tau * self.rate_hz, 0.0, len(self.q) - 1)
        k = int(np.floor(x))
        if k >= len(self.q) - 1:
            return self.q[-1]
        f = x - k
        return (1 - f) * self.q[k] + f * self.q[k + 1]

    def parts_at(self, tau: float) -> tuple[str, ...]:
        for t0, t1, parts in self.held:
            if t0 <= tau < t1:
                return parts
        return ()

    def until(self, tau: float) -> ArmTrack:
        """The track up to ``tau``, the arm resting where it is then (``at`` holds the last
        sample): an option whose way home is not run, its arm waiting where it opened."""
        k = int(np.floor(tau * self.rate_hz))
        q = np.vstack([self.q[: k + 1], self.at(tau)[None]])
        held = [(t0, min(t1, tau), parts) for t0, t1, parts in self.held if t0 < tau]
        return ArmTrack(self.arm, q, held, self.rate_hz)


@dataclass
class PlannedOption:
    """An option of a step (for the schedule) with the candidate and result behind it."""

    option: Option
    candidate: Candidate
    result: CandidateResult
    tracks: dict[Arm, ArmTrack]


def option_from(
    step: MotionStep,
    cand: Candidate,
    res: CandidateResult,
    layout: Workcell,
    tcp_position,
    arm_indices: Mapping[Arm, np.ndarray],
    hold_times: Sequence[tuple[Arm, float, float, tuple[str, ...]]],
    windows_from: float = 0.0,
) -> PlannedOption:
    """The schedule's view of a planned candidate: duration, arms, slot, cell windows.

    ``tcp_position(arm, q)`` is forward kinematics; ``hold_times`` are the candidate's
    grasps (arm, closed from, open at, parts) in option time; the windows count only the
    time from ``windows_from`` on (a linked option: the start of its link, still in the
    previous step's column, belongs to that step's window).
    """
    assert res.duration is not None
    t, q = sample_result(res, TRACK_RATE_HZ)
    tracks = {}
    for arm in cand.arms:
        held = [(t0, t1, parts) for a, t0, t1, parts in hold_times if a is arm]
        tracks[arm] = ArmTrack(arm, q[:, arm_indices[arm]], held, TRACK_RATE_HZ)
    tcp = {arm: [tcp_position(arm, row).copy() for row in q] for arm in cand.arms}
    top = column_top(layout)
    windows = {}
    for cell in sorted(cells_touched(step.motion)):
        inside = [
            tau
            for k, tau in enumerate(t)
            if tau >= windows_from
            and any(in_column(layout, cell, tcp[arm][k], top) for arm in cand.arms)
        ]
        pad = 1.0 / TRACK_RATE_HZ
        windows[cell] = (
            (max(0.0, min(inside) - pad), min(res.duration, max(inside) + pad))
            if inside
            else (0.0, res.duration)
        )
    bound = option_bound(cand, layout, tcp_position, set(windows))
    key = option_key(cand.arms, cand.slot)
    option = Option(step.index, key, cand.arms, res.duration, windows, cand.slot, bound)
    return PlannedOption(option, cand, res, tracks)


def option_key(arms: Sequence[Arm], slot: int | None) -> str:
    """An option's key among its step's options: its arms and stock slot."""
    key = arms[0].word + " arm" if len(arms) == 1 else "both arms"
    return key if slot is None else key + f", slot {slot}"


@dataclass
class SlotGroup:
    """The candidates of one arm and stock slot for a step, not planned to the end yet, and
    the *provisional option* standing for them in the search (docs/motion.md, "Two-arm
    schedule"): the least duration they may have, no cell windows, no conflicts - a
    relaxation of the option they give once planned."""

    option: Option
    candidates: list[Candidate]  # all of the group's
    todo: list[Candidate]  # those still to plan
    known: CandidateResult | None  # the group's best valid result so far

    def may_be_best(self) -> list[Candidate]:
        """The candidates that may be the group's best valid one once planned: the best so
        far and every candidate still to plan whose lower bound is below its duration."""
        known = self.known
        out = [c for c in self.todo if known is None or c.lower_bound < known.duration]
        if known is not None:
            out += [c for c in self.candidates if c.name == known.name]
        return out


def provisional_groups(
    step: MotionStep,
    cands: Sequence[Candidate],
    results: Sequence[CandidateResult],
    kept: Mapping[tuple, CandidateResult],
) -> list[SlotGroup]:
    """Every (arms, slot) group of ``cands`` that is not in ``kept`` (the groups planned)
    and may still hold a valid candidate, as a provisional option: its duration is the
    least of its best valid result so far and the lower bounds of the candidates the branch
    and bound left (``results``: what it planned and pruned)."""
    done = {r.name: r for r in results if r.planned and not r.pruned}
    groups: dict[tuple, list[Candidate]] = {}
    for c in cands:
        groups.setdefault((c.arms, c.slot), []).append(c)
    out = []
    for (arms, slot), mine in groups.items():
        if (arms, slot) in kept:
            continue
        valid = [done[c.name] for c in mine if c.name in done and done[c.name].valid]
        known = min(valid, key=lambda r: r.duration, default=None)
        todo = [c for c in mine if c.name not in done]
        if known is None and not todo:
            continue  # planned to the end, nothing valid
        least = min([c.lower_bound for c in todo] + ([known.duration] if known else []))
        key = option_key(arms, slot)
        option = Option(step.index, key, arms, least, {}, slot, None, provisional=True)
        out.append(SlotGroup(option, mine, todo, known))
    return out


def _from_rest(d: float, v: float, a: float) -> float:
    """Least time to cover ``d`` starting (or ending) at rest, with |v| <= v, |a| <= a."""
    d = max(d, 0.0)
    return math.sqrt(2 * d / a) if d <= v * v / (2 * a) else d / v + v / (2 * a)


def _column_distance(layout: Workcell, cell: str, p: np.ndarray) -> float:
    """How far a TCP position is from the column above ``cell`` (0 inside)."""
    c = layout.cell(cell)
    half = layout.grid.pitch / 2
    dx = max(abs(p[0] - c.xy[0]) - half, 0.0)
    dy = max(abs(p[1] - c.xy[1]) - half, 0.0)
    dz = max(p[2] - column_top(layout), 0.0)
    return float(math.sqrt(dx * dx + dy * dy + dz * dz))


def option_bound(cand: Candidate, layout: Workcell, tcp_position, cells) -> OptionBound:
    """Physical lower bounds of a candidate, valid for any path through the configurations
    where its arms rest (the gripper events, the start and the end) - so for continuous
    motions too: between two rest configurations each joint needs at least its
    rest-to-rest bang-bang time; gripper moves take their exact time; near a cell the TCP
    keeps ABB's Cartesian limits (docs/motion.md, "Lower bound")."""
    fingers = finger_limits()
    tcp = tcp_limits()
    rests: list[tuple[int, float, float]] = []  # (op index, bound until the op, its time)
    runs: list[float] = []
    total = 0.0
    run_arm, run_q0, q = None, cand.q_start, cand.q_start

    def run_bound(arm: Arm, q0: np.ndarray, q1: np.ndarray) -> float:
        return rest_run_bound(arm, q0, q1, tcp_position)

    for i, op in enumerate(cand.ops):
        if op.kind is OpKind.GRIP or op.arm is not run_arm:
            if run_arm is not None:  # a run of one arm's moves ends at rest
                runs.append(run_bound(run_arm, run_q0, q))
                total += runs[-1]
            run_arm, run_q0 = (None, q) if op.kind is OpKind.GRIP else (op.arm, q)
        if op.kind is OpKind.GRIP:
            d = grip_duration(
                abs(op.finger_to - op.finger_from), fingers.velocity, fingers.acceleration
            )
            rests.append((i, total, d))
            total += d
        else:
            q = op.q_end
    if run_arm is not None:
        runs.append(run_bound(run_arm, run_q0, q))
        total += runs[-1]
    v, a = tcp.max_speed, tcp.max_acceleration
    top = column_top(layout)
    out = {}
    for cell in cells:
        visits = [(c.close_op, c.arm) for c in cand.carries if c.from_cell == cell]
        visits += [(c.open_op, c.arm) for c in cand.carries if c.to_cell == cell]
        if not visits:
            continue
        inside = 0.0
        for op_index, arm in visits:
            q_grip = cand.ops[op_index].q_end
            depth = top - float(tcp_position(arm, q_grip)[2])
            grip = next(d for i, _, d in rests if i == op_index)
            inside += grip + 2 * _from_rest(depth, v, a)
        first_op, first_arm = min(visits)
        _, last_arm = max(visits)
        start = tcp_position(first_arm, cand.q_start)
        end = tcp_position(last_arm, cand.ops[-1].q_end)
        head = _from_rest(_column_distance(layout, cell, start), v, a)
        earlier = [(i, t, d) for i, t, d in rests if i < first_op]
        if earlier and cand.carries[0].from_cell != cell:  # it picks elsewhere first
            i, t, d = earlier[0]
            grasp = tcp_position(first_arm, cand.ops[i].q_end)
            head = max(head, t + d + _from_rest(_column_distance(layout, cell, grasp), v, a))
        tail = _from_rest(_column_distance(layout, cell, end), v, a)
        out[cell] = CellBound(head, inside, tail)
    if len(cand.arms) == 1 and len(runs) >= 2:  # home -> first grip ... last grip -> home
        return OptionBound(total, out, one_arm=True, head=runs[0], tail=runs[-1])
    return OptionBound(total, out)


def rest_run_bound(arm: Arm, q0: np.ndarray, q1: np.ndarray, tcp_position) -> float:
    """Least time for ``arm`` from rest at ``q0`` to rest at ``q1`` on any path: each joint's
    bang-bang time, and the TCP's over the straight line at ABB's Cartesian limits."""
    tcp = tcp_limits()
    lim = arm_motion_limits(arm)
    joints = segment_lower_bound(q0[lim.indices], q1[lim.indices], lim.velocity, lim.acceleration)
    d = float(np.linalg.norm(tcp_position(arm, q1) - tcp_position(arm, q0)))
    line = rest_to_rest_time(
        np.array([d]), np.array([tcp.max_speed]), np.array([tcp.max_acceleration])
    )
    return max(joints, float(line[0]))


def grip_configurations(cand: Candidate) -> tuple[np.ndarray, np.ndarray] | None:
    """Where a one-arm candidate's gripper first closes and last opens (None otherwise)."""
    grips = [op for op in cand.ops if op.kind is OpKind.GRIP]
    if len(cand.arms) != 1 or not grips:
        return None
    return grips[0].q_end, grips[-1].q_end


def with_entries(
    options: Sequence[Sequence[tuple[Option, Candidate]]], tcp_position
) -> list[list[Option]]:
    """The options (each with its candidate) with each one-arm option's ``bound.from_steps``
    set: the least bound from any other step's last gripper opening on the same arm to its
    first gripper event (the lower bound then holds for linked steps,
    schedule.makespan_lower_bound)."""
    ends = []  # (step, arm, configuration of the last opening)
    for opts in options:
        for option, cand in opts:
            g = grip_configurations(cand)
            if g is not None:
                ends.append((option.step, cand.arms[0], g[1]))
    known: dict[tuple, float] = {}

    def run_bound(arm: Arm, q0: np.ndarray, q1: np.ndarray) -> float:
        key = (arm, q0.tobytes(), q1.tobytes())
        if key not in known:
            known[key] = rest_run_bound(arm, q0, q1, tcp_position)
        return known[key]

    out = []
    for opts in options:
        mine = []
        for option, cand in opts:
            b, g = option.bound, grip_configurations(cand)
            if b is None or not b.one_arm or g is None:
                mine.append(option)
                continue
            arm = cand.arms[0]
            from_steps: dict[int, float] = {}
            for step, a, q_open in ends:
                if a is arm and step != option.step:
                    t = run_bound(arm, q_open, g[0])
                    from_steps[step] = min(from_steps.get(step, math.inf), t)
            mine.append(replace(option, bound=replace(b, from_steps=from_steps)))
        out.append(mine)
    return out


def bound_stand_ins(
    group: SlotGroup, step: MotionStep, layout: Workcell, tcp_position
) -> list[tuple[Option, Candidate]]:
    """For the lower bound only: a slot group never planned gives its best valid candidate,
    so each candidate that may be that one (:meth:`SlotGroup.may_be_best`) stands in with
    its own physical bounds (:func:`option_bound`)."""
    cells = sorted(cells_touched(step.motion))
    out = []
    for cand in group.may_be_best():
        bound = option_bound(cand, layout, tcp_position, cells)
        windows = {c: (0.0, 0.0) for c in cells}  # the cells it touches (the bound's keys)
        key = f"{group.option.key}: {cand.name}"
        option = Option(step.index, key, cand.arms, cand.lower_bound, windows, cand.slot, bound)
        out.append((option, cand))
    return out


def sample_result(res: CandidateResult, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """A planned candidate's 14 arm positions at ``rate_hz`` over its duration (both arms;
    the one a segment does not move keeps its position)."""
    total = sum(s.duration for s in res.segments)
    n = int(np.floor(total * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    if t[-1] < total - 1e-9:
        t = np.append(t, total)
    first = next(s for s in res.segments if s.q_start is not None)
    q = np.tile(first.q_start, (len(t), 1))
    t0 = 0.0
    last = first.q_start.copy()
    for seg in res.segments:
        sel = (t >= t0 - 1e-12) & (t <= t0 + seg.duration + 1e-12)
        if seg.kind is OpKind.GRIP:
            q[sel] = last
        else:
            q[sel] = seg.positions(t[sel] - t0)
            last = seg.q_end.copy()
        q[t > t0 + seg.duration + 1e-12] = last
        t0 += seg.duration
    return t, q


def linked_option(
    step: MotionStep,
    prev: PlannedOption,
    nxt: PlannedOption,
    link,
    layout: Workcell,
    tcp_position,
    arm_indices: Mapping[Arm, np.ndarray],
    holds_of,
) -> PlannedOption:
    """``nxt`` continuing ``prev`` on the same arm through ``link`` (continuous/links.py), as an
    option of the schedule: it starts where ``prev``'s gripper opened, ``lead`` s before
    ``prev``'s end (or later, the arm waiting there).  Where the link leaves ``prev``'s cell
    columns later than ``prev``'s own way home did, ``extends`` says when (the schedule then
    holds ``prev``'s window open); ``exits``, when it leaves each of them (a wait moves it).
    ``holds_of(result)``: the grasps of ``nxt``'s candidate in a result (option_from)."""
    arm = prev.candidate.arms[0]
    _, lead = without_way_home(prev.candidate, prev.result)
    opened = prev.option.duration - lead  # prev time of its last gripper opening
    ts = np.append(np.arange(0.0, link.duration, 1.0 / TRACK_RATE_HZ), link.duration)
    qs = link.positions(ts)
    top = column_top(layout)
    out_at = 0.0  # link time from which the TCP is outside prev's columns
    extends: dict[str, float] = {}  # prev's cells the link leaves later than prev's way home
    exits: dict[str, float] = {}  # every cell of prev's the link starts in: when it leaves
    tcp = [tcp_position(arm, q) for q in qs]
    for cell, (_, leave) in prev.option.windows.items():
        inside = [in_column(layout, cell, p, top) for p in tcp]
        k = next((i for i, flag in enumerate(inside) if not flag), len(inside))
        if k == 0:
            continue  # the link starts outside this column
        # the first visit (from the start while the TCP stays in the column) is prev's
        last_inside = ts[k - 1] + 1.0 / TRACK_RATE_HZ
        exits[cell] = opened + last_inside
        if opened + last_inside > leave + 1e-9:
            extends[cell] = opened + last_inside
        out_at = max(out_at, last_inside)
    res = linked_result(nxt.candidate, nxt.result, link)
    planned = option_from(
        step, nxt.candidate, res, layout, tcp_position, arm_indices, holds_of(res), out_at
    )
    option = replace(
        planned.option,
        key=f"{nxt.option.key} after {option_id(prev.option)}",
        after=base_id(prev.option),
        lead=lead,
        base=option_id(nxt.option),
        bound=None,
        extends=extends,
        exits=exits,
    )
    return replace(planned, option=option)
