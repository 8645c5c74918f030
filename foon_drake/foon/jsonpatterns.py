"""The regular expressions the FOON JSON reader (foon_drake.foon.jsonformat) matches, built
once per workcell's names: a FOON learned in one workcell is read in it, and a part or
cell another workcell lacks fails its fast path and is named by its general path."""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

from foon_drake.foon.model import Action, Vocabulary

# a list's items: strings without escapes or newlines (so a line's head is on the line)
STRINGS = r'(?:"[^"\\\n]+"(?:, "[^"\\\n]+")*)?'
ACTION = "(" + "|".join(re.escape(a.value) for a in Action) + ")"


@dataclass(frozen=True)
class ReaderPatterns:
    """What the reader matches, for one workcell's names (:func:`reader_patterns`)."""

    parts: frozenset[str]
    locations: frozenset[str]
    grid_label: re.Pattern  # occupied cells in cell order, each once; "" the empty grid
    unit_head: re.Pattern  # a unit's line up to its observations
    # Whole lines, each from a line's start through its newline: ``]},`` ends every unit's
    # line but the last, which ends ``]}``; any other line is matched by the alternative, its
    # text the last group (so every line is one match, and a row with that group is a line
    # to refuse).
    unit_line: re.Pattern
    last_line: re.Pattern
    state: re.Pattern  # an object state's label as ObjectState.parse reads it (no newline)


@lru_cache(maxsize=8)
def reader_patterns(vocab: Vocabulary) -> ReaderPatterns:
    """The reader's expressions built from the workcell's part and cell names, once each."""
    part = "(?:" + "|".join(re.escape(p) for p in vocab.parts) + ")"
    location = "(" + "|".join(re.escape(loc) for loc in vocab.locations) + ")"
    head = (
        rf'\{{"motion": \{{"action": "{ACTION}", '
        rf'"parts": \[({STRINGS})\], "from": "{location}", "to": "{location}", '
        rf'"onto": \[({STRINGS})\], "kind": "[^"\\\n]*"\}}, '
        rf'"inputs": \[({STRINGS})\], "outputs": \[({STRINGS})\], "observations": \['
    )
    cells = "".join(rf"(?:{re.escape(c)}:{part}(?:,{part})*(?: (?=\S)|\Z))?" for c in vocab.cells)
    return ReaderPatterns(
        frozenset(vocab.parts),
        frozenset(vocab.locations),
        re.compile(cells + r"\Z"),
        re.compile(head),
        re.compile("^(?:" + head + r"[^\n]*\]\},\n|([^\n]*\n))", re.MULTILINE),
        re.compile("^(?:" + head + r"[^\n]*\]\}\n|([^\n]*\n))", re.MULTILINE),
        re.compile(rf"({part}(?:,{part})*)@{location}"),
    )
