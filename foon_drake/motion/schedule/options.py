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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from foon_drake.foon.order import cells_touched
from foon_drake.motion.candidates.candidate import Candidate
from foon_drake.motion.candidates.ops import OpKind
from foon_drake.motion.candidates.situation import WorldState
from foon_drake.motion.candidates.steps import MotionStep
from foon_drake.motion.choice.evaluate import CandidateResult
from foon_drake.motion.continuous.links import linked_result, without_way_home
from foon_drake.motion.schedule.model import Option, base_id, option_id
from foon_drake.workcell.blocks import PlacedBlock, block_pose_in_cell, cell_block_name
from foon_drake.workcell.layout import Workcell, column_top, in_column
from foon_drake.workcell.model import Arm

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
    key = option_key(cand.arms, cand.slot)
    option = Option(step.index, key, cand.arms, res.duration, windows, cand.slot, None)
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
