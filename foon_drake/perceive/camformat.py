"""Camera recordings: RGB-D frames with their stamps and calibration (docs/camera.md).

Two formats, both read by :func:`read_camera` and written by :func:`camera_writer`:

* **A folder of PNGs**: ``camera.yaml`` (the calibration,
  :meth:`~foon_drake.perceive.calibration.Calibration.to_yaml`), ``frames.csv`` (header
  ``frame,t,color,depth``: the frame number, its time in seconds and the two image files
  relative to the folder), ``color/NNNNNN.png`` (8-bit RGB) and ``depth/NNNNNN.png`` (16-bit,
  millimetres, 0 = no depth). ``foon-drake record --camera`` also writes ``ground_truth.csv``,
  the simulated poses (a recording in the CSV format), which the tracker ignores.
* **A ROS 2 bag** (``rosbags``): ``sensor_msgs/msg/Image`` on ``/camera/color/image_raw``
  (``rgb8`` or ``bgr8``) and ``/camera/depth/image_raw`` (``16UC1`` in mm or ``32FC1`` in m),
  ``sensor_msgs/msg/CameraInfo`` on ``/camera/color/camera_info`` and the camera pose in the
  world on ``/tf_static`` (``tf2_msgs/msg/TFMessage``, parent ``world``, child the images'
  ``frame_id``). A colour and a depth image with the same stamp are one frame (registered
  images: the depth image is in the colour camera's frame).
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from foon_drake.errors import InputError
from foon_drake.perceive.calibration import DEPTH_UNIT, Calibration, load_calibration

FRAMES_HEADER = ("frame", "t", "color", "depth")
COLOR_TOPIC = "/camera/color/image_raw"
DEPTH_TOPIC = "/camera/depth/image_raw"
INFO_TOPIC = "/camera/color/camera_info"
TF_TOPIC = "/tf_static"
IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
OPTICAL_FRAME = "camera_color_optical_frame"
MAX_DEPTH_MM = 65535


@dataclass(frozen=True)
class Frame:
    """One RGB-D frame: ``rgb`` (h, w, 3) uint8, ``depth`` (h, w) float32 metres (0: none)."""

    index: int
    t: float
    rgb: np.ndarray
    depth: np.ndarray
    source: str  # where it came from ("DIR/color/000012.png", "BAG topic ... t=...")


@dataclass
class CameraRecording:
    """A camera recording opened for reading: its calibration, frame count and frames."""

    source: str
    calibration: Calibration
    count: int
    _frames: object  # a callable returning an iterator of Frame
    times: np.ndarray | None = None  # frame times, when known without reading the images
    _one: object = None  # folders: frame number in frames.csv order -> Frame

    def frames(self) -> Iterator[Frame]:
        return self._frames()  # type: ignore[operator]

    def frame_near(self, t: float) -> Frame | None:
        """The frame nearest ``t`` (image folders only; ``None`` for bags)."""
        if self.times is None or self._one is None or not len(self.times):
            return None
        i = int(np.argmin(np.abs(self.times - t)))
        return self._one(i)  # type: ignore[operator]


def is_image_folder(path: str | os.PathLike[str]) -> bool:
    p = Path(path)
    return p.is_dir() and (p / "frames.csv").is_file()


def is_camera_bag(path: str | os.PathLike[str]) -> bool:
    """A bag directory whose metadata lists an Image topic."""
    p = Path(path)
    meta = p / "metadata.yaml"
    if not (p.is_dir() and meta.is_file()):
        return False
    try:
        return IMAGE in meta.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False


def is_camera_recording(path: str | os.PathLike[str]) -> bool:
    return is_image_folder(path) or is_camera_bag(path)


def depth_to_mm(depth_m: np.ndarray) -> np.ndarray:
    """Metres -> 16-bit millimetres (0 stays "no depth"; beyond 65.535 m is no depth)."""
    mm = np.rint(depth_m * (1.0 / DEPTH_UNIT))
    return np.where((mm > 0) & (mm <= MAX_DEPTH_MM), mm, 0).astype(np.uint16)


# -- folders of PNGs -------------------------------------------------------------------------


def _decode_png(data: bytes, flags: int, name: str):
    import cv2

    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags) if data else None
    if image is None:
        raise InputError("corrupt or unreadable image (not a PNG/JPEG cv2 can decode)", name)
    return image


def _read_image(path: Path, depth: bool, calib: Calibration) -> np.ndarray:
    import cv2

    name = str(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError("image file not found", name) from None
    except OSError as exc:
        raise InputError(f"cannot read image ({exc.strerror})", name) from None
    if depth:
        image = _decode_png(data, cv2.IMREAD_UNCHANGED, name)
        if image.ndim != 2 or image.dtype != np.uint16:
            raise InputError(
                f"depth image must be 16-bit single channel (mm), got {image.dtype} "
                f"with shape {image.shape}",
                name,
            )
        out = image.astype(np.float32) * np.float32(DEPTH_UNIT)
    else:
        image = _decode_png(data, cv2.IMREAD_COLOR, name)
        out = cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    if out.shape[:2] != (calib.height, calib.width):
        raise InputError(
            f"image is {out.shape[1]}x{out.shape[0]}, the calibration says "
            f"{calib.width}x{calib.height}",
            name,
        )
    return out


def _read_folder(path: Path) -> CameraRecording:
    source = str(path)
    calib = load_calibration(path / "camera.yaml")
    index_file = path / "frames.csv"
    try:
        text = index_file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read ({exc.__class__.__name__})", str(index_file)) from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or tuple(c.strip() for c in rows[0]) != FRAMES_HEADER:
        raise InputError(
            f"expected the header {','.join(FRAMES_HEADER)}", str(index_file), "line 1"
        )
    entries: list[tuple[int, float, str, str]] = []
    last = -np.inf
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        where = f"line {line}"
        if len(row) != 4:
            raise InputError(f"expected 4 columns, got {len(row)}", str(index_file), where)
        try:
            frame, t = int(row[0]), float(row[1])
        except ValueError:
            raise InputError("frame or t is not a number", str(index_file), where) from None
        if not np.isfinite(t) or t < last:
            raise InputError(f"t={row[1]} is not finite or runs backwards", str(index_file), where)
        last = t
        entries.append((frame, t, row[2].strip(), row[3].strip()))
    if not entries:
        raise InputError("no frames listed", str(index_file))

    def one(i: int) -> Frame:
        frame, t, color, depth = entries[i]
        rgb = _read_image(path / color, False, calib)
        d = _read_image(path / depth, True, calib)
        return Frame(frame, t, rgb, d, str(path / color))

    def frames() -> Iterator[Frame]:
        for i in range(len(entries)):
            yield one(i)

    times = np.array([e[1] for e in entries])
    return CameraRecording(source, calib, len(entries), frames, times, one)


class _FolderWriter:
    def __init__(self, staged: Path, calib: Calibration):
        self.dir = staged
        (staged / "color").mkdir(parents=True)
        (staged / "depth").mkdir()
        (staged / "camera.yaml").write_text(calib.to_yaml(), encoding="utf-8")
        self.rows = [",".join(FRAMES_HEADER)]

    def add(self, index: int, t: float, rgb: np.ndarray, depth_m: np.ndarray) -> None:
        import cv2

        name = f"{index:06d}.png"
        cv2.imwrite(str(self.dir / "color" / name), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(self.dir / "depth" / name), depth_to_mm(depth_m))
        self.rows.append(f"{index},{t:.6f},color/{name},depth/{name}")

    def extra(self, name: str, text: str) -> None:
        (self.dir / name).write_text(text, encoding="utf-8")

    def close(self) -> None:
        (self.dir / "frames.csv").write_text("\n".join(self.rows) + "\n", encoding="utf-8")


# -- ROS 2 bags ------------------------------------------------------------------------------


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def _stamp(ns: int, store):
    return store.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


class _BagWriter:
    def __init__(self, staged: Path, calib: Calibration, storage: str):
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.store = store = _typestore()
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self.writer = Writer(staged, version=9, storage_plugin=plugin)
        self.writer.open()
        self.calib = calib
        add = self.writer.add_connection
        self.color = add(COLOR_TOPIC, IMAGE, typestore=store)
        self.depth = add(DEPTH_TOPIC, IMAGE, typestore=store)
        self.info = add(INFO_TOPIC, CAMERA_INFO, typestore=store)
        self.tf = add(TF_TOPIC, TF_MESSAGE, typestore=store)
        self.started = False

    def _header(self, ns: int, frame_id: str = OPTICAL_FRAME):
        return self.store.types["std_msgs/msg/Header"](
            stamp=_stamp(ns, self.store), frame_id=frame_id
        )

    def _write_static(self, ns: int) -> None:
        from foon_drake.perceive.rotations import quaternion_from_matrix

        T = self.store.types
        c = self.calib
        qw, qx, qy, qz = quaternion_from_matrix(c.rotation)
        tf = T["geometry_msgs/msg/TransformStamped"](
            header=self._header(ns, "world"),
            child_frame_id=OPTICAL_FRAME,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](*map(float, c.position)),
                rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
            ),
        )
        msg = T[TF_MESSAGE](transforms=[tf])
        self.writer.write(self.tf, ns, self.store.serialize_cdr(msg, TF_MESSAGE))

    def _camera_info(self, ns: int):
        T, c = self.store.types, self.calib
        return T[CAMERA_INFO](
            header=self._header(ns),
            height=c.height,
            width=c.width,
            distortion_model="plumb_bob",
            d=np.zeros(5),
            k=c.K.reshape(-1),
            r=np.eye(3).reshape(-1),
            p=np.array([c.fx, 0, c.cx, 0, 0, c.fy, c.cy, 0, 0, 0, 1, 0], dtype=float),
            binning_x=0,
            binning_y=0,
            roi=T["sensor_msgs/msg/RegionOfInterest"](
                x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
            ),
        )

    def add(self, index: int, t: float, rgb: np.ndarray, depth_m: np.ndarray) -> None:
        del index
        ns = round(t * 1e9)
        if not self.started:
            self._write_static(ns)
            self.started = True
        T, s = self.store.types, self.store
        h, w = rgb.shape[:2]
        color = T[IMAGE](
            header=self._header(ns),
            height=h,
            width=w,
            encoding="rgb8",
            is_bigendian=0,
            step=3 * w,
            data=np.ascontiguousarray(rgb, dtype=np.uint8).reshape(-1),
        )
        depth = T[IMAGE](
            header=self._header(ns),
            height=h,
            width=w,
            encoding="16UC1",
            is_bigendian=0,
            step=2 * w,
            data=depth_to_mm(depth_m).astype("<u2").view(np.uint8).reshape(-1),
        )
        self.writer.write(self.info, ns, s.serialize_cdr(self._camera_info(ns), CAMERA_INFO))
        self.writer.write(self.color, ns, s.serialize_cdr(color, IMAGE))
        self.writer.write(self.depth, ns, s.serialize_cdr(depth, IMAGE))

    def extra(self, name: str, text: str) -> None:
        del name, text  # ground truth is kept only in image folders

    def close(self) -> None:
        self.writer.close()


def _image_array(msg, source: str, where: str) -> np.ndarray:
    h, w, enc = int(msg.height), int(msg.width), msg.encoding
    data = np.asarray(msg.data, dtype=np.uint8)
    shapes = {
        "rgb8": (3, np.uint8),
        "bgr8": (3, np.uint8),
        "16UC1": (1, ">u2" if msg.is_bigendian else "<u2"),
        "mono16": (1, ">u2" if msg.is_bigendian else "<u2"),
        "32FC1": (1, ">f4" if msg.is_bigendian else "<f4"),
    }
    if enc not in shapes:
        raise InputError(f"unsupported image encoding {enc!r}", source, where)
    channels, dtype = shapes[enc]
    size = np.dtype(dtype).itemsize * channels
    if h <= 0 or w <= 0 or msg.step < w * size or data.size < msg.step * h:
        raise InputError(f"corrupt image: {data.size} bytes for {w}x{h} {enc}", source, where)
    rows = data[: msg.step * h].reshape(h, msg.step)[:, : w * size]
    img = np.ascontiguousarray(rows).view(dtype).reshape(h, w, channels)
    if enc == "bgr8":
        img = img[:, :, ::-1]
    if channels == 1:
        img = img[:, :, 0]
        if enc == "32FC1":
            return np.where(np.isfinite(img), img, 0).astype(np.float32)
        return img.astype(np.float32) * np.float32(DEPTH_UNIT)
    return np.ascontiguousarray(img)


def _read_bag(path: Path) -> CameraRecording:
    source = str(path)
    store = _typestore()
    info, tf, count = _bag_calibration_messages(path, store, source)
    calib = _bag_calibration(info, tf, source)

    def frames() -> Iterator[Frame]:
        yield from _bag_frames(path, store, calib, source)

    return CameraRecording(source, calib, count, frames)


def _bag_calibration_messages(path: Path, store, source: str):
    """(the first camera_info, the first transform from 'world', the frame count)."""
    from rosbags.rosbag2 import Reader

    try:
        with Reader(path) as reader:
            topics = {c.topic: c for c in reader.connections}
            for topic in (COLOR_TOPIC, DEPTH_TOPIC):
                if topic not in topics:
                    raise InputError(f"no {topic} topic (a camera bag needs it)", source)
            wanted = [topics[t] for t in (INFO_TOPIC, TF_TOPIC) if t in topics]
            info = tf = None
            for conn, _, raw in reader.messages(connections=wanted):
                msg = store.deserialize_cdr(raw, conn.msgtype)
                if conn.topic == INFO_TOPIC and info is None:
                    info = msg
                elif conn.topic == TF_TOPIC and tf is None:
                    tf = next((x for x in msg.transforms if x.header.frame_id == "world"), None)
                if info is not None and tf is not None:
                    break
            count = min(topics[COLOR_TOPIC].msgcount, topics[DEPTH_TOPIC].msgcount)
    except InputError:
        raise
    except Exception as exc:  # rosbags' storage plugins raise assorted errors
        raise InputError(f"unreadable bag ({exc.__class__.__name__})", source) from None
    return info, tf, count


def _bag_calibration(info, tf, source: str) -> Calibration:
    """The pinhole calibration of a bag's camera_info and world transform."""
    from foon_drake.perceive.rotations import matrix_from_quaternion

    if info is None:
        raise InputError(f"missing camera calibration: no {INFO_TOPIC} message", source)
    if tf is None:
        raise InputError(
            f"missing camera calibration: no {TF_TOPIC} transform from 'world' to the camera",
            source,
        )
    k = [float(v) for v in info.k]
    if any(abs(float(v)) > 1e-9 for v in info.d):
        raise InputError("camera_info has distortion: rectify the images first", source)
    tr, q = tf.transform.translation, tf.transform.rotation
    calib = Calibration(
        int(info.width),
        int(info.height),
        k[0],
        k[4],
        k[2],
        k[5],
        matrix_from_quaternion((q.w, q.x, q.y, q.z)),
        np.array([tr.x, tr.y, tr.z]),
        source,
    )
    if calib.fx <= 0 or calib.fy <= 0:
        raise InputError("missing camera calibration: camera_info K is empty", source)
    return calib


