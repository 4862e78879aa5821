"""The embedded default reasoner: critical-object CoT from the six segmentation images alone.

Per view, connected components of vehicle / pedestrian / obstacle pixels; each component's lowest
pixel is projected to the ground with the camera model (distance and bearing in the ego frame);
detections seen by two overlapping views are merged; a per-stream tracker matches them to the previous
query's to measure their velocity relative to the ego. Traffic lights: a lamp's pixels carry its state
(a class per colour); its position comes from its pixel's ray and the lamps' known height above the road,
as a driver judges a light's distance, and (reasoner v5) a lamp whose lit face looks far smaller than a lamp
facing the camera at that distance faces another road: its hood hides it from the side. No simulator state
is used.
"""

from __future__ import annotations

import dataclasses
import math
import time

import cv2
import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.sensors.cameras import CAMERA_NAMES, CameraRig, CameraRigConfig
from covlm_mj.sim.traffic.lights import LAMP_HEIGHT_M, LAMP_M
from covlm_mj.vlm.backends.base import Query, VLMBackend
from covlm_mj.vlm.dialogue import Dialogue, converse
from covlm_mj.vlm.plan_details import answers
from covlm_mj.vlm.prompts import Prompts
from covlm_mj.vlm.reasoning import LIGHT_KINDS, Detection, ReasonerConfig, assess, route_light

OBJECT_CLASSES = (SemanticClass.VEHICLE, SemanticClass.PEDESTRIAN, SemanticClass.STATIC_OBSTACLE)
MERGE_RADIUS_M = 2.5
MAX_RANGE_M = 60.0
LIGHT_VIEWS = (0, 1, 2)  # lamps face the traffic they guard: the ego's own light is in a front view
# A lamp facing the camera is as tall as LAMP_M says (its pixel height / the expected one: median 1.03-1.09
# within 30 m, with the expert on Town02's random routes); one seen 35 deg or more off its axis shows
# 0.2-0.5 of that past its hood. Judged only where the expected height is at least LAMP_JUDGE_PX.
LAMP_FACING_MIN = 0.6
LAMP_JUDGE_PX = 3.0


def components(views: np.ndarray, which, classes) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
    """(view, class, stats, centroids) of each class's connected pixel components in each view of `which`
    (OpenCV's 8-connected stats and centroids, background row dropped)."""
    out = []
    for k in which:
        for cls in classes:
            mask = views[k] == cls
            rows = np.flatnonzero(mask.any(axis=1))
            if len(rows):
                out.append((k, int(cls), *_cropped_components(mask, rows)))
    return out


