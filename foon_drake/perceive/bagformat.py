"""Recordings as ROS 2 bags, read and written with ``rosbags`` (no ROS install).

A bag is a directory with ``metadata.yaml`` and one ``.db3`` (sqlite3) or ``.mcap`` file.
Each part instance has its own ``geometry_msgs/msg/PoseStamped`` topic
``/demo/parts/<type>-<instance>``; the hands are ``/demo/hands/left`` and
``/demo/hands/right``. ``header.stamp`` is the sample time, ``header.frame_id`` must be
``world``. A hand whose orientation is unknown has the all-zero quaternion. Other topics are
ignored. (``-`` is not allowed in ROS 2 topic names by ``rclcpp``; ``rosbags`` does not
mind, and ``/demo/parts/O3_2`` is read as ``O3-2`` for bags made by ROS tools.)
"""

from __future__ import annotations

import contextlib
import enum
import os
import shutil
import sqlite3
import tempfile
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.foon.model import PARTS
from foon_drake.perceive.tracks import HANDS, Recording, TrackBuilder

PARTS_TOPIC = "/demo/parts/"
HANDS_TOPIC = "/demo/hands/"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
FRAME_ID = "world"


class Storage(enum.StrEnum):
    SQLITE3 = "sqlite3"
    MCAP = "mcap"


def is_bag(path: str | os.PathLike[str]) -> bool:
    """True for a directory holding ``metadata.yaml`` (a ROS 2 bag)."""
    p = Path(path)
    return p.is_dir() and (p / "metadata.yaml").is_file()


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def _track_of_topic(topic: str) -> tuple[str, bool] | None:
    if topic.startswith(PARTS_TOPIC):
        name = topic[len(PARTS_TOPIC) :]
        if "-" not in name and "_" in name:  # O3_2, green_plate_2: the last "_"
            head, _, tail = name.rpartition("_")
            name = f"{head}-{tail}"
        return name, False
    if topic.startswith(HANDS_TOPIC):
        return topic[len(HANDS_TOPIC) :], True
    return None


def read_bag(path: str | os.PathLike[str], types: tuple[str, ...] = PARTS) -> Recording:
    """Read and check a ROS 2 bag of parts of ``types`` (the workcell's part types); a
    damaged or truncated bag is an InputError."""
    source = str(path)
    p = Path(path)
    if not p.exists():
        raise InputError("bag not found", source)
    if not is_bag(p):
        raise InputError("not a ROS 2 bag: a directory with metadata.yaml expected", source)
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError

    store = _typestore()
    builder = TrackBuilder(source, ordered_globally=False, types=types)
    read = 0
    expected = 0
    try:
        with Reader(p) as reader:
            wanted = []
            for conn in reader.connections:
                track = _track_of_topic(conn.topic)
                if track is None:
                    continue
                if conn.msgtype != POSE_STAMPED:
                    raise InputError(
                        f"topic {conn.topic} has type {conn.msgtype}, expected {POSE_STAMPED}",
                        source,
                    )
                if track[1] and track[0] not in HANDS:
                    raise InputError(
                        f"unknown hand topic {conn.topic} (hands are left, right)", source
                    )
                wanted.append(conn)
                expected += conn.msgcount
            for conn, _, raw in reader.messages(connections=wanted):
                name, is_hand = _track_of_topic(conn.topic)  # type: ignore[misc]
                msg = store.deserialize_cdr(raw, conn.msgtype)
                read += 1
                stamp = msg.header.stamp
                t = stamp.sec + stamp.nanosec * 1e-9
                where = f"topic {conn.topic}"
                if msg.header.frame_id != FRAME_ID:
                    raise InputError(
                        f"frame_id {msg.header.frame_id!r} at t={t:.3f}, expected "
                        f"{FRAME_ID!r} (poses in the workcell's world frame)",
                        source,
                        where,
                    )
                pos, q = msg.pose.position, msg.pose.orientation
                quat = (q.w, q.x, q.y, q.z)
                if is_hand and not any(quat):
                    quat = None
                builder.add(name, is_hand, t, (pos.x, pos.y, pos.z), quat, where)
    except InputError:
        raise
    except (ReaderError, sqlite3.Error, OSError, Exception) as exc:
        # rosbags' storage plugins raise assorted errors on damaged files
        raise InputError(
            f"unreadable or truncated bag ({exc.__class__.__name__}: {str(exc)[:120]})",
            source,
        ) from None
    if read < expected:
        raise InputError(
            f"truncated bag: {read} of the {expected} messages in metadata.yaml could be read",
            source,
        )
    return builder.build()


def write_bag(
    recording: Recording, path: str | os.PathLike[str], storage: Storage | str = Storage.SQLITE3
) -> None:
    """Write ``recording`` as a bag directory at ``path``, atomically (an old bag is replaced).

    The bag is built in a temporary directory beside ``path`` and renamed into place.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    storage = Storage(storage)
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    store = _typestore()
    pose_stamped = store.types[POSE_STAMPED]
    header_t = store.types["std_msgs/msg/Header"]
    time_t = store.types["builtin_interfaces/msg/Time"]
    pose_t = store.types["geometry_msgs/msg/Pose"]
    point_t = store.types["geometry_msgs/msg/Point"]
    quat_t = store.types["geometry_msgs/msg/Quaternion"]
    plugin = StoragePlugin.MCAP if storage is Storage.MCAP else StoragePlugin.SQLITE3
    work = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        staged = work / target.name
        events = []
        with Writer(staged, version=9, storage_plugin=plugin) as writer:
            for tracks, prefix in ((recording.parts, PARTS_TOPIC), (recording.hands, HANDS_TOPIC)):
                for name, track in tracks.items():
                    conn = writer.add_connection(prefix + name, POSE_STAMPED, typestore=store)
                    for i in range(len(track)):
                        ns = round(float(track.t[i]) * 1e9)
                        events.append((ns, conn.topic, conn, track, i))
            events.sort(key=lambda e: (e[0], e[1]))
            for ns, _, conn, track, i in events:
                x, y, z = (float(v) for v in track.xyz[i])
                qw, qx, qy, qz = (float(v) for v in track.quat[i])
                if qw != qw:  # unknown hand orientation: the all-zero quaternion
                    qw = qx = qy = qz = 0.0
                msg = pose_stamped(
                    header=header_t(
                        stamp=time_t(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=FRAME_ID
                    ),
                    pose=pose_t(
                        position=point_t(x=x, y=y, z=z),
                        orientation=quat_t(x=qx, y=qy, z=qz, w=qw),
                    ),
                )
                writer.write(conn, ns, store.serialize_cdr(msg, POSE_STAMPED))
        if target.exists():
            old = work / ".old"
            os.replace(target, old)
        os.replace(staged, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            shutil.rmtree(work)
