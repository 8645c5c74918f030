"""The recorder: a demonstration file -> the tracks a human doing it would leave.

The human model (docs/recordings.md): the parts start in their stock slots; for every step
a hand (the one on the part's side of the bench) reaches for the part, pauses to grasp it,
carries it on a smooth arc (lift first, then across, then down; varying speed, sometimes a
hesitation), pauses to release it and retreats. A switch uses both hands: one lifts the top
part aside, the other takes the part below out, the first sets its part down at the lower
level and the second puts its part on top. Between steps a hand may nudge a stack or lift a
part and put it back (a no-op). Parts are set down off the cell centre and rotated.

The tracker model: one frame rate for the recording (with jitter), Gaussian position and
orientation noise, single-sample dropouts, dropout bursts, isolated outliers, and occlusion:
a part is not seen while a hand holds it or is within ``OCCLUSION_RADIUS`` of it. Hands are
always tracked, without orientation. Everything is drawn from one seeded generator.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, replace

import numpy as np

from foon_drake.errors import InputError
from foon_drake.foon.demo import Demonstration, Step, replay
from foon_drake.foon.model import CELLS, STOCK, Action, AssemblyState
from foon_drake.perceive.tracks import Recording, Track
from foon_drake.workcell.layout import MAX_LEVEL, Workcell, load_layout

HAND_ABOVE = 0.04  # the tracked hand point is this far above the centre of the grasped part
OCCLUSION_RADIUS = 0.06
HAND_HOME = {"left": (0.74, -0.22, 0.18), "right": (0.74, 0.22, 0.18)}  # z above the bench
MAX_NUDGED_OFFSET = 0.025  # a nudge never pushes a stack farther than this off its centre


@dataclass(frozen=True)
class Noise:
    """What the tracker and the human add; ``limit`` is the edge of what segmentation handles."""

    position_sigma: float = 0.0015  # m, per axis
    orientation_sigma_deg: float = 1.5
    rate_hz: tuple[float, float] = (30.0, 30.0)  # the frame rate is drawn from this range
    jitter: float = 0.1  # frame interval jitter (fraction of the interval)
    dropout: float = 0.02  # probability that a sample is missing
    burst_rate: float = 0.02  # dropout bursts per second and track
    burst_max: float = 0.5  # s
    outlier_rate: float = 0.002  # fraction of samples replaced by an outlier ...
    outlier_distance: float = 0.05  # ... this far off
    placement_offset: float = 0.008  # m: set down up to this far off the cell centre
    stack_offset: float = 0.003  # m: on a stack, off the centre of the part below
    rotation_deg: float = 20.0  # set down rotated by up to this (about z)
    nudge: float = 0.005  # m: a nudge pushes a stack by up to this
    nudge_probability: float = 0.1  # per step
    noop_probability: float = 0.05  # per step: a part lifted and put back
    occlusion: bool = True
    hands: bool = True  # record the hand tracks

    @classmethod
    def preset(cls, name: str) -> Noise:
        if name == "default":
            return cls()
        if name == "limit":
            return cls(
                position_sigma=0.003,
                orientation_sigma_deg=3.0,
                rate_hz=(15.0, 60.0),
                jitter=0.2,
                dropout=0.05,
                burst_rate=0.05,
                burst_max=1.0,
                outlier_rate=0.005,
                placement_offset=0.015,
                stack_offset=0.005,
                rotation_deg=45.0,
                nudge=0.010,
                nudge_probability=0.2,
                noop_probability=0.1,
            )
        if name == "none":
            return cls(
                position_sigma=0.0,
                orientation_sigma_deg=0.0,
                jitter=0.0,
                dropout=0.0,
                burst_rate=0.0,
                outlier_rate=0.0,
                placement_offset=0.0,
                stack_offset=0.0,
                rotation_deg=0.0,
                nudge=0.0,
                nudge_probability=0.0,
                noop_probability=0.0,
            )
        raise ValueError(f"unknown noise preset {name!r} (default, limit, none)")

    @classmethod
    def parse(cls, text: str) -> Noise:
        """``limit``, ``default,position_sigma=0.002`` or ``rate_hz=15:60,occlusion=0``."""
        items = [s.strip() for s in text.split(",") if s.strip()]
        noise = cls()
        if items and "=" not in items[0]:
            noise = cls.preset(items.pop(0))
        kinds = {f.name: f for f in fields(cls)}
        changes: dict[str, object] = {}
        for item in items:
            key, sep, value = item.partition("=")
            key = key.strip()
            if not sep or key not in kinds:
                known = ", ".join(kinds)
                raise ValueError(f"unknown noise setting {item!r} (known: {known})")
            current = getattr(noise, key)
            try:
                if isinstance(current, bool):
                    changes[key] = value.strip().lower() in ("1", "true", "yes", "on")
                elif isinstance(current, tuple):
                    lo, _, hi = value.partition(":")
                    changes[key] = (float(lo), float(hi or lo))
                else:
                    changes[key] = float(value)
            except ValueError:
                raise ValueError(f"noise setting {key}: not a number: {value!r}") from None
        return replace(noise, **changes)


@dataclass(frozen=True)
class RecorderLog:
    """What the simulated human did besides the steps (ground truth for tests)."""

    noops: tuple[tuple[str, float], ...]  # (part instance, time lifted)
    nudges: tuple[tuple[str, float], ...]  # (place, time)
    frame_rate: float


# -- paths -----------------------------------------------------------------------------------


def _min_jerk(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10 - 15 * u + 6 * u * u)


def _arc(p0, p1, lift: float, warp: float) -> Callable[[np.ndarray], np.ndarray]:
    """A smooth carry: up first, then across, then down; ``warp`` varies the speed."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)

    def at(u: np.ndarray) -> np.ndarray:
        u = u + warp * np.sin(2 * np.pi * u) / (2 * np.pi)
        across = _min_jerk((u - 0.2) / 0.6)[:, None]
        out = p0 + (p1 - p0) * across
        out[:, 2] = p0[2] + (p1[2] - p0[2]) * _min_jerk(u) + lift * np.sin(np.pi * u)
        return out

    return at


