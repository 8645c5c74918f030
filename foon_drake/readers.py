"""One reader per input format: every failure is an :class:`InputError` naming the file.

Every file foon-drake reads goes through :func:`read_text` (bytes to text) and then
:func:`parse_yaml` or :func:`parse_json`. Whatever is wrong with the file - missing,
a folder, too large, not UTF-8, malformed, a key given twice, nested too deeply, a number
that does not fit - becomes one ``InputError(message, source, location)``; nothing else
escapes (no RecursionError, UnicodeDecodeError, OverflowError, ValueError, yaml.YAMLError).

Limits (:mod:`foon_drake.limits`, docs/inputs.md): a file is at most ``MAX_INPUT_BYTES``,
nested at most ``MAX_DEPTH`` levels, integers have at most ``MAX_INT_DIGITS`` digits and every
number written in a file must fit a float (``1e400`` is refused, not read as infinity).
"""

from __future__ import annotations

import json
import math
import os
import stat
from typing import Any

import yaml

from foon_drake.errors import InputError
from foon_drake.limits import MAX_DEPTH, MAX_INPUT_BYTES, MAX_INT_DIGITS, MAX_YAML_CHARS


def _megabytes(n: int) -> str:
    return f"{n / 2**20:.1f} MB"


def read_bytes(
    path: str | os.PathLike[str], what: str = "file", limit: int = MAX_INPUT_BYTES
) -> bytes:
    """The bytes of ``path`` (at most ``limit``, default :data:`MAX_INPUT_BYTES`); ``what``
    names it in errors.

    Regular files, pipes and process substitutions (``<(...)``) are read; a folder is not.
    """
    source = str(path)
    try:
        info = os.stat(path)
        if stat.S_ISDIR(info.st_mode):
            raise InputError(f"is a folder, not a {what}", source)
        if stat.S_ISREG(info.st_mode) and info.st_size > limit:
            raise InputError(
                f"{what} too large ({_megabytes(info.st_size)}; the limit is {_megabytes(limit)})",
                source,
            )
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except FileNotFoundError:
        raise InputError(f"cannot read: {what} not found", source) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc.__class__.__name__}", source) from None
    if len(data) > limit:
        raise InputError(f"{what} too large (the limit is {_megabytes(limit)})", source)
    return data


