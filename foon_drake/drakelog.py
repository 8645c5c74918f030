"""Drake's own log messages, routed so that an error of ours stays one line on stderr.

pydrake sends Drake's C++ log (spdlog) to the Python logger ``drake`` at level INFO, which
prints lines such as ``INFO:drake:Meshcat listening for connections at ...`` on stderr. The
Drake-level commands call :func:`route_drake_logging` first: below WARNING nothing is
printed, and a warning or error from Drake is one line ``drake: warning: ...``.
"""

from __future__ import annotations

import logging
import sys

from foon_drake.errors import one_line


class _OneLine(logging.Handler):
    def emit(self, record: logging.LogRecord) -> None:
        try:
            text = one_line(record.getMessage())
            sys.stderr.write(f"drake: {record.levelname.lower()}: {text}\n")
        except Exception:  # a log line must never be the error
            self.handleError(record)


def route_drake_logging() -> None:
    """Quiet Drake's INFO messages and print its warnings as single lines (idempotent)."""
    import pydrake.common  # noqa: F401 - pydrake sets the "drake" logger up when imported

    logger = logging.getLogger("drake")
    logger.setLevel(logging.WARNING)  # also lowers Drake's C++ level: INFO is not even made
    logger.propagate = False
    if not any(isinstance(h, _OneLine) for h in logger.handlers):
        logger.addHandler(_OneLine())
