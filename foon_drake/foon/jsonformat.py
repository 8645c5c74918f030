"""This project's own FOON file format: JSON, lossless and versioned.

Version 2 (written): one unit per line, each observation ``[demo, step, before, after]`` with
the grids as labels::

    {"format": "foon-drake", "version": 2,
     "counts": {"object_state_nodes": 2, ...},
     "units": [
    {"motion": {"action": "pick_place", "parts": ["O1"], "from": "stock", "to": "G1",
     "onto": [], "kind": "single-arm-single-part"}, "inputs": ["O1@stock"], "outputs": ["O1@G1"],
     "observations": [["stacking_1", 1, "", "G1:O1"]]}
    ]}

Object states are written as their labels (``O1,O2@G5``: component bottom to top, location);
a grid as its occupied cells in cell order, ``G1:O1 G5:O1,O2`` (``""``: the empty grid).
Units keep their order; observations are sorted, so equal FOONs give equal files.

Version 1 (observations as objects, grids as mappings ``{"G1": ["O1"]}``, indented) is still
read. The version changes whenever a file could not be read by the previous reader.

Reading checks what a corrupt or hand-edited file can get wrong and reports the first problem
as an :class:`~foon_drake.errors.InputError` naming the unit: every unit must be well-formed
and a consistent manipulation (checked on loading), every observation well-formed (version 2:
checked when the unit's observations are first used, e.g. by ``learn`` or ``convert`` -
retrieval does not need them, and checking a large FOON's hundreds of thousands of grids
would take longer than loading its units; see :mod:`foon_drake.foon.graph`).

A version-2 file in exactly the layout the writer (foon_drake.foon.jsonwriter) writes is
read by a fast path (:func:`_fast_units`): one regular expression per line, and each unit's
observations kept as the file's text until first used, when their JSON is parsed as
strictly as the rest and checked (so a broken observation - its JSON syntax included - is
reported then, naming the unit).  Anything else (another layout, a unit listed twice, any
doubtful value) is read by the general path, which reports the first problem; both give
the same FOON (property-tested).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from functools import partial
from typing import Any

from foon_drake.errors import InputError
from foon_drake.foon.gcpause import paused_gc
from foon_drake.foon.graph import Foon, Observations, Stored, merge
from foon_drake.foon.jsonpatterns import ReaderPatterns, reader_patterns
from foon_drake.foon.model import (
    CELL_NAME,
    PAPER,
    STOCK,
    Action,
    AssemblyState,
    FunctionalUnit,
    Motion,
    ObjectState,
    Observation,
    Vocabulary,
    make_motion,
    make_unit,
)
from foon_drake.foon.world import is_consistent
from foon_drake.limits import MAX_FOON_UNITS
from foon_drake.readers import parse_json

FORMAT_NAME = "foon-drake"
FORMAT_VERSION = 2
READ_VERSIONS = (1, 2)

# A FOON file at least this long (characters; about 20,000 units) is loaded as long-lived:
# its objects are left out of later garbage collections (foon_drake.foon.gcpause).
LONG_LIVED_TEXT = 20_000_000
_ACTIONS = {a.value: a for a in Action}


def grid_label(state: AssemblyState) -> str:
    """A grid as written in version 2: ``G1:O1 G5:O1,O2``."""
    return " ".join(f"{cell}:{','.join(comp)}" for cell, comp in state.cells)


def _grid_from_label(label: str) -> AssemblyState:
    """Inverse of :func:`grid_label` for a label that matched ``ReaderPatterns.grid_label``."""
    cells = []
    for item in label.split():
        cell, _, comp = item.partition(":")
        cells.append((cell, tuple(comp.split(","))))
    return AssemblyState(tuple(cells))


class _Reader:
    """One file's reader; object states, motions' parts and grids are interned while reading."""

    def __init__(self, source: str, vocab: Vocabulary = PAPER):
        self.source, self.vocab = source, vocab
        self.pat = reader_patterns(vocab)
        self.nodes: dict[str, ObjectState] = {}
        self.grids: dict[str, AssemblyState] = {}

    def fail(self, message: str, where: str | None = None) -> InputError:
        return InputError(message, self.source, where)

    def parts(self, value: Any, where: str) -> tuple[str, ...]:
        if type(value) is not list or not self.pat.parts.issuperset(value):
            vocab = self.vocab
            raise self.fail(
                f"expected a list of parts {vocab.parts_text()}{vocab.where()}, got {value!r}",
                where,
            )
        return tuple(value)

    def node(self, text: Any, where: str) -> ObjectState:
        node = self.nodes.get(text) if type(text) is str else None
        if node is None:
            try:
                node = ObjectState.parse(text)
            except (ValueError, AttributeError, TypeError):
                raise self.fail(f"bad object state {text!r}", where) from None
            if node.location not in self.pat.locations:
                raise self.fail(
                    f"bad object state {text!r}: {self.unknown_cell(node.location)}", where
                )
            self.parts(list(node.component), where)
            self.nodes[text] = node
        return node

    def unknown_cell(self, cell: str) -> str:
        vocab = self.vocab
        return f"no cell {cell!r}{vocab.where()} (cells are {vocab.cells_text()})"

    def motion(self, m: Any, where: str) -> Motion:
        if type(m) is not dict:
            raise self.fail(f"a motion must be an object, got {m!r}", where)
        action = _ACTIONS.get(m["action"]) if type(m["action"]) is str else None
        if action is None:
            raise self.fail(f"bad value ({m['action']!r} is not a valid Action)", where)
        source, target = m["from"], m["to"]
        for loc in (source, target):
            if loc not in self.pat.locations:
                if type(loc) is str and CELL_NAME.match(loc):
                    raise self.fail(f"{self.unknown_cell(loc)} in motion {m!r}", where)
                raise self.fail(f"unknown location in motion {m!r}", where)
        return Motion(
            action,
            self.parts(m["parts"], where),
            source,
            target,
            self.parts(m.get("onto", []), where),
        )

    def unit(self, entry: Any, where: str) -> FunctionalUnit:
        if type(entry) is not dict:
            raise self.fail("a unit must be an object", where)
        motion = self.motion(entry["motion"], where)
        inputs, outputs = entry["inputs"], entry["outputs"]
        if type(inputs) is not list or type(outputs) is not list:
            raise self.fail("inputs and outputs must be lists of object states", where)
        unit = FunctionalUnit(
            frozenset([self.node(t, where) for t in inputs]),
            motion,
            frozenset([self.node(t, where) for t in outputs]),
        )
        if not is_consistent(unit):
            raise self.fail(f"unit {unit.label!r} is not a consistent manipulation", where)
        return unit

    def step(self, value: Any, where: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise self.fail(f"an observation's step must be a positive integer: {value!r}", where)
        return value

    # version 1: observations as objects with grids as mappings ---------------------------
    def grid_v1(self, value: Any, where: str) -> AssemblyState:
        if type(value) is not dict or any(c not in self.vocab.cells for c in value):
            raise self.fail(f"bad assembly state {value!r}", where)
        return AssemblyState.from_mapping({c: self.parts(p, where) for c, p in value.items()})

    def observations_v1(self, raw: Any, where: str) -> Observations:
        if type(raw) is not list:
            raise self.fail("observations must be a list", where)
        return frozenset(
            Observation(
                str(o["demo"]),
                self.step(o["step"], where),
                self.grid_v1(o["before"], where),
                self.grid_v1(o["after"], where),
            )
            for o in raw
        )

    # version 2: [demo, step, before label, after label], checked and built on first use --
    def observations_v2(self, raw: Any, where: str) -> Observations:
        if type(raw) is not list:
            raise self.fail("observations must be a list", where)
        grids = self.grids
        built = []
        for o in raw:
            if type(o) is not list or len(o) != 4:
                raise self.fail(f"an observation is [demo, step, before, after], got {o!r}", where)
            demo, step, before, after = o
            if type(demo) is not str or type(step) is not int or step < 1:
                raise self.fail(f"bad demonstration or step in observation {o!r}", where)
            pair = []
            for label in (before, after):
                state = grids.get(label) if type(label) is str else None
                if state is None:
                    if type(label) is not str or not self.pat.grid_label.match(label):
                        raise self.fail(f"bad assembly state {label!r}", where)
                    state = grids[label] = _grid_from_label(label)
                pair.append(state)
            built.append(Observation(demo, step, *pair))
        return frozenset(built)


# The writer's own layout of version 2 (jsonwriter.dumps): the fast path of :func:`loads`.
_UNITS_START = ',\n "units": [\n'
_UNITS_END = "\n]}\n"
_CHUNK = 1 << 20  # characters of lines matched at once (bounds the rows held at a time)


def _strings(items: str) -> list[str]:
    """The strings of a list's items matched by ``jsonpatterns.STRINGS`` (``"a", "b"`` -> a, b)."""
    return items[1:-1].split('", "') if items else []


