"""The public FOON text format (``//``-separated units), for assembly FOONs.

**What is read: assembly FOONs only.** Every object must be parts O1-O5 at a location
(``in [stock]`` or ``at [G1]``..``at [G9]``) and every motion an assembly manipulation
(pick_place, move, move_top, switch), so that each unit is a consistent manipulation of the
grid. General FOON files (the FOON-111 kitchen subgraphs: ``mixing bowl``, ``contains
{flour}``, ``M1 attach Assumed Assumed``) are refused at the first object or motion outside
that subset with ``not an assembly FOON: object 'mixing bowl' has no grid location`` (or
``... holds 'flour', not a part O1-O5``, ``... is at [bowl], not at a grid location``,
``... unknown motion 'attach'``), naming the file and line.

This lets FOONs travel between this project and the FOON authors' tools (README,
"Commands", says which subset is read). What this writer produces for one unit::

    # observed	stacking_2	4	G5:O1,O2	G5:O1,O2,O3
    O5	O2O1	0
    S3	at	[G5]
    S6	contains	{O1,O2}
    O6	O3	1
    S1	in	[stock]
    S7	contains	{O3}
    M4	pick_place O3 stock->G5 onto O1,O2	<Assumed>	<Assumed>
    O7	O3O2O1	1
    S3	at	[G5]
    S8	contains	{O1,O2,O3}
    //

Encoding choices (all readable by public tools, which skip ``#`` lines):

* **Objects.** The object label is the paper's name of the component (top part first, e.g.
  ``O2O1``); the states are the location (``at [G5]``, or ``in [stock]``) and the parts,
  bottom to top (``contains {O1,O2}``). The flag is 1 for the objects the motion moves.
  Object and state ids are file-local: equal nodes get equal ids in one written file.
* **Motions.** The motion label is :attr:`Motion.label` (``pick_place O3 stock->G5 onto
  O1,O2``, ``move O1,O2 G1->G5``, ``switch O1,O2 at G5``), which names action, parts, from,
  to and onto; times are ``<Assumed>``. The writer (foon_drake.foon.textwriter) can append
  ``Robot <rate>``.
* **Observations** (provenance) are comment lines before their unit:
  ``# observed<TAB>demo<TAB>step<TAB>before<TAB>after``, grids written as
  :attr:`AssemblyState.label` (``G1:O1,O2 G5:O3`` or ``empty grid``). Backslash, tab, CR and
  LF in a demo name are written as ``\\\\``, ``\\t``, ``\\r``, ``\\n``.

Reading (:func:`loads_text`) is tolerant of the public variants: ``#`` header and comment
lines, blank lines, CRLF line ends, objects and motions without ids, ids reused for different
objects (ids are ignored: a node is its parts and location), extra integer columns and ``!``
goal markers on object lines (ignored), every motion time form (``1:06 1:12``,
``<1:06,1:12>``, ``<1:06-1:12>``, ``<Assumed>``, ``Assumed``, none) optionally followed by
``<entity> <success rate>`` (the rate is returned by :func:`read_text_weights`), states with
``{a,b}``/``[object]`` extras in their own column or after a space, and state labels this
model does not know (ignored). The parts of an object come from ``contains {..}``, else from
a paper-name label (``O2O1``); a stock input with neither (``O12 block`` + ``in [stock]``)
gets the part the motion picks. A motion label that is only an action (``pick_place``,
``pick_and_place``, ``move``, ``move_top``, ``switch``) has its parts and cells inferred from
the unit's objects, as a file written by another tool needs. Every unit read must be a
consistent manipulation (:func:`~foon_drake.foon.world.rebuild_unit`); anything else is an
:class:`~foon_drake.errors.InputError` naming the file and line. A unit seen twice pools its
observations, as :func:`~foon_drake.foon.graph.merge` does.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from foon_drake.errors import InputError
from foon_drake.foon.graph import Foon
from foon_drake.foon.model import (
    PAPER,
    STOCK,
    Action,
    AssemblyState,
    Component,
    FunctionalUnit,
    Motion,
    ObjectState,
    Observation,
    Vocabulary,
)
from foon_drake.foon.textlex import TIME_RE, action_name, is_float, split_fields, unescape
from foon_drake.foon.world import StepImpossible, observe_step, rebuild_unit
from foon_drake.limits import MAX_FOON_UNITS

OBSERVED = "# observed"
ASSUMED = "<Assumed>"
ENTITY = "Robot"

# -- reading ---------------------------------------------------------------------------------

_TAG_RE = re.compile(r"^([OSM])([0-9]*)$")
_STATE_RE = re.compile(r"^(?P<label>[^{\[]*?)\s*(?P<extra>[{\[].*)?$")
_PAPER_NAME_RE = re.compile(r"^(?:O[0-9]+)+$")
_PART_LIKE_RE = re.compile(r"^O[0-9]+$")
_CELL_LIKE_RE = re.compile(r"^G[0-9]+$")
NOT_ASSEMBLY = "not an assembly FOON"
_MOVE_LABEL_RE = re.compile(
    r"^(?P<action>\S+)\s+(?P<parts>\S+)\s+(?P<source>[^\s-]+)->(?P<target>\S+)"
    r"(?:\s+onto\s+(?P<onto>\S+))?$"
)
_SWITCH_LABEL_RE = re.compile(r"^(?P<action>\S+)\s+(?P<parts>\S+)\s+at\s+(?P<source>\S+)$")
_LOCATION_STATES = ("at", "in", "on")


@dataclass
class _Object:
    """An object line and its states as read, before it becomes an :class:`ObjectState`."""

    line: int
    label: str
    parts: Component | None = None
    location: str | None = None


@dataclass
class _Unit:
    start: int
    inputs: list[_Object] = field(default_factory=list)
    outputs: list[_Object] = field(default_factory=list)
    motion_label: str | None = None
    motion_line: int = 0
    rate: float | None = None
    observations: list[Observation] = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return not (self.inputs or self.outputs or self.motion_label or self.observations)


class _TextReader:
    """One pass over the lines; ``self.line`` is the current line for error messages."""

    def __init__(self, source: str, vocab: Vocabulary = PAPER):
        self.source, self.vocab = source, vocab
        self.line = 0
        self.units: dict[FunctionalUnit, set[Observation]] = {}
        self.weights: dict[FunctionalUnit, float] = {}

    def fail(self, message: str, line: int | None = None) -> InputError:
        return InputError(message, self.source, f"line {line or self.line}")

    # -- small parsers ---------------------------------------------------------------------
    def parts(self, text: str, what: str) -> Component:
        names = tuple(p.strip() for p in text.split(",") if p.strip())
        if not names:
            raise self.fail(f"{what}: no parts listed")
        vocab = self.vocab
        for name in names:
            if name not in vocab.parts:
                known = f"{vocab.parts_text()}{vocab.where()}"
                if not _PART_LIKE_RE.match(name) and vocab == PAPER:
                    raise self.fail(f"{NOT_ASSEMBLY}: {what} holds {name!r}, not a part {known}")
                raise self.fail(f"{what}: unknown part {name!r} (parts are {known})")
        return names

    def location(self, text: str, what: str) -> str:
        vocab = self.vocab
        if text not in vocab.locations:
            known = f"stock, {vocab.cells_text()}{vocab.where()}"
            if not _CELL_LIKE_RE.match(text):
                raise self.fail(
                    f"{NOT_ASSEMBLY}: {what} is at [{text}], not at a grid location ({known})"
                )
            raise self.fail(f"{what}: unknown cell {text!r} (locations are {known})")
        return text

    def grid(self, text: str) -> AssemblyState:
        text = text.strip()
        if text in ("empty grid", "", "-"):
            return AssemblyState()
        grid: dict[str, Component] = {}
        for item in text.split():
            cell, sep, parts = item.partition(":")
            if not sep:
                raise self.fail(f"observed: bad grid entry {item!r} (expected G5:O1,O2)")
            if cell not in self.vocab.cells:
                raise self.fail(
                    f"observed: unknown cell {cell!r} (cells are "
                    f"{self.vocab.cells_text()}{self.vocab.where()})"
                )
            if cell in grid:
                raise self.fail(f"observed: cell {cell} listed twice")
            grid[cell] = self.parts(parts, "observed")
        return AssemblyState.from_mapping(grid)

    # -- lines -----------------------------------------------------------------------------
    def observed(self, raw: str, unit: _Unit) -> None:
        fields = raw.split("\t")
        if len(fields) != 5 or fields[0] != OBSERVED:
            raise self.fail(
                "garbled observed line (expected '# observed', demo, step, "
                "before, after separated by tabs)"
            )
        try:
            demo = unescape(fields[1])
            step = int(fields[2])
        except ValueError as exc:
            raise self.fail(f"garbled observed line ({exc})") from None
        unit.observations.append(
            Observation(demo, step, self.grid(fields[3]), self.grid(fields[4]))
        )

    def close_object(self, unit: _Unit) -> None:
        """The last object read has all its states: it must have a location (so a general
        FOON file is named as such at its first object, not at a later line)."""
        objects = unit.outputs if unit.motion_label is not None else unit.inputs
        if objects and objects[-1].location is None:
            raise self._no_location(objects[-1])

    def _no_location(self, obj: _Object) -> InputError:
        return self.fail(
            f"{NOT_ASSEMBLY}: object {obj.label!r} has no grid location (a state like "
            "'at [G5]' or 'in [stock]')",
            obj.line,
        )

    def object_line(self, fields: list[str], unit: _Unit) -> None:
        self.close_object(unit)
        if len(fields) < 2 or not fields[1].strip("! "):
            raise self.fail("object line without a label")
        label = fields[1].strip().strip("!").strip()
        for extra in fields[2:]:
            extra = extra.strip()
            if extra != "!" and not re.fullmatch(r"!?-?[0-9]+!?", extra):
                raise self.fail(f"garbled object line: unexpected column {extra!r}")
        obj = _Object(self.line, label)
        if _PAPER_NAME_RE.match(label):
            top_first = re.findall(r"O[0-9]+", label)
            obj.parts = self.parts(",".join(reversed(top_first)), f"object {label!r}")
        (unit.outputs if unit.motion_label is not None else unit.inputs).append(obj)

    def state_line(self, fields: list[str], unit: _Unit) -> None:
        objects = unit.outputs if unit.motion_label is not None else unit.inputs
        if not objects:
            raise self.fail("state line before any object line")
        obj = objects[-1]
        match = _STATE_RE.match(" ".join(f.strip() for f in fields[1:]).strip())
        if match is None or not match["label"]:
            raise self.fail(
                "garbled state line (expected S, a state label, an optional {a,b} or [object])"
            )
        label, extra = match["label"].strip().lower(), (match["extra"] or "").strip()
        inner = extra[1:-1].strip()
        if extra and (extra[0], extra[-1]) not in (("{", "}"), ("[", "]")):
            raise self.fail(f"garbled state extra {extra!r} (expected {{a,b}} or [object])")
        what = f"object {obj.label!r}"
        if label in _LOCATION_STATES and extra:
            location = self.location(inner, what)
            if obj.location is not None and obj.location != location:
                raise self.fail(f"{what} is both at {obj.location} and at {location}")
            obj.location = location
        elif label == "contains" and extra:
            parts = self.parts(inner, what)
            if obj.parts is not None and obj.parts != parts:
                raise self.fail(
                    f"{what}: parts {','.join(obj.parts)} (bottom to top) by its "
                    f"label or an earlier state, but contains {{{inner}}}"
                )
            obj.parts = parts
        # Other states (``whole``, ``near [G4]``...) carry nothing this model knows: skipped.

    def motion_line(self, fields: list[str], unit: _Unit) -> None:
        self.close_object(unit)
        if unit.motion_label is not None:
            raise self.fail(f"a second motion line in the unit starting at line {unit.start}")
        if len(fields) < 2 or not fields[1].strip():
            raise self.fail("motion line without a label")
        tokens = " ".join(fields[2:]).split()
        times = 0
        while tokens and times < 2 and TIME_RE.match(tokens[0]):
            tokens.pop(0)
            times += 1
        rate: float | None = None
        if len(tokens) > 2 or (len(tokens) == 2 and not is_float(tokens[1])):
            raise self.fail(
                f"garbled motion line: unexpected {' '.join(tokens)!r} "
                "(expected times, then an entity and a success rate)"
            )
        if tokens and is_float(tokens[-1]):
            rate = float(tokens[-1])
            if not 0.0 <= rate <= 1.0:
                raise self.fail(f"success rate {tokens[-1]} is not in [0, 1]")
        unit.motion_label = fields[1].strip()
        unit.motion_line = self.line
        unit.rate = rate

    # -- units -----------------------------------------------------------------------------
    def motion(self, unit: _Unit, inputs: dict[str, Component]) -> Motion | None:
        """The motion a full label names, or ``None`` for a bare action name."""
        label = unit.motion_label or ""
        if action_name(label) is not None:
            return None
        what = f"motion {label!r}"
        match = _SWITCH_LABEL_RE.match(label) or _MOVE_LABEL_RE.match(label)
        action = action_name(match["action"]) if match else None
        if match is None or action is None:
            known = ", ".join(a.value for a in Action)
            raise self.fail(
                f"{NOT_ASSEMBLY}: unknown motion {label!r} (expected an action ({known}) or "
                "a label like 'pick_place O3 stock->G5 onto O1,O2')"
            )
        parts = self.parts(match["parts"], what)
        source = self.location(match["source"], what)
        if "target" not in match.groupdict():
            if action is not Action.SWITCH:
                raise self.fail(f"{what}: only switch happens 'at' one cell")
            return Motion(action, parts, source, source, inputs.get(source, ())[:-2])
        target = self.location(match["target"], what)
        onto = self.parts(match["onto"], what) if match["onto"] else ()
        return Motion(action, parts, source, target, onto)

    def infer(
        self, action: Action, grid: dict[str, Component], outputs: dict[str, Component]
    ) -> FunctionalUnit | None:
        """Rebuild a unit from a bare action name and the unit's grid inputs and outputs."""
        grew = [c for c, comp in outputs.items() if len(comp) > len(grid.get(c, ()))]
        shrank = [c for c, comp in grid.items() if len(outputs.get(c, ())) < len(comp)]
        try:
            if action is Action.PICK_PLACE:
                if len(grew) != 1:
                    return None
                target = grew[0]
                added = outputs[target][len(grid.get(target, ())) :]
                if len(added) != 1:
                    return None
                unit, _ = observe_step(grid, action, part=added[0], target=target)
            elif action is Action.SWITCH:
                if len(grid) != 1:
                    return None
                unit, _ = observe_step(grid, action, source=next(iter(grid)))
            else:
                if len(grew) != 1 or len(shrank) != 1:
                    return None
                unit, _ = observe_step(grid, action, source=shrank[0], target=grew[0])
        except (StepImpossible, AssertionError):
            return None
        return unit

    def finish(self, unit: _Unit) -> None:
        """Turn a unit read up to its ``//`` into a checked :class:`FunctionalUnit`."""
        if unit.motion_label is None:
            raise self.fail(f"the unit starting at line {unit.start} has no motion line")
        for obj in (*unit.inputs, *unit.outputs):
            if obj.location is None:
                raise self._no_location(obj)
        grid: dict[str, Component] = {}
        for obj in unit.inputs:
            if obj.location != STOCK:
                if obj.parts is None:
                    raise self._no_parts(obj)
                if obj.location in grid and grid[obj.location] != obj.parts:
                    raise self.fail(f"two different input objects at {obj.location}", obj.line)
                grid[obj.location] = obj.parts
        outputs: dict[str, Component] = {}
        for obj in unit.outputs:
            if obj.parts is None:
                raise self._no_parts(obj)
            outputs[str(obj.location)] = obj.parts
        self.line = unit.motion_line
        motion = self.motion(unit, grid)
        if motion is None:
            action = action_name(unit.motion_label)
            rebuilt = self.infer(action, grid, outputs) if action is not None else None
            picked = rebuilt.motion.parts if rebuilt is not None else None
        else:
            rebuilt = None
            picked = motion.parts if motion.action is Action.PICK_PLACE else None
        inputs = set()
        for obj in unit.inputs:
            parts = obj.parts if obj.parts is not None else picked
            if parts is None:
                raise self._no_parts(obj)
            inputs.add(ObjectState(parts, str(obj.location)))
        outs = {ObjectState(o.parts or (), str(o.location)) for o in unit.outputs}
        if motion is not None:
            read = FunctionalUnit(frozenset(inputs), motion, frozenset(outs))
            if rebuild_unit(read) != read:
                raise self.fail(f"unit {read.label!r} is not a consistent manipulation")
        else:
            if rebuilt is None or rebuilt.inputs != inputs or rebuilt.outputs != outs:
                ins = " + ".join(n.label for n in sorted(inputs))
                got = " + ".join(n.label for n in sorted(outs))
                raise self.fail(
                    f"{unit.motion_label!r} cannot turn {ins or 'nothing'} into "
                    f"{got or 'nothing'}: not a consistent manipulation"
                )
            read = rebuilt
        self.units.setdefault(read, set()).update(unit.observations)
        if len(self.units) > MAX_FOON_UNITS:
            raise self.fail(f"more than {MAX_FOON_UNITS} units; a FOON file has at most that")
        if unit.rate is not None:
            self.weights.setdefault(read, unit.rate)

    def _no_parts(self, obj: _Object) -> InputError:
        return self.fail(
            f"object {obj.label!r}: cannot tell its parts (give a state "
            "'contains {O1,O2}' or a label like 'O2O1')",
            obj.line,
        )

    def read(self, text: str) -> None:
        unit = _Unit(1)
        last = 0
        for self.line, raw in enumerate(text.split("\n"), start=1):
            raw = raw.removesuffix("\r")
            stripped = raw.strip()
            if not stripped:
                continue
            last = self.line
            if unit.empty:
                unit.start = self.line
            if raw.startswith(OBSERVED + "\t"):
                self.observed(raw, unit)
                continue
            if stripped.startswith("#"):
                continue
            if stripped == "//":
                if not unit.empty:
                    self.finish(unit)
                unit = _Unit(self.line + 1)
                continue
            fields = (
                [f for f in raw.split("\t") if f.strip()] if "\t" in raw else split_fields(stripped)
            )
            tag = _TAG_RE.match(fields[0].strip().strip("!"))
            if tag is None:
                shown = stripped if len(stripped) <= 40 else stripped[:37] + "..."
                raise self.fail(
                    f"garbled line {shown!r} (expected an O, S or M line, '//' or a '#' comment)"
                )
            handler = {"O": self.object_line, "S": self.state_line, "M": self.motion_line}
            handler[tag[1]](fields, unit)
        if not unit.empty:
            raise self.fail(
                f"truncated file: the unit starting at line {unit.start} is not ended by '//'", last
            )


def _read(text: str, source: str, vocab: Vocabulary = PAPER) -> _TextReader:
    reader = _TextReader(source, vocab)
    try:
        reader.read(text)
    except InputError:
        raise
    except Exception as exc:  # a reader never lets anything but InputError escape
        raise reader.fail(f"cannot read this line ({exc.__class__.__name__}: {exc})") from None
    return reader


def loads_text(text: str, source: str = "<string>", vocab: Vocabulary = PAPER) -> Foon:
    """Read a FOON in the public text format (tolerantly; see the module docstring), its
    parts and cells those of ``vocab``'s workcell."""
    return Foon(_read(text, source, vocab).units)


def read_text_weights(text: str, source: str = "<string>") -> dict[FunctionalUnit, float]:
    """The success rates on the motion lines (``Robot 0.8``), per unit read.

    Units without a rate are left out; a unit given twice keeps its first rate.
    """
    return _read(text, source).weights
