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
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

import numpy as np

from foon_drake.errors import InputError
from foon_drake.foon.demo import Demonstration, replay
from foon_drake.foon.model import Action
from foon_drake.perceive.human import HAND_HOME, OCCLUSION_RADIUS, TYPICAL_CARRY, Human
from foon_drake.perceive.tracks import Recording, Track
from foon_drake.workcell.layout import MAX_LEVEL, Workcell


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
    # The wider model of people and trackers (docs/recordings.md, "People and trackers"):
    # off by default; each is drawn per recording (probabilities) or per step (ranges).
    carry_s: tuple[float, float] = (0.0, 0.0)  # a person's typical carry (s); 0: as above
    hover: tuple[float, float] = (0.0, 0.0)  # s a hand hovers over a part before grasping
    linger: tuple[float, float] = (0.0, 0.0)  # s a hand stays over a part after release
    side_approach: float = 0.0  # P(hands approach and grip from any side, not from above)
    late_start: float = 0.0  # P(the recording starts just before the first part is touched)
    early_end: float = 0.0  # P(it ends soon after the last part settles, a hand still near)
    visible_carry: float = 0.0  # P(parts seen while carried: motion capture, not a camera)
    no_hands: float = 0.0  # P(no hand tracked)
    one_hand: float = 0.0  # P(only one hand tracked)
    stamp_jitter: float = 0.0  # s: each sample's stamp is off its frame by up to this
    swap_rate: float = 0.0  # per minute: two parts of one type swap identities ...
    swap_max: float = 1.0  # ... for 0.1 s to this long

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
        if name == "wide":
            return replace(
                cls.preset("limit"),
                rate_hz=(15.0, 120.0),
                carry_s=(0.6, 4.0),
                hover=(0.0, 3.0),
                linger=(0.0, 3.0),
                side_approach=0.5,
                late_start=0.5,
                early_end=0.5,
                visible_carry=0.5,
                no_hands=0.2,
                one_hand=0.2,
                stamp_jitter=0.002,
                swap_rate=1.0,
                swap_max=1.0,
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
        raise ValueError(f"unknown noise preset {name!r} (default, limit, wide, none)")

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
class Person:
    """One recording's person and tracker, drawn from a :class:`Noise` (docs/recordings.md,
    "People and trackers"); the defaults are the model of the table above."""

    tempo: float = 1.0  # every duration of the human is multiplied by this
    side_approach: bool = False
    late_start: bool = False
    early_end: bool = False
    occlusion: bool = True  # parts hidden while held or under a hand (a camera)
    hands: tuple[str, ...] = ("left", "right")  # the hands tracked

    @classmethod
    def draw(cls, noise: Noise, rng: np.random.Generator) -> Person:
        """Draw the per-recording choices; with a :class:`Noise` of today's model (no wider
        setting on), the person of the table above and no random draw at all."""
        lo, hi = noise.carry_s
        tempo = 1.0
        if hi > 0:
            tempo = float(rng.uniform(lo, hi)) / TYPICAL_CARRY

        def chance(p: float) -> bool:
            return p > 0 and bool(rng.uniform() < p)

        hands: tuple[str, ...] = ("left", "right") if noise.hands else ()
        if hands and chance(noise.no_hands):
            hands = ()
        elif hands and chance(noise.one_hand):
            hands = (str(rng.choice(["left", "right"])),)
        return cls(
            tempo,
            chance(noise.side_approach),
            chance(noise.late_start),
            chance(noise.early_end),
            noise.occlusion and not chance(noise.visible_carry),
            hands,
        )


@dataclass(frozen=True)
class RecorderLog:
    """What the simulated human did besides the steps (ground truth for tests)."""

    noops: tuple[tuple[str, float], ...]  # (part instance, time lifted)
    nudges: tuple[tuple[str, float], ...]  # (place, time)
    frame_rate: float
    person: Person = Person()
    swaps: tuple[tuple[str, str, float, float], ...] = ()  # (part, part, from, to)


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
    layout: Workcell,
    noise: Noise | None = None,
    seed: int = 0,
    source: str = "<recording>",
) -> tuple[Recording, RecorderLog]:
    """A recording of ``demo`` done by the simulated human; the same seed, the same tracks."""
    noise = noise if noise is not None else Noise()
    check_recordable(demo, layout)
    rng = np.random.default_rng(seed)
    wide = np.random.default_rng([seed, 0x5EED])  # the wider model's own draws
    person = Person.draw(noise, wide)
    human = Human(demo, layout, noise, rng, person, wide)
    human.perform()
    t_end = human.clock
    times, rate = _frame_times(rng, noise, t_end)
    start = float(rng.uniform(100.0, 1000.0))
    tl = human.tl
    hand_pos = {h: tl.evaluate(f"hand_{h}", times)[0] for h in HAND_HOME}
    truth: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for name in sorted(n for n in tl.pieces if not n.startswith("hand_")):
        xyz, yaw = tl.evaluate(name, times)
        hidden = np.zeros(len(times), dtype=bool)
        if person.occlusion:
            for t0, t1 in tl.held[name]:
                hidden |= (times >= t0) & (times <= t1)
            for hp in hand_pos.values():
                hidden |= np.linalg.norm(hp - xyz, axis=1) < OCCLUSION_RADIUS
        truth[name] = (xyz, yaw, hidden)
    touched, settled = _first_and_last(person, times, truth)
    # with a late start or an early end, a part's first or final rest is all there is of
    # it: no identity swap there
    swaps = _swap_identities(
        noise,
        times,
        truth,
        wide,
        touched if person.late_start else {},
        settled if person.early_end else {},
    )
    parts: dict[str, Track] = {}
    for name, (xyz, yaw, hidden) in truth.items():
        t, p, q = _observe(rng, noise, times, xyz, _quat_yaw(yaw), hidden)
        parts[name] = Track(name, t, p, q)
    hands: dict[str, Track] = {}
    for h, xyz in hand_pos.items():
        if h not in person.hands:
            continue
        hidden = np.zeros(len(times), dtype=bool)
        t, p, q = _observe(rng, noise, times, xyz, None, hidden)
        hands[h] = Track(h, t, p, q)
    begin, end = -math.inf, math.inf
    if person.late_start:
        begin = _late_start(parts, touched, wide)
    if person.early_end:
        end = _early_end(parts, settled, wide)
    if begin > -math.inf or end < math.inf:
        parts = {n: _between(tr, begin, end) for n, tr in parts.items()}
        hands = {n: _between(tr, begin, end) for n, tr in hands.items()}
    parts = {n: _stamped(_shifted(tr, start), noise, wide) for n, tr in parts.items()}
    hands = {n: _stamped(_shifted(tr, start), noise, wide) for n, tr in hands.items()}
    log = RecorderLog(
        tuple((p, t + start) for p, t in human.noops),
        tuple((p, t + start) for p, t in human.nudges),
        rate,
        person,
        tuple((a, b, t0 + start, t1 + start) for a, b, t0, t1 in swaps),
    )
    return Recording(source, parts, hands), log