class _LazyObservations:
    """The observations of a fast-path file's units, left in its text until first used:
    then parsed strictly and checked as the general path checks them.  Where each unit's
    line starts is found on the first use (loading does not need it)."""

    def __init__(self, reader: _Reader, text: str, first: int, end: int):
        self.reader, self.text, self.first, self.end = reader, text, first, end
        self.starts: list[int] | None = None

    def at(self, index: int) -> Observations:
        """The observations of unit ``index`` (1-based, the file's order)."""
        text, reader, where = self.text, self.reader, f"unit {index}"
        if self.starts is None:
            find, at, starts = text.find, self.first, []
            while at <= self.end:
                starts.append(at)
                at = find("\n", at) + 1
            self.starts = starts
        start = self.starts[index - 1]
        stop = text.find("\n", start)  # the line's newline: "]}," before it ("]}" at the end)
        head = reader.pat.unit_head.match(text, start)
        assert head is not None  # the line matched when the file was read
        try:
            raw = parse_json(
                text[head.end() - 1 : stop - (1 if stop == self.end else 2)],
                reader.source,
                bulk=True,
            )
        except InputError as exc:
            raise reader.fail(exc.message, where) from None
        return reader.observations_v2(raw, where)


def _fast_units(text: str, reader: _Reader) -> dict[FunctionalUnit, Stored] | None:
    """The units of a version-2 file exactly as :func:`dumps` writes it, each line's head
    read with one regular expression and its observations left as text; None for anything else
    (another layout, a unit listed twice, any value the general path would question), which
    the general path then reads and, where something is wrong, reports.

    Why: at 100,000 units most of a load was building the JSON tree of 765,000 observations
    that retrieval never looks at, and per-unit dictionary work (docs/benchmarks.md, "The task
    level at 100,000 units").  The header is still parsed strictly; the observations' JSON is
    checked when first used, with their content (:class:`_LazyObservations`).

    At 100,000 units what remained was per-unit Python (docs/benchmarks.md, "The reader's fast
    path"), so: the lines are matched a chunk at a time (``findall``: a tuple of strings per
    line, built in C); lists of object states and parts are read once per distinct text
    (:class:`_Interned`); motions and units are built through their slots
    (:func:`~foon_drake.foon.model.make_unit`); and a unit is checked consistent by comparing
    its lists' text with what the writer writes for its motion (:func:`_written_consistent`),
    ``is_consistent`` deciding only where that does not show it.
    """
    start, end = text.find(_UNITS_START), len(text) - len(_UNITS_END)
    first = start + len(_UNITS_START)  # where the first unit's line starts
    if start < 0 or not text.endswith(_UNITS_END) or end <= first:
        return None
    head = parse_json(text[:start] + "}", reader.source)
    if not isinstance(head, dict) or head.get("format") != FORMAT_NAME or "units" in head:
        return None
    if head.get("version") != 2 or type(head.get("version")) is not int:
        return None
    last = text.rfind("\n", first, end) + 1 or first  # where the last unit's line starts
    nodes = _Interned(partial(_state, reader.pat.state))  # a label -> its object state
    lists = _Interned(lambda items: frozenset(map(nodes.__getitem__, items[1:-1].split('", "'))))
    parts = _Interned(partial(_parts, reader))  # a list's text -> its parts, their label
    stored: dict[FunctionalUnit, Stored] = {}
    observations = _LazyObservations(reader, text, first, end).at
    actions, index = _ACTIONS, 0
    try:
        for rows in _line_chunks(text, first, last, end, reader.pat):
            if index + len(rows) > MAX_FOON_UNITS:
                return None
            for action, moved, source, target, onto, inputs, outputs, other in rows:
                index += 1
                if other:  # not a unit's line as dumps() writes it
                    return None
                held, below, ins, outs = parts[moved], parts[onto], lists[inputs], lists[outputs]
                act = actions[action]
                unit = make_unit(ins, make_motion(act, held[0], source, target, below[0]), outs)
                if not _written_consistent(
                    act, held, below, source, target, ins, inputs, outputs
                ) and not is_consistent(unit):
                    return None
                stored[unit] = partial(observations, index)
    except (KeyError, ValueError, TypeError, AttributeError, InputError):
        return None
    if len(stored) != index:  # a unit listed twice
        return None
    return stored