def decode_text(data: bytes, source: str) -> str:
    """UTF-8 text (a leading byte-order mark is allowed); the first bad byte is named."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        offset = exc.start
        line = data.count(b"\n", 0, offset) + 1
        column = offset - (data.rfind(b"\n", 0, offset) + 1) + 1
        raise InputError(
            f"not UTF-8 text: byte 0x{data[offset]:02x} at column {column}",
            source,
            f"line {line}",
        ) from None


def read_text(
    path: str | os.PathLike[str], what: str = "file", limit: int = MAX_INPUT_BYTES
) -> str:
    return decode_text(read_bytes(path, what, limit), str(path))


# -- YAML ------------------------------------------------------------------------------------


def _line_of(mark: Any) -> str | None:
    return f"line {mark.line + 1}" if mark is not None else None


# libyaml's parser (C) when PyYAML has it: six times faster, and it refuses nesting deeper
# than 1000 itself (the pure-Python one runs out of recursion instead: caught below). The
# composed node tree is then checked against MAX_DEPTH, with the line.
_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _StrictLoader(_SafeLoader):
    """SafeLoader that refuses duplicate keys, deep nesting and numbers that do not fit."""

    source = "<string>"

    def construct_mapping(self, node, deep=False):  # type: ignore[override]
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, Any] = {}
            for key_node, _value in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # unhashable: the base class says so with its line
                    continue
                if first is not None:
                    raise InputError(
                        f"key {key!r} given twice (first at line {first.line + 1})",
                        self.source,
                        _line_of(key_node.start_mark),
                    )
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node):  # type: ignore[override]
        digits = sum(ch.isdigit() for ch in str(node.value))
        if digits > MAX_INT_DIGITS:
            raise InputError(
                f"integer with {digits} digits (at most {MAX_INT_DIGITS})",
                self.source,
                _line_of(node.start_mark),
            )
        return super().construct_yaml_int(node)

    def construct_yaml_float(self, node):  # type: ignore[override]
        value = super().construct_yaml_float(node)
        text = str(node.value).lower()
        if math.isinf(value) and "inf" not in text:
            raise InputError(
                f"number {_short(node.value)} is too large for a float",
                self.source,
                _line_of(node.start_mark),
            )
        return value


_StrictLoader.add_constructor("tag:yaml.org,2002:int", _StrictLoader.construct_yaml_int)
_StrictLoader.add_constructor("tag:yaml.org,2002:float", _StrictLoader.construct_yaml_float)


def _short(text: Any, n: int = 24) -> str:
    text = str(text)
    return text if len(text) <= n else text[: n - 3] + "..."


def _check_node_depth(node: yaml.Node, source: str) -> None:
    stack = [(node, 1)]
    while stack:
        current, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise InputError(
                f"nested deeper than {MAX_DEPTH} levels", source, _line_of(current.start_mark)
            )
        if isinstance(current, yaml.SequenceNode):
            stack.extend((child, depth + 1) for child in current.value)
        elif isinstance(current, yaml.MappingNode):
            stack.extend((v, depth + 1) for _, v in current.value)


def parse_yaml(text: str, source: str = "<string>") -> tuple[Any, yaml.Node | None]:
    """The data of a YAML document and its node tree (for line numbers)."""
    if len(text) > MAX_YAML_CHARS:
        raise InputError(
            f"YAML file too large ({len(text)} characters; the limit is {MAX_YAML_CHARS})",
            source,
        )
    loader = None
    try:
        loader = _StrictLoader(text)
        loader.source = source
        node = loader.get_single_node()
        if node is not None:
            _check_node_depth(node, source)
        data = loader.construct_document(node) if node is not None else None
    except InputError:
        raise
    except yaml.MarkedYAMLError as exc:
        problem = exc.problem or exc.context or "malformed YAML"
        raise InputError(f"malformed YAML: {problem}", source, _line_of(exc.problem_mark)) from None
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1 if exc.position is not None else None
        problem = f"malformed YAML: character #x{exc.character:04x} is not allowed"
        raise InputError(problem, source, f"line {line}" if line else None) from None
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        raise InputError(f"malformed YAML: {first}", source) from None
    except RecursionError:
        raise InputError(f"nested deeper than {MAX_DEPTH} levels", source) from None
    except (ValueError, OverflowError, TypeError) as exc:
        raise InputError(f"malformed YAML: {_short(exc, 80)}", source) from None
    finally:
        if loader is not None:
            loader.dispose()
    return data, node


def read_yaml(path: str | os.PathLike[str], what: str = "file") -> tuple[Any, yaml.Node | None]:
    """Read and parse a YAML file: ``(data, node)``; see :func:`parse_yaml`."""
    return parse_yaml(read_text(path, what), str(path))


# -- JSON ------------------------------------------------------------------------------------


class _JsonProblem(Exception):
    pass


def yaml_child(node: yaml.Node | None, key: str) -> yaml.Node | None:
    """The value node under ``key`` of a YAML mapping node (None if absent)."""
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode) and k.value == key:
                return v
    return None


def yaml_line(node: yaml.Node | None) -> str | None:
    """``line N`` of a YAML node, for error messages (None without a node)."""
    return f"line {node.start_mark.line + 1}" if node is not None else None


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    obj: dict[str, Any] = {}
    for key, value in pairs:
        if key in obj:
            raise _JsonProblem(f"key {key!r} given twice in one object")
        obj[key] = value
    return obj


def _float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _JsonProblem(f"number {_short(text)} is too large for a float")
    return value


def _int(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        raise _JsonProblem(f"integer with {digits} digits (at most {MAX_INT_DIGITS})")
    return int(text)


def _constant(text: str) -> float:
    raise _JsonProblem(f"{text} is not a JSON number")


def _check_depth(data: Any, source: str) -> None:
    stack = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise InputError(f"nested deeper than {MAX_DEPTH} levels", source)
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for v in value.values() if isinstance(v, dict | list))
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value if isinstance(v, dict | list))


def parse_json(text: str, source: str = "<string>", *, bulk: bool = False) -> Any:
    """Parse JSON strictly: no duplicate keys, NaN/Infinity, overflowing numbers or deep
    nesting.  ``bulk=True`` is for large files whose reader checks every value's type anyway
    (FOON JSON, 100k units): integers are left to Python (which refuses more than 4300
    digits) and nesting to the parser's own recursion limit (a RecursionError, still one
    line) instead of a hook per integer and a walk over the whole tree, which would make the
    load 4x slower."""
    try:
        data = json.loads(
            text,
            object_pairs_hook=_pairs,
            parse_float=_float,
            parse_int=None if bulk else _int,
            parse_constant=_constant,
        )
    except json.JSONDecodeError as exc:
        raise InputError(f"malformed JSON: {exc.msg}", source, f"line {exc.lineno}") from None
    except _JsonProblem as exc:
        raise InputError(str(exc), source) from None
    except RecursionError:
        raise InputError(f"nested deeper than {MAX_DEPTH} levels", source) from None
    except (ValueError, OverflowError) as exc:
        raise InputError(f"malformed JSON: {_short(exc, 80)}", source) from None
    if not bulk:
        _check_depth(data, source)
    return data


def read_json(path: str | os.PathLike[str], what: str = "file") -> Any:
    """Read and parse a JSON file; see :func:`parse_json`."""
    return parse_json(read_text(path, what), str(path))
