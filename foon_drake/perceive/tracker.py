"""The part tracker: RGB-D frames of the top-view camera -> part and hand pose tracks.

How it works (docs/camera.md, "The tracker"), per frame, all image work in OpenCV / numpy:

1. **Heights.** The depth image and the calibration give every pixel's world height; a pixel
   is on a *top face at level k* when its height is within ``level_tolerance`` of the top of
   a k-part stack (the layout's part heights). Side faces, hands and parts in the air are
   not at such heights and are never taken for a part.
2. **Colours.** The colour image in HSV is split per part type by hue ranges around the
   colours of plans/workcell.yaml (half-way to the next part hue at most), with minimum
   saturation and value; small holes (the pips on the blocks) are closed.
3. **Detections.** Connected components of (colour of type T) and (level k) whose area is
   a whole top face (``min_area``..``max_area`` of the face as seen at that depth) and whose
   minimum-area rectangle is not a sliver: a part of type T, its top face centre back-projected
   through the calibration at the measured height, its yaw from the rectangle (modulo 90 deg,
   a cube's symmetry). A part partly covered (under a hand, under the part stacked on it)
   gives no detection, so no sample is written while it is hidden.
4. **Hands.** White-glove components (low saturation, bright, above the bench) are the hands;
   the palm is the end of the blob nearest the robot. The blob on the robot's left (+y) is
   the human's right hand when both are seen, otherwise each keeps its nearest last position.
5. **Association** per part type, greedily by distance: a detection within ``gate_xy``
   horizontally and ``gate_z`` vertically of a track's last position continues it; the
   others go to the tracks not seen in this frame, preferring those whose last place is now
   visibly empty (the part left) over those still covered there (hidden in place); any rest
   start new tracks, kept (as ``<type>-<n>``, numbered in the order confirmed) once seen in
   ``confirm_frames`` consecutive frames. Identities survive any gap.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import cv2
import numpy as np

from foon_drake.errors import InputError
from foon_drake.perceive.calibration import Calibration
from foon_drake.perceive.camformat import CameraRecording, Frame
from foon_drake.perceive.rotations import yaw_quaternion
from foon_drake.perceive.tracks import Recording, Track
from foon_drake.workcell.layout import MAX_LEVEL, Workcell

HANDS = ("left", "right")


@dataclass(frozen=True)
class TrackerSettings:
    """Thresholds of the tracker (SI units; colours as fractions 0-1)."""

    hue_tolerance_deg: float = 14.0  # at most; less when another part hue is nearer
    min_saturation: float = 0.45
    min_value: float = 0.2
    level_tolerance: float = 0.008  # m
    min_area: float = 0.55  # fraction of a whole top face
    max_area: float = 1.7
    min_side: float = 0.6  # the min-area rectangle's short side / the face's side
    gate_xy: float = 0.03  # m
    gate_z: float = 0.010  # m
    confirm_frames: int = 3
    adopt_frames: int = 30  # a new part waits this long for a hidden one to be seen gone
    glove_max_saturation: float = 0.18
    glove_min_value: float = 0.7
    glove_min_height: float = 0.03  # m above the bench
    hand_min_area_m2: float = 0.002  # a glove blob covers at least this much (m^2 of bench)
    palm_length: float = 0.085  # m: the palm is this end of a glove blob


@dataclass(frozen=True)
class Detection:
    part_type: str
    xyz: np.ndarray  # part centre, world
    yaw: float
    pixel: tuple[float, float]
    area_fraction: float


@dataclass(frozen=True)
class FrameDetections:
    t: float
    parts: list[Detection]
    hands: list[np.ndarray]  # palm centres, world


class Detector:
    """Per-frame detection of parts and hands (steps 1-4 above)."""

    def __init__(self, calib: Calibration, layout: Workcell, settings: TrackerSettings):
        self.calib, self.layout, self.s = calib, layout, settings
        self.bench = layout.bench_top
        self.types = sorted(layout.part_types)
        heights = sorted({layout.part_type(t).size[2] for t in self.types})
        tops = {0.0}
        for _ in range(MAX_LEVEL):
            tops = tops | {a + h for a in tops for h in heights}
        self.level_tops = sorted(t for t in tops if t > 0)
        self.ranges = self._hue_ranges()
        self.kernel = np.ones((3, 3), np.uint8)

    def _hue_ranges(self) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
        """OpenCV HSV ranges (hue 0-179) per part type, split where red wraps around."""
        hues = {}
        for t in self.types:
            r, g, b = self.layout.part_type(t).colour[:3]
            hues[t] = cv2.cvtColor(
                np.uint8([[[round(255 * r), round(255 * g), round(255 * b)]]]), cv2.COLOR_RGB2HSV
            )[0, 0, 0].astype(float)
        s_min = round(255 * self.s.min_saturation)
        v_min = round(255 * self.s.min_value)
        out = {}
        for t, h in hues.items():
            others = [abs((h - o + 90) % 180 - 90) for u, o in hues.items() if u != t]
            tol = min([self.s.hue_tolerance_deg / 2, *(d / 2 - 0.5 for d in others)])
            lo, hi = h - tol, h + tol
            spans = [(lo, hi)]
            if lo < 0:
                spans = [(0, hi), (180 + lo, 179)]
            elif hi > 179:
                spans = [(lo, 179), (0, hi - 180)]
            out[t] = [
                (np.array([math.ceil(a), s_min, v_min]), np.array([math.floor(b), 255, 255]))
                for a, b in spans
            ]
        return out

    def detect(self, frame: Frame) -> FrameDetections:
        return self.detect_with_heights(frame)[0]

    def detect_with_heights(self, frame: Frame) -> tuple[FrameDetections, np.ndarray]:
        """The detections and the world height map (z, NaN where no depth) of ``frame``."""
        c, s = self.calib, self.s
        hsv = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2HSV)
        height = c.height_map(frame.depth) - np.float32(self.bench)
        levels = [
            cv2.inRange(height, float(top - s.level_tolerance), float(top + s.level_tolerance))
            for top in self.level_tops
        ]
        parts: list[Detection] = []
        for t in self.types:
            colour = None
            for lo, hi in self.ranges[t]:
                m = cv2.inRange(hsv, lo, hi)
                colour = m if colour is None else cv2.bitwise_or(colour, m)
            colour = cv2.morphologyEx(colour, cv2.MORPH_CLOSE, self.kernel)
            if not cv2.countNonZero(colour):
                continue
            x, y, w, h = cv2.boundingRect(colour)
            for k, level in enumerate(levels):
                mask = cv2.bitwise_and(colour[y : y + h, x : x + w], level[y : y + h, x : x + w])
                parts += self._components(t, mask, (x, y), height, self.level_tops[k], frame)
        found = FrameDetections(frame.t, parts, self._hands(hsv, height))
        return found, height + np.float32(self.bench)

    def _components(self, ptype, mask, offset, height, top, frame) -> list[Detection]:
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=4)
        if n <= 1:
            return []
        c, s = self.calib, self.s
        size = self.layout.part_type(ptype).size
        # where the top face would be: depth along each candidate's ray
        out = []
        ox, oy = offset
        for i in range(1, n):
            area = stats[i, cv2.CC_STAT_AREA]
            u, v = centroids[i] + (ox, oy)
            a = float(c.world_z_per_depth[round(v), round(u)])
            if a >= -1e-6:
                continue  # a ray that does not go down towards the bench
            depth = (self.bench + top - c.position[2]) / a
            face = (size[0] * c.fx / depth) * (size[1] * c.fy / depth)
            fraction = area / face
            if not s.min_area <= fraction <= s.max_area:
                continue
            ys, xs = np.nonzero(labels == i)
            rect = cv2.minAreaRect(np.column_stack([xs, ys]).astype(np.float32))
            side = min(size[0], size[1]) * c.fx / depth
            if min(rect[1]) + 1 < s.min_side * side:
                continue  # a sliver: an edge seen past the part above, or half under a hand
            z_top = self.bench + float(np.median(height[ys + oy, xs + ox]))
            d = (z_top - c.position[2]) / a
            xyz = c.to_world([u], [v], [d])[0]
            xyz[2] = z_top - size[2] / 2
            out.append(Detection(ptype, xyz, self._yaw(u, v, d, rect[2]), (u, v), fraction))
        return out

    def _yaw(self, u: float, v: float, depth: float, angle_deg: float) -> float:
        """The image angle of a rectangle side -> the part's yaw in the world, in [-45, 45)."""
        a = math.radians(angle_deg)
        p = self.calib.to_world([u, u + 10 * math.cos(a)], [v, v + 10 * math.sin(a)], [depth] * 2)
        yaw = math.atan2(p[1, 1] - p[0, 1], p[1, 0] - p[0, 0])
        return (yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4

    def _hands(self, hsv: np.ndarray, height: np.ndarray) -> list[np.ndarray]:
        s, c = self.s, self.calib
        glove = cv2.inRange(
            hsv,
            np.array([0, 0, round(255 * s.glove_min_value)]),
            np.array([179, round(255 * s.glove_max_saturation), 255]),
        )
        above = cv2.inRange(height, float(s.glove_min_height), 10.0)
        glove = cv2.bitwise_and(glove, above)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(glove, connectivity=8)
        hands = []
        for i in range(1, n):
            x, y, w, h = stats[i, :4]
            depth = c.position[2] - self.bench  # roughly: the bench seen from the camera
            if stats[i, cv2.CC_STAT_AREA] * (depth / c.fx) ** 2 < s.hand_min_area_m2:
                continue
            ys, xs = np.nonzero(labels[y : y + h, x : x + w] == i)
            ys, xs = ys + y, xs + x
            z = height[ys, xs] + np.float32(self.bench)
            d = (z - c.position[2]) / c.world_z_per_depth[ys, xs]
            world = c.to_world(xs, ys, d)
            palm = world[:, 0] <= world[:, 0].min() + s.palm_length  # the end nearest the robot
            centre = np.median(world[palm], axis=0)
            centre[2] -= 0.015  # the palm's top face -> its centre (camera/render.py)
            hands.append(centre)
        return sorted(hands, key=lambda p: p[1])[-2:]


@dataclass
class _Track:
    ptype: str
    last: np.ndarray
    samples: list[tuple[float, np.ndarray, float]] = field(default_factory=list)
    name: str | None = None  # set when confirmed
    streak: int = 0
    seen: bool = False  # in this frame
    before: bool = False  # in the frame before


class Associator:
    """Detections over time -> part instances (step 5 above)."""

    def __init__(self, calib: Calibration, layout: Workcell, settings: TrackerSettings):
        self.calib, self.layout, self.s = calib, layout, settings
        self.tracks: list[_Track] = []
        self.count: dict[str, int] = {}
        self.hands: dict[str, list[tuple[float, np.ndarray]]] = {h: [] for h in HANDS}
        self.switches = 0

    def _covered(self, track: _Track, height: np.ndarray) -> bool:
        """Is the track's last place covered now (something above its top face)?"""
        top = track.last + np.array([0.0, 0.0, self.layout.part_type(track.ptype).size[2] / 2])
        uv, _ = self.calib.project(top[None, :])
        u, v = round(float(uv[0, 0])), round(float(uv[0, 1]))
        h, w = height.shape
        if not (1 <= u < w - 1 and 1 <= v < h - 1):
            return False
        patch = height[v - 1 : v + 2, u - 1 : u + 2]
        if np.all(np.isnan(patch)):
            return True
        return bool(np.nanmedian(patch) > top[2] + self.s.gate_z)

    def update(self, found: FrameDetections, height: np.ndarray) -> None:
        """Add one frame's detections; ``height``: its world height map (for occlusion)."""
        s = self.s
        for tr in self.tracks:
            tr.before, tr.seen = tr.seen, False
        for ptype in sorted({d.part_type for d in found.parts} | {t.ptype for t in self.tracks}):
            dets = [d for d in found.parts if d.part_type == ptype]
            tracks = [t for t in self.tracks if t.ptype == ptype]
            free = set(range(len(dets)))
            pairs = []
            for i, d in enumerate(dets):
                for j, tr in enumerate(tracks):
                    dxy = float(np.hypot(*(d.xyz[:2] - tr.last[:2])))
                    dz = abs(float(d.xyz[2] - tr.last[2]))
                    if dxy <= s.gate_xy and dz <= s.gate_z:
                        pairs.append((dxy, i, j))
            taken = set()
            for _, i, j in sorted(pairs):
                if i in free and j not in taken:
                    self._extend(tracks[j], dets[i], found.t)
                    free.discard(i)
                    taken.add(j)
            # the rest: parts that reappear elsewhere, taken by tracks whose last place is
            # visibly empty now (the part left); a track still covered there is hidden in place
            waiting = [j for j, tr in enumerate(tracks) if j not in taken and tr.name is not None]
            covered = {j for j in waiting if self._covered(tracks[j], height)}
            gone = [j for j in waiting if j not in covered]
            pairs = [
                (float(np.linalg.norm(dets[i].xyz - tracks[j].last)), i, j)
                for j in gone
                for i in free
            ]
            # a part seen at another level of the place where one is hidden: that one, moved
            # up or down in its stack (a switch)
            pairs += [
                (1.0 + float(np.hypot(*(dets[i].xyz[:2] - tracks[j].last[:2]))), i, j)
                for j in covered
                for i in free
                if float(np.hypot(*(dets[i].xyz[:2] - tracks[j].last[:2]))) <= s.gate_xy
            ]
            for _, i, j in sorted(pairs):
                if i in free and j not in taken:
                    self._extend(tracks[j], dets[i], found.t)
                    free.discard(i)
                    taken.add(j)
            for i in sorted(free, key=lambda i: (round(dets[i].xyz[1], 2), dets[i].xyz[0])):
                tr = _Track(ptype, dets[i].xyz)
                self._extend(tr, dets[i], found.t)
                self.tracks.append(tr)
            self._confirm(
                ptype,
                [tracks[j] for j in gone if j not in taken],
                [tracks[j] for j in covered if j not in taken],
            )
        self.tracks = [tr for tr in self.tracks if tr.name is not None or tr.seen]
        self._update_hands(found)

    def _confirm(self, ptype: str, gone: list[_Track], covered: list[_Track]) -> None:
        """Tentative tracks seen ``confirm_frames`` times in a row: a part that reappeared
        (it takes over a track that left its place; after ``adopt_frames``, also one still
        covered there: every part is in view at the start, none comes from nowhere), else a
        new part."""
        for tr in self.tracks:
            if tr.ptype != ptype or tr.name is not None or not tr.seen:
                continue
            if tr.streak < self.s.confirm_frames:
                continue
            if not gone and covered and tr.streak < self.s.adopt_frames:
                continue
            candidates = gone or covered
            if candidates:
                old = min(candidates, key=lambda o: float(np.linalg.norm(o.last - tr.last)))
                candidates.remove(old)
                old.samples += tr.samples
                old.last, old.seen, old.streak = tr.last, True, tr.streak
                tr.seen = False  # dropped below
                continue
            self.count[ptype] = self.count.get(ptype, 0) + 1
            tr.name = f"{ptype}-{self.count[ptype]}"

    def finish(self) -> None:
        """At the end: tentative tracks seen long enough are parts."""
        for tr in self.tracks:
            if tr.name is None and tr.streak >= self.s.confirm_frames:
                self.count[tr.ptype] = self.count.get(tr.ptype, 0) + 1
                tr.name = f"{tr.ptype}-{self.count[tr.ptype]}"

    def _extend(self, tr: _Track, d: Detection, t: float) -> None:
        tr.samples.append((t, d.xyz, d.yaw))
        tr.last = d.xyz
        tr.streak = tr.streak + 1 if tr.before else 1
        tr.seen = True

    def _update_hands(self, found: FrameDetections) -> None:
        seen = found.hands
        last = {h: (v[-1][1] if v else None) for h, v in self.hands.items()}
        if len(seen) == 2:
            # the human faces the robot: their right hand is on the robot's left (+y)
            assign = {"left": seen[0], "right": seen[1]}
        elif len(seen) == 1:
            p = seen[0]
            known = {h: q for h, q in last.items() if q is not None}
            if known:
                hand = min(known, key=lambda h: float(np.linalg.norm(known[h] - p)))
            else:
                hand = "right" if p[1] > 0 else "left"
            assign = {hand: p}
        else:
            assign = {}
        for h, p in assign.items():
            self.hands[h].append((found.t, p))

    def recording(self, source: str) -> Recording:
        parts = {}
        for tr in self.tracks:
            if tr.name is None or not tr.samples:
                continue
            t = np.array([s[0] for s in tr.samples])
            xyz = np.array([s[1] for s in tr.samples])
            quat = np.array([yaw_quaternion(s[2]) for s in tr.samples])
            parts[tr.name] = Track(tr.name, t, xyz, quat)
        hands = {}
        for h, samples in self.hands.items():
            if samples:
                t = np.array([s[0] for s in samples])
                xyz = np.array([s[1] for s in samples])
                hands[h] = Track(h, t, xyz, np.full((len(t), 4), np.nan))
        if not parts:
            raise InputError("no part could be tracked in any frame", source)
        return Recording(source, parts, hands)


@dataclass(frozen=True)
class TrackResult:
    recording: Recording
    frames: int
    seconds: float  # tracking only (not reading the images)
    detections: list[FrameDetections]

    @property
    def frames_per_second(self) -> float:
        return self.frames / max(self.seconds, 1e-9)


def track_frames(
    frames: Iterator[Frame],
    calib: Calibration,
    layout: Workcell,
    source: str,
    settings: TrackerSettings | None = None,
    keep_detections: bool = False,
) -> TrackResult:
    """Track parts and hands through ``frames``; a frame with nothing recognisable (no part,
    no hand; in the first frame: no part) is an InputError naming it."""
    settings = settings or TrackerSettings()
    detector = Detector(calib, layout, settings)
    assoc = Associator(calib, layout, settings)
    spent = 0.0
    count = 0
    kept: list[FrameDetections] = []
    for frame in frames:
        t0 = time.perf_counter()
        found, height = detector.detect_with_heights(frame)
        if not found.parts and (count == 0 or not found.hands):
            raise InputError(
                f"nothing recognisable in frame {frame.index} (t={frame.t:.3f}): no part of the "
                "layout's colours standing on the bench or a stack (check the calibration, "
                "the lighting and the depth image)",
                frame.source,
            )
        assoc.update(found, height)
        spent += time.perf_counter() - t0
        count += 1
        if keep_detections:
            kept.append(found)
    if count == 0:
        raise InputError("no frames", source)
    assoc.finish()
    return TrackResult(assoc.recording(source), count, spent, kept)


def track_camera(
    camera: CameraRecording,
    layout: Workcell,
    settings: TrackerSettings | None = None,
    draw_first: str | None = None,
) -> TrackResult:
    """Track a camera recording (its own calibration); ``draw_first``: a PNG of the first
    frame with its detections drawn."""
    result = track_frames(camera.frames(), camera.calibration, layout, camera.source, settings)
    if draw_first:
        frame = next(iter(camera.frames()))
        found = Detector(camera.calibration, layout, settings or TrackerSettings()).detect(frame)
        from foon_drake.atomic import write_bytes_atomic

        _ok, png = cv2.imencode(
            ".png", cv2.cvtColor(draw_detections(frame, found), cv2.COLOR_RGB2BGR)
        )
        write_bytes_atomic(draw_first, png.tobytes())
    return result


def draw_detections(
    frame: Frame, found: FrameDetections, calib: Calibration | None = None
) -> np.ndarray:
    """The frame's colour image with each detection outlined and labelled (RGB)."""
    img = frame.rgb.copy()
    for d in found.parts:
        u, v = (round(x) for x in d.pixel)
        cv2.rectangle(img, (u - 9, v - 9), (u + 9, v + 9), (255, 255, 255), 1)
        cv2.putText(
            img, d.part_type, (u - 10, v - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1
        )
    if calib is not None:
        for p in found.hands:
            uv, _ = calib.project(p[None, :])
            cv2.drawMarker(
                img, (round(uv[0, 0]), round(uv[0, 1])), (255, 0, 255), cv2.MARKER_CROSS, 14, 2
            )
    return img
