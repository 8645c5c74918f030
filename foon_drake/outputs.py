"""Output paths: checked before the work starts, written atomically, never harmed.

The policy (docs/inputs.md, "Outputs"), for every ``-o``/``--html``/``OUT`` of every command:

* **Checked first.** :func:`check_output` (a file) and :func:`check_output_dir` (a folder)
  run before any long work: the target must be a regular file (or a folder, for ``-o DIR``)
  or not exist yet, and the nearest existing folder must accept a new file - tested by
  creating and removing a probe file, so a read-only file system, ``/proc`` or a folder
  without write permission is refused up front. Missing folders are created only when the
  result is written.
* **Symlinks are written through**: the file the link points to is replaced atomically and
  the link stays; a link to a FIFO, device or folder is refused like the thing itself.
* **Non-regular targets are refused** (a FIFO, a device such as ``/dev/full``, a socket, a
  folder where a file is expected) and left exactly as they were; so is a read-only file.
* **Finished work is never lost**: when the final write fails after long work
  (:func:`write_output` with ``keep=True``), the result goes to the temporary folder and the
  one-line error says where.
* **Output folders are staged** (:func:`staged_dir`): files are written into a hidden
  ``.foon-drake-incomplete-*`` folder inside the output folder and moved into place only
  when the command has finished (the report last). An interrupted or failed run leaves
  nothing new: the staging folder is removed, and an output folder the run created is
  removed again if it is empty.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import signal
import stat
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

from foon_drake.atomic import file_kind, resolve_target, write_bytes_atomic
from foon_drake.errors import OutputError
from foon_drake.interrupts import raise_if_interrupted

STAGE_PREFIX = ".foon-drake-incomplete-"
# Written last, in this order, when a staged folder is committed: a report exists only when
# everything it links to is in place.
COMMIT_LAST = ("report.md", "report.json")


def _reason(exc: OSError) -> str:
    return exc.strerror or exc.__class__.__name__


def _existing_ancestor(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            return candidate
    return Path("/")


def _probe(folder: Path, shown: str) -> None:
    """Create and remove a file in ``folder``: the only test that is right for root, for
    read-only file systems and for ``/proc`` alike.  A folder whose mode has no write bit at
    all is refused before that, for root too (root may write there, but whoever made it
    read-only did not want it written)."""
    try:
        mode = os.stat(folder).st_mode
    except OSError as exc:
        raise OutputError(f"cannot write in {folder}: {_reason(exc)}", shown) from None
    if not mode & 0o222:
        raise OutputError(
            f"cannot write in {folder}: a read-only folder ({stat.filemode(mode)})", shown
        )
    try:
        fd, name = tempfile.mkstemp(prefix=".foon-drake-probe-", dir=folder)
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise OutputError(f"cannot write in {folder}: {_reason(exc)}", shown) from None


def _check_parent(target: Path, shown: str) -> None:
    ancestor = _existing_ancestor(target.parent)
    if not ancestor.is_dir():
        raise OutputError(f"{ancestor} is not a folder", shown)
    _probe(ancestor, shown)


def check_output(path: str | os.PathLike[str]) -> Path:
    """Check a file output before the work; returns the file that will be written.

    Raises :class:`OutputError` (one line, exit 2) for an unusable path.
    """
    shown = str(path)
    if not shown or shown.endswith(("/", os.sep)):
        raise OutputError("names a folder, not a file", shown or "''")
    target = resolve_target(path)
    if target.exists() and not os.access(target, os.W_OK):
        raise OutputError("the file is read-only (foon-drake does not replace it)", shown)
    _check_parent(target, shown)
    return target


def check_output_dir(path: str | os.PathLike[str]) -> Path:
    """Check an output folder before the work; returns it resolved (symlinks followed)."""
    shown = str(path)
    if not shown:
        raise OutputError("empty output folder name", "''")
    target = Path(os.path.realpath(path))
    try:
        info = os.stat(target)
    except FileNotFoundError:
        _check_parent(target, shown)
        return target
    except OSError as exc:
        raise OutputError(f"cannot use as output folder: {_reason(exc)}", shown) from None
    if not stat.S_ISDIR(info.st_mode):
        kind = "a file" if stat.S_ISREG(info.st_mode) else file_kind(info.st_mode)
        raise OutputError(f"is {kind}, not a folder", shown)
    _probe(target, shown)
    return target


def _keep(data: bytes, name: str) -> Path | None:
    try:
        fd, kept = tempfile.mkstemp(prefix="foon-drake-kept-", suffix=f"-{name}")
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        return Path(kept)
    except OSError:
        return None


def write_output(path: str | os.PathLike[str], data: str | bytes, *, keep: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically; on failure raise a one-line OutputError.

    With ``keep`` (finished long work) the data is first saved in the temporary folder and
    the error says where.
    """
    raw = data.encode("utf-8") if isinstance(data, str) else data
    try:
        write_bytes_atomic(path, raw)
    except OutputError as exc:
        if not keep:
            raise
        kept = _keep(raw, Path(path).name)
        raise OutputError(f"{exc.message}{_kept_note(kept)}", exc.source) from None
    except OSError as exc:
        kept = _keep(raw, Path(path).name) if keep else None
        note = _kept_note(kept) if keep else ""
        raise OutputError(f"cannot write: {_reason(exc)}{note}", str(path)) from None
    return Path(path)


