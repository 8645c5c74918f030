"""The simulated top-view RGB-D camera: Drake renders a recording's poses (docs/camera.md).

The scene is the bench of plans/workcell.yaml (grid lines, stock patches), one block per
part instance of the recording (coloured as its part type, pips on top) and the human's two
hands as gloves: a palm box at the hand point (the recorder puts it 40 mm above the centre of
a held part, so the palm hides what it holds and what is below) and a forearm box towards
the human (+x). No robot: the human demonstrates while the YuMi is parked and the camera
looks at the bench in front of it; leaving it out also keeps rendering fast.

Every body is a free body of a continuous MultibodyPlant that is never simulated: for each
frame the poses are written into the context and the ``RgbdSensor`` (VTK, headless) renders
colour and depth. :func:`add_sensor_noise` then adds the sensor's noise (plans/camera.yaml).
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np
from pydrake.geometry import (
    Box,
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from foon_drake.foon.demo import Demonstration
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.perceive.calibration import CameraSettings, SensorNoise
from foon_drake.perceive.camformat import camera_writer
from foon_drake.perceive.csvformat import format_csv
from foon_drake.perceive.recorder import Noise, RecorderLog, record
from foon_drake.perceive.tracks import Recording, part_type
from foon_drake.workcell.blocks import add_block_body
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.scene import add_bench

RENDERER = "foon_drake_vtk"
GLOVE_COLOUR = (0.93, 0.93, 0.90, 1.0)  # white gloves: unsaturated, unlike every part colour
PALM_SIZE = (0.085, 0.075, 0.03)  # m (x along the forearm, y across, z thickness)
FOREARM_SIZE = (0.16, 0.065, 0.05)


@dataclass(frozen=True)
class RenderedFrame:
    """One camera frame: ``rgb`` (h, w, 3) uint8 and ``depth`` (h, w) float32 metres, 0 where
    the sensor has no depth (out of range or nothing there)."""

    t: float
    rgb: np.ndarray
    depth: np.ndarray


def _add_hand(plant: MultibodyPlant, name: str):
    instance = plant.AddModelInstance(name)
    body = plant.AddRigidBody(name, instance, SpatialInertia.SolidBoxWithMass(0.4, 0.1, 0.1, 0.1))
    colour = np.array(GLOVE_COLOUR)
    plant.RegisterVisualGeometry(body, RigidTransform(), Box(*PALM_SIZE), "palm", colour)
    offset = [PALM_SIZE[0] / 2 + FOREARM_SIZE[0] / 2 - 0.01, 0.0, 0.02]
    plant.RegisterVisualGeometry(body, RigidTransform(offset), Box(*FOREARM_SIZE), "arm", colour)
    return body


class CameraScene:
    """The bench, one block per part of ``recording`` and its hands, seen by the camera."""

    def __init__(self, layout: Workcell, settings: CameraSettings, recording: Recording):
        self.settings = settings
        calib = settings.calibration
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))
        add_bench(plant, layout)
        self._bodies = {}
        for name in sorted(recording.parts):
            self._bodies[name] = add_block_body(plant, layout, name, part_type(name), False)
        for hand in sorted(recording.hands):
            self._bodies[f"hand_{hand}"] = _add_hand(plant, f"hand_{hand}")
        plant.Finalize()
        near, far = settings.depth_range
        info = CameraInfo(calib.width, calib.height, calib.fx, calib.fy, calib.cx, calib.cy)
        core = RenderCameraCore(
            RENDERER, info, ClippingRange(near * 0.5, far * 2), RigidTransform()
        )
        color = ColorRenderCamera(core, False)
        depth = DepthRenderCamera(core, DepthRange(near, far))
        X_WC = RigidTransform(RotationMatrix(calib.rotation), calib.position)
        world = scene_graph.world_frame_id()
        self.sensor = builder.AddSystem(RgbdSensor(world, X_WC, color, depth))
        builder.Connect(scene_graph.get_query_output_port(), self.sensor.query_object_input_port())
        self.diagram = builder.Build()
        self.plant = plant
        self._context = self.diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyContextFromRoot(self._context)
        self._sensor_context = self.sensor.GetMyContextFromRoot(self._context)
        self._q = plant.GetPositions(self._plant_context)
        self._start = {n: b.floating_positions_start() for n, b in self._bodies.items()}

    def render(
        self, poses: Mapping[str, tuple[np.ndarray, np.ndarray | None]], t: float = 0.0
    ) -> RenderedFrame:
        """Render with ``poses``: name -> (xyz, quaternion wxyz or None); others stay put."""
        q = self._q
        for name, (xyz, quat) in poses.items():
            i = self._start[name]
            q[i : i + 4] = (1.0, 0.0, 0.0, 0.0) if quat is None or np.isnan(quat[0]) else quat
            q[i + 4 : i + 7] = xyz
        self.plant.SetPositions(self._plant_context, q)
        rgba = self.sensor.color_image_output_port().Eval(self._sensor_context).data
        depth = self.sensor.depth_image_32F_output_port().Eval(self._sensor_context).data
        d = np.array(depth[:, :, 0], dtype=np.float32)
        d[~np.isfinite(d)] = 0.0
        near, far = self.settings.depth_range
        d[(d < near) | (d > far)] = 0.0
        return RenderedFrame(t, np.array(rgba[:, :, :3]), d)


def recording_frames(recording: Recording) -> Iterator[tuple[float, dict]]:
    """(t, poses) at every sample time of a complete recording (every track at every frame,
    as the recorder writes ground truth): what :meth:`CameraScene.render` takes."""
    tracks = {**recording.parts, **{f"hand_{h}": tr for h, tr in recording.hands.items()}}
    times = np.unique(np.concatenate([tr.t for tr in tracks.values()]))
    index = {n: 0 for n in tracks}
    for t in times:
        poses = {}
        for name, tr in tracks.items():
            i = index[name]
            while i + 1 < len(tr) and tr.t[i + 1] <= t:
                i += 1
            index[name] = i
            poses[name] = (tr.xyz[i], tr.quat[i])
        yield float(t), poses


def add_sensor_noise(
    frame: RenderedFrame, noise: SensorNoise, rng: np.random.Generator
) -> RenderedFrame:
    """Kinect-like noise: Gaussian depth noise growing with depth squared, kept where there is
    depth; Gaussian blur and noise on the colour image."""
    rgb = frame.rgb
    if noise.blur_sigma_px > 0:
        rgb = cv2.GaussianBlur(rgb, (0, 0), noise.blur_sigma_px)
    if noise.colour_sigma > 0:
        n = rng.normal(0.0, noise.colour_sigma, size=rgb.shape).astype(np.float32)
        rgb = np.clip(rgb.astype(np.float32) + n, 0, 255).astype(np.uint8)
    depth = frame.depth
    if noise.depth_sigma > 0:
        n = rng.normal(0.0, noise.depth_sigma, size=depth.shape).astype(np.float32)
        depth = np.where(depth > 0, depth + n * depth * depth, 0.0).astype(np.float32)
    return RenderedFrame(frame.t, rgb, depth)


def ground_truth_noise(noise: Noise, rate_hz: float) -> Noise:
    """The recorder's human (placements, nudges, no-ops) without its tracker model: every
    part and hand at every frame, exact, at the camera's steady frame rate."""
    return replace(
        noise,
        position_sigma=0.0,
        orientation_sigma_deg=0.0,
        rate_hz=(rate_hz, rate_hz),
        jitter=0.0,
        dropout=0.0,
        burst_rate=0.0,
        outlier_rate=0.0,
        occlusion=False,
        hands=True,
    )