@dataclass(frozen=True)
class _Piece:
    t0: float
    t1: float
    path: Callable[[np.ndarray], np.ndarray]  # u in [0, 1] -> (n, 3)
    u0: float
    u1: float
    yaw0: float
    yaw1: float


class _Timeline:
    """Where every part and hand is over time, built piece by piece."""

    def __init__(self):
        self.pieces: dict[str, list[_Piece]] = {}
        self.now: dict[str, float] = {}
        self.pos: dict[str, np.ndarray] = {}
        self.yaw: dict[str, float] = {}
        self.held: dict[str, list[tuple[float, float]]] = {}

    def place(self, name: str, t: float, pos, yaw: float = 0.0) -> None:
        self.pieces[name], self.now[name] = [], t
        self.pos[name], self.yaw[name] = np.asarray(pos, float), yaw
        self.held[name] = []

    def wait(self, name: str, t: float) -> None:
        if t > self.now[name] + 1e-12:
            p = self.pos[name].copy()
            self._add(name, t, lambda u, p=p: np.broadcast_to(p, (len(u), 3)), 0, 1, None)

    def _add(self, name, t1, path, u0, u1, yaw1) -> None:
        y0 = self.yaw[name]
        self.pieces[name].append(
            _Piece(self.now[name], t1, path, u0, u1, y0, y0 if yaw1 is None else yaw1)
        )
        self.now[name] = t1
        self.pos[name] = np.asarray(path(np.array([u1]))[0], float).copy()
        if yaw1 is not None:
            self.yaw[name] = yaw1

    def go(self, name, t0, t1, path, u0=0.0, u1=1.0, yaw1=None) -> None:
        self.wait(name, t0)
        self._add(name, t1, path, u0, u1, yaw1)

    def evaluate(self, name: str, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xyz = np.repeat(self.pos[name][None, :], len(times), axis=0)
        yaw = np.full(len(times), self.yaw[name])
        for pc in self.pieces[name]:
            m = (times >= pc.t0) & (times < pc.t1)
            if not m.any():
                continue
            f = (times[m] - pc.t0) / max(pc.t1 - pc.t0, 1e-9)
            xyz[m] = pc.path(pc.u0 + (pc.u1 - pc.u0) * f)
            yaw[m] = pc.yaw0 + (pc.yaw1 - pc.yaw0) * _min_jerk(f)
        return xyz, yaw


# -- the human -------------------------------------------------------------------------------


class _Human:
    def __init__(self, demo: Demonstration, layout: Workcell, noise: Noise, rng):
        self.layout, self.noise, self.rng = layout, noise, rng
        self.demo = demo
        self.tl = _Timeline()
        self.clock = float(rng.uniform(1.0, 2.0))
        self.bench = layout.bench_top
        self.stock: dict[str, list[str]] = {}  # part type -> instances still in the stock
        self.grid: dict[str, list[str]] = {}
        self.slot_of: dict[str, int] = {}
        self.noops: list[tuple[str, float]] = []
        self.nudges: list[tuple[str, float]] = []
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

    def reach_time(self, a, b) -> float:
        """Human reaching: about 1 m/s average over long distances, never hurried."""
        return self.u(0.4, 0.7) + float(np.linalg.norm(np.asarray(b) - a)) * self.u(1.2, 1.8)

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

    # one hand moving a group of parts (bottom first) to new centre positions
    def transfer(self, hand: str, parts: list[str], targets: list[np.ndarray], yaw: float):
        tl, h = self.tl, f"hand_{hand}"
        grip = np.array([0.0, 0.0, HAND_ABOVE + sum(self.height(p) for p in parts[1:])])
        start = max(self.clock, tl.now[h])
        grasp_at = tl.pos[parts[0]] + grip
        reach = self.reach_time(tl.pos[h], grasp_at)
        tl.go(h, start, start + reach, _arc(tl.pos[h], grasp_at, 0.04, self.u(-0.3, 0.3)))
        t = start + reach + self.u(0.15, 0.4)
        dist = float(np.linalg.norm(targets[0] - tl.pos[parts[0]]))
        carry = self.u(0.7, 1.3) + 0.8 * dist
        top = max(float(tl.pos[parts[-1]][2]), float(targets[-1][2]))
        lift = top - float(tl.pos[parts[0]][2]) + self.u(0.05, 0.10)
        warp = self.u(-0.4, 0.4)
        hesitate = self.u(0.2, 0.8) if self.rng.uniform() < 0.3 else 0.0
        grasp_t = start + reach
        for p, target in zip(parts, targets, strict=True):
            path = _arc(tl.pos[p], target, lift, warp)
            yaw1 = tl.yaw[p] + yaw
            self._carry(p, t, carry, hesitate, path, yaw1)
        hand_path = _arc(grasp_at, targets[0] + grip, lift, warp)
        self._carry(h, t, carry, hesitate, hand_path, None)
        release = t + carry + hesitate
        done = release + self.u(0.15, 0.35)
        for p in parts:
            tl.held[p].append((grasp_t, done))
        tl.wait(h, done)
        home = np.array(HAND_HOME[hand]) + np.array([0, 0, self.bench])
        tl.go(h, done, done + self.reach_time(tl.pos[h], home), _arc(tl.pos[h], home, 0.03, 0.0))
        self.clock = done + self.u(0.4, 1.2)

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
        self.transfer(hand, [name], [target], self.set_down_yaw())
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
        self.transfer(hand, moved, targets, self.set_down_yaw())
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
        h1, h2 = f"hand_{first}", f"hand_{second}"
        top = self.stack_top_z(stack)
        grip = np.array([0, 0, HAND_ABOVE])
        t = max(self.clock, tl.now[h1], tl.now[h2])
        # first hand: reach the upper part and lift it aside
        r1 = self.reach_time(tl.pos[h1], tl.pos[upper] + grip)
        tl.go(h1, t, t + r1, _arc(tl.pos[h1], tl.pos[upper] + grip, 0.04, 0.0))
        t1 = t + r1 + self.u(0.15, 0.3)
        aside1 = tl.pos[upper] + np.array([0.0, side * 0.05, top - tl.pos[upper][2] + 0.06])
        up1 = self.u(0.5, 0.8)
        for name, off in ((upper, 0), (h1, grip)):
            tl.go(name, t1, t1 + up1, _arc(tl.pos[name], aside1 + off, 0.02, 0.0))
        # second hand: take the lower part out, aside the other way
        t2 = max(t1 + up1, tl.now[h2])
        r2 = self.reach_time(tl.pos[h2], tl.pos[lower] + grip)
        tl.go(h2, t2, t2 + r2, _arc(tl.pos[h2], tl.pos[lower] + grip, 0.04, 0.0))
        t3 = t2 + r2 + self.u(0.15, 0.3)
        aside2 = tl.pos[lower] + np.array([0.0, -side * 0.05, top - tl.pos[lower][2] + 0.03])
        up2 = self.u(0.5, 0.8)
        for name, off in ((lower, 0), (h2, grip)):
            tl.go(name, t3, t3 + up2, _arc(tl.pos[name], aside2 + off, 0.02, 0.0))
        # the first hand sets the upper part down at the lower level
        t4 = t3 + up2 + self.u(0.1, 0.3)
        xy = self.target_xy(cell, rest)
        low = np.array([*xy, self.stack_top_z(rest) + self.height(upper) / 2])
        d1 = self.u(0.5, 0.9)
        yaw = self.set_down_yaw()
        for name, off, y in ((upper, 0, tl.yaw[upper] + yaw), (h1, grip, None)):
            tl.go(name, t4, t4 + d1, _arc(tl.pos[name], low + off, 0.0, 0.0), yaw1=y)
        rel1 = t4 + d1 + self.u(0.15, 0.3)
        tl.held[upper].append((t + r1, rel1))
        tl.wait(h1, rel1)
        home1 = np.array(HAND_HOME[first]) + np.array([0, 0, self.bench])
        tl.go(
            h1, rel1, rel1 + self.reach_time(tl.pos[h1], home1), _arc(tl.pos[h1], home1, 0.03, 0.0)
        )
        # the second hand puts the lower part on top
        t5 = rel1 + self.u(0.1, 0.3)
        xy2 = low[:2] + self._disc(self.noise.stack_offset)
        high = np.array([*xy2, low[2] + self.height(upper) / 2 + self.height(lower) / 2])
        d2 = self.u(0.5, 0.9)
        for name, off, y in ((lower, 0, tl.yaw[lower] + yaw), (h2, grip, None)):
            tl.go(name, t5, t5 + d2, _arc(tl.pos[name], high + off, 0.0, 0.0), yaw1=y)
        rel2 = t5 + d2 + self.u(0.15, 0.3)
        tl.held[lower].append((t2 + r2, rel2))
        tl.wait(h2, rel2)
        home2 = np.array(HAND_HOME[second]) + np.array([0, 0, self.bench])
        tl.go(
            h2, rel2, rel2 + self.reach_time(tl.pos[h2], home2), _arc(tl.pos[h2], home2, 0.03, 0.0)
        )
        stack[-2:] = [upper, lower]
        self.clock = rel2 + self.u(0.4, 1.2)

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
        tl.go(h, t, t + reach, _arc(tl.pos[h], touch, 0.04, 0.0))
        t += reach
        slide = self.u(0.3, 0.5)
        shift = np.array([*push, 0.0])
        for name in [h, *group]:
            p0 = tl.pos[name]
            tl.go(name, t, t + slide, _arc(p0, p0 + shift, 0.0, 0.0))
        home = np.array(HAND_HOME[hand]) + np.array([0, 0, self.bench])
        tl.go(
            h,
            t + slide,
            t + slide + self.reach_time(tl.pos[h], home),
            _arc(tl.pos[h], home, 0.03, 0.0),
        )
        self.nudges.append((place, t))
        self.clock = t + slide + self.u(0.4, 1.0)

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
        tl.go(h, t, t + reach, _arc(tl.pos[h], p0 + grip, 0.04, 0.0))
        t1 = t + reach + self.u(0.15, 0.3)
        up = p0 + np.array([0, 0, self.u(0.03, 0.08)])
        back = p0 + np.array([*self._disc(0.003), 0.0])
        d = self.u(0.4, 0.7)
        hold = self.u(0.2, 0.6)
        for name, off in ((part, 0), (h, grip)):
            tl.go(name, t1, t1 + d, _arc(tl.pos[name], up + off, 0.0, 0.0))
            tl.wait(name, t1 + d + hold)
            tl.go(name, t1 + d + hold, t1 + 2 * d + hold, _arc(up + off, back + off, 0.0, 0.0))
        done = t1 + 2 * d + hold + self.u(0.15, 0.3)
        tl.held[part].append((t + reach, done))
        tl.wait(h, done)
        home = np.array(HAND_HOME[hand]) + np.array([0, 0, self.bench])
        tl.go(h, done, done + self.reach_time(tl.pos[h], home), _arc(tl.pos[h], home, 0.03, 0.0))
        self.noops.append((part, t1))
        self.clock = done + self.u(0.4, 1.0)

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
        self.clock += self.u(1.0, 2.0)


# -- the tracker -----------------------------------------------------------------------------


def _quat_yaw(yaw: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a.T
    w2, x2, y2, z2 = b.T
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=1,
    )


def _observe(rng, noise: Noise, times, xyz, quat, hidden) -> tuple[np.ndarray, ...]:
    n = len(times)
    keep = ~hidden & (rng.uniform(size=n) >= noise.dropout)
    duration = times[-1] - times[0]
    for _ in range(int(rng.poisson(noise.burst_rate * duration))):
        t0 = rng.uniform(times[0], times[-1])
        keep &= ~((times >= t0) & (times < t0 + rng.uniform(0.1, max(0.1, noise.burst_max))))
    xyz = xyz + rng.normal(0.0, 1.0, size=xyz.shape) * noise.position_sigma
    out = rng.uniform(size=n) < noise.outlier_rate
    if out.any():
        d = rng.normal(size=(int(out.sum()), 3))
        xyz[out] += d / np.linalg.norm(d, axis=1, keepdims=True) * noise.outlier_distance
    if quat is not None and noise.orientation_sigma_deg > 0:
        axis = rng.normal(size=(n, 3))
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        angle = np.radians(rng.normal(0.0, noise.orientation_sigma_deg, size=n))
        dq = np.concatenate([np.cos(angle / 2)[:, None], axis * np.sin(angle / 2)[:, None]], 1)
        quat = _quat_mul(quat, dq)
    if quat is None:
        quat = np.full((n, 4), np.nan)
    else:
        quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    return times[keep], xyz[keep], quat[keep]


def _frame_times(rng, noise: Noise, t_end: float) -> tuple[np.ndarray, float]:
    lo, hi = noise.rate_hz
    rate = float(rng.uniform(lo, hi)) if hi > lo else float(lo)
    n = int(t_end * rate) + 2
    dt = (1.0 / rate) * (1.0 + rng.uniform(-noise.jitter, noise.jitter, size=n))
    times = np.concatenate([[0.0], np.cumsum(dt)])
    return times[times <= t_end], rate


def check_recordable(demo: Demonstration, layout: Workcell) -> None:
    """The demonstration must be possible in this workcell: stock counts, stack heights."""
    stock: dict[str, int] = {}
    for slot in layout.stock:
        stock[slot.part] = stock.get(slot.part, 0) + 1
    used: dict[str, int] = {}
    for index, (_, obs) in enumerate(replay(demo), start=1):
        step = demo.steps[index - 1]
        where = f"line {step.line}, step {index}" if step.line else f"step {index}"
        if step.action is Action.PICK_PLACE:
            used[step.part] = used.get(step.part, 0) + 1
            if used[step.part] > stock.get(step.part, 0):
                raise InputError(
                    f"the stock holds {stock.get(step.part, 0)} {step.part}, this is number "
                    f"{used[step.part]}",
                    demo.source,
                    where,
                )
        for cell, comp in obs.after.cells:
            if len(comp) > MAX_LEVEL:
                raise InputError(
                    f"{cell} would hold {len(comp)} parts; the workcell has {MAX_LEVEL} levels",
                    demo.source,
                    where,
                )


def record(
    demo: Demonstration,
    layout: Workcell | None = None,
    noise: Noise | None = None,
    seed: int = 0,
    source: str = "<recording>",
) -> tuple[Recording, RecorderLog]:
    """A recording of ``demo`` done by the simulated human; the same seed, the same tracks."""
    layout = layout if layout is not None else load_layout()
    noise = noise if noise is not None else Noise()
    check_recordable(demo, layout)
    rng = np.random.default_rng(seed)
    human = _Human(demo, layout, noise, rng)
    human.perform()
    t_end = human.clock
    times, rate = _frame_times(rng, noise, t_end)
    start = float(rng.uniform(100.0, 1000.0))
    tl = human.tl
    hand_pos = {h: tl.evaluate(f"hand_{h}", times)[0] for h in HAND_HOME}
    parts: dict[str, Track] = {}
    for name in sorted(n for n in tl.pieces if not n.startswith("hand_")):
        xyz, yaw = tl.evaluate(name, times)
        hidden = np.zeros(len(times), dtype=bool)
        if noise.occlusion:
            for t0, t1 in tl.held[name]:
                hidden |= (times >= t0) & (times <= t1)
            for hp in hand_pos.values():
                hidden |= np.linalg.norm(hp - xyz, axis=1) < OCCLUSION_RADIUS
        t, p, q = _observe(rng, noise, times, xyz, _quat_yaw(yaw), hidden)
        parts[name] = Track(name, t + start, p, q)
    hands: dict[str, Track] = {}
    if noise.hands:
        for h, xyz in hand_pos.items():
            hidden = np.zeros(len(times), dtype=bool)
            t, p, q = _observe(rng, noise, times, xyz, None, hidden)
            hands[h] = Track(h, t + start, p, q)
    log = RecorderLog(
        tuple((p, t + start) for p, t in human.noops),
        tuple((p, t + start) for p, t in human.nudges),
        rate,
    )
    return Recording(source, parts, hands), log


def noise_settings(noise: Noise) -> Mapping[str, object]:
    return {f.name: getattr(noise, f.name) for f in fields(noise)}


def random_recordable_demonstration(
    rng: random.Random, steps: int, layout: Workcell | None = None, name: str = "random"
) -> Demonstration:
    """Random possible manipulations a human could do in this workcell (stock counts, stack
    heights of at most ``MAX_LEVEL``); the goal is where they end. All four actions occur."""
    layout = layout if layout is not None else load_layout()
    stock: dict[str, int] = {}
    for slot in layout.stock:
        stock[slot.part] = stock.get(slot.part, 0) + 1
    grid: dict[str, list[str]] = {}
    out: list[Step] = []
    for _ in range(steps):
        options: list[tuple[Action, str, str, str]] = []
        for part, left in sorted(stock.items()):
            if left:
                options += [
                    (Action.PICK_PLACE, part, STOCK, c)
                    for c in CELLS
                    if len(grid.get(c, [])) < MAX_LEVEL
                ]
        moves, tops, switches = [], [], []
        for src, stack in sorted(grid.items()):
            for dst in CELLS:
                if dst == src:
                    continue
                height = len(grid.get(dst, []))
                if height + len(stack) <= MAX_LEVEL:
                    moves.append((Action.MOVE, "", src, dst))
                if len(stack) >= 2 and height < MAX_LEVEL:
                    tops.append((Action.MOVE_TOP, "", src, dst))
            if len(stack) >= 2:
                switches.append((Action.SWITCH, "", src, src))
        kinds = [k for k in (options, moves, tops, switches) if k]
        weights = [3 if k is options else 1 for k in kinds]
        action, part, src, dst = rng.choice(rng.choices(kinds, weights)[0])
        if action is Action.PICK_PLACE:
            stock[part] -= 1
            grid.setdefault(dst, []).append(part)
            out.append(Step(action, part=part, source=STOCK, target=dst))
        elif action is Action.SWITCH:
            s = grid[src]
            s[-2:] = [s[-1], s[-2]]
            out.append(Step(action, source=src, target=src))
        else:
            stack = grid[src]
            k = 1 if action is Action.MOVE_TOP else len(stack)
            moved = stack[len(stack) - k :]
            del stack[len(stack) - k :]
            if not stack:
                grid.pop(src)
            grid.setdefault(dst, []).extend(moved)
            out.append(Step(action, source=src, target=dst))
    goal = AssemblyState.from_mapping({c: tuple(s) for c, s in grid.items()})
    return Demonstration("random", goal, tuple(out), f"<{name}>", name)