def _kept_note(kept: Path | None) -> str:
    return f"; the result is kept in {kept}" if kept else "; the result could not be kept"


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold Ctrl-C while files are moved into place (re-raised afterwards)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        if callable(previous):
            previous(signal.SIGINT, None)  # remembered by foon_drake.interrupts
        raise KeyboardInterrupt


def _commit(stage: Path, out: Path, shown: str) -> list[Path]:
    names = sorted(p.name for p in stage.iterdir())
    names.sort(key=lambda n: COMMIT_LAST.index(n) + 1 if n in COMMIT_LAST else 0)
    moved = []
    with _sigint_deferred():
        try:
            for name in names:
                source = stage / name
                target = resolve_target(out / name)
                try:
                    os.replace(source, target)
                except OSError as exc:  # a symlink onto another file system
                    if exc.errno != errno.EXDEV:
                        raise
                    write_bytes_atomic(target, source.read_bytes())
                    source.unlink()
                moved.append(target)
            stage.rmdir()
        except OSError as exc:
            raise OutputError(
                f"cannot move the results into place: {_reason(exc)}; the unmoved files are "
                f"kept in {stage}",
                shown,
            ) from None
        except OutputError as exc:
            raise OutputError(
                f"{exc.source}: {exc.message}; the unmoved files are kept in {stage}", shown
            ) from None
    return moved


@contextlib.contextmanager
def staged_dir(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A staging folder for a command whose outputs go to the folder ``path``.

    Yields the staging folder; when the block ends normally its files are moved into
    ``path`` (``report.md``, ``report.json`` last). On an exception (including Ctrl-C) the
    staging folder is removed, and so are the folders this call created, so nothing new is
    left. Call :func:`check_output_dir` (and check the inputs) before entering.
    """
    shown = str(path)
    out = check_output_dir(path)
    created = [p for p in (out, *out.parents) if not os.path.lexists(p)]
    try:
        out.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=STAGE_PREFIX, dir=out))
    except OSError as exc:
        _remove_empty(created)
        raise OutputError(f"cannot create the output folder: {_reason(exc)}", shown) from None
    try:
        yield stage
        raise_if_interrupted()  # a Ctrl-C whose exception was swallowed moves nothing
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        _remove_empty(created)
        raise
    _commit(stage, out, shown)


def _remove_empty(folders: list[Path]) -> None:
    for folder in folders:  # deepest first
        with contextlib.suppress(OSError):
            folder.rmdir()