def _bag_frames(path: Path, store, calib: Calibration, source: str) -> Iterator[Frame]:
    """The bag's colour and depth images paired by stamp, in order."""
    from rosbags.rosbag2 import Reader

    pending: dict[int, dict[str, np.ndarray]] = {}
    index = 0
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if c.topic in (COLOR_TOPIC, DEPTH_TOPIC)]
            for conn, _, raw in reader.messages(connections=conns):
                msg = store.deserialize_cdr(raw, conn.msgtype)
                ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                where = f"topic {conn.topic} t={ns * 1e-9:.3f}"
                img = _image_array(msg, source, where)
                if img.shape[:2] != (calib.height, calib.width):
                    raise InputError(
                        f"image is {img.shape[1]}x{img.shape[0]}, camera_info says "
                        f"{calib.width}x{calib.height}",
                        source,
                        where,
                    )
                slot = pending.setdefault(ns, {})
                slot["rgb" if conn.topic == COLOR_TOPIC else "depth"] = img
                if len(slot) == 2:
                    del pending[ns]
                    yield Frame(index, ns * 1e-9, slot["rgb"], slot["depth"], where)
                    index += 1
    except InputError:
        raise
    except Exception as exc:
        raise InputError(
            f"unreadable or truncated bag ({exc.__class__.__name__})", source
        ) from None


