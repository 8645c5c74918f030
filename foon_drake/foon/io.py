"""Reading and writing FOONs by file extension.

Inputs: a demonstration (``.yaml``/``.yml``, turned into its subgraph), a recording (a
``.csv`` file or a ROS 2 bag directory, read by the ``read_recording`` the caller passes -
:func:`foon_drake.perceive.learn.read_recording` segments it on the fly - so the task level
imports no perception), this project's JSON (``.json``) or the public FOON text format
(``.txt``). Outputs: ``.json``, ``.txt``, ``.graphml``. Every write is atomic.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from foon_drake.errors import InputError
from foon_drake.foon import jsonformat, jsonwriter
from foon_drake.foon.demo import Demonstration, load_demonstration, subgraph
from foon_drake.foon.graph import Foon, merge
from foon_drake.foon.model import PAPER
from foon_drake.limits import MAX_FOON_BYTES
from foon_drake.outputs import write_output
from foon_drake.readers import read_text

if TYPE_CHECKING:
    from foon_drake.workcell.layout import Workcell

# (a recording, the workcell to read it in or None) -> (its demonstration, lines that say
# which steps were inferred and how sure each is)
RecordingReader = Callable[[Path, "Workcell | None"], tuple[Demonstration, list[str]]]

READ_SUFFIXES = (".yaml", ".yml", ".json", ".txt", ".csv", "a ROS 2 bag directory")
RECORDING_SUFFIXES = (".csv", ".db3", ".mcap")


def report_to_stderr(lines: list[str]) -> None:
    """The default report of steps inferred from a recording: on stderr, ``foon-drake:`` first."""
    for line in lines:
        sys.stderr.write(f"foon-drake: {line}\n")


WRITE_SUFFIXES = (".json", ".txt", ".graphml")


def _read_text(path: Path) -> str:
    return read_text(path, "FOON file", MAX_FOON_BYTES)


def is_recording(path: str | os.PathLike[str]) -> bool:
    """A ``.csv`` file, a ROS 2 bag directory (or the ``.db3``/``.mcap`` file in one)."""
    p = Path(path)
    return p.suffix.lower() in RECORDING_SUFFIXES or p.is_dir()


def load_foon(
    path: str | os.PathLike[str],
    *,
    layout: Workcell | None = None,
    report: Callable[[list[str]], None] | None = report_to_stderr,
    read_recording: RecordingReader | None = None,
) -> Foon:
    """Read one input as a FOON (a demonstration becomes its subgraph).

    A recording is read by ``read_recording`` in ``layout`` (default plans/workcell.yaml) and
    ``report`` receives the lines saying which steps were inferred (``None``: silent). Every
    input must name only the layout's part types and cells (a FOON learned in another
    workcell is refused, naming what this one lacks).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if is_recording(p):
        if read_recording is None:
            raise InputError("a recording, but no reader of recordings was given", str(p))
        demonstration, lines = read_recording(p, layout)
        if report is not None:
            report(lines)
        return subgraph(demonstration)
    vocab = layout.vocabulary if layout is not None else PAPER
    if suffix in (".yaml", ".yml"):
        return subgraph(load_demonstration(p, vocab))
    if suffix == ".json":
        return jsonformat.loads(_read_text(p), str(p), vocab)
    if suffix == ".txt":
        from foon_drake.foon.textformat import loads_text

        return loads_text(_read_text(p), str(p), vocab)
    raise InputError(
        f"unknown input type {suffix or '(none)'!r} (expected {', '.join(READ_SUFFIXES)})", str(p)
    )


def load_and_merge(
    paths: Iterable[str | os.PathLike[str]],
    *,
    layout: Workcell | None = None,
    report: Callable[[list[str]], None] | None = report_to_stderr,
    read_recording: RecordingReader | None = None,
) -> Foon:
    """Merge the inputs in the order given (Algorithm 1); recordings as in :func:`load_foon`."""
    return merge(
        *(load_foon(p, layout=layout, report=report, read_recording=read_recording) for p in paths)
    )


def format_foon(foon: Foon, suffix: str) -> str:
    suffix = suffix.lower()
    if suffix == ".json":
        return jsonwriter.dumps(foon)
    if suffix == ".txt":
        from foon_drake.foon.textwriter import dumps_text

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
