"""Task-level sub-commands: ``learn``, ``convert``, ``show``, ``plan``, ``reproduce``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from foon_drake.errors import InputError, NoPlanError
from foon_drake.foon.model import PAPER
from foon_drake.outputs import check_output, check_output_dir, staged_dir, write_output


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("learn", help="merge demonstrations / FOONs into a universal FOON")
    p.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="demonstration .yaml, recording (.csv or ROS 2 bag directory), FOON .json or "
        "public FOON text .txt",
    )
    p.add_argument("-o", "--output", help="write the universal FOON (.json, .txt, .graphml)")
    p.add_argument("--json", action="store_true", help="print one JSON object with counts")
    p.add_argument(
        "--weights", help="weight table shown per unit (default plans/weights/paper.yaml)"
    )
    _layout_option(p)
    p.set_defaults(func=cmd_learn)

    p = subparsers.add_parser("convert", help="convert a FOON between file formats")
    p.add_argument("input")
    p.add_argument("output")
    _layout_option(p)
    p.set_defaults(func=cmd_convert)

    p = subparsers.add_parser("show", help="draw a demonstration's subgraph or a FOON")
    p.add_argument("inputs", nargs="+", metavar="INPUT")
    p.add_argument("-o", "--output", required=True, help="figure file (.svg or .png)")
    p.add_argument("--no-assembly", action="store_true", help="hide assembly-state nodes")
    p.add_argument("--title")
    _layout_option(p)
    p.set_defaults(func=cmd_show)

    p = subparsers.add_parser("plan", help="retrieve the best assembly process for a goal")
    p.add_argument("goal", help="goal file (task: and goal:)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--demos",
        nargs="+",
        metavar="DEMO",
        help="demonstrations (.yaml) or recordings (.csv, ROS 2 bag directories) to learn from",
    )
    src.add_argument("--foon", help="a universal FOON (.json or .txt)")
    p.add_argument("--weights", help="weight table (default plans/weights/paper.yaml)")
    p.add_argument("--method", choices=("exact", "paper"), default="exact")
    p.add_argument(
        "--max-trees", type=int, default=None, help="limit of the paper's tree enumeration"
    )
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument("-o", "--output", help="also write the JSON plan to this file")
    _layout_option(p)
    p.set_defaults(func=cmd_plan)

    p = subparsers.add_parser("reproduce", help="the paper's task-level experiment, Tables I-III")
    p.add_argument("--json", action="store_true")
    p.add_argument("-o", "--output-dir", help="also write the tables and Figs. 11 and 13 here")
    p.add_argument("--weights", help="weight table (default plans/weights/paper.yaml)")
    p.add_argument("--method", choices=("exact", "paper"), default="exact")
    p.set_defaults(func=cmd_reproduce)


def _layout_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--layout",
        default=None,
        help="workcell YAML whose part types and cells the inputs use (default "
        "plans/workcell.yaml, the paper's)",
    )


def _workcell(args: argparse.Namespace):
    """(the workcell of ``--layout`` or None, its names): the layout is read by the reader the
    CLI hands down (``args.load_layout``; foon_drake.foon imports no workcell code)."""
    if not getattr(args, "layout", None):
        return None, PAPER
    layout = args.load_layout(args.layout)
    return layout, layout.vocabulary


def _weights(path: str | None):
    from foon_drake.foon.weights import load_weight_table, paper_weights

    return load_weight_table(path) if path else paper_weights()


def _print_json(data: object) -> None:
    sys.stdout.write(json.dumps(data, indent=1) + "\n")


def cmd_learn(args: argparse.Namespace) -> int:
    from foon_drake.foon.io import WRITE_SUFFIXES, load_and_merge, save_foon
    from foon_drake.foon.report import format_counts

    if args.output:
        _check_foon_output(args.output, WRITE_SUFFIXES)
    layout, _ = _workcell(args)
    foon = load_and_merge(args.inputs, layout=layout, read_recording=args.read_recording)
    weights = _weights(args.weights)
    if args.output:
        save_foon(foon, args.output)
    if args.json:
        units = []
        for unit in foon.units:
            w = weights.of(unit)
            units.append(
                {
                    "unit": unit.label,
                    "kind": unit.motion.kind.value,
                    "sources": foon.sources(unit),
                    "success_rate": w.success_rate,
                    "efficiency": w.efficiency,
                    "weight_source": w.source,
                }
            )
        _print_json(
            {**foon.counts(), "inputs": list(args.inputs), "output": args.output, "units": units}
        )
    else:
        print(f"universal FOON from {len(args.inputs)} input(s): {format_counts(foon)}")
        for unit in foon.units:
            w = weights.of(unit)
            print(
                f"  {unit.motion.label:<38} {unit.motion.kind.value:<26} "
                f"W_SR={w.success_rate:.2f} W_e={w.efficiency:.2f}  "
                f"[{', '.join(foon.sources(unit))}]"
            )
        if args.output:
            print(f"written to {args.output}")
    return 0


def cmd_convert(args: argparse.Namespace) -> int:
    from foon_drake.foon.io import WRITE_SUFFIXES, load_foon, save_foon

    _check_foon_output(args.output, WRITE_SUFFIXES)
    layout, _ = _workcell(args)
    save_foon(load_foon(args.input, layout=layout, read_recording=args.read_recording), args.output)
    return 0


def _check_foon_output(path: str, suffixes: tuple[str, ...]) -> None:
    if Path(path).suffix.lower() not in suffixes:
        raise InputError(f"unknown output type (expected {', '.join(suffixes)})", path)
    check_output(path)


def cmd_show(args: argparse.Namespace) -> int:
    from foon_drake.foon.draw import draw_foon
    from foon_drake.foon.io import load_and_merge

    if Path(args.output).suffix.lower() not in (".svg", ".png"):
        raise InputError("the figure must be .svg or .png", args.output)
    check_output(args.output)
    layout, _ = _workcell(args)
    foon = load_and_merge(args.inputs, layout=layout, read_recording=args.read_recording)
    title = args.title or ", ".join(Path(p).stem for p in args.inputs)
    draw_foon(foon, args.output, title=title, show_assembly=not args.no_assembly)
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    from foon_drake.foon.demo import load_goal
    from foon_drake.foon.io import load_and_merge, load_foon
    from foon_drake.foon.report import format_counts, format_plan, retrieval_json
    from foon_drake.foon.retrieval import retrieve

    if args.output:
        check_output(args.output)
    if args.max_trees is not None and args.max_trees < 1:
        raise InputError(f"--max-trees must be at least 1, not {args.max_trees}")
    layout, vocab = _workcell(args)
    goal = load_goal(args.goal, vocab)
    weights = _weights(args.weights)
    foon = (
        load_and_merge(args.demos, layout=layout, read_recording=args.read_recording)
        if args.demos
        else load_foon(args.foon, layout=layout, read_recording=args.read_recording)
    )
    limits = {"max_trees": args.max_trees} if args.method == "paper" and args.max_trees else {}
    result = retrieve(foon, goal.state, weights, args.method, **limits)
    data = retrieval_json(goal.task, goal.state, foon, result)
    if args.output and result.plan is not None:  # exit 1 writes nothing
        write_output(args.output, json.dumps(data, indent=1) + "\n")
    if args.json:
        _print_json(data)
    else:
        print(f"task {goal.task}: goal [{goal.state.label}]")
        print(f"universal FOON: {format_counts(foon)}")
        how = (
            f"{result.trees_enumerated} task trees enumerated"
            if result.trees_enumerated is not None
            else f"{result.expansions} states expanded"
        )
        print(f"method {result.method}: {how} in {result.seconds * 1000:.1f} ms")
        if result.plan is not None:
            print(format_plan(result.plan, foon))
    if result.plan is None:
        raise NoPlanError(result.reason or "no plan")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from foon_drake.foon.experiment import format_tables, run_reproduction, weight_differences
    from foon_drake.paths import plans_dir

    weights = _weights(args.weights)
    if args.output_dir:
        check_output_dir(args.output_dir)
    rep = run_reproduction(plans_dir(), weights, args.method)
    text = format_tables(rep)
    if args.output_dir:
        with staged_dir(args.output_dir) as stage:
            _write_reproduction(rep, text, stage)
    if args.json:
        _print_json(rep.to_json())
    else:
        print(text)
        worst = weight_differences(rep)
        print(
            f"\nlargest weight difference to the paper: {worst['processes']:.4f} over every "
            f"process, {worst['averages']:.4f} in the paper's average columns"
        )
    return 0


def _write_reproduction(rep, text: str, out: Path) -> None:
    from foon_drake.foon.draw import draw_foon
    from foon_drake.foon.graph import Foon

    write_output(out / "tables.txt", text + "\n")
    write_output(out / "reproduce.json", json.dumps(rep.to_json(), indent=1) + "\n")
    figures = {
        "fig11_optimal_stacking.svg": (3, "stacking", "Fig. 11: optimal stacking"),
        "fig13_optimal_shape.svg": (3, "shape", "Fig. 13: optimal shape constructing"),
        "fig9_stage1_universal_foon.svg": (1, None, "Fig. 9: stage-1 universal FOON"),
    }
    for name, (stage, task, title) in figures.items():
        foon = rep.foons[stage]
        if task is not None:
            plan = rep.results[(stage, task)].plan
            foon = Foon({u: foon.observations(u) for u in plan.units})
        draw_foon(foon, out / name, title=title)
