"""Atomic file output: write to a temporary file beside the target, then rename.

A crash or an error half-way never leaves a half-written output, and an old file at the
target stays untouched until the new one is complete. The output-path policy
(:mod:`foon_drake.outputs`, docs/inputs.md) is applied here, to every write:

* a symlink is written *through*: its target is replaced, the link itself stays;
* an existing target must be a regular file - a folder, FIFO, device or socket is refused
  with :class:`~foon_drake.errors.OutputError` and left as it was;
* a replaced file keeps its permission bits; a new one gets the usual ``0666 & ~umask``.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from foon_drake.errors import OutputError
from foon_drake.interrupts import raise_if_interrupted

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def file_kind(mode: int) -> str:
    """'a folder', 'a FIFO', ... for a non-regular ``st_mode``."""
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def resolve_target(path: str | os.PathLike[str]) -> Path:
    """The file a write to ``path`` replaces: symlinks followed, an existing target regular."""
    target = Path(os.path.realpath(path))
    try:
        info = os.stat(target)
    except (FileNotFoundError, NotADirectoryError):  # a new file (its folder is checked later)
        return target
    except OSError as exc:
        raise OutputError(f"cannot write: {exc.strerror}", str(path)) from None
    if not stat.S_ISREG(info.st_mode):
        raise OutputError(
            f"is {file_kind(info.st_mode)}, not a regular file (foon-drake writes only regular "
            "files and leaves anything else as it is)",
            str(path),
        )
    return target


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w") -> Iterator[IO]:
    """Open a temporary file for writing; on success rename it onto ``path``."""
    target = resolve_target(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        keep_mode: int | None = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        keep_mode = None
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        encoding = None if "b" in mode else "utf-8"
        with os.fdopen(fd, mode, encoding=encoding) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        raise_if_interrupted()  # a swallowed Ctrl-C still writes nothing
        # mkstemp makes 0600; use the replaced file's mode, or the usual one
        os.chmod(tmp_name, keep_mode if keep_mode is not None else 0o666 & ~_umask())
        os.replace(tmp_name, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    with atomic_write(path, "w") as handle:
        handle.write(text)


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    with atomic_write(path, "wb") as handle:
        handle.write(data)
