"""One exception hierarchy for the whole package.

Every error caused by user input carries *where* it happened (a file, and a line or a step)
so that the CLI can print one line and exit with status 2.
"""

from __future__ import annotations


class FoonError(Exception):
    """Root of every error raised on purpose by foon-drake."""


class InputError(FoonError):
    """Bad input: a malformed file, an unknown name, an impossible step.

    ``source`` names the file (or ``<string>``), ``location`` the line or step ("line 4",
    "step 3"), and the message says what is wrong.
    """

    def __init__(self, message: str, source: str | None = None, location: str | None = None):
        super().__init__(message)
        self.message = message
        self.source = source
        self.location = location

    def with_source(self, source: str) -> InputError:
        """Return a copy that names ``source`` if no file was named yet."""
        if self.source is not None:
            return self
        return InputError(self.message, source, self.location)

    def __str__(self) -> str:
        where = ": ".join(part for part in (self.source, self.location) if part)
        return f"{where}: {self.message}" if where else self.message


class NoPlanError(FoonError):
    """A goal that the universal FOON (or the robot) cannot reach; the message says why."""


class SearchLimitError(FoonError):
    """An exponential search (the paper's Algorithm 2) hit its configured limit."""
