"""The paper's task-level experiment (section V.C-D): three stages, Tables I-III.

Stage 1 merges the three stacking demonstrations, stage 2 adds the first shape-constructing
demonstration, stage 3 all six. For each stage the best stacking and shape processes are
retrieved; Tables II and III compare the raw demonstrations with the optimum of stage 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from foon_drake.foon.demo import (
    Demonstration,
    demonstrated_process,
    load_demonstration,
    load_goal,
    subgraph,
)
from foon_drake.foon.graph import Foon, merge
from foon_drake.foon.model import AssemblyState
from foon_drake.foon.process import Plan, replay_process
from foon_drake.foon.report import plan_summary
from foon_drake.foon.retrieval import RetrievalResult, retrieve
from foon_drake.foon.weights import WeightTable

STACKING_DEMOS = ("stacking_1", "stacking_2", "stacking_3")
SHAPE_DEMOS = ("shape_1", "shape_2", "shape_3")
STAGES = {1: STACKING_DEMOS, 2: (*STACKING_DEMOS, "shape_1"), 3: (*STACKING_DEMOS, *SHAPE_DEMOS)}

# The paper's published values: (units, success rate, efficiency, integrated weight).
PAPER_TABLE1 = {
    1: {"counts": (13, 12, 12), "stacking": (4, 0.693, 0.690, 0.478), "shape": None},
    2: {
        "counts": (16, 16, 16),
        "stacking": (3, 0.770, 0.812, 0.625),
        "shape": (5, 0.694, 0.621, 0.432),
    },
    3: {
        "counts": (18, 24, 24),
        "stacking": (3, 0.770, 0.812, 0.625),
        "shape": (4, 0.772, 0.772, 0.595),
    },
}
PAPER_TABLE2 = {  # shape constructing
    "demos": [(5, 0.694, 0.621, 0.432), (5, 0.694, 0.656, 0.456), (6, 0.696, 0.696, 0.485)],
    "average": (5.33, 0.695, 0.658, 0.457),
    "optimized": (4, 0.772, 0.772, 0.595),
}
PAPER_TABLE3 = {  # stacking
    "demos": [(4, 0.693, 0.690, 0.478), (4, 0.616, 0.081, 0.050), (5, 0.520, 0.061, 0.032)],
    "average": (4.33, 0.609, 0.280, 0.187),
    "optimized": (3, 0.770, 0.812, 0.625),
}
FIELDS = ("functional_units", "success_rate", "efficiency", "integrated_weight")


def _paper_dict(values: tuple | None) -> dict[str, float] | None:
    return None if values is None else dict(zip(FIELDS, values, strict=True))


@dataclass
class Reproduction:
    stages: list[dict[str, Any]]  # per stage: counts, results per task
    demo_plans: dict[str, Plan]  # demonstration name -> its own process
    goals: dict[str, AssemblyState]
    foons: dict[int, Foon]
    results: dict[tuple[int, str], RetrievalResult]

    def table1(self) -> list[dict[str, Any]]:
        rows = []
        for stage in self.stages:
            rows.append(
                {
                    "stage": stage["stage"],
                    **stage["counts"],
                    "stacking": plan_summary(self.results[(stage["stage"], "stacking")].plan),
                    "shape": plan_summary(self.results[(stage["stage"], "shape")].plan),
                }
            )
        return rows

    def _demo_table(self, names: tuple[str, ...], task: str) -> dict[str, Any]:
        demos = [plan_summary(self.demo_plans[n]) for n in names]
        average = {k: sum(d[k] for d in demos) / len(demos) for k in FIELDS}
        optimized = plan_summary(self.results[(3, task)].plan)
        return {"demos": demos, "average": average, "optimized": optimized}

    def table2(self) -> dict[str, Any]:
        return self._demo_table(SHAPE_DEMOS, "shape")

    def table3(self) -> dict[str, Any]:
        return self._demo_table(STACKING_DEMOS, "stacking")

    def to_json(self) -> dict[str, Any]:
        return {
            "table1": self.table1(),
            "table2": self.table2(),
            "table3": self.table3(),
            "paper": {
                "table1": [
                    {
                        "stage": s,
                        "object_state_nodes": v["counts"][0],
                        "motion_nodes": v["counts"][1],
                        "functional_units": v["counts"][2],
                        "stacking": _paper_dict(v["stacking"]),
                        "shape": _paper_dict(v["shape"]),
                    }
                    for s, v in PAPER_TABLE1.items()
                ],
                "table2": {
                    "demos": [_paper_dict(d) for d in PAPER_TABLE2["demos"]],
                    "average": _paper_dict(PAPER_TABLE2["average"]),
                    "optimized": _paper_dict(PAPER_TABLE2["optimized"]),
                },
                "table3": {
                    "demos": [_paper_dict(d) for d in PAPER_TABLE3["demos"]],
                    "average": _paper_dict(PAPER_TABLE3["average"]),
                    "optimized": _paper_dict(PAPER_TABLE3["optimized"]),
                },
            },
        }


def run_reproduction(plans_dir: Path, weights: WeightTable, method: str = "exact") -> Reproduction:
    demos: dict[str, Demonstration] = {
        n: load_demonstration(plans_dir / "demos" / f"{n}.yaml")
        for n in (*STACKING_DEMOS, *SHAPE_DEMOS)
    }
    goals = {t: load_goal(plans_dir / "tasks" / f"{t}.yaml").state for t in ("stacking", "shape")}
    subgraphs = {n: subgraph(d) for n, d in demos.items()}
    demo_plans = {
        n: replay_process(demonstrated_process(d), d.goal, weights) for n, d in demos.items()
    }
    stages, foons, results = [], {}, {}
    for stage, names in STAGES.items():
        foon = merge(*(subgraphs[n] for n in names))
        foons[stage] = foon
        counts = foon.counts()
        stages.append(
            {
                "stage": stage,
                "demos": list(names),
                "counts": {
                    "object_state_nodes": counts["object_state_nodes"],
                    "motion_nodes": counts["motion_nodes"],
                    "functional_units": counts["functional_units"],
                },
            }
        )
        for task, goal in goals.items():
            results[(stage, task)] = retrieve(foon, goal, weights, method)
    return Reproduction(stages, demo_plans, goals, foons, results)


# -- printing side by side -------------------------------------------------------------------


TOLERANCE = 0.001  # the paper prints 3 decimals; differences up to this are rounding


def _cell(ours: float | None, paper: float | None, digits: int = 3) -> str:
    """``ours (paper, ours-paper)``; ``!`` marks a difference above :data:`TOLERANCE`."""
    if ours is None or paper is None:
        return "None" if ours is None and paper is None else f"{ours} (paper {paper}) !"
    diff = ours - paper
    if digits == 0 and float(ours).is_integer() and float(paper).is_integer():
        return f"{int(ours)} ({int(paper)}, {int(diff):+d}{' !' if diff else ''})"
    tol = TOLERANCE if digits == 3 else 0.5 * 10**-digits
    mark = " !" if abs(diff) > tol + 1e-12 else ""
    return f"{ours:.3f} ({paper:.{digits}f}, {diff:+.3f}{mark})"


def _rows_to_text(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    line = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True))  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths]), *map(line, rows)])


def format_tables(rep: Reproduction) -> str:
    """Tables I-III as text: each cell ``ours (paper, ours-paper)``; ``!`` marks a cell
    that differs by more than the paper's rounding."""
    out = [
        "Table I - assembly process optimisation at each stage of the universal FOON",
        "cells: ours (paper, ours - paper); ! marks a difference above 0.001",
    ]
    header = [
        "stage",
        "object states",
        "motions",
        "units",
        "stacking: units",
        "W_SR",
        "W_e",
        "W_I",
        "shape: units",
        "W_SR",
        "W_e",
        "W_I",
    ]
    rows = []
    for row in rep.table1():
        paper = PAPER_TABLE1[row["stage"]]
        cells = [str(row["stage"])]
        for i, key in enumerate(("object_state_nodes", "motion_nodes", "functional_units")):
            ours, theirs = row[key], paper["counts"][i]
            cells.append(f"{ours} ({theirs}, {ours - theirs:+d}{'' if ours == theirs else ' !'})")
        for task in ("stacking", "shape"):
            ours = row[task]
            theirs = paper[task]
            for j, key in enumerate(FIELDS):
                cells.append(
                    _cell(
                        None if ours is None else ours[key],
                        None if theirs is None else theirs[j],
                        3 if j else 0,
                    )
                )
        rows.append(cells)
    out.append(_rows_to_text(header, rows))
    for title, table, paper in (
        (
            "Table II - raw demonstrations vs optimised solution, shape constructing",
            rep.table2(),
            PAPER_TABLE2,
        ),
        (
            "Table III - raw demonstrations vs optimised solution, stacking",
            rep.table3(),
            PAPER_TABLE3,
        ),
    ):
        out += ["", title]
        header = ["item", "1st", "2nd", "3rd", "average", "optimised"]
        names = {
            "functional_units": "No. of actions",
            "success_rate": "success rate",
            "efficiency": "efficient weight",
            "integrated_weight": "integrated weight",
        }
        rows = []
        for j, key in enumerate(FIELDS):
            cells = [names[key]]
            digits = 3 if j else 0
            for d, p in zip(table["demos"], paper["demos"], strict=True):
                cells.append(_cell(d[key], p[j], digits))
            cells.append(_cell(table["average"][key], paper["average"][j], 3 if j else 2))
            cells.append(_cell(table["optimized"][key], paper["optimized"][j], digits))
            rows.append(cells)
        out.append(_rows_to_text(header, rows))
    return "\n".join(out)


def weight_differences(rep: Reproduction) -> dict[str, float]:
    """The largest |ours - paper| over the weights (W_SR, W_e, W_I) of Tables I-III, split into
    the per-process cells and the paper's "average" columns of Tables II-III."""
    worst = {"processes": 0.0, "averages": 0.0}

    def compare(ours: dict | None, theirs: tuple | None, kind: str) -> None:
        if ours is None or theirs is None:
            if (ours is None) != (theirs is None):
                worst[kind] = math.inf
            return
        for j, key in enumerate(FIELDS[1:], start=1):
            worst[kind] = max(worst[kind], abs(ours[key] - theirs[j]))

    for row in rep.table1():
        for task in ("stacking", "shape"):
            compare(row[task], PAPER_TABLE1[row["stage"]][task], "processes")
    for table, paper in ((rep.table2(), PAPER_TABLE2), (rep.table3(), PAPER_TABLE3)):
        for d, p in zip(table["demos"], paper["demos"], strict=True):
            compare(d, p, "processes")
        compare(table["optimized"], paper["optimized"], "processes")
        compare(table["average"], paper["average"], "averages")
    return worst
