"""The simulated human of the recorder (docs/recordings.md, "The recorder"): where every part
and hand is over time while a person does a demonstration - reaching, grasping, carrying on
smooth arcs, releasing, hovering and lingering, switches with two hands, nudges and no-op
lifts. :mod:`foon_drake.perceive.recorder` turns this into what a tracker records."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from foon_drake.foon.demo import Demonstration
from foon_drake.foon.model import Action
from foon_drake.perceive.hand_paths import Timeline, carry_arc
from foon_drake.workcell.layout import Workcell

if TYPE_CHECKING:
    from foon_drake.perceive.recorder import Noise, Person

HAND_ABOVE = 0.04  # the tracked hand point is this far above the centre of the grasped part
OCCLUSION_RADIUS = 0.06
HAND_HOME = {"left": (0.74, -0.22, 0.18), "right": (0.74, 0.22, 0.18)}  # z above the bench
MAX_NUDGED_OFFSET = 0.025  # a nudge never pushes a stack farther than this off its centre
TYPICAL_CARRY = 1.3  # s: today's human carries a part across the bench in about this long
REST_SEEN = 0.35  # s a part set down stays untouched with no hand over it before the next
HOVER_HEIGHT = (0.04, 0.075)  # a hovering or lingering hand: this far above the part's centre


# -- the human -------------------------------------------------------------------------------


class Human:
    def __init__(
        self,
        demo: Demonstration,
        layout: Workcell,
        noise: Noise,
        rng,
        person: Person,
        wide_rng: np.random.Generator,
    ):
        self.layout, self.noise, self.rng = layout, noise, rng
        self.person = person
        # draws of the wider model come from their own generator, so that with those
        # settings off a seed gives exactly the tracks it always gave
        self.wide = wide_rng
        self.demo = demo
        self.tl = Timeline()
        self.clock = float(rng.uniform(1.0, 2.0))
        self.bench = layout.bench_top
        self.stock: dict[str, list[str]] = {}  # part type -> instances still in the stock
        self.grid: dict[str, list[str]] = {}
        self.slot_of: dict[str, int] = {}
        self.noops: list[tuple[str, float]] = []
        self.nudges: list[tuple[str, float]] = []
        self.released: list[float] = []  # when each step's last part was let go
        # when another hand may come to a part again: a part set down is seen at rest (for
        # REST_SEEN) before anyone touches it or what stands on it (docs/recordings.md)
        self.free: dict[str, float] = {}
        count: dict[str, int] = {}
        for slot in layout.stock:
            count[slot.part] = count.get(slot.part, 0) + 1
            name = f"{slot.part}-{count[slot.part]}"
            off = self._disc(0.002)
            z = self.bench + self.height(name) / 2
            yaw = slot.yaw + math.radians(rng.uniform(-5, 5))
            self.tl.place(name, 0.0, (slot.xy[0] + off[0], slot.xy[1] + off[1], z), yaw)
            self.stock.setdefault(slot.part, []).append(name)
            self.slot_of[name] = slot.index
        for hand, (x, y, dz) in HAND_HOME.items():
            self.tl.place(f"hand_{hand}", 0.0, (x, y, self.bench + dz))

    def height(self, name: str) -> float:
        return self.layout.part_type(name.split("-")[0]).size[2]

    def _disc(self, radius: float) -> np.ndarray:
        r = radius * math.sqrt(self.rng.uniform())
        a = self.rng.uniform(0, 2 * math.pi)
        return np.array([r * math.cos(a), r * math.sin(a)])

    def u(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def d(self, lo: float, hi: float) -> float:
        """A duration drawn from ``lo..hi`` s for today's human, scaled by the person's tempo."""
        return self.u(lo, hi) * self.person.tempo

    def reach_time(self, a, b) -> float:
        """Human reaching: about 1 m/s average over long distances, never hurried."""
        return self.d(0.4, 0.7) + float(np.linalg.norm(np.asarray(b) - a)) * self.d(1.2, 1.8)

    def hand_for(self, xy) -> str:
        """The human faces the robot (-x): their right hand works at +y."""
        y = xy[1]
        if abs(y) < 0.04:
            return "right" if self.rng.uniform() < 0.5 else "left"
        return "right" if y > 0 else "left"

    def stack_top_z(self, stack: list[str]) -> float:
        return self.bench + sum(self.height(p) for p in stack)

    def target_xy(self, cell: str, under: list[str]) -> np.ndarray:
        if under:
            return self.tl.pos[under[-1]][:2] + self._disc(self.noise.stack_offset)
        c = np.array(self.layout.cell(cell).xy)
        return c + self._disc(self.noise.placement_offset)

    # -- the wider model: the hand's side, hovering and lingering ---------------------------

    def grip_direction(self) -> np.ndarray:
        """From the grasped part's centre to the tracked hand point: straight up, or (a person
        who approaches from any side) any direction from horizontal to vertical."""
        if not self.person.side_approach:
            return np.array([0.0, 0.0, 1.0])
        azimuth = self.wide.uniform(0, 2 * math.pi)
        elevation = self.wide.uniform(0, math.pi / 2)
        c = math.cos(elevation)
        return np.array([c * math.cos(azimuth), c * math.sin(azimuth), math.sin(elevation)])

    def wide_duration(self, span: tuple[float, float]) -> float:
        lo, hi = span
        return float(self.wide.uniform(lo, hi)) if hi > 0 else 0.0

    def over(self, part: str) -> np.ndarray:
        """A point a hovering or lingering hand holds above ``part``."""
        off = self.wide.uniform(-0.01, 0.01, size=2)
        return self.tl.pos[part] + np.array([off[0], off[1], self.wide.uniform(*HOVER_HEIGHT)])

    def approach(
        self, h: str, start: float, grasp_at, direction, top_part: str, warp: float | None = None
    ) -> float:
        """The hand goes from where it is to ``grasp_at`` (hovering over ``top_part`` first,
        or coming in from the side); returns when it is there. ``warp`` varies the speed of
        a plain reach (drawn when None)."""
        tl = self.tl
        hover = self.wide_duration(self.noise.hover)
        if not hover and not self.person.side_approach:
            reach = self.reach_time(tl.pos[h], grasp_at)
            warp = self.u(-0.3, 0.3) if warp is None else warp
            tl.go(h, start, start + reach, carry_arc(tl.pos[h], grasp_at, 0.04, warp))
            return start + reach
        t = start
        if hover:
            above = self.over(top_part)
            reach = self.reach_time(tl.pos[h], above)
            tl.go(h, t, t + reach, carry_arc(tl.pos[h], above, 0.04, 0.0))
            t += reach + hover
            tl.wait(h, t)
        pre = grasp_at + 0.05 * np.asarray(direction)
        reach = self.reach_time(tl.pos[h], pre)
        tl.go(h, t, t + reach, carry_arc(tl.pos[h], pre, 0.02, 0.0))
        t += reach
        inward = float(self.wide.uniform(0.15, 0.3)) * self.person.tempo
        tl.go(h, t, t + inward, carry_arc(pre, grasp_at, 0.0, 0.0))
        return t + inward

    def leave(self, h: str, hand: str, done: float, direction, top_part: str) -> None:
        """The hand backs off the released part (along its approach), lingers over it and goes
        home; the part is free for the next hand once this one has left and it was seen."""
        tl = self.tl
        t = done
        if self.person.side_approach:
            out = tl.pos[h] + 0.05 * np.asarray(direction)
            back = float(self.wide.uniform(0.15, 0.3)) * self.person.tempo
            tl.go(h, t, t + back, carry_arc(tl.pos[h], out, 0.0, 0.0))
            t += back
        linger = self.wide_duration(self.noise.linger)
        if linger:
            above = self.over(top_part)
            rise = float(self.wide.uniform(0.15, 0.4)) * self.person.tempo
            tl.go(h, t, t + rise, carry_arc(tl.pos[h], above, 0.0, 0.0))
            t += rise + linger
            tl.wait(h, t)
        home = np.array(HAND_HOME[hand]) + np.array([0, 0, self.bench])
        reach = self.reach_time(tl.pos[h], home)
        tl.go(h, t, t + reach, carry_arc(tl.pos[h], home, 0.03, 0.0))
        self.free[top_part] = t + min(reach, 0.5) + REST_SEEN

    def touchable(self, parts) -> float:
        """When a hand may come to all of ``parts`` (with the wider model's hovering,
        lingering or tempo on; today's human never comes back that soon)."""
        n = self.noise
        if not (n.linger[1] > 0 or n.hover[1] > 0 or n.carry_s[1] > 0):
            return 0.0
        return max((self.free.get(p, 0.0) for p in parts), default=0.0)

    # one hand moving a group of parts (bottom first) to new centre positions
    def transfer(
        self,
        hand: str,
        parts: list[str],
        targets: list[np.ndarray],
        yaw: float,
        under: tuple[str, ...] = (),
    ):
        """``hand`` moves ``parts`` (bottom first) to ``targets``, onto the stack ``under``."""
        tl, h = self.tl, f"hand_{hand}"
        direction = self.grip_direction()
        above = sum(self.height(p) for p in parts[1:])
        grip = HAND_ABOVE * direction + np.array([0.0, 0.0, above])
        start = max(self.clock, tl.now[h], self.touchable([*parts, *under]))
        grasp_at = tl.pos[parts[0]] + grip
        grasp_t = self.approach(h, start, grasp_at, direction, parts[-1])
        t = grasp_t + self.d(0.15, 0.4)
        dist = float(np.linalg.norm(targets[0] - tl.pos[parts[0]]))
        carry = self.d(0.7, 1.3) + 0.8 * dist * self.person.tempo
        top = max(float(tl.pos[parts[-1]][2]), float(targets[-1][2]))
        lift = top - float(tl.pos[parts[0]][2]) + self.u(0.05, 0.10)
        warp = self.u(-0.4, 0.4)
        hesitate = self.d(0.2, 0.8) if self.rng.uniform() < 0.3 else 0.0
        for p, target in zip(parts, targets, strict=True):
            path = carry_arc(tl.pos[p], target, lift, warp)
            yaw1 = tl.yaw[p] + yaw
            self._carry(p, t, carry, hesitate, path, yaw1)
        hand_path = carry_arc(grasp_at, targets[0] + grip, lift, warp)
        self._carry(h, t, carry, hesitate, hand_path, None)
        release = t + carry + hesitate
        done = release + self.d(0.15, 0.35)
        for p in parts:
            tl.held[p].append((grasp_t, done))
        tl.wait(h, done)
        self.released.append(release)
        self.leave(h, hand, done, direction, parts[-1])
        # the next step may start (with the other hand) while this one still lingers
        self.clock = done + self.d(0.4, 1.2)

    def _carry(self, name, t, carry, hesitate, path, yaw1) -> None:
        tl = self.tl
        if hesitate:
            half = carry / 2
            tl.go(name, t, t + half, path, 0.0, 0.5)
            tl.wait(name, t + half + hesitate)
            tl.go(name, t + half + hesitate, t + carry + hesitate, path, 0.5, 1.0, yaw1)
        else:
            tl.go(name, t, t + carry, path, 0.0, 1.0, yaw1)

    def set_down_yaw(self) -> float:
        return math.radians(self.u(-1, 1) * self.noise.rotation_deg)

    def pick_place(self, part_type: str, cell: str) -> None:
        choices = self.stock[part_type]
        name = choices.pop(int(self.rng.integers(len(choices))))
        under = self.grid.setdefault(cell, [])
        xy = self.target_xy(cell, under)
        target = np.array([*xy, self.stack_top_z(under) + self.height(name) / 2])
        hand = self.hand_for(self.tl.pos[name][:2])
        self.transfer(hand, [name], [target], self.set_down_yaw(), tuple(under))
        under.append(name)

    def move(self, source: str, target: str, top_only: bool) -> None:
        stack = self.grid[source]
        moved = stack[-1:] if top_only else list(stack)
        under = self.grid.setdefault(target, [])
        xy = self.target_xy(target, under)
        base = self.tl.pos[moved[0]][:2]
        z = self.stack_top_z(under)
        targets = []
        for p in moved:
            rel = self.tl.pos[p][:2] - base
            targets.append(np.array([*(xy + rel), z + self.height(p) / 2]))
            z += self.height(p)
        hand = self.hand_for(self.layout.cell(target).xy)
        self.transfer(hand, moved, targets, self.set_down_yaw(), tuple(under))
        del stack[len(stack) - len(moved) :]
        if not stack:
            self.grid.pop(source)
        under.extend(moved)

    def switch(self, cell: str) -> None:
        tl, stack = self.tl, self.grid[cell]
        lower, upper = stack[-2], stack[-1]
        rest = stack[:-2]
        first, second = ("left", "right") if self.rng.uniform() < 0.5 else ("right", "left")
        side = -1.0 if first == "left" else 1.0
        aside = np.array([0.0, side * 0.05])
        if self.person.side_approach:  # parts put aside in any direction
            a = self.wide.uniform(0, 2 * math.pi)
            aside = 0.05 * np.array([math.cos(a), math.sin(a)])
        h1, h2 = f"hand_{first}", f"hand_{second}"
        top = self.stack_top_z(stack)
        up = np.array([0.0, 0.0, 1.0])
        grip = HAND_ABOVE * up
        t = max(self.clock, tl.now[h1], tl.now[h2], self.touchable(stack))
        # first hand: reach the upper part and lift it aside
        grasp1 = self.approach(h1, t, tl.pos[upper] + grip, up, upper, warp=0.0)
        t1 = grasp1 + self.d(0.15, 0.3)
        aside1 = tl.pos[upper] + np.array([*aside, top - tl.pos[upper][2] + 0.06])
        up1 = self.d(0.5, 0.8)
        for name, off in ((upper, 0), (h1, grip)):
            tl.go(name, t1, t1 + up1, carry_arc(tl.pos[name], aside1 + off, 0.02, 0.0))
        # second hand: take the lower part out, aside the other way
        t2 = max(t1 + up1, tl.now[h2])
        grasp2 = self.approach(h2, t2, tl.pos[lower] + grip, up, lower, warp=0.0)
        t3 = grasp2 + self.d(0.15, 0.3)
        aside2 = tl.pos[lower] + np.array([*-aside, top - tl.pos[lower][2] + 0.03])
        up2 = self.d(0.5, 0.8)
        for name, off in ((lower, 0), (h2, grip)):
            tl.go(name, t3, t3 + up2, carry_arc(tl.pos[name], aside2 + off, 0.02, 0.0))
        # the first hand sets the upper part down at the lower level
        t4 = t3 + up2 + self.d(0.1, 0.3)
        xy = self.target_xy(cell, rest)
        low = np.array([*xy, self.stack_top_z(rest) + self.height(upper) / 2])
        d1 = self.d(0.5, 0.9)
        yaw = self.set_down_yaw()
        for name, off, y in ((upper, 0, tl.yaw[upper] + yaw), (h1, grip, None)):
            tl.go(name, t4, t4 + d1, carry_arc(tl.pos[name], low + off, 0.0, 0.0), yaw1=y)
        rel1 = t4 + d1 + self.d(0.15, 0.3)
        tl.held[upper].append((grasp1, rel1))
        tl.wait(h1, rel1)
        self.leave(h1, first, rel1, up, upper)
        # the second hand puts the lower part on top
        t5 = rel1 + self.d(0.1, 0.3)
        xy2 = low[:2] + self._disc(self.noise.stack_offset)
        high = np.array([*xy2, low[2] + self.height(upper) / 2 + self.height(lower) / 2])
        d2 = self.d(0.5, 0.9)
        for name, off, y in ((lower, 0, tl.yaw[lower] + yaw), (h2, grip, None)):
            tl.go(name, t5, t5 + d2, carry_arc(tl.pos[name], high + off, 0.0, 0.0), yaw1=y)
        rel2 = t5 + d2 + self.d(0.15, 0.3)
        tl.held[lower].append((grasp2, rel2))
        tl.wait(h2, rel2)
        self.released.append(rel2)
        self.leave(h2, second, rel2, up, lower)
        stack[-2:] = [upper, lower]
        self.clock = rel2 + self.d(0.4, 1.2)

    def maybe_fidget(self) -> None:
        """Sometimes a nudge of a stack or a part lifted and put back."""
        n = self.noise
        roll = self.rng.uniform()
        if roll < n.nudge_probability and n.nudge > 0:
            self.nudge()
        elif roll < n.nudge_probability + n.noop_probability:
            self.noop_lift()

    def _places(self) -> list[list[str]]:
        grid = [s for s in self.grid.values() if s]
        stock = [[p] for ps in self.stock.values() for p in ps]
        return grid + stock

    def nudge(self) -> None:
        tl = self.tl
        group = self._places()[int(self.rng.integers(len(self._places())))]
        base = tl.pos[group[0]]
        if group[0] in self.slot_of and any(group[0] in s for s in self.stock.values()):
            centre = np.array(self.layout.slot(self.slot_of[group[0]]).xy)
            place = f"slot {self.slot_of[group[0]]}"
        else:
            cell = next(c for c, s in self.grid.items() if s is group)
            centre, place = np.array(self.layout.cell(cell).xy), cell
        push = self._disc(self.noise.nudge)
        offset = base[:2] + push - centre
        if np.linalg.norm(offset) > MAX_NUDGED_OFFSET:  # push back towards the centre instead
            push = -push
        hand = self.hand_for(base[:2])
        h = f"hand_{hand}"
        t = max(self.clock, tl.now[h])
        side = np.array([*(-push / max(np.linalg.norm(push), 1e-9) * 0.045), 0.02])
        touch = base + side
        reach = self.reach_time(tl.pos[h], touch)
        tl.go(h, t, t + reach, carry_arc(tl.pos[h], touch, 0.04, 0.0))
        t += reach
        slide = self.d(0.3, 0.5)
        shift = np.array([*push, 0.0])
        for name in [h, *group]:
            p0 = tl.pos[name]
            tl.go(name, t, t + slide, carry_arc(p0, p0 + shift, 0.0, 0.0))
        home = np.array(HAND_HOME[hand]) + np.array([0, 0, self.bench])
        tl.go(
            h,
            t + slide,
            t + slide + self.reach_time(tl.pos[h], home),
            carry_arc(tl.pos[h], home, 0.03, 0.0),
        )
        self.nudges.append((place, t))
        self.clock = t + slide + self.d(0.4, 1.0)

    def noop_lift(self) -> None:
        tl = self.tl
        group = self._places()[int(self.rng.integers(len(self._places())))]
        part = group[-1]
        hand = self.hand_for(tl.pos[part][:2])
        h = f"hand_{hand}"
        t = max(self.clock, tl.now[h])
        grip = np.array([0, 0, HAND_ABOVE])
        p0 = tl.pos[part].copy()
        reach = self.reach_time(tl.pos[h], p0 + grip)
        tl.go(h, t, t + reach, carry_arc(tl.pos[h], p0 + grip, 0.04, 0.0))
        t1 = t + reach + self.d(0.15, 0.3)
        up = p0 + np.array([0, 0, self.u(0.03, 0.08)])
        back = p0 + np.array([*self._disc(0.003), 0.0])
        d = self.d(0.4, 0.7)
        hold = self.d(0.2, 0.6)
        for name, off in ((part, 0), (h, grip)):
            tl.go(name, t1, t1 + d, carry_arc(tl.pos[name], up + off, 0.0, 0.0))
            tl.wait(name, t1 + d + hold)
            tl.go(name, t1 + d + hold, t1 + 2 * d + hold, carry_arc(up + off, back + off, 0.0, 0.0))
        done = t1 + 2 * d + hold + self.d(0.15, 0.3)
        tl.held[part].append((t + reach, done))
        tl.wait(h, done)
        home = np.array(HAND_HOME[hand]) + np.array([0, 0, self.bench])
        tl.go(
            h, done, done + self.reach_time(tl.pos[h], home), carry_arc(tl.pos[h], home, 0.03, 0.0)
        )
        self.noops.append((part, t1))
        self.clock = done + self.d(0.4, 1.0)

    def perform(self) -> None:
        for step in self.demo.steps:
            self.maybe_fidget()
            if step.action is Action.PICK_PLACE:
                self.pick_place(step.part, step.target)
            elif step.action is Action.SWITCH:
                self.switch(step.source)
            else:
                stack = self.grid.get(step.source, [])
                self.move(
                    step.source, step.target, step.action is Action.MOVE_TOP and len(stack) > 1
                )
        self.maybe_fidget()
        if self.noise.linger[1] > 0 or self.noise.hover[1] > 0:
            # a lingering hand may still be over a part: the recording goes on until both
            # hands are home (the model of the table above ends at the last step's clock)
            self.clock = max(self.clock, *(self.tl.now[f"hand_{h}"] for h in HAND_HOME))
        # the recording goes on 1-2 s (at least 1.5 s for a fast person of the wider model:
        # longer than a dropout burst, so the last rests are seen)
        pad = self.d(1.0, 2.0)
        self.clock += max(pad, 1.5) if self.person.tempo != 1.0 else pad