# -- entry points ----------------------------------------------------------------------------


def read_camera(path: str | os.PathLike[str]) -> CameraRecording:
    """Open a camera recording (a folder of PNGs or a bag); frames are read lazily."""
    p = Path(path)
    if not p.exists():
        raise InputError("camera recording not found", str(p))
    if is_image_folder(p):
        return _read_folder(p)
    if is_camera_bag(p):
        return _read_bag(p)
    if p.is_dir() and not (p / "metadata.yaml").exists():
        raise InputError("not a camera recording: no frames.csv and no bag metadata.yaml", str(p))
    raise InputError("not a camera recording (a folder of PNGs or a bag with images)", str(p))


@contextlib.contextmanager
def camera_writer(
    path: str | os.PathLike[str], calibration: Calibration, bag: bool, storage: str = "sqlite3"
):
    """Write a camera recording at ``path`` (a folder of PNGs, or a bag if ``bag``): built in a
    temporary folder beside it and renamed into place when complete (an old one replaced)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        staged = work / target.name
        writer = (
            _BagWriter(staged, calibration, storage) if bag else _FolderWriter(staged, calibration)
        )
        try:
            yield writer
        finally:
            writer.close()
        if target.exists():
            os.replace(target, work / ".old")
        os.replace(staged, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            shutil.rmtree(work)
