"""Segmentation benchmark: accuracy at the noise limits, and time for a long recording.

Accuracy: ``--recordings`` random non-expert demonstrations (4-14 steps of all four actions on
up to 9 cells, stacks up to the layout's 3 levels, the stock's 12 parts), each recorded by the
simulated human at the ``limit`` noise preset (3 mm / 3 deg noise, 15-60 Hz with 20 % jitter,
dropouts and bursts up to 1 s, 5 cm outliers, parts 15 mm off centre and rotated, nudges of up
to 10 mm, no-op lifts) and segmented. A recording is exact when its inferred steps equal the
demonstration's; a step is exact when it equals the demonstration's step at the same index (a
recording that fails to segment counts all its steps as wrong).

Timing: a 60 s recording at 30 Hz with 12 parts and two hands (a random demonstration long
enough to fill 60 s), segmented ``--repeat`` times on one core; the best time is reported,
and the time to read it from CSV.

    python benchmarks/segment.py [--recordings 500] [--seed 0] [--repeat 5] [--noise SPEC]

Prints a Markdown summary (used in docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import platform
import random
import tempfile
import time
from collections import Counter
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.perceive.csvformat import read_csv, write_csv
from foon_drake.perceive.recorder import Noise, random_recordable_demonstration, record
from foon_drake.perceive.segment import segment
from foon_drake.workcell.layout import MAX_LEVEL, load_layout


def accuracy(count: int, seed: int, noise: Noise) -> dict:
    layout = load_layout()
    exact_recordings = exact_steps = total_steps = 0
    actions: Counter[str] = Counter()
    failures: list[str] = []
    rates = []
    for i in range(count):
        rng = random.Random(seed * 100_003 + i)
        demo = random_recordable_demonstration(rng, rng.randint(4, 14), layout, f"bench_{i}")
        actions.update(s.action.value for s in demo.steps)
        want = [s.as_dict() for s in demo.steps]
        total_steps += len(want)
        recording, log = record(demo, layout, noise, seed=seed * 100_003 + i)
        rates.append(log.frame_rate)
        try:
            got = [s.step.as_dict() for s in segment(recording, layout).steps]
        except InputError as exc:
            failures.append(f"recording {i}: {exc}")
            continue
        exact_steps += sum(1 for a, b in zip(got, want, strict=False) if a == b)
        if got == want:
            exact_recordings += 1
        else:
            failures.append(f"recording {i}: {len(got)} steps inferred, {len(want)} demonstrated")
    return {
        "recordings": count,
        "exact_recordings": exact_recordings,
        "steps": total_steps,
        "exact_steps": exact_steps,
        "actions": dict(actions),
        "failures": failures,
        "rates": (min(rates), max(rates)),
    }


def long_recording(seed: int, repeat: int) -> dict:
    layout = load_layout()
    noise = Noise(rate_hz=(30.0, 30.0))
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recordings", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--noise", default="limit", help="recorder noise (docs/recordings.md)")
    ap.add_argument("--no-timing", action="store_true", help="accuracy only")
    args = ap.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}"
    )
    t0 = time.perf_counter()
    acc = accuracy(args.recordings, args.seed, Noise.parse(args.noise))
    wall = time.perf_counter() - t0
    n, s = acc["recordings"], acc["steps"]
    print(f"\naccuracy, noise {args.noise!r} ({n} recordings, {wall:.0f} s to record and segment)")
    print(
        f"stacks up to {MAX_LEVEL} levels (the layout's maximum), frame rates "
        f"{acc['rates'][0]:.0f}-{acc['rates'][1]:.0f} Hz; actions: {acc['actions']}\n"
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
    for failure in acc["failures"]:
        print(f"  - {failure}")
    if args.no_timing:
        return
    long = long_recording(args.seed, args.repeat)
    print(
        f"\nlong recording: {long['duration']:.1f} s at 30 Hz, {long['parts']} parts + "
        f"{long['hands']} hands, {long['samples']} samples, {long['steps']} steps"
    )
    print(
        f"| segmentation (best of {args.repeat}, one core) | {long['segment_s']:.3f} s | < 0.5 s |"
    )
    print(f"| reading it from CSV (best of {args.repeat}) | {long['read_csv_s']:.3f} s | |")


if __name__ == "__main__":
    main()