def _first_and_last(
    person: Person, times: np.ndarray, truth
) -> tuple[dict[str, float], dict[str, float]]:
    """When each part is first touched or hidden, and when it settled for good (in view and
    at its final place); empty unless the recording starts late or ends early."""
    touched: dict[str, float] = {}
    settled: dict[str, float] = {}
    if not (person.late_start or person.early_end) or len(times) < 2:
        return touched, settled
    for name, (xyz, _, hidden) in truth.items():
        off_start = hidden | (np.linalg.norm(xyz - xyz[0], axis=1) > 0.003)
        off_end = hidden | (np.linalg.norm(xyz - xyz[-1], axis=1) > 0.003)
        touched[name] = times[np.argmax(off_start)] if off_start.any() else np.inf
        settled[name] = times[len(times) - 1 - np.argmax(off_end[::-1])] if off_end.any() else 0.0
    return touched, settled


def _seen_for(t: np.ndarray, span: float = 0.3, samples: int = 6) -> float | None:
    """The first time by which ``t`` (sorted sample times) holds ``samples`` samples over
    ``span`` s without a gap of 0.25 s (a rest the segmenter can see), or None."""
    start = 0
    for i in range(len(t)):
        if i > start and t[i] - t[i - 1] > 0.25:
            start = i
        if i - start + 1 >= samples and t[i] - t[start] >= span:
            return float(t[i])
    return None


