"""Loading FOON files: this checkout's reader against another checkout's, in fresh processes.

    python benchmarks/load.py U.json [more.json ...] --against ../main [--repeats 7]

Each round loads each file once with this checkout and once with the other (``PYTHONPATH``
set to each checkout's root), one after the other, so that on a shared machine both see the
same background load; the seconds are ``load_foon`` in a fresh interpreter (imports not
counted), as in benchmarks/retrieval.py. Prints a Markdown table: the fastest and the median
of the rounds for each checkout, their ratios, and this checkout's peak resident memory.

Make the files with benchmarks/retrieval.py's ``build`` (or any ``foon-drake learn -o``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from retrieval import _LOAD  # the same measuring script as the retrieval benchmark's

HERE = Path(__file__).resolve().parent.parent


def load_once(checkout: Path, path: Path) -> dict:
    """One fresh-process ``load_foon(path)`` with ``checkout``'s code: seconds, peak MB.
    (Run in the checkout: ``python -c`` imports from the working folder first.)"""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    out = subprocess.run(
        [sys.executable, "-c", _LOAD, str(path.resolve()), "load_foon"],
        cwd=checkout,
        capture_output=True,
        text=True,
        check=True,
        env=env,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", type=Path, nargs="+")
    ap.add_argument("--against", type=Path, required=True, help="the other checkout's root")
    ap.add_argument("--repeats", type=int, default=7, help="rounds (one load each per round)")
    args = ap.parse_args()
    other = args.against.resolve()
    print(f"this checkout: {HERE}; against: {other}; {args.repeats} rounds")
    print(
        "| file | units | this min / median (s) | other min / median (s) "
        "| ratio min / median | this peak RSS (MB) | other peak RSS (MB) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    med = statistics.median
    for path in args.files:
        mine, theirs = [], []
        for _ in range(args.repeats):
            theirs.append(load_once(other, path))
            mine.append(load_once(HERE, path))
        assert {r["units"] for r in mine} == {r["units"] for r in theirs}
        a = [r["seconds"] for r in mine]
        b = [r["seconds"] for r in theirs]
        print(
            f"| {path.name} | {mine[0]['units']} | {min(a):.2f} / {med(a):.2f} "
            f"| {min(b):.2f} / {med(b):.2f} | {min(a) / min(b):.2f} / {med(a) / med(b):.2f} "
            f"| {max(r['peak_mb'] for r in mine):.0f} | {max(r['peak_mb'] for r in theirs):.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
