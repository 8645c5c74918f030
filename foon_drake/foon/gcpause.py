"""Pausing Python's cyclic garbage collector while large FOONs are built."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def paused_gc(long_lived: bool = False) -> Iterator[None]:
    """Suspend the cyclic collector for the block (it runs again afterwards, if it ran).

    Loading or merging a large FOON allocates millions of small tuples, sets and records that
    all stay alive; every full collection would traverse all of them again (json.loads of a
    100,000-unit FOON took 6x longer with the collector running). Nothing built there forms
    a reference cycle, so reference counting alone frees what dies.

    ``long_lived``: what the block builds stays for the rest of the process (a large FOON
    being loaded to plan with). Garbage is collected before the block, and when the block
    ends without an error every object the collector tracks is moved to its permanent
    generation (``gc.freeze``): otherwise the next collections traverse the FOON's half a
    million objects again - the first one at the end of the load, inside it
    (docs/benchmarks.md, "The reader's fast path"). What is frozen is still freed by
    reference counting, but never collected as a cycle: an object alive then that later
    becomes part of cyclic garbage stays in memory, which is why only large loads ask for it.
    """
    if long_lived:
        gc.collect()
    running = gc.isenabled()
    gc.disable()
    try:
        yield
        if long_lived:
            gc.freeze()
    finally:
        if running:
            gc.enable()
