"""Segmentation benchmark: accuracy on recordings never looked at while tuning, and time.

Accuracy: ``--recordings`` random non-expert demonstrations (4-14 steps of all four actions on
up to 9 cells, stacks up to the layout's 3 levels, the stock's 12 parts), each recorded by the
simulated human at a noise preset and segmented. A recording is exact when its inferred steps
equal the demonstration's; a step is exact when it equals the demonstration's step at the
same index (a refused recording counts all its steps as wrong).

Seeds are split: recording ``i`` of the **tune** split uses seed ``i * 100003`` (the cases
looked at while the segmenter was written and tuned), recording ``i`` of the **held-out**
split seed ``(HELD_OUT + i) * 100003`` - never looked at while tuning; report those.

Presets: ``wide`` (every behaviour of docs/recordings.md "People and trackers" drawn per
recording, at its stated limit: hovering and lingering hands 0-3 s, carries of 0.6-4 s,
approach from any side, late starts and early ends, motion capture or camera, no hand, one
hand, 15-120 Hz, stamp jitter, identity swaps), the same without any hand track, and
``limit`` (today's model of one human and tracker at the noise limits).

Timing: a 60 s recording with 12 parts and two hands (a random demonstration long enough to
fill 60 s) at 30 Hz and at 120 Hz, segmented ``--repeat`` times on one core; the best time,
and the time to read it from CSV.

    python benchmarks/segment.py [--split held-out] [--recordings 500] [--repeat 5]
    python benchmarks/segment.py --noise SPEC   # one preset only

Prints a Markdown summary (used in docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import platform
import random
import tempfile
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.perceive.csvformat import read_csv, write_csv
from foon_drake.perceive.random_demos import random_recordable_demonstration
from foon_drake.perceive.recorder import Noise, record
from foon_drake.perceive.segment import segment
from foon_drake.workcell.layout import MAX_LEVEL, load_layout

# First recording index of the held-out split. 1_000_000 was held out first, run once midway
# (98.4 % exact) and retired because its failure messages were read; 2_000_000 (reported on
# 2026-12-20) and 3_000_000 (run once on 2026-12-25 midway) were retired the same way;
# 4_000_000 has not been looked at (docs/benchmarks.md, "Segmentation").
HELD_OUT = 4_000_000
SPLITS = {
    "tune": 0,
    "held-out": HELD_OUT,
    "retired": 1_000_000,
    "retired-2": 2_000_000,
    "retired-3": 3_000_000,
}


def accuracy(count: int, first: int, noise: Noise) -> dict:
    layout = load_layout()
    exact_recordings = exact_steps = total_steps = refused = low = 0
    actions: Counter[str] = Counter()
    failures: list[str] = []
    rates = []
    for i in range(first, first + count):
        seed = i * 100_003
        rng = random.Random(seed)
        demo = random_recordable_demonstration(rng, rng.randint(4, 14), layout, f"bench_{i}")
        actions.update(s.action.value for s in demo.steps)
        want = [s.as_dict() for s in demo.steps]
        total_steps += len(want)
        recording, log = record(demo, layout, noise, seed=seed)
        rates.append(log.frame_rate)
        try:
            seg = segment(recording, layout)
        except InputError as exc:
            refused += 1
            failures.append(f"recording {i}: refused: {exc.message}")
            continue
        got = [s.step.as_dict() for s in seg.steps]
        low += sum(s.low_confidence for s in seg.steps)
        exact_steps += sum(1 for a, b in zip(got, want, strict=False) if a == b)
        if got == want:
            exact_recordings += 1
        else:
            failures.append(f"recording {i}: {len(got)} steps inferred, {len(want)} demonstrated")
    return {
        "recordings": count,
        "exact_recordings": exact_recordings,
        "refused": refused,
        "steps": total_steps,
        "exact_steps": exact_steps,
        "low_confidence_steps": low,
        "actions": dict(actions),
        "failures": failures,
        "rates": (min(rates), max(rates)),
    }


def long_recording(seed: int, repeat: int, rate: float) -> dict:
    layout = load_layout()
    noise = Noise(rate_hz=(rate, rate))
    rng = random.Random(seed)
    steps = 12
    while True:
        demo = random_recordable_demonstration(rng, steps, layout, "long")
        recording, _ = record(demo, layout, noise, seed=seed)
        if recording.end - recording.start >= 60.0:
            break
        steps += 2
    best = min(_timed(lambda: segment(recording, layout)) for _ in range(repeat))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "long.csv"
        write_csv(recording, path)
        read = min(_timed(lambda: read_csv(path)) for _ in range(repeat))
    return {
        "duration": recording.end - recording.start,
        "samples": recording.sample_count(),
        "parts": len(recording.parts),
        "hands": len(recording.hands),
        "steps": len(demo.steps),
        "segment_s": best,
        "read_csv_s": read,
    }


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def _report(name: str, acc: dict, wall: float) -> None:
    n, s = acc["recordings"], acc["steps"]
    print(f"\n{name}: {n} recordings, {wall:.0f} s to record and segment")
    print(
        f"stacks up to {MAX_LEVEL} levels, frame rates {acc['rates'][0]:.0f}-"
        f"{acc['rates'][1]:.0f} Hz; actions: {acc['actions']}\n"
    )
    print("| measure | result | target |")
    print("|---|---|---|")
    print(
        f"| recordings with every step exact | {acc['exact_recordings']}/{n} "
        f"({100 * acc['exact_recordings'] / n:.1f} %) | >= 99 % |"
    )
    print(
        f"| steps exact | {acc['exact_steps']}/{s} ({100 * acc['exact_steps'] / s:.2f} %) "
        "| >= 99.8 % |"
    )
    print(
        f"| recordings refused | {acc['refused']}/{n} ({100 * acc['refused'] / n:.1f} %) "
        "| <= 0.5 % |"
    )
    print(f"| steps flagged low confidence | {acc['low_confidence_steps']} | |")
    for failure in acc["failures"]:
        print(f"  - {failure}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recordings", type=int, default=500)
    ap.add_argument("--split", choices=sorted(SPLITS), default="held-out")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0, help="seed of the long recording")
    ap.add_argument("--noise", help="one recorder preset/spec only (docs/recordings.md)")
    ap.add_argument("--no-timing", action="store_true", help="accuracy only")
    args = ap.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}"
        f"; split {args.split} (recordings {SPLITS[args.split]}..)"
    )
    wide = Noise.preset("wide")
    presets = (
        {args.noise: Noise.parse(args.noise)}
        if args.noise
        else {
            "wide": wide,
            "wide, no hand tracks": replace(wide, hands=False),
            "limit": Noise.preset("limit"),
        }
    )
    for name, noise in presets.items():
        t0 = time.perf_counter()
        acc = accuracy(args.recordings, SPLITS[args.split], noise)
        _report(name, acc, time.perf_counter() - t0)
    if args.no_timing:
        return
    for rate in (30.0, 120.0):
        long = long_recording(args.seed, args.repeat, rate)
        print(
            f"\nlong recording: {long['duration']:.1f} s at {rate:.0f} Hz, {long['parts']} parts "
            f"+ {long['hands']} hands, {long['samples']} samples, {long['steps']} steps"
        )
        print(
            f"| segmentation (best of {args.repeat}, one core) | {long['segment_s']:.3f} s "
            "| < 0.5 s |"
        )
        print(f"| reading it from CSV (best of {args.repeat}) | {long['read_csv_s']:.3f} s | |")


if __name__ == "__main__":
    main()
