"""Arm-arm clearance over time: two options running at the same time on different arms
(docs/motion.md, "Two-arm schedule").

Each option is planned with the other arm at home, so a collision between the arms can only
happen while two options overlap in time.  For such a pair, started ``offset`` seconds
apart, the two arms (and the blocks their grippers hold at that moment) are checked at
every 10 ms of the overlap, and between samples wherever the distances at the two ends do
not prove the interval clear: the distance between two bodies changes at most as fast as
their points move apart, bounded by ``MAX_RELATIVE_SPEED``, so an interval of length ``h``
with end distances ``d0``, ``d1`` is clear when ``(d0 + d1) / 2 - MAX_RELATIVE_SPEED * h / 2``
exceeds the clearance; otherwise it is halved, down to 0.5 ms (then its middle sample must
keep the clearance).  Only pairs of bodies of different arms count (the environment is the
planner's, the same for any schedule: foon_drake.motion.schedule.options).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from foon_drake.motion.candidates.situation import SceneCache
from foon_drake.motion.schedule.options import PlannedOption
from foon_drake.motion.stage_clock import timed
from foon_drake.workcell.model import ARMS, Arm

# A bound on how fast the closest points of the two arms approach each other (m/s): each
# arm's TCP and carried blocks keep ABB's 1.5 m/s; 2 m/s per arm leaves room for points
# off the TCP (gripper corners, block corners).
MAX_RELATIVE_SPEED = 4.0
SAMPLE_STEP = 0.01  # s
MIN_STEP = 0.0005  # s
DISTANCE_CAP = 0.06  # m; farther pairs are not reported by the query
OFFSET_STEP = 0.02  # s, resolution of the delays the schedule adds

_SIDE = re.compile(r"^(?:yumi_link_\d_([rl])|gripper_([rl])_\w+|held_([rl])_\w+)$")


def body_arm(name: str) -> Arm | None:
    """The arm a body belongs to (its links, gripper and held blocks), None for the rest."""
    m = _SIDE.match(name)
    if m is None:
        return None
    return Arm(next(g for g in m.groups() if g))


@dataclass(frozen=True)
class ArmArmConflict:
    time: float  # in the first option's time
    distance: float
    bodies: tuple[str, str]


class ArmArmChecker:
    """Distances between the two arms, on planning scenes with the held blocks welded."""

    def __init__(self, cache: SceneCache, q_home: np.ndarray, clearance: float):
        self.cache = cache
        self.q_home = np.asarray(q_home, float)
        self.clearance = clearance
        base = cache.get([])
        self.indices = {arm: base.scene.arm_position_indices(arm) for arm in ARMS}
        self.queries = 0

    def distance(
        self, q: dict[Arm, np.ndarray], held: dict[Arm, tuple[str, ...]]
    ) -> tuple[float, tuple[str, str]]:
        """The smallest distance between a body of one arm and a body of the other."""
        world = self.cache.get([], {arm.value: parts for arm, parts in held.items() if parts})
        full = self.q_home.copy()
        for arm, qa in q.items():
            full[self.indices[arm]] = qa
        self.queries += 1
        best, pair = DISTANCE_CAP, ("", "")
        for d, a, b in world.distances(full, DISTANCE_CAP):
            side_a, side_b = body_arm(a), body_arm(b)
            if side_a is not None and side_b is not None and side_a is not side_b and d < best:
                best, pair = d, (a, b)
        return best, pair

    def _state(self, first: PlannedOption, second: PlannedOption, offset: float, tau: float):
        """Both arms at ``tau`` of ``first`` (``second`` started ``offset`` later)."""
        q, held = {}, {}
        for option, t in ((first, tau), (second, tau - offset)):
            for arm, track in option.tracks.items():
                q[arm] = track.at(t)
                held[arm] = track.parts_at(t)
        return q, held

    @timed("schedule")
    def conflict(
        self, first: PlannedOption, second: PlannedOption, offset: float
    ) -> ArmArmConflict | None:
        """The first moment the two options, ``second`` started ``offset`` s after
        ``first``, bring the arms closer than the clearance (None: clear)."""
        t0 = max(0.0, offset)
        t1 = min(first.option.duration, offset + second.option.duration)
        if t1 <= t0:
            return None
        ts = np.append(np.arange(t0, t1, SAMPLE_STEP), t1)

        def at(tau: float):
            return self.distance(*self._state(first, second, offset, tau))

        prev_t, (prev_d, prev_pair) = ts[0], at(ts[0])
        if prev_d <= self.clearance:
            return ArmArmConflict(float(prev_t), prev_d, prev_pair)
        for t in ts[1:]:
            d, pair = at(t)
            if d <= self.clearance:
                return ArmArmConflict(float(t), d, pair)
            found = self._between(at, prev_t, prev_d, t, d)
            if found is not None:
                return found
            prev_t, prev_d = t, d
        return None

    def _between(self, at, ta: float, da: float, tb: float, db: float) -> ArmArmConflict | None:
        if (da + db) / 2 - MAX_RELATIVE_SPEED * (tb - ta) / 2 > self.clearance:
            return None
        tm = (ta + tb) / 2
        dm, pair = at(tm)
        if dm <= self.clearance:
            return ArmArmConflict(float(tm), dm, pair)
        if tb - ta <= MIN_STEP:
            return None
        return self._between(at, ta, da, tm, dm) or self._between(at, tm, dm, tb, db)

    @timed("schedule")
    def least_offset(self, first: PlannedOption, second: PlannedOption, offset: float) -> float:
        """The smallest offset >= ``offset`` (in OFFSET_STEP steps) at which ``second`` can
        start after ``first`` without an arm-arm conflict (at the latest when ``first``
        ends)."""
        end = first.option.duration
        while offset < end:
            if self.conflict(first, second, offset) is None:
                return offset
            offset = round(offset + OFFSET_STEP, 6)
        return end