class _Interned(dict):
    """A cache of values read from text: ``cache[text]`` builds the value on first use
    (``build(text)``, which may raise) and returns the same object after."""

    def __init__(self, build: Callable[[str], Any]):
        super().__init__()
        self.build = build

    def __missing__(self, text: str) -> Any:
        value = self[text] = self.build(text)
        return value


def _state(pattern: re.Pattern, label: str) -> ObjectState:
    """An object state's label as ``ObjectState.parse`` reads it (for a line's text, which
    holds no newline); ValueError if it is not one."""
    m = pattern.fullmatch(label)
    if m is None:
        raise ValueError(label)
    return ObjectState(tuple(m[1].split(",")), m[2])


def _parts(reader: _Reader, items: str) -> tuple[tuple[str, ...], str]:
    """A list of parts matched by ``jsonpatterns.STRINGS``, checked, with its label (``O1,O2``)."""
    value = reader.parts(_strings(items), "")
    return value, ",".join(value)


def _written_consistent(
    action: Action,
    moved: tuple[tuple[str, ...], str],
    onto: tuple[tuple[str, ...], str],
    source: str,
    target: str,
    inputs: frozenset[ObjectState],
    inputs_text: str,
    outputs_text: str,
) -> bool:
    """Whether a unit's lists of inputs and outputs are exactly the text :func:`dumps`
    writes for the consistent unit of this motion (``moved``, ``onto``: parts and label;
    ``inputs``, the parsed ``inputs_text``, give the rest of a stack a ``move_top`` leaves).

    True implies the unit is consistent (the rules of
    :func:`~foon_drake.foon.world.is_consistent`; property-tested), so the fast path checks
    most units by comparing two strings; False (a move to the stock, another order, an
    inconsistent unit) leaves it to ``is_consistent``.
    """
    (parts, label), (under, under_label) = moved, onto
    if source == target:
        if action is not Action.SWITCH or source == STOCK or len(parts) != 2:
            return False
        lower, upper = parts
        if under:
            return (
                inputs_text == f'"{under_label},{label}@{source}"'
                and outputs_text == f'"{under_label},{upper},{lower}@{source}"'
            )
        return (
            inputs_text == f'"{label}@{source}"' and outputs_text == f'"{upper},{lower}@{source}"'
        )
    if target == STOCK:
        return False
    if action is Action.PICK_PLACE:
        if source != STOCK or len(parts) != 1:
            return False
        held, held_at, held_label = parts, STOCK, label
    elif source == STOCK or not parts:
        return False
    elif action is Action.MOVE:
        held, held_at, held_label = parts, source, label
    elif action is Action.MOVE_TOP:
        held = next((n.component for n in inputs if n.location == source), ())
        if len(parts) != 1 or len(held) < 2 or held[-1] != parts[0]:
            return False
        held_at, held_label = source, ",".join(held)
    else:
        return False
    # the lists as dumps() writes them: the states' labels in sorted order
    held_text = f'"{held_label}@{held_at}"'
    if under:
        below = f'"{under_label}@{target}"'
        if inputs_text != (
            f"{held_text}, {below}"
            if (held, held_at) < (under, target)
            else f"{below}, {held_text}"
        ):
            return False
        placed = f'"{under_label},{label}@{target}"'
    elif inputs_text != held_text:
        return False
    else:
        placed = f'"{label}@{target}"'
    if action is not Action.MOVE_TOP:
        return outputs_text == placed
    rest = held[:-1]
    left = f'"{",".join(rest)}@{source}"'
    return outputs_text == (
        f"{placed}, {left}" if (under + parts, target) < (rest, source) else f"{left}, {placed}"
    )


