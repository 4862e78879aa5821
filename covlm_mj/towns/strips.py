"""Drawn surfaces of towns given lane by lane (``lane_roads``, e.g. OpenDRIVE imports), for the 3-D
scene and the 2-D map alike: every lane as a ribbon between its edges, a paved hull per junction, and
lane markings (a yellow centre line between opposite directions, dashed lines between lanes of one
direction, solid edge lines beside the outermost driving lanes; none inside junctions).

The outer edge of a lane is the right-hand edge seen in its direction of travel, on both sides of a road.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from covlm_mj.towns.geometry import Polyline
from covlm_mj.towns.meshes import (
    MeshAccumulator,
    convex_hull,
    polygon_prism,
    ribbon,
    simplify_strip,
    vertex_normals,
)
from covlm_mj.towns.schema import StripSpec, TownSpec

DRAW_TOLERANCE_M = 0.1
#: lane kind -> (scene layer, map colour name, raised like a kerb)
KIND_STYLE = {
    "driving": ("road", "road", False),
    "road": ("road", "road", False),
    "parking": ("road", "road", False),
    "shoulder": ("road", "road", False),
    "sidewalk": ("sidewalk", "sidewalk", True),
    "median": ("island", "island", True),
}


@dataclass(frozen=True)
class StripShape:
    """One lane's drawn ribbon."""

    kind: str
    junction: bool
    center: np.ndarray  # (N, 2), direction of travel
    normals: np.ndarray  # (N, 2) left, mitred
    widths: np.ndarray  # (N,)

    def edge(self, d: np.ndarray | float) -> np.ndarray:
        """Points at lateral offset d (left +) from the centre."""
        return self.center + self.normals * np.broadcast_to(d, self.widths.shape)[:, None]

    @property
    def left(self) -> np.ndarray:
        return self.edge(self.widths / 2)

    @property
    def right(self) -> np.ndarray:
        return self.edge(-self.widths / 2)

    def polygon(self) -> np.ndarray:
        """The ribbon as a closed polygon (right edge, then the left edge back)."""
        return np.vstack([self.right, self.left[::-1]])


def _shape(lane: StripSpec, junction: bool) -> StripShape | None:
    pts = np.asarray(lane.center, float)
    widths = np.asarray(lane.width_at_points(), float)
    keep = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6]
    pts, widths = pts[keep], widths[keep]
    if len(pts) < 2 or widths.max() < 0.05:
        return None
    idx = simplify_strip(pts, widths, DRAW_TOLERANCE_M)  # drawn: 10 cm is invisible from the cameras
    pts, widths = pts[idx], widths[idx]
    return StripShape(lane.kind, junction, pts, vertex_normals(pts), widths)


def strip_shapes(spec: TownSpec) -> list[StripShape]:
    """Every drawable lane of the town's lane roads."""
    out = []
    for lr in spec.lane_roads:
        for lane in lr.lanes:
            shape = _shape(lane, lr.junction is not None)
            if shape is not None:
                out.append(shape)
    return out


def junction_hulls(spec: TownSpec) -> list[np.ndarray]:
    """A paved convex hull per junction, under its lanes (closing the gaps between connectors)."""
    pts: dict[str, list[np.ndarray]] = {}
    for lr in spec.lane_roads:
        if lr.junction is None:
            continue
        for lane in lr.lanes:
            shape = _shape(lane, True)
            if shape is not None and lane.kind == "driving":
                pts.setdefault(lr.junction, []).extend([shape.left, shape.right])
    return [hull for p in pts.values() if len(hull := convex_hull(np.vstack(p))) >= 3]


def marking_lines(spec: TownSpec) -> list[tuple[str, np.ndarray, bool]]:
    """(layer, polyline, dashed) of every lane marking of the lane roads outside junctions."""
    out: list[tuple[str, np.ndarray, bool]] = []
    for lr in spec.lane_roads:
        if lr.junction is not None:
            continue
        lanes = {ln.id: ln for ln in lr.lanes}
        drive = {i for i, ln in lanes.items() if ln.kind == "driving"}
        if 1 in drive and -1 in drive:
            out.append(("marking_yellow", np.asarray(lr.line, float), False))
        for i in drive:
            shape = _shape(lanes[i], False)
            if shape is None:
                continue
            outward = i + (1 if i > 0 else -1)
            if outward in drive:
                out.append(("marking", shape.right, True))
            else:
                out.append(("marking", shape.edge(-(shape.widths / 2 - 0.25)), False))
    return out


def _line_band(points: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    vn = vertex_normals(points)
    return points + vn * half, points - vn * half


def add_strip_meshes(
    acc: MeshAccumulator,
    spec: TownSpec,
    road_z: float,
    kerb_z: float,
    marking_z: float,
    marking_width: float,
    dash: tuple[float, float],
) -> None:
    """Road, sidewalk and median ribbons, junction hulls and markings into the scene's accumulator."""
    for hull in junction_hulls(spec):
        acc.add("road", polygon_prism(hull, 0.0, road_z * 0.8), split=True)
    for shape in strip_shapes(spec):
        layer, _, kerb = KIND_STYLE[shape.kind]
        # kerbed strips keep the wall on their inner (road) side only, as the scene's sidewalks do
        piece = ribbon(shape.left, shape.right, 0.0, kerb_z, walls="left") if kerb else None
        acc.add(layer, piece or ribbon(shape.left, shape.right, 0.0, road_z), split=True)
    half = marking_width / 2
    for layer, pts, dashed in marking_lines(spec):
        line = Polyline(pts)
        if not dashed:
            acc.add(layer, ribbon(*_line_band(line.points, half), 0.0, marking_z), split=True)
            continue
        on, off = dash
        for a in np.arange(off / 2, line.length - on, on + off):
            piece = line.trimmed(a, a + on).points
            acc.add(layer, ribbon(*_line_band(piece, half), 0.0, marking_z))
