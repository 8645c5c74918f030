"""One typed loader for the settings files under plans/ (docs/inputs.md, "Settings files").

A settings file's schema is a frozen dataclass: its fields are the keys, their annotations
the types (``bool``, ``int``, ``float``, ``str``, ``tuple[float, ...]``), their defaults the
values used when a key is left out (a field without a default must be given), and
:func:`setting` adds what a type cannot say (bounds, choices, a vector's length, the key's
name in the file and a unit to convert). A field whose type is a dataclass is a section; a
field may also name the file's section it is read from (``section=``), so a flat dataclass
can mirror a file in sections. Everything wrong gives one line naming the file and the key
(``InputError(message, file, "section.key")``). Drake-free: the task level may use it.

Collections of sections: ``tuple[Slot, ...]`` is a list of sections (keys ``stock[3].part``),
``Mapping[str, Part]`` a mapping of named sections (``part_types.O2.mass``; a field with
``from_key=True`` receives the name); ``X | None`` may be left out or null; an ``enum`` takes
one of its values. Rules that span fields live in the dataclass's ``validate()`` method, which
raises :class:`SettingError` with the key relative to the dataclass.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from foon_drake.errors import InputError
from foon_drake.readers import read_yaml

T = TypeVar("T")


class SettingError(ValueError):
    """Raised by a schema's ``validate()``: ``key`` relative to the checked dataclass ("" for
    itself), ``message`` one line."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key, self.message = key, message


def setting(
    default: Any = dataclasses.MISSING,
    *,
    lo: float | None = 0.0,
    hi: float | None = None,
    open_lo: bool = True,
    choices: tuple[str, ...] | None = None,
    length: int | None = None,
    section: str | None = None,
    key: str | None = None,
    scale: float = 1.0,
    internal: bool = False,
    from_key: bool = False,
) -> Any:
    """A dataclass field with its rules: numbers within ``lo`` (excluded when ``open_lo``)
    and ``hi`` (included; ``None``: no bound), a string one of ``choices``, a vector of
    ``length`` numbers; read from ``section``/``key`` of the file and multiplied by ``scale``
    (e.g. degrees in the file, radians in the dataclass); an ``internal`` field is set by
    the caller, a ``from_key`` field by the name of its section in a mapping."""
    rules = {
        "lo": lo,
        "hi": hi,
        "open_lo": open_lo,
        "choices": choices,
        "length": length,
        "section": section,
        "key": key,
        "scale": scale,
        "internal": internal or from_key,
        "from_key": from_key,
    }
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=rules)
    return dataclasses.field(default=default, metadata=rules)


def load_settings(cls: type[T], path: str | Path, what: str) -> T:
    """Read and validate the settings file ``path`` into ``cls`` (``what`` names the kind of
    file in a read error: "motion settings file")."""
    data = read_yaml(path, what)[0]
    return settings_from(cls, {} if data is None else data, str(path))


def settings_from(
    cls: type[T], data: Any, source: str, where: str = "", name: str | None = None
) -> T:
    """``cls`` from parsed YAML ``data`` (a mapping of keys and sections); ``name`` goes to
    the ``from_key`` field of a section read from a mapping."""
    if not isinstance(data, Mapping):
        raise InputError("expected a mapping", source, where or "top level")
    hints = typing.get_type_hints(cls)
    fields = dataclasses.fields(cls)
    sections = {f.metadata.get("section") for f in fields} - {None}
    fields = [f for f in fields if not f.metadata.get("internal")]  # set by the caller
    known = {_key(f) for f in fields if not f.metadata.get("section")} | sections
    _check_keys(data, known, source, where)
    values: dict[str, Any] = {
        f.name: name
        for f in dataclasses.fields(cls)
        if f.metadata.get("from_key") and name is not None
    }
    checked: set[str] = set()  # sections whose keys were checked
    for f in fields:
        node, at = data, where
        section = f.metadata.get("section")
        if section is not None:
            node, at = data.get(section), _join(where, section)
            if not isinstance(node, Mapping):
                raise InputError("missing section" if node is None else "expected a mapping",
                                 source, at)  # fmt: skip
            if section not in checked:
                checked.add(section)
                mine = {_key(g) for g in fields if g.metadata.get("section") == section}
                _check_keys(node, mine, source, at)
        key = _key(f)
        if key not in node:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                if not _all_defaults(hints[f.name]):
                    raise InputError("missing key", source, _join(at, key))
                values[f.name] = settings_from(hints[f.name], {}, source, _join(at, key))
            continue
        values[f.name] = _value(hints[f.name], f, node[key], source, _join(at, key))
    out = cls(**values)
    validate = getattr(out, "validate", None)
    if validate is not None:
        try:
            validate()
        except SettingError as e:
            raise InputError(e.message, source, _join(where, e.key) or "top level") from None
    return out


