"""The public FOON text format's small lexical rules (foon_drake.foon.textformat reads it):
escapes in demo names, motion names and their aliases, times, how a line splits into fields."""

from __future__ import annotations

import re

from foon_drake.foon.model import Action

TIME_RE = re.compile(r"^(?:[0-9]+:[0-9]+(?:[.:][0-9]+)?|<[^<>]*>|Assumed)$", re.IGNORECASE)

_UNESCAPES = {"\\": "\\", "t": "\t", "n": "\n", "r": "\r"}


def unescape(text: str) -> str:
    """A demo name as written, its escapes (backslash, t, n, r after a backslash) undone."""
    out: list[str] = []
    chars = iter(text)
    for ch in chars:
        if ch != "\\":
            out.append(ch)
            continue
        nxt = next(chars, None)
        if nxt not in _UNESCAPES:
            raise ValueError(f"bad escape '\\{nxt or ''}' in demo name")
        out.append(_UNESCAPES[nxt])
    return "".join(out)


_ACTION_ALIASES: dict[str, Action] = {
    "pick_place": Action.PICK_PLACE,
    "pick_and_place": Action.PICK_PLACE,
    "pickplace": Action.PICK_PLACE,
    "move": Action.MOVE,
    "move_top": Action.MOVE_TOP,
    "move_top_part": Action.MOVE_TOP,
    "switch": Action.SWITCH,
    "swap": Action.SWITCH,
}


def action_name(text: str) -> Action | None:
    return _ACTION_ALIASES.get(re.sub(r"[\s\-]+", "_", text.strip().lower()))


def split_fields(line: str) -> list[str]:
    """Fields of a line without tabs (not the format, but seen): split at spaces, except
    that a motion label runs up to the first time (``M pick_place O1 stock->G1 0:00 0:05``)."""
    tokens = line.split()
    if len(tokens) < 3 or not tokens[0].strip("!").startswith("M"):
        return tokens
    end = next((i for i, t in enumerate(tokens) if i > 1 and TIME_RE.match(t)), len(tokens))
    return [tokens[0], " ".join(tokens[1:end]), *tokens[end:]]


def is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
