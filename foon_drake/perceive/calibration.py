"""The camera model shared by the simulated camera and the tracker (docs/camera.md).

* :class:`Calibration` - a pinhole camera (rectified images, no distortion): intrinsics and
  its pose in the world frame of plans/workcell.yaml. The camera frame is the optical frame of
  OpenCV, ROS and Drake: x right, y down, z forward (out of the lens); pixel centres are at
  integer coordinates. Written beside every camera recording as ``camera.yaml``.
* :class:`CameraSettings` - what plans/camera.yaml says: the calibration (given as a field of
  view, a position and a point looked at), the frame rate, the depth range and the noise of
  the simulated sensor.

Pure Python and numpy (no Drake): the tracker must run on a real camera's images.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from foon_drake.errors import InputError
from foon_drake.paths import plans_dir
from foon_drake.readers import parse_yaml, read_text
from foon_drake.settings import load_settings, setting

DEFAULT_CAMERA = plans_dir() / "camera.yaml"
DEPTH_UNIT = 0.001  # m per unit of a 16-bit depth image (millimetres, as Kinect drivers)


@dataclass(frozen=True, eq=False)
class Calibration:
    """A pinhole camera: ``K`` from ``fx, fy, cx, cy`` (pixels) and ``X_WC`` (world from camera)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    rotation: np.ndarray  # (3, 3) R_WC: columns are the camera axes in world coordinates
    position: np.ndarray  # (3,) camera centre in the world frame
    source: str = "<calibration>"

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    @property
    def X_WC(self) -> np.ndarray:
        """The 4x4 homogeneous transform world <- camera."""
        out = np.eye(4)
        out[:3, :3], out[:3, 3] = self.rotation, self.position
        return out

    @cached_property
    def world_z_per_depth(self) -> np.ndarray:
        """(height, width): d(world z)/d(depth) along each pixel's ray, for height maps."""
        u = (np.arange(self.width, dtype=np.float32) - self.cx) / self.fx
        v = (np.arange(self.height, dtype=np.float32) - self.cy) / self.fy
        r = self.rotation[2].astype(np.float32)
        return (r[0] * u[None, :] + r[1] * v[:, None] + r[2]).astype(np.float32)

    def height_map(self, depth_m: np.ndarray) -> np.ndarray:
        """World z of every pixel from a depth image in metres (NaN where depth is unknown)."""
        d = np.where(depth_m > 0, depth_m, np.nan).astype(np.float32)
        return np.float32(self.position[2]) + d * self.world_z_per_depth

    def to_world(self, u: np.ndarray, v: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Pixels (u right, v down) at ``depth`` (m along the optical axis) -> world (n, 3)."""
        u, v, d = (np.asarray(a, dtype=float).reshape(-1) for a in (u, v, depth))
        p_c = np.stack([(u - self.cx) / self.fx * d, (v - self.cy) / self.fy * d, d], axis=1)
        return p_c @ self.rotation.T + self.position

    def project(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (n, 3) -> pixels (n, 2) and their depth (n,)."""
        p_c = (np.asarray(xyz, dtype=float).reshape(-1, 3) - self.position) @ self.rotation
        d = p_c[:, 2]
        uv = np.stack([self.fx * p_c[:, 0] / d + self.cx, self.fy * p_c[:, 1] / d + self.cy], 1)
        return uv, d

    def pixel_size_at(self, depth: float) -> float:
        """Metres per pixel (horizontally) at ``depth``."""
        return depth / self.fx

    def to_yaml(self) -> str:
        """The calibration file written beside a camera recording (read by :func:`load`)."""
        k = ", ".join(f"{v:.6f}" for v in self.K.reshape(-1))
        r = ", ".join(f"{v:.9f}" for v in self.rotation.reshape(-1))
        t = ", ".join(f"{v:.6f}" for v in self.position)
        return (
            "# Camera calibration (docs/camera.md): a pinhole camera, rectified images.\n"
            "# Camera frame: x right, y down, z forward (OpenCV / ROS optical frame).\n"
            f"image_width: {self.width}\n"
            f"image_height: {self.height}\n"
            f"camera_matrix: [{k}]  # K, row-major, pixels\n"
            "distortion: [0, 0, 0, 0, 0]  # plumb_bob; only rectified images are supported\n"
            "world_from_camera:  # world frame of plans/workcell.yaml, metres\n"
            f"  translation: [{t}]\n"
            f"  rotation: [{r}]  # R_WC, row-major\n"
            f"depth_unit: {DEPTH_UNIT}  # metres per unit of the 16-bit depth PNGs\n"
        )


def look_at(position: Sequence[float], target: Sequence[float], up: Sequence[float]) -> np.ndarray:
    """R_WC of a camera at ``position`` looking at ``target`` with image-up ``up`` (world)."""
    p, t, u = (np.asarray(a, dtype=float) for a in (position, target, up))
    z = t - p
    if np.linalg.norm(z) < 1e-9:
        raise ValueError("the camera looks at its own position")
    z /= np.linalg.norm(z)
    y = -(u - np.dot(u, z) * z)  # image y points down, opposite to "up"
    if np.linalg.norm(y) < 1e-9:
        raise ValueError("'up' is parallel to the viewing direction")
    y /= np.linalg.norm(y)
    return np.stack([np.cross(y, z), y, z], axis=1)


@dataclass(frozen=True)
class SensorNoise:
    """What the simulated sensor adds: depth noise grows with depth squared (Kinect-like)."""

    depth_sigma: float = setting(0.002, hi=1e3, open_lo=False)  # m at 1 m depth, Gaussian
    colour_sigma: float = setting(2.0, hi=1e3, open_lo=False)  # 8-bit levels, Gaussian
    blur_sigma_px: float = setting(0.5, hi=1e3, open_lo=False)  # colour blur (0: none)


@dataclass(frozen=True)
class CameraFile:
    """plans/camera.yaml as written (read by foon_drake.settings): the camera's image size,
    field of view, rate and pose, and the sensor noise."""

    width: int = setting(section="camera", hi=100_000)  # px
    height: int = setting(section="camera", hi=100_000)
    horizontal_fov_deg: float = setting(section="camera", hi=170.0)
    rate_hz: float = setting(section="camera", hi=1000.0)
    position: tuple[float, float, float] = setting(section="camera", lo=None, length=3)
    look_at: tuple[float, float, float] = setting(section="camera", lo=None, length=3)
    up: tuple[float, float, float] = setting((-1.0, 0.0, 0.0), section="camera", lo=None, length=3)
    depth_range: tuple[float, float] = setting((0.3, 4.0), section="camera", length=2)  # m
    noise: SensorNoise = field(default_factory=SensorNoise)


@dataclass(frozen=True)
class CameraSettings:
    """plans/camera.yaml: the calibration, the frame rate, the depth range and the noise."""

    calibration: Calibration
    rate_hz: float
    depth_range: tuple[float, float]
    noise: SensorNoise
    source: str


def _get(data: Mapping[str, Any], key: str, source: str, where: str) -> Any:
    if not isinstance(data, Mapping) or key not in data:
        raise InputError(f"missing key {where}{key}", source)
    return data[key]


def _floats(value: Any, n: int, key: str, source: str) -> list[float]:
    if (
        not isinstance(value, list | tuple)
        or len(value) != n
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        or not all(math.isfinite(float(v)) for v in value)
    ):
        raise InputError(f"{key} must be a list of {n} finite numbers, got {value!r}", source)
    return [float(v) for v in value]


def _positive(value: Any, key: str, source: str, integer: bool = False) -> float:
    ok = isinstance(value, int) if integer else isinstance(value, int | float)
    if isinstance(value, bool) or not ok or not math.isfinite(value) or value <= 0:
        kind = "a positive integer" if integer else "a positive number"
        raise InputError(f"{key} must be {kind}, got {value!r}", source)
    return value


def load_camera_settings(path: str | os.PathLike[str] | None = None) -> CameraSettings:
    """Read plans/camera.yaml (or another file in its format)."""
    path = DEFAULT_CAMERA if path is None else path
    source = str(path)
    cam = load_settings(CameraFile, path, "camera file")
    try:
        rotation = look_at(cam.position, cam.look_at, cam.up)
    except ValueError as exc:
        raise InputError(f"camera pose: {exc}", source) from None
    w, h = cam.width, cam.height
    f = (w / 2) / math.tan(math.radians(cam.horizontal_fov_deg) / 2)
    pos = np.array(cam.position)
    calib = Calibration(w, h, f, f, (w - 1) / 2, (h - 1) / 2, rotation, pos, source)
    near, far = cam.depth_range
    if not near < far:
        raise InputError("must be [near, far] with 0 < near < far", source, "camera.depth_range")
    return CameraSettings(calib, cam.rate_hz, (near, far), cam.noise, source)


def parse_calibration(text: str, source: str) -> Calibration:
    """A ``camera.yaml`` calibration file (the format of :meth:`Calibration.to_yaml`)."""
    data, _ = parse_yaml(text, source)
    if not isinstance(data, Mapping):
        raise InputError("not a camera calibration (a mapping expected)", source)
    w = int(_positive(_get(data, "image_width", source, ""), "image_width", source, True))
    h = int(_positive(_get(data, "image_height", source, ""), "image_height", source, True))
    k = _floats(_get(data, "camera_matrix", source, ""), 9, "camera_matrix", source)
    fx, fy, cx, cy = k[0], k[4], k[2], k[5]
    if fx <= 0 or fy <= 0 or abs(k[1]) > 1e-9 or k[6:] != [0.0, 0.0, 1.0]:
        raise InputError("camera_matrix is not [fx, 0, cx, 0, fy, cy, 0, 0, 1]", source)
    dist = data.get("distortion", [0, 0, 0, 0, 0])
    if not isinstance(dist, list) or any(
        not isinstance(v, int | float) or abs(v) > 1e-9 for v in dist
    ):
        raise InputError(
            "distortion must be zero: rectify the images first (docs/camera.md)", source
        )
    pose = _get(data, "world_from_camera", source, "")
    t = _floats(_get(pose, "translation", source, "world_from_camera."), 3, "translation", source)
    r = np.array(
        _floats(_get(pose, "rotation", source, "world_from_camera."), 9, "rotation", source)
    ).reshape(3, 3)
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-5) or np.linalg.det(r) < 0:
        raise InputError("world_from_camera.rotation is not a rotation matrix", source)
    unit = data.get("depth_unit", DEPTH_UNIT)
    if not isinstance(unit, int | float) or abs(unit - DEPTH_UNIT) > 1e-12:
        raise InputError(f"depth_unit must be {DEPTH_UNIT} (millimetres)", source)
    return Calibration(w, h, fx, fy, cx, cy, r, np.array(t), source)


def load_calibration(path: str | os.PathLike[str]) -> Calibration:
    """Read a ``camera.yaml`` calibration; a missing file is a one-line InputError."""
    if not os.path.exists(path):
        raise InputError("missing camera calibration (camera.yaml)", str(path))
    return parse_calibration(read_text(path, "camera calibration"), str(path))
