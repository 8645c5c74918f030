"""Retrieval benchmark: exact A* vs the paper's Algorithm 2, by universal-FOON size.

Each FOON merges goal-directed non-expert demonstrations (foon_drake.foon.synthetic) of
``--goals`` random goals (up to 5 parts, up to 3 stacks) with random-walk demonstrations, until it
has the wanted number of units. For 8 of its goals both methods are run; the paper's method
stops at ``--paper-seconds`` per goal or ``--max-trees`` trees. Both methods' best weights
are compared wherever the paper's finishes (they must agree, or exact must be higher).

    python benchmarks/retrieval.py [--sizes 100 1000 10000 20000] [--seed 0]

Prints a Markdown table (used in docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import platform
import random
import statistics
import time

from foon_drake.errors import SearchLimitError
from foon_drake.foon.demo import subgraph
from foon_drake.foon.graph import merge
from foon_drake.foon.retrieval import retrieve_exact, retrieve_paper
from foon_drake.foon.synthetic import random_demonstration, random_goal, random_walk_demonstration
from foon_drake.foon.weights import paper_weights


def build(size: int, goals: int, rng: random.Random, kind: str):
    """``mixed``: goal-directed non-expert demos of ``goals`` goals interleaved with random
    walks; ``walks``: random walks only, the goals being where walks ended (adversarial:
    up to 8 parts, thousands of relevant units per goal)."""
    targets = [random_goal(rng) for _ in range(goals)]
    subs, units, i = [], set(), 0
    walks = []
    while len(units) < size:
        if kind == "mixed" and i % 2 == 0:
            demo = random_demonstration(rng, targets[(i // 2) % goals], f"d{i}", rng.random())
        else:
            demo = random_walk_demonstration(rng, 8, f"w{i}")
            walks.append(demo.goal)
        sub = subgraph(demo)
        subs.append(sub)
        units.update(sub.units)
        i += 1
    return merge(*subs), (targets if kind == "mixed" else walks[:goals])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 300, 1000, 3000, 10000, 20000])
    ap.add_argument("--goals", type=int, default=40)
    ap.add_argument("--queries", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--paper-seconds", type=float, default=20.0)
    ap.add_argument("--max-trees", type=int, default=2_000_000)
    ap.add_argument("--kind", choices=("mixed", "walks"), default="mixed")
    args = ap.parse_args()
    weights = paper_weights()
    print(
        f"machine: {platform.machine()}, Python {platform.python_version()}, "
        f"{args.queries} goals per size, paper's method capped at {args.paper_seconds:g} s "
        f"per goal, FOONs of kind {args.kind!r}"
    )
    print(
        "| units | exact median (s) | exact max (s) | A* expansions median / max "
        "| paper finished | paper median (s) | paper trees median / max "
        "| median paper/exact time | same optimum |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    paper_alive = True
    for size in args.sizes:
        rng = random.Random(args.seed + size)
        foon, targets = build(size, args.goals, rng, args.kind)
        exact_t, exps, paper_t, trees, ratios = [], [], [], [], []
        same, finished = 0, 0
        for goal in targets[: args.queries]:
            t = time.perf_counter()
            exact = retrieve_exact(foon, goal, weights)
            exact_t.append(time.perf_counter() - t)
            exps.append(exact.expansions)
            if not paper_alive:
                continue
            try:
                t = time.perf_counter()
                paper = retrieve_paper(
                    foon, goal, weights, max_trees=args.max_trees, max_seconds=args.paper_seconds
                )
                elapsed = time.perf_counter() - t
            except SearchLimitError:
                continue
            finished += 1
            paper_t.append(elapsed)
            trees.append(paper.trees_enumerated)
            ratios.append(elapsed / exact_t[-1])
            pw = paper.plan.integrated_weight if paper.plan else 0.0
            ew = exact.plan.integrated_weight if exact.plan else 0.0
            assert ew >= pw * (1 - 1e-9), (ew, pw)
            same += abs(ew - pw) <= 1e-12 * max(ew, 1e-300)
        finished_cell = f"{finished}/{len(exact_t)}" if paper_alive else "not run"
        paper_alive = finished > 0  # once it finishes nothing, larger FOONs are hopeless
        med = statistics.median
        paper_cells = (
            (
                f"{med(paper_t):.4f} | {med(trees):.0f} / {max(trees)} | "
                f"{med(ratios):.1f}x | {same}/{finished}"
            )
            if paper_t
            else "- | - | - | -"
        )
        print(
            f"| {len(foon)} | {med(exact_t):.4f} | {max(exact_t):.4f} | {med(exps):.0f} / "
            f"{max(exps)} | {finished_cell} | {paper_cells} |",
            flush=True,
        )
    print("\nThe paper's method is not run past the first size where it finished no goal.")


if __name__ == "__main__":
    main()
