"""Ctrl-C that cannot be lost.

Python delivers SIGINT as a ``KeyboardInterrupt`` raised wherever the main thread happens to
be. When that is inside a callback whose exceptions Python swallows (an at-fork hook of
``logging`` when a worker process starts, a ``__del__``, a weakref callback) the interrupt
is lost - Python prints "Exception ignored" - and the command carries on as if Ctrl-C had
never been pressed. The handler installed here also remembers the interrupt: outputs are never moved
into place after it (:mod:`foon_drake.outputs` asks :func:`interrupted`), long loops call
:func:`raise_if_interrupted`, and the CLI exits 130 whatever happened to the exception.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator

__all__ = [
    "interrupted",
    "raise_if_interrupted",
    "remembering_interrupts",
    "signalling_interrupts",
]

_SEEN = threading.Event()


def _on_sigint(signum: int, frame: object) -> None:
    _SEEN.set()
    raise KeyboardInterrupt


def interrupted() -> bool:
    """Whether Ctrl-C was pressed during the current command."""
    return _SEEN.is_set()


def raise_if_interrupted() -> None:
    """Raise ``KeyboardInterrupt`` if Ctrl-C was pressed, even if its exception was lost."""
    if _SEEN.is_set():
        raise KeyboardInterrupt


@contextlib.contextmanager
def remembering_interrupts() -> Iterator[None]:
    """Within the block Ctrl-C raises ``KeyboardInterrupt`` and is remembered."""
    _SEEN.clear()
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, _on_sigint)
    previous_hook = sys.unraisablehook
    sys.unraisablehook = _quiet_about_interrupts(previous_hook)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        sys.unraisablehook = previous_hook


def _quiet_about_interrupts(hook):
    """An unraisable-exception hook that drops KeyboardInterrupt (remembered already), so a
    swallowed Ctrl-C prints no traceback; anything else goes to ``hook``."""

    def quiet(unraisable) -> None:
        if not isinstance(unraisable.exc_value, KeyboardInterrupt):
            hook(unraisable)

    return quiet


@contextlib.contextmanager
def signalling_interrupts(on_interrupt) -> Iterator[None]:
    """Within the block the first Ctrl-C calls ``on_interrupt()`` (and is remembered)
    instead of raising, so a loop can stop in its own way (``foon-drake stream`` slows the
    robot to rest); a second Ctrl-C raises ``KeyboardInterrupt``."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        if _SEEN.is_set():
            raise KeyboardInterrupt
        _SEEN.set()
        on_interrupt()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
