"""Steps 4-5 of segmentation (docs/recordings.md, "Segmentation"): changes of rest grouped
into manipulations, replayed on the part instances in order, each checked against the stack
it lands on and scored."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from foon_drake.errors import InputError
from foon_drake.foon.demo import Step
from foon_drake.foon.model import STOCK, Action
from foon_drake.perceive.evidence import (
    Geometry,
    InferredStep,
    Place,
    Rest,
    Thresholds,
    Transit,
)
from foon_drake.perceive.tracks import part_type

# -- steps 4-5: manipulations and replay -----------------------------------------------------


def manipulations(transits: list[Transit], th: Thresholds) -> list[list[Transit]]:
    """The transits grouped into manipulations, in the order they are replayed: the order
    the parts left - a hand lingering over a part it set down (or a dropout) delays when the
    arrival is seen, by seconds, but the next step's part leaves after this one's left
    whatever the hands do (docs/recordings.md, "Segmentation", step 5)."""
    groups = split_reversed(group_transits(transits))
    groups.sort(key=lambda g: (min(tr.t_leave for tr in g), max(tr.t_arrive for tr in g)))
    _together_by_arrival(groups, th)
    return groups


def group_transits(transits: list[Transit]) -> list[list[Transit]]:
    """Transits overlapping in time between the same two cells: one manipulation."""
    groups: list[list[Transit]] = []
    for tr in sorted(transits, key=lambda x: (x.t_leave, x.part)):
        for g in groups:
            g0 = g[0]
            if (
                not g0.source.place.in_stock
                and g0.source.place == tr.source.place
                and g0.target.place == tr.target.place
                and tr.t_leave < max(x.t_arrive for x in g)
                and tr.t_arrive > min(x.t_leave for x in g)
            ):
                g.append(tr)
                break
        else:
            groups.append([tr])
    return groups


def _together_by_arrival(groups: list[list[Transit]], th: Thresholds) -> None:
    """Manipulations leaving one cell together (within ``ride_sync``: a stack and a part on
    it that the tracker sees go elsewhere) in the order they arrived, so the stack's move
    comes first and the replay can infer what rode along on it."""
    for i in range(len(groups) - 1):
        a, b = groups[i], groups[i + 1]
        if (
            a[0].source.place == b[0].source.place
            and abs(min(t.t_leave for t in a) - min(t.t_leave for t in b)) <= th.ride_sync
            and max(t.t_arrive for t in b) < max(t.t_arrive for t in a)
        ):
            groups[i], groups[i + 1] = b, a


def split_reversed(groups: list[list[Transit]]) -> list[list[Transit]]:
    """A multi-part group whose parts land in the reverse height order was two manipulations."""
    out = []
    for g in groups:
        src, dst = g[0].source.place, g[0].target.place
        if len(g) > 1 and src != dst:
            by_src = sorted(g, key=lambda tr: tr.source.xyz[2])
            by_dst = sorted(g, key=lambda tr: tr.target.xyz[2])
            if [tr.part for tr in by_src] != [tr.part for tr in by_dst]:
                out += [[tr] for tr in g]
                continue
        out.append(g)
    return out


def _score(value: float, safe: float, limit: float) -> float:
    """1 up to ``safe``, falling linearly to 0 at ``limit``."""
    if value <= safe:
        return 1.0
    return max(0.0, 1.0 - (value - safe) / max(limit - safe, 1e-9))


class Replay:
    """The scene at instance level while the manipulations are replayed."""

    def __init__(self, geo: Geometry, th: Thresholds, source: str):
        self.geo, self.th, self.source = geo, th, source
        self.grid: dict[str, list[str]] = {}
        self.where: dict[str, Place] = {}
        self.last: dict[str, Rest] = {}  # each part's latest rest
        self.notes: list[str] = []

    def fail(self, message: str) -> InputError:
        return InputError(message, self.source)

    def snapshot(self) -> dict[str, tuple[str, ...]]:
        return {c: tuple(s) for c, s in sorted(self.grid.items()) if s}

    def expected_z(self, stack: Sequence[str], part: str) -> float:
        return (
            self.geo.bench_top + sum(self.geo.height(p) for p in stack) + self.geo.height(part) / 2
        )

    def check_height(self, tr: Transit, below: Sequence[str]) -> float:
        """The height error of ``tr``'s arrival on ``below`` (as a fraction of its height)."""
        z = tr.target.xyz[2]
        want = self.expected_z(below, tr.part)
        h = self.geo.height(tr.part)
        err = (z - want) / h
        cell = tr.target.place.label
        at = f"t={tr.t_arrive:.3f}"
        if err > self.th.level_tolerance:
            raise self.fail(
                f"{tr.part} released in mid-air above {cell} at {at}: still at z={z:.3f} m, "
                f"{1000 * (z - want):.0f} mm above the top of the {len(below)} part(s) there"
            )
        if err < -self.th.level_tolerance:
            raise self.fail(
                f"{tr.part} at {cell} at {at} is {1000 * (want - z):.0f} mm lower than the top "
                f"of the {len(below)} part(s) there (z={z:.3f} m, expected {want:.3f} m)"
            )
        return abs(err)

    def start(self, part: str, rest: Rest) -> None:
        if not rest.place.in_stock:
            raise self.fail(
                f"{part} is first seen at {rest.place.label} at t={rest.t_start:.3f}: a "
                "recording starts with every part in the stock"
            )
        self.check_level_one(part, rest)
        self.where[part] = rest.place
        self.last[part] = rest

    def check_level_one(self, part: str, rest: Rest) -> None:
        z, want = rest.xyz[2], self.expected_z((), part)
        if abs(z - want) > self.th.level_tolerance * self.geo.height(part):
            raise self.fail(
                f"{part} at {rest.place.label} at t={rest.t_start:.3f} is not standing on the "
                f"bench (z={z:.3f} m, expected {want:.3f} m)"
            )

    def apply(
        self, group: list[Transit], pending: Sequence[list[Transit]] = ()
    ) -> InferredStep | None:
        """Replay one manipulation; ``pending`` are the later ones (see :meth:`_ride_along`)."""
        src, dst = group[0].source.place, group[0].target.place
        before = self.snapshot()
        heights: list[float] = []
        for tr in group:
            if self.where.get(tr.part) != tr.source.place:
                raise self.fail(
                    f"{tr.part} left {tr.source.place.label} at t={tr.t_leave:.3f} but it was "
                    f"at {self.where[tr.part].label}"
                )
        if src.in_stock and dst.in_stock:
            (tr,) = group
            self.check_level_one(tr.part, tr.target)
            self.where[tr.part] = dst
            self.notes.append(
                f"{tr.part} moved within the stock ({src.label} -> {dst.label}) at "
                f"t={tr.t_leave:.2f}-{tr.t_arrive:.2f} (not a step)"
            )
            return None
        if dst.in_stock:
            tr = group[0]
            raise self.fail(
                f"{tr.part} put back into the stock ({dst.label}) at t={tr.t_arrive:.3f}: a "
                "demonstration cannot take parts off the grid"
            )
        if src.in_stock:
            (tr,) = group
            under = self.grid.get(dst.cell, [])
            heights.append(self.check_height(tr, under))
            self.grid.setdefault(dst.cell, []).append(tr.part)
            self.where[tr.part] = dst
            step = Step(Action.PICK_PLACE, part=part_type(tr.part), source=STOCK, target=dst.cell)
            parts: tuple[str, ...] = (tr.part,)
        elif src == dst:
            self._switched_under(group, pending)
            step, parts = self._switch(group, heights)
        else:
            self._ride_along(group, pending)
            self._carried_under(group, pending)
            step, parts = self._move(group, heights)
        for tr in group:
            if tr.part not in self.last or not tr.target.under:
                self.last[tr.part] = tr.target
        return self._inferred(step, parts, group, heights, before)

    def _add_unseen(self, group, pending, part: str, unseen: Rest) -> None:
        """Add ``part``'s transit to an unseen rest; a later transit of it from its last rest
        (seen again after being uncovered) now starts there, or is dropped when it ends at
        the same place and level (that is the rest it had there)."""
        source = self.last[part]
        group.append(Transit(part, source, unseen))
        h = self.geo.height(part)
        for g in pending:
            if len(g) == 1 and g[0].part == part and g[0].source is source:
                later = g[0].target
                same = later.place == unseen.place and abs(later.xyz[2] - unseen.xyz[2]) < (
                    self.th.level_tolerance * h
                )
                g[:] = [] if same else [Transit(part, unseen, later)]
                if same:
                    self.last[part] = later
                break

    def _switched_under(self, group: list[Transit], pending: Sequence[list[Transit]]) -> None:
        """A switch whose upper part was not seen set down: the part under it rose one level
        in its cell after the upper one was lifted, and the upper one - not seen since - is
        under it now (hidden by it, as a top-view camera sees a switch)."""
        if len(group) != 1:
            return
        (tr,) = group
        cell = tr.source.place.cell
        stack = self.grid.get(cell, [])
        if len(stack) < 2 or stack[-2] != tr.part:
            return
        upper = stack[-1]
        rest = self.last.get(upper)
        if rest is None or rest.place != tr.source.place or rest.t_end > tr.t_leave + 1e-6:
            return
        h_up, h_low = self.geo.height(upper), self.geo.height(tr.part)
        rise = tr.target.xyz[2] - tr.source.xyz[2]
        if abs(rise - h_up) > self.th.level_tolerance * h_up:
            return
        z = tr.source.xyz[2] - h_low / 2 + h_up / 2
        xy = tr.target.xyz[:2]
        unseen = Rest(
            upper,
            tr.t_arrive,
            tr.t_arrive,
            (float(xy[0]), float(xy[1]), float(z)),
            0,
            tr.source.place,
            tr.target.offset,
            under=True,
        )
        self._add_unseen(group, pending, upper, unseen)
        self.notes.append(
            f"{upper} was set down under {tr.part} at {cell} (switch, t={rest.t_end:.2f}), "
            "hidden under it (inferred)"
        )

    def _carried_under(self, group: list[Transit], pending: Sequence[list[Transit]]) -> None:
        """Parts under a moved stack that were hidden under it before it left and not seen
        at the source after it left went with it, hidden under it at both ends (a top-view
        camera never sees the bottom of a stack): the moved parts landing that much higher
        than the target stack says how many. Their transits are added; a later one of theirs
        from the source (seen again after being uncovered) now starts at the target."""
        src, dst = group[0].source.place, group[0].target.place
        stack = self.grid.get(src.cell, [])
        moving = {tr.part for tr in group}
        if not stack or not moving <= set(stack):
            return
        ordered = self._stack_order(group, stack)
        bottom = ordered[0]
        below = stack[: stack.index(bottom.part)]
        if not below:
            return
        under_dst = self.grid.get(dst.cell, [])
        rise = bottom.target.xyz[2] - self.expected_z(under_dst, bottom.part)
        leave = min(tr.t_leave for tr in group)
        carried: list[str] = []
        for part in reversed(below):  # from the one just under the moved parts down
            if rise < (1 - self.th.level_tolerance) * self.geo.height(part):
                break
            rest = self.last.get(part)
            if rest is None or rest.place != src or rest.t_end > leave + 1e-6:
                break  # seen at the source after the stack left: it stayed
            carried.append(part)
            rise -= self.geo.height(part)
        if not carried:
            return
        z = self.geo.bench_top + sum(self.geo.height(p) for p in under_dst)
        arrive = max(tr.t_arrive for tr in group)
        for part in reversed(carried):  # bottom first
            rel = np.subtract(self.last[part].xyz, bottom.source.xyz)[:2]
            xy = np.add(bottom.target.xyz[:2], rel)
            h = self.geo.height(part)
            unseen = Rest(
                part,
                arrive,
                arrive,
                (float(xy[0]), float(xy[1]), z + h / 2),
                0,
                dst,
                bottom.target.offset,
                under=True,
            )
            z += h
            self._add_unseen(group, pending, part, unseen)
            self.notes.append(
                f"{part} went along under {bottom.part} ({src.label} -> {dst.label}, "
                f"t={leave:.2f}), hidden under it at both ends (inferred)"
            )

    def _ride_along(self, group: list[Transit], pending: Sequence[list[Transit]]) -> None:
        """Parts standing on a moved stack that left with it but were next seen elsewhere rode
        along unseen (their rest at the target hidden by occlusion and dropouts): split their
        transit at the target and carry the rest of it over to a later manipulation."""
        src, dst = group[0].source.place, group[0].target.place
        stack = self.grid.get(src.cell, [])
        moving = {tr.part for tr in group}
        lowest = min((stack.index(p) for p in moving if p in stack), default=len(stack))
        leave = min(tr.t_leave for tr in group)
        arrive = max(tr.t_arrive for tr in group)
        bottom = min(group, key=lambda tr: stack.index(tr.part) if tr.part in stack else 0)
        for part in stack[lowest + 1 :]:
            if part in moving:
                continue
            later = next(
                (
                    g
                    for g in pending
                    if len(g) == 1
                    and g[0].part == part
                    and g[0].source.place == src
                    and abs(g[0].t_leave - leave) <= self.th.ride_sync
                ),
                None,
            )
            if later is None:
                return  # it stayed: _move reports it
            tr = later[0]
            rel = np.subtract(tr.source.xyz, bottom.source.xyz)
            unseen = Rest(
                part,
                arrive,
                arrive,
                tuple(float(v) for v in np.add(bottom.target.xyz, rel)),  # type: ignore[arg-type]
                0,
                dst,
                bottom.target.offset,
            )
            group.append(Transit(part, tr.source, unseen))
            later[:] = [Transit(part, unseen, tr.target)]
            moving.add(part)
            self.notes.append(
                f"{part} rode along on the stack moved {src.label} -> {dst.label} at "
                f"t={leave:.2f} (not seen at {dst.label}; inferred)"
            )

    def _stack_order(self, group: list[Transit], stack: list[str]) -> list[Transit]:
        index = {p: i for i, p in enumerate(stack)}
        return sorted(group, key=lambda tr: index[tr.part])

    def _move(self, group: list[Transit], heights: list[float]) -> tuple[Step, tuple[str, ...]]:
        src, dst = group[0].source.place.cell, group[0].target.place.cell
        stack = self.grid.get(src, [])
        ordered = self._stack_order(group, stack)
        moved = [tr.part for tr in ordered]
        k = len(moved)
        if stack[-k:] != moved:
            tr = ordered[0]
            above = stack[stack.index(tr.part) + 1 :]
            left = [p for p in above if p not in moved]
            raise self.fail(
                f"{tr.part} left {src} at t={tr.t_leave:.3f} from under {', '.join(left)}, "
                "which stayed: only the top part or the whole stack can be moved"
            )
        if 1 < k < len(stack):
            raise self.fail(
                f"{', '.join(moved)} left {src} together at t={ordered[0].t_leave:.3f}: the "
                f"top {k} of {len(stack)} parts; a step moves the top part or the whole stack"
            )
        under = list(self.grid.get(dst, []))
        for tr in ordered:
            heights.append(self.check_height(tr, under))
            under.append(tr.part)
        self.grid[dst] = under
        rest = stack[: len(stack) - k]
        if rest:
            self.grid[src] = rest
        else:
            self.grid.pop(src, None)
        for p in moved:
            self.where[p] = Place(cell=dst)
        action = Action.MOVE if k == len(stack) else Action.MOVE_TOP
        return Step(action, source=src, target=dst), tuple(moved)

    def _switch(self, group: list[Transit], heights: list[float]) -> tuple[Step, tuple[str, ...]]:
        cell = group[0].source.place.cell
        stack = self.grid.get(cell, [])
        t0 = min(tr.t_leave for tr in group)
        names = ", ".join(sorted({tr.part for tr in group}))
        if len(group) == 1:
            tr = group[0]
            raise self.fail(
                f"{tr.part} changed height at {cell} at t={tr.t_leave:.3f}-{tr.t_arrive:.3f} "
                "without another part moving: not a manipulation of the demonstrations"
            )
        ordered = self._stack_order(group, stack)
        if len(group) != 2 or [tr.part for tr in ordered] != stack[-2:]:
            raise self.fail(
                f"{names} left and came back to {cell} at t={t0:.3f}: only the top two parts "
                "of a stack can be switched"
            )
        lower, upper = ordered
        rest = stack[:-2]
        heights.append(self.check_height(upper, rest))
        heights.append(self.check_height(lower, [*rest, upper.part]))
        self.grid[cell] = [*rest, upper.part, lower.part]
        return Step(Action.SWITCH, source=cell, target=cell), (lower.part, upper.part)

    def _inferred(self, step, parts, group, heights, before) -> InferredStep:
        th = self.th
        doubts: list[str] = []
        scores = [1.0]
        for tr in group:
            place = _score(tr.target.offset, th.place_safe, th.place_tolerance)
            if place < 1:
                doubts.append(
                    f"{tr.part} {1000 * tr.target.offset:.0f} mm off {tr.target.place.label}"
                )
            # a part hidden under a moved one is judged by that one (its rests are not seen)
            target = (
                1.0
                if tr.target.under
                else _score(-tr.target.duration, -th.rest_safe_duration, -th.min_rest_duration)
            )
            source = (
                1.0
                if tr.target.under
                else _score(-tr.source.duration, -th.rest_safe_duration, -th.min_rest_duration)
            )
            evidence = target * source
            if evidence < 1:
                doubts.append(f"{tr.part} seen at rest only briefly")
            scores += [place, evidence]
        for err in heights:
            level = _score(err, th.level_safe, th.level_tolerance)
            if level < 1:
                doubts.append(f"height {100 * err:.0f} % of a part off its level")
            scores.append(level)
        seen = [tr for tr in group if not tr.target.under] or group
        span = (min(tr.t_leave for tr in seen), max(tr.t_arrive for tr in group))
        return InferredStep(
            step,
            tuple(parts),
            tuple(group),
            span,
            round(min(scores), 2),
            tuple(doubts),
            before,
            self.snapshot(),
        )