def _all_defaults(kind: Any) -> bool:
    """True if ``kind`` is a section whose every key may be left out."""
    return dataclasses.is_dataclass(kind) and all(
        f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        for f in dataclasses.fields(kind)
        if not f.metadata.get("internal")
    )


def _check_keys(node: Mapping, known: set[str], source: str, where: str) -> None:
    for name in node:
        if name not in known:
            choices = ", ".join(sorted(known))
            raise InputError(f"unknown key (known: {choices})", source, _join(where, name))


def _key(f: dataclasses.Field) -> str:
    return f.metadata.get("key") or f.name


def _join(where: str, key: str) -> str:
    if not key:
        return where
    return f"{where}{key}" if key.startswith("[") else f"{where}.{key}" if where else key


def _value(kind: Any, f: dataclasses.Field, raw: Any, source: str, where: str) -> Any:
    hook = getattr(kind, "from_setting", None)
    if hook is not None:  # a type that reads its own value (e.g. a tagged union)
        return hook(raw, f.metadata, source, where)
    if dataclasses.is_dataclass(kind):
        return settings_from(kind, {} if raw is None else raw, source, where)
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin in (typing.Union, types.UnionType) and type(None) in args:  # X | None
        (inner,) = [a for a in args if a is not type(None)]
        return None if raw is None else _value(inner, f, raw, source, where)
    if origin is tuple and args[-1] is Ellipsis and dataclasses.is_dataclass(args[0]):
        if not isinstance(raw, list):
            raise InputError("expected a list", source, where)
        return tuple(
            settings_from(args[0], item, source, f"{where}[{i}]") for i, item in enumerate(raw)
        )
    if origin in (Mapping, dict) and dataclasses.is_dataclass(args[1]):
        if not isinstance(raw, Mapping):
            raise InputError("expected a mapping", source, where)
        return {
            str(k): settings_from(args[1], v, source, _join(where, str(k)), name=str(k))
            for k, v in raw.items()
        }
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        values = [m.value for m in kind]
        if raw not in values:
            known = ", ".join(repr(v) for v in values)
            raise InputError(f"expected one of {known}, got {raw!r}", source, where)
        return kind(raw)
    rules = f.metadata
    if kind is bool:
        if not isinstance(raw, bool):
            raise InputError(f"expected true or false, got {raw!r}", source, where)
        return raw
    if kind is str:
        choices = rules.get("choices")
        if choices is None and (not isinstance(raw, str) or not raw):
            raise InputError(f"expected a non-empty string, got {raw!r}", source, where)
        if not isinstance(raw, str) or (choices is not None and raw not in choices):
            known = ", ".join(repr(c) for c in choices or ())
            raise InputError(f"expected one of {known}, got {raw!r}", source, where)
        return raw
    if typing.get_origin(kind) is tuple:
        n = rules.get("length")
        if not isinstance(raw, list) or (n is not None and len(raw) != n):
            raise InputError(f"expected a list of {n} numbers", source, where)
        return tuple(_number(float, rules, v, source, f"{where}[{i}]") for i, v in enumerate(raw))
    return _number(kind, rules, raw, source, where)


def _number(kind: type, rules: Mapping, raw: Any, source: str, where: str) -> float | int:
    if isinstance(raw, bool) or not isinstance(raw, int | float):
        raise InputError(f"expected a number, got {raw!r}", source, where)
    if kind is int and (not math.isfinite(raw) or int(raw) != raw):
        raise InputError(f"expected an integer, got {raw!r}", source, where)
    lo, hi, open_lo = rules.get("lo", 0.0), rules.get("hi"), rules.get("open_lo", True)
    inside = math.isfinite(raw) and (
        lo is None or (raw > lo if open_lo else raw >= lo)
    ) and (hi is None or raw <= hi)  # fmt: skip
    if not inside:
        raise InputError(f"{_allowed(lo, hi, open_lo)}, got {raw!r}", source, where)
    if kind is int:
        return int(raw)
    return float(raw) * rules.get("scale", 1.0)


def _allowed(lo: float | None, hi: float | None, open_lo: bool) -> str:
    """``must be in (0, 0.01]``, ``must be positive``, ``must be at least 0`` (all finite)."""
    if hi is not None:
        low = "(-inf" if lo is None else f"{'(' if open_lo else '['}{lo:g}"
        return f"must be in {low}, {hi:g}]"
    if lo is None:
        return "must be finite"
    if lo == 0:
        return "must be positive" if open_lo else "must be at least 0"
    return f"must be {'more than' if open_lo else 'at least'} {lo:g}"