def _line_chunks(
    text: str, first: int, last: int, end: int, pat: ReaderPatterns
) -> Iterator[list[tuple[str, ...]]]:
    """The fast path's lines from ``first``, a chunk of whole lines at a time, as rows of
    ``pat.unit_line``'s groups, the line at ``last`` (ending at ``end``) the last."""
    at = first
    while at < last:
        stop = min(text.find("\n", at + _CHUNK) + 1 or last, last)
        yield pat.unit_line.findall(text, at, stop)
        at = stop
    yield pat.last_line.findall(text, last, end + 1)


def loads(text: str, source: str = "<string>", vocab: Vocabulary = PAPER) -> Foon:
    """Read a FOON file's text (version 1 or 2); ``source`` names it in errors. Every part
    and cell must be one of ``vocab``'s workcell (a FOON learned in another is refused)."""
    reader = _Reader(source, vocab)
    with paused_gc(long_lived=len(text) >= LONG_LIVED_TEXT):
        stored = _fast_units(text, reader)
        if stored is None:
            stored = _general_units(text, reader)
    return Foon._stored(stored)


def _general_units(text: str, reader: _Reader) -> dict[FunctionalUnit, Stored]:
    """Any version-1 or version-2 file, through its JSON tree; the first problem raised."""
    data = parse_json(text, reader.source, bulk=True)
    if not isinstance(data, dict) or data.get("format") != FORMAT_NAME:
        raise reader.fail(f'not a {FORMAT_NAME} FOON file (missing "format": "{FORMAT_NAME}")')
    version = data.get("version")
    if version not in READ_VERSIONS or type(version) is not int:
        raise reader.fail(
            f"unsupported format version {version!r} "
            f"(this reads {', '.join(map(str, READ_VERSIONS))})"
        )
    units = data.get("units")
    if not isinstance(units, list):
        raise reader.fail("missing key 'units'")
    if len(units) > MAX_FOON_UNITS:
        raise reader.fail(f"{len(units)} units; a FOON file has at most {MAX_FOON_UNITS}")
    stored: dict[FunctionalUnit, Stored] = {}
    repeated: dict[FunctionalUnit, list[Stored]] = {}
    for index, entry in enumerate(units, start=1):
        where = f"unit {index}"
        try:
            unit = reader.unit(entry, where)
            raw = entry.get("observations", [])
            if version == 1:
                observations: Stored = reader.observations_v1(raw, where)
            else:
                observations = partial(reader.observations_v2, raw, where)
        except KeyError as exc:
            raise reader.fail(f"missing key {exc.args[0]!r}", where) from None
        except (ValueError, TypeError, AttributeError) as exc:
            raise reader.fail(f"bad value ({exc})", where) from None
        if unit in stored:
            repeated.setdefault(unit, []).append(observations)
        else:
            stored[unit] = observations
    for unit, more in repeated.items():  # a unit listed twice (a hand-made file)
        alone = (Foon._stored({unit: s}) for s in (stored[unit], *more))
        stored[unit] = merge(*alone).observations(unit)
    return stored
