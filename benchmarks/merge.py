"""Merge benchmark (Algorithm 1): time to merge subgraphs into a universal FOON vs its size.

Synthetic random-walk demonstrations (8 steps each) are turned into subgraphs first (not
timed); then their merge is timed, best of 3. For comparison, the all-pairs merge of the
public FOON library (each new unit compared with every unit already merged) is timed up to
the size where it stays under ~20 s.

    python benchmarks/merge.py [--sizes 1000 5000 ...] [--seed 0]

Prints a Markdown table (used in docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import platform
import random
import time

from foon_drake.foon.demo import subgraph
from foon_drake.foon.graph import merge
from foon_drake.foon.synthetic import random_walk_demonstration


def all_pairs_merge(subgraphs):
    """Algorithm 1 as the public library implements it: a linear scan per new unit."""
    merged: list = []
    for sub in subgraphs:
        for unit in sub.units:
            if not any(unit == other for other in merged):
                merged.append(unit)
    return merged


def subgraphs_for(units_wanted: int, rng: random.Random):
    subs, seen = [], set()
    while len(seen) < units_wanted:
        sub = subgraph(random_walk_demonstration(rng, 8, f"walk_{len(subs)}"))
        subs.append(sub)
        seen.update(sub.units)
    return subs


def best_of(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t)
    return min(times), result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 5000, 10000, 20000, 50000])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}"
    )
    print(
        "| units in universal FOON | subgraphs merged | unit occurrences | hash merge (s) "
        "| all-pairs merge (s) | ratio |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    pairs_ok = True
    for size in args.sizes:
        rng = random.Random(args.seed + size)
        subs = subgraphs_for(size, rng)
        occurrences = sum(len(s) for s in subs)
        t_hash, foon = best_of(lambda subs=subs: merge(*subs))
        cell_pairs, ratio = "-", "-"
        if pairs_ok:
            t_pairs, units = best_of(lambda subs=subs: all_pairs_merge(subs), repeat=1)
            assert len(units) == len(foon)
            cell_pairs, ratio = f"{t_pairs:.3f}", f"{t_pairs / t_hash:.0f}x"
            pairs_ok = t_pairs < 20
        print(
            f"| {len(foon)} | {len(subs)} | {occurrences} | {t_hash:.4f} | {cell_pairs} "
            f"| {ratio} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
