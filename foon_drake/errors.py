"""One exception hierarchy for the whole package.

Every error caused by user input carries *where* it happened (a file, and a line or a step)
so that the CLI can print one line and exit with status 2.
"""

from __future__ import annotations

MAX_MESSAGE_CHARS = 300  # a value quoted in a message is cut to keep the error one short line


def one_line(text: str, limit: int | None = None) -> str:
    """``text`` on one line (line breaks shown as ``\\n``), at most ``limit`` characters."""
    text = text.replace("\r", "\\r").replace("\n", "\\n")
    if limit is not None and len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


class FoonError(Exception):
    """Root of every error raised on purpose by foon-drake."""


class InputError(FoonError):
    """Bad input: a malformed file, an unknown name, an impossible step.

    ``source`` names the file (or ``<string>``), ``location`` the line or step ("line 4",
    "step 3"), and the message says what is wrong.
    """

    max_chars = MAX_MESSAGE_CHARS

    def __init__(self, message: str, source: str | None = None, location: str | None = None):
        message = one_line(str(message), self.max_chars)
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
        where = ": ".join(one_line(str(p)) for p in (self.source, self.location) if p)
        return f"{where}: {self.message}" if where else self.message


class OutputError(InputError):
    """An output path that cannot be written (a folder, a FIFO, a read-only place...).

    Exit status 2 like bad input: the command line named it. The message says what was kept
    and where when finished work could not be written to it (so it is never cut short).
    """

    max_chars = 2000


class NoPlanError(FoonError):
    """A goal that the universal FOON (or the robot) cannot reach; the message says why."""


class SearchLimitError(FoonError):
    """An exponential search (the paper's Algorithm 2) hit its configured limit."""
