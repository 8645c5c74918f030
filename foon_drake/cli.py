"""The ``foon-drake`` command line.

Each pipeline stage registers its own sub-commands through a ``register(subparsers)`` function
in a small ``commands`` module, so this file only wires them together. Drake-level commands
import pydrake lazily, inside the command, so the task-level commands start fast.

Exit status: 0 success, 1 no plan / goal not reached, 2 bad input or an unusable output
path (one line on stderr), 130 interrupted (Ctrl-C). docs/inputs.md lists them per command.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from foon_drake import __version__
from foon_drake.errors import FoonError, InputError, one_line
from foon_drake.interrupts import interrupted, remembering_interrupts

# Modules that contribute sub-commands, in the order they appear in ``--help``.
COMMAND_MODULES = (
    "foon_drake.foon.commands",
    "foon_drake.camera.commands",
    "foon_drake.perceive.commands",
    "foon_drake.workcell.commands",
    "foon_drake.motion.commands",
    "foon_drake.measure.commands",
    "foon_drake.execute.commands",
    "foon_drake.robot.commands",
)

EXIT_OK = 0
EXIT_NO_RESULT = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="foon-drake",
        description="Learn assembly FOONs from non-expert demonstrations and run them on a YuMi.",
    )
    parser.add_argument("--version", action="version", version=f"foon-drake {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    subparsers.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    # the task level's commands read recordings with perception's reader, handed down here
    # (foon_drake.foon imports no perception: docs/recordings.md)
    parser.set_defaults(read_recording=read_recording, load_layout=load_layout)
    return parser


def load_layout(path):
    """The workcell of a task-level command's ``--layout`` (foon_drake.workcell.layout)."""
    from foon_drake.workcell.layout import load_layout as load

    return load(path)


def read_recording(path, layout):
    """foon_drake.perceive.learn.read_recording, imported when a recording is read; in the
    shipped workcell when the command names none (``--layout``)."""
    from foon_drake.perceive.learn import read_recording as read
    from foon_drake.workcell.layout import load_layout

    return read(path, layout if layout is not None else load_layout())


def configure_logging() -> None:
    """Libraries' chatter stays off the terminal: toppra logs a warning for every path it
    cannot parameterise, which the motion level reports itself (as a TIMING failure)."""
    logging.getLogger("toppra").setLevel(logging.ERROR)


def main(argv: Sequence[str] | None = None) -> int:
    configure_logging()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with remembering_interrupts():
            code = _run(args)
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
    except Exception:
        # Ctrl-C inside a C++ binding's argument conversion comes back as another error
        # (pybind11 reports "incompatible constructor arguments"): an interrupt all the same
        if not interrupted():
            raise
        code = EXIT_INTERRUPTED
    if interrupted() or code == EXIT_INTERRUPTED:  # also when its KeyboardInterrupt was lost
        sys.stderr.write("foon-drake: interrupted\n")
        return EXIT_INTERRUPTED
    return code


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        sys.stderr.write(f"foon-drake: error: {exc}\n")
        return EXIT_BAD_INPUT
    except FoonError as exc:
        sys.stderr.write(f"foon-drake: {one_line(str(exc))}\n")
        return EXIT_NO_RESULT
    except BrokenPipeError:  # e.g. piped into `head`: not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:  # the file system changed under a running command
        where = f"{exc.filename}: " if exc.filename else ""
        reason = exc.strerror or exc.__class__.__name__
        sys.stderr.write(f"foon-drake: error: {one_line(where + reason)}\n")
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    raise SystemExit(main())
