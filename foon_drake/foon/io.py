"""Reading and writing FOONs by file extension.

Inputs: a demonstration (``.yaml``/``.yml``, turned into its subgraph), this project's JSON
(``.json``) or the public FOON text format (``.txt``). Outputs: ``.json``, ``.txt``,
``.graphml``. Every write is atomic.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.foon import jsonformat
from foon_drake.foon.demo import load_demonstration, subgraph
from foon_drake.foon.graph import Foon, merge
from foon_drake.outputs import write_output
from foon_drake.readers import read_text

READ_SUFFIXES = (".yaml", ".yml", ".json", ".txt")
WRITE_SUFFIXES = (".json", ".txt", ".graphml")


def _read_text(path: Path) -> str:
    return read_text(path, "FOON file")


def load_foon(path: str | os.PathLike[str]) -> Foon:
    """Read one input file as a FOON (a demonstration becomes its subgraph)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return subgraph(load_demonstration(p))
    if suffix == ".json":
        return jsonformat.loads(_read_text(p), str(p))
    if suffix == ".txt":
        from foon_drake.foon.textformat import loads_text

        return loads_text(_read_text(p), str(p))
    raise InputError(
        f"unknown input type {suffix or '(none)'!r} (expected {', '.join(READ_SUFFIXES)})", str(p)
    )


def load_and_merge(paths: Iterable[str | os.PathLike[str]]) -> Foon:
    """Merge the inputs in the order given (Algorithm 1)."""
    return merge(*(load_foon(p) for p in paths))


def format_foon(foon: Foon, suffix: str) -> str:
    suffix = suffix.lower()
    if suffix == ".json":
        return jsonformat.dumps(foon)
    if suffix == ".txt":
        from foon_drake.foon.textformat import dumps_text

        return dumps_text(foon)
    if suffix == ".graphml":
        from foon_drake.foon.graphml import dumps_graphml

        return dumps_graphml(foon)
    raise ValueError(suffix)


def save_foon(foon: Foon, path: str | os.PathLike[str]) -> None:
    """Write ``foon`` in the format named by the extension, atomically."""
    p = Path(path)
    if p.suffix.lower() not in WRITE_SUFFIXES:
        raise InputError(
            f"unknown output type {p.suffix or '(none)'!r} (expected {', '.join(WRITE_SUFFIXES)})",
            str(p),
        )
    write_output(p, format_foon(foon, p.suffix))