@dataclass(frozen=True)
class CameraRun:
    """What :func:`record_camera` did: the ground truth, the frames, the time spent."""

    truth: Recording
    log: RecorderLog
    frames: int
    render_seconds: float  # rendering and noise only (not the scene build, not the writing)
    build_seconds: float


def record_camera(
    demo: Demonstration,
    layout: Workcell,
    settings: CameraSettings,
    output: str | Path,
    *,
    noise: Noise | None = None,
    seed: int = 0,
    bag: bool = False,
    storage: str = "sqlite3",
    rate_hz: float | None = None,
) -> CameraRun:
    """Simulate the human doing ``demo`` and film it: a camera recording at ``output``."""
    rate = settings.rate_hz if rate_hz is None else rate_hz
    truth, log = record(demo, layout, ground_truth_noise(noise or Noise(), rate), seed, str(output))
    t0 = time.perf_counter()
    scene = CameraScene(layout, settings, truth)
    build = time.perf_counter() - t0
    rng = np.random.default_rng(seed + 7919)
    rendering = 0.0
    n = 0
    with camera_writer(output, settings.calibration, bag, storage) as writer:
        writer.extra("ground_truth.csv", format_csv(truth))
        for t, poses in recording_frames(truth):
            raise_if_interrupted()
            t1 = time.perf_counter()
            frame = add_sensor_noise(scene.render(poses, t), settings.noise, rng)
            rendering += time.perf_counter() - t1
            writer.add(n, t, frame.rgb, frame.depth)
            n += 1
    return CameraRun(truth, log, n, rendering, build)
