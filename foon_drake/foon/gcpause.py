"""Pausing Python's cyclic garbage collector while large FOONs are built."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def paused_gc() -> Iterator[None]:
    """Suspend the cyclic collector for the block (it runs again afterwards, if it ran).

    Loading or merging a large FOON allocates millions of small tuples, sets and records that
    all stay alive; every full collection would traverse all of them again (json.loads of a
    100,000-unit FOON took 6x longer with the collector running). Nothing built there forms
    a reference cycle, so reference counting alone frees what dies.
    """
    running = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if running:
            gc.enable()
