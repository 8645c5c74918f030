"""Reading and writing recordings by path: ``.csv`` files and ROS 2 bag directories."""

from __future__ import annotations

import os
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.perceive.bagformat import Storage, is_bag, read_bag, write_bag
from foon_drake.perceive.camformat import (
    is_camera_bag,
    is_camera_recording,
    is_image_folder,
    read_camera,
)
from foon_drake.perceive.csvformat import read_csv, write_csv
from foon_drake.perceive.tracks import Recording
from foon_drake.workcell.layout import Workcell

BAG_FILE_SUFFIXES = (".db3", ".mcap")


def is_recording_path(path: str | os.PathLike[str]) -> bool:
    """True for a ``.csv`` file, a bag directory or a bag's ``.db3``/``.mcap`` file, or a
    camera recording (a folder of PNGs)."""
    p = Path(path)
    return p.suffix.lower() in (".csv", *BAG_FILE_SUFFIXES) or is_bag(p) or is_image_folder(p)


def load_recording(path: str | os.PathLike[str], layout: Workcell) -> Recording:
    """Read a recording: a ``.csv`` file or a bag (its directory, or the file inside it); a
    camera recording (a folder of PNGs, a bag with images) is tracked first
    (:mod:`~foon_drake.perceive.tracker`, docs/camera.md) in ``layout``."""
    p = Path(path)
    if p.suffix.lower() in BAG_FILE_SUFFIXES and p.is_file() and is_camera_bag(p.parent):
        p = p.parent
    if is_camera_recording(p):
        from foon_drake.perceive.tracker import track_camera

        return track_camera(read_camera(p), layout).recording
    types = tuple(layout.part_types)
    if p.suffix.lower() == ".csv":
        return read_csv(p, types)
    if p.suffix.lower() in BAG_FILE_SUFFIXES and p.is_file():
        return read_bag(p.parent, types)
    if p.is_dir():
        return read_bag(p, types)
    if not p.exists():
        raise InputError("recording not found", str(p))
    raise InputError("not a recording (expected a .csv file or a ROS 2 bag directory)", str(p))


def save_recording(
    recording: Recording, path: str | os.PathLike[str], storage: Storage | str = Storage.SQLITE3
) -> None:
    """Write a ``.csv`` file, or a bag directory for any other path (atomically)."""
    if Path(path).suffix.lower() == ".csv":
        write_csv(recording, path)
    else:
        write_bag(recording, path, storage)