def _late_start(parts: Mapping[str, Track], touched: Mapping[str, float], rng) -> float:
    """A late start: 0.4-0.8 s before the first part is touched or hidden, but never after
    a part's last 0.3 s and 6 samples in view in the stock before it is touched."""
    begin = min(touched.values(), default=0.0) - float(rng.uniform(0.4, 0.8))
    for name, tr in parts.items():
        seen = _seen_for(-tr.t[tr.t < touched.get(name, np.inf)][::-1])
        if seen is None:  # not seen that long in the stock (dropouts): no late start
            return -math.inf
        begin = min(begin, -seen)
    return begin


def _early_end(parts: Mapping[str, Track], settled: Mapping[str, float], rng) -> float:
    """An early end: 0.4-0.8 s after the last part settled, a hand maybe still near it, but
    never before every part has been seen at its final place for 0.3 s in 6 samples (the
    least a rest must show, docs/recordings.md)."""
    end = max(settled.values(), default=0.0) + float(rng.uniform(0.4, 0.8))
    for name, tr in parts.items():
        seen = _seen_for(tr.t[tr.t > settled.get(name, 0.0)])
        if seen is None:  # not seen that long at its final place (dropouts): no early end
            return math.inf
        end = max(end, seen)
    return end


def _between(track: Track, begin: float, end: float) -> Track:
    m = (track.t >= begin) & (track.t <= end)
    return Track(track.name, track.t[m], track.xyz[m], track.quat[m])


def _shifted(track: Track, start: float) -> Track:
    return Track(track.name, track.t + start, track.xyz, track.quat)


def _swap_identities(
    noise: Noise,
    times: np.ndarray,
    truth,
    rng,
    touched: Mapping[str, float],
    settled: Mapping[str, float],
) -> list[tuple]:
    """A tracker that swaps two parts of one type for a moment (both in view): their true
    poses exchanged on those frames. Returns (part, part, from, to) per swap."""
    if noise.swap_rate <= 0 or len(times) < 2:
        return []
    by_type: dict[str, list[str]] = {}
    for name in truth:
        by_type.setdefault(name.split("-")[0], []).append(name)
    pairs = [names for names in by_type.values() if len(names) >= 2]
    minutes = (times[-1] - times[0]) / 60.0
    out = []
    for _ in range(int(rng.poisson(noise.swap_rate * minutes))):
        names = pairs[int(rng.integers(len(pairs)))]
        a, b = (names[i] for i in rng.choice(len(names), size=2, replace=False))
        t0 = float(rng.uniform(times[0], times[-1]))
        t1 = t0 + float(rng.uniform(0.1, max(0.1, noise.swap_max)))
        (xa, ya, ha), (xb, yb, hb) = truth[a], truth[b]
        m = (times >= t0) & (times <= t1) & ~ha & ~hb
        m &= times < min(settled.get(a, np.inf), settled.get(b, np.inf))
        m &= times > min(touched.values(), default=-np.inf) + 1.0
        if not m.any():
            continue
        xa, xb, ya, yb = xa.copy(), xb.copy(), ya.copy(), yb.copy()
        xa[m], xb[m] = truth[b][0][m], truth[a][0][m]
        ya[m], yb[m] = truth[b][1][m], truth[a][1][m]
        truth[a], truth[b] = (xa, ya, ha), (xb, yb, hb)
        out.append((a, b, t0, t1))
    return out


def _stamped(track: Track, noise: Noise, rng: np.random.Generator) -> Track:
    """Each sample's stamp off its frame time by up to ``stamp_jitter`` (sorted again)."""
    if noise.stamp_jitter <= 0 or len(track) == 0:
        return track
    t = track.t + rng.uniform(-noise.stamp_jitter, noise.stamp_jitter, size=len(track))
    order = np.argsort(t, kind="stable")
    return Track(track.name, t[order], track.xyz[order], track.quat[order])


def noise_settings(noise: Noise) -> Mapping[str, object]:
    return {f.name: getattr(noise, f.name) for f in fields(noise)}
