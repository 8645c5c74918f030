"""Recordings as CSV (docs/recordings.md)::

    t,part,x,y,z,qw,qx,qy,qz
    12.000,O3-2,0.470012,-0.199871,0.762504,0.999998,0.000000,0.000000,0.001745
    12.000,hand_left,0.702110,0.251003,0.901230,,,,

``t`` in seconds (any start, need not be uniform, never decreasing from row to row), ``part``
a part instance ``<type>-<instance>`` or ``hand_left`` / ``hand_right``, the position in
metres and the orientation as a unit quaternion, world frame of plans/workcell.yaml. A
hand's orientation may be left empty. A missing row means the part was not seen.
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path

from foon_drake.atomic import write_text_atomic
from foon_drake.errors import InputError
from foon_drake.foon.model import PARTS
from foon_drake.perceive.tracks import HAND_PREFIX, HANDS, Recording, TrackBuilder, track_label

HEADER = ("t", "part", "x", "y", "z", "qw", "qx", "qy", "qz")


def read_csv(path: str | os.PathLike[str], types: tuple[str, ...] = PARTS) -> Recording:
    """Read and check a CSV recording of parts of ``types`` (the workcell's part types); every
    problem names the file and the line."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", source) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read file ({exc.__class__.__name__})", source) from None
    return parse_csv(text, source, types)


def parse_csv(text: str, source: str = "<string>", types: tuple[str, ...] = PARTS) -> Recording:
    rows = csv.reader(io.StringIO(text))
    builder = TrackBuilder(source, ordered_globally=True, types=types)
    header_seen = False
    for row in rows:
        line = rows.line_num
        where = f"line {line}"
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        cells = [c.strip() for c in row]
        if not header_seen:
            if tuple(cells) != HEADER:
                raise InputError(
                    f"expected the header {','.join(HEADER)}, got {','.join(cells)[:60]!r}",
                    source,
                    where,
                )
            header_seen = True
            continue
        if len(cells) != len(HEADER):
            raise InputError(
                f"expected {len(HEADER)} columns ({','.join(HEADER)}), got {len(cells)}",
                source,
                where,
            )
        label = cells[1]
        is_hand = label.startswith(HAND_PREFIX)
        name = label[len(HAND_PREFIX) :] if is_hand else label
        if is_hand and name not in HANDS:
            raise InputError(
                f"unknown hand {label!r} (hands are hand_left, hand_right)", source, where
            )
        t = _number(cells[0], "t", label, source, where)
        at = f"{label} at t={t:.3f}"
        xyz = tuple(
            _number(c, k, at, source, where) for c, k in zip(cells[2:5], "xyz", strict=True)
        )
        q_cells = cells[5:9]
        if is_hand and all(c == "" for c in q_cells):
            quat = None
        else:
            quat = tuple(
                _number(c, k, at, source, where)
                for c, k in zip(q_cells, ("qw", "qx", "qy", "qz"), strict=True)
            )
        builder.add(name, is_hand, t, xyz, quat, where)  # type: ignore[arg-type]
    if not header_seen:
        raise InputError("empty recording: no header and no samples", source)
    return builder.build()


def _number(cell: str, column: str, what: str, source: str, where: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise InputError(
            f"{what}: column {column} is not a number: {cell!r}", source, where
        ) from None
    if not math.isfinite(value):
        raise InputError(f"{what}: column {column} is not finite ({cell})", source, where)
    return value


def format_csv(recording: Recording) -> str:
    """The CSV text of ``recording``: rows sorted by time, then by track name."""
    rows: list[tuple[float, str, str]] = []
    for is_hand, tracks in ((False, recording.parts), (True, recording.hands)):
        for name, track in tracks.items():
            label = track_label(name, is_hand)
            for i in range(len(track)):
                x, y, z = track.xyz[i]
                q = track.quat[i]
                quat = ",,," if math.isnan(q[0]) else ",".join(f"{v:.6f}" for v in q)
                rows.append((float(track.t[i]), label, f"{x:.6f},{y:.6f},{z:.6f},{quat}"))
    rows.sort(key=lambda r: (r[0], r[1]))
    out = [",".join(HEADER)]
    out += [f"{t:.6f},{label},{rest}" for t, label, rest in rows]
    return "\n".join(out) + "\n"


def write_csv(recording: Recording, path: str | os.PathLike[str]) -> None:
    write_text_atomic(path, format_csv(recording))