def _cropped_components(mask: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's components of the whole mask, computed on the box around its pixels (~2x faster: objects
    are small). The box starts on even rows and columns, where OpenCV's 2 x 2 block scan labels the
    components in the same order as on the whole image; stats are shifted back, and each centroid is
    recomputed from its exact pixel sum, as OpenCV divides it (tests check both against the whole image)."""
    cols = np.flatnonzero(mask.any(axis=0))
    r0, c0 = int(rows[0]) & ~1, int(cols[0]) & ~1
    box = np.ascontiguousarray(mask[r0 : int(rows[-1]) + 1, c0 : int(cols[-1]) + 1]).view(np.uint8)
    _, _, stats, centroids = cv2.connectedComponentsWithStats(box, connectivity=8)
    stats, area = stats[1:], stats[1:, cv2.CC_STAT_AREA, None].astype(np.float64)
    stats[:, cv2.CC_STAT_LEFT] += c0
    stats[:, cv2.CC_STAT_TOP] += r0
    return stats, (np.rint(centroids[1:] * area) + area * (c0, r0)) / area


def detect_lights(views: np.ndarray, rig: CameraRig, facing_only: bool = False) -> list[Detection]:
    """Traffic-light lamps in the front views: one Detection per lit lamp (its class is its state), at
    the ground point below it, located from its centre pixel's ray and the lamps' height. `facing_only`:
    drop the lamps that face another road (`faces_the_camera`; a lamp cut by the image's edge is kept)."""
    found: list[Detection] = []
    cam_z = rig.cfg.mount_height
    for k, cls, stats, centroids in components(views, LIGHT_VIEWS, LIGHT_KINDS):
        top, height = stats[:, cv2.CC_STAT_TOP], stats[:, cv2.CC_STAT_HEIGHT]
        whole = (top > 0) & (top + height < views.shape[1])  # a lamp cut by the image's edge: not judged
        for (u, v), height_px, judged in zip(centroids, height, whole & facing_only, strict=True):
            ray = rig.pixel_ray(k, u, v)
            if ray[2] <= 1e-3:
                continue  # at or below the horizon: not a lamp above the road
            t = (LAMP_HEIGHT_M - cam_z) / ray[2]
            x, y = rig.positions[k, 0] + t * ray[0], rig.positions[k, 1] + t * ray[1]
            if math.hypot(x, y) >= MAX_RANGE_M:
                continue
            depth = -t * float(rig.rotations[k][:, 2] @ ray)  # along the camera's axis (its -z)
            if judged and not faces_the_camera(float(height_px), depth, rig.focal):
                continue
            found.append(Detection(SemanticClass(cls), float(x), float(y), view=CAMERA_NAMES[k]))
    return found


def faces_the_camera(height_px: float, depth_m: float, focal_px: float) -> bool:
    """Whether a lamp at depth `depth_m` (along the camera's axis) that shows `height_px` tall faces the
    camera: at least LAMP_FACING_MIN of a facing lamp's height, or too small to judge (LAMP_JUDGE_PX)."""
    expected = focal_px * LAMP_M[2] / max(depth_m, 1e-3)
    return expected < LAMP_JUDGE_PX or height_px >= LAMP_FACING_MIN * expected


def detect(
    views: np.ndarray, rig: CameraRig, min_pixels: int = 3, facing_lights: bool = False
) -> list[Detection]:
    """Objects in six class images: one ground point per connected component, merged across views, then
    the lamps (`facing_lights`: only those facing the ego, `detect_lights`)."""
    found: list[tuple[Detection, int]] = []
    for k, cls, stats, centroids in components(views, range(views.shape[0]), OBJECT_CLASSES):
        keep = np.flatnonzero(stats[:, cv2.CC_STAT_AREA] >= min_pixels)
        if len(keep) == 0:
            continue
        bottom = stats[keep, cv2.CC_STAT_TOP] + stats[keep, cv2.CC_STAT_HEIGHT] - 0.5
        x, y = rig.pixel_to_ground(k, centroids[keep, 0], bottom)
        for xi, yi, area in zip(x, y, stats[keep, cv2.CC_STAT_AREA], strict=True):
            if math.isfinite(xi) and math.hypot(xi, yi) < MAX_RANGE_M:
                found.append(
                    (Detection(SemanticClass(cls), float(xi), float(yi), view=CAMERA_NAMES[k]), area)
                )
    found.sort(key=lambda t: -t[1])  # biggest first: it wins the merge
    merged: list[Detection] = []
    for det, _ in found:
        if all(m.kind != det.kind or math.hypot(m.x - det.x, m.y - det.y) > MERGE_RADIUS_M for m in merged):
            merged.append(det)
    return merged + detect_lights(views, rig, facing_lights)


class SegBackend(VLMBackend):
    """Reasons over the six class images; tracks objects per stream between queries for velocities."""

    name = "seg"
    stream_memory = (*VLMBackend.stream_memory, "_tracks")

    def __init__(self, prompts: Prompts | None = None, cfg: ReasonerConfig | None = None):
        super().__init__(prompts)
        self.cfg = cfg or ReasonerConfig()
        self._rigs: dict[tuple, CameraRig] = {}
        self._tracks: dict[int, tuple[float, list[Detection]]] = {}

    def _rig(self, rig_cfg: CameraRigConfig | None, views: np.ndarray) -> CameraRig:
        base = rig_cfg or CameraRigConfig()
        cfg = dataclasses.replace(base, width=views.shape[2], height=views.shape[1])
        key = dataclasses.astuple(cfg)
        if key not in self._rigs:
            self._rigs[key] = CameraRig(cfg)
        return self._rigs[key]

    def _track(self, stream: int, time_s: float, dets: list[Detection], v_ego: float) -> list[Detection]:
        previous = self._tracks.get(stream)
        out = []
        for d in dets:
            vx, vy, tracked = -v_ego, 0.0, False  # unseen before: assume it stands still in the world
            if previous is not None and time_s > previous[0]:
                dt = time_s - previous[0]
                gate = 2.0 + 20.0 * dt
                same = [p for p in previous[1] if p.kind == d.kind]
                if same:
                    p = min(same, key=lambda p: math.hypot(p.x - d.x, p.y - d.y))
                    if math.hypot(p.x - d.x, p.y - d.y) < gate:
                        vx, vy, tracked = (d.x - p.x) / dt, (d.y - p.y) / dt, True
            out.append(dataclasses.replace(d, vx=vx, vy=vy, tracked=tracked))
        self._tracks[stream] = (time_s, out)
        return out

    def reason(self, query: Query) -> tuple[tuple[str, str, str], str | None]:
        """The three answers for one query, and the critical object's class name."""
        rig = self._rig(query.rig, query.views)
        v_ego = max(query.context.speed_kmh / 3.6, 0.0)
        dets = self._track(
            query.stream, query.time_s, detect(query.views, rig, facing_lights=self.cfg.route_lights), v_ego
        )
        if self.cfg.route_lights:
            dets = [d for d in dets if d.kind not in LIGHT_KINDS or route_light(d, query.context, self.cfg)]
        assessment = assess(dets, query.context, self.cfg)
        critical = assessment.critical.kind.name.lower() if assessment.critical is not None else None
        return answers(assessment, query.context, self.cfg), critical

    def _query(self, queries: list[Query]) -> list[Dialogue]:
        return answer_with(self, queries)


def answer_with(backend: SegBackend | VLMBackend, queries: list[Query]) -> list[Dialogue]:
    """Run `backend.reason` on each query and record the answers as three-turn dialogues."""
    results, seconds = [], []
    for q in queries:
        start = time.perf_counter()
        results.append(backend.reason(q))
        seconds.append(time.perf_counter() - start)

    def ask(histories, _images):
        turn = (len(histories[0]) - 2) // 2  # system + user (+ assistant, user) ...
        return [answers[turn] for answers, _ in results]

    dialogues = converse(
        ask, backend.prompts, [q.context for q in queries], [None] * len(queries), backend.name
    )
    for d, (_, critical), spent in zip(dialogues, results, seconds, strict=True):
        d.critical_object = critical
        d.turn_seconds[0] += spent  # the reasoning happens before the turns are written down
    return dialogues
