"""``foon-drake workcell``: the reachability table and a Meshcat HTML of the workcell."""

from __future__ import annotations

import argparse
import json
import sys
import time


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "workcell",
        help="check the YuMi workcell: reachability table, Meshcat HTML",
        description=(
            "Load the workcell (YuMi, bench, stock, 3x3 grid), solve collision-free top-down "
            "IK for every stock slot and every grid cell at stack levels 1-3 with each arm, "
            "and print the table (yaws reached / tried)."
        ),
    )
    p.add_argument("--layout", default=None, help="workcell YAML (default plans/workcell.yaml)")
    p.add_argument("--html", metavar="OUT", default=None, help="write a standalone Meshcat HTML")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.add_argument(
        "--first-only",
        action="store_true",
        help="stop at the first reachable yaw per target and arm (faster)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from foon_drake.outputs import check_output, write_output
    from foon_drake.workcell.layout import DEFAULT_LAYOUT, load_layout

    if args.html:
        check_output(args.html)  # before the minute of IK, not after
    layout = load_layout(args.layout or DEFAULT_LAYOUT)

    from foon_drake.drakelog import route_drake_logging

    route_drake_logging()
    from foon_drake.workcell.reach import format_table, reachability, table_json

    start = time.perf_counter()
    entries = reachability(layout, first_only=args.first_only)
    seconds = time.perf_counter() - start
    if args.html:
        from foon_drake.workcell.viz import workcell_html

        write_output(args.html, workcell_html(layout), keep=True)
    unreachable = sorted(
        {(e.target, e.level) for e in entries}
        - {(e.target, e.level) for e in entries if e.reachable}
    )
    if args.json:
        doc = {
            "layout": layout.source,
            "seconds": round(seconds, 2),
            "entries": table_json(entries),
            "unreachable": [f"{t}@{lvl}" for t, lvl in unreachable],
        }
        sys.stdout.write(json.dumps(doc, indent=1) + "\n")
    else:
        sys.stdout.write(format_table(entries) + "\n")
        sys.stdout.write(
            f"{len(entries)} target/arm pairs in {seconds:.1f} s; "
            f"unreachable by both arms: {len(unreachable)}\n"
        )
        if args.html:
            sys.stdout.write(f"wrote {args.html}\n")
    return 0 if not unreachable else 1
