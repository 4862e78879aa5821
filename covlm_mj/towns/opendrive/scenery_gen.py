"""Town-like scenery in the free space between an imported town's roads, seeded.

OpenDRIVE files describe roads only (CARLA's buildings and trees are meshes in the Unreal project), so
the six segmentation cameras would see an empty plain. :func:`generate_scenery` fills the space left by
the paved surfaces (driving lanes, shoulders, sidewalks, ...) instead:

- **buildings** along every block's frontage, set back ``SETBACK_M`` from the paving, facing it, with
  seeded widths, depths and heights (houses and shops for a small-street town, offices and towers for a
  downtown with multi-lane avenues);
- **trees** on a jittered grid in the open ground behind and between them, only within ``TREE_REACH_M``
  of the paving (the cameras see no further through the blocks; every tree costs a hidden collider);
- **poles** (signs / street lights) every ``POLE_SPACING_M`` along the outer edge of each sidewalk.

The ground itself is grass (terrain class). The result is plain town-file data (``buildings``, ``trees``,
``props``), so a user can edit it like any hand-written town.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from shapely import Polygon, box, contains_xy, prepare, unary_union
from shapely.geometry import LineString, MultiPolygon
from shapely.geometry.polygon import orient

from covlm_mj.towns.opendrive.lanes import Section, Strip

SETBACK_M = 2.0
TREE_REACH_M = 30.0
POLE_SPACING_M = 60.0
MAX_TREES = 120  # every tree is a hidden collider geom: physics pays per geom


@dataclass
class GeneratedScenery:
    """Scenery as town-file mappings."""

    buildings: list[dict] = field(default_factory=list)
    trees: list[list[float]] = field(default_factory=list)
    props: list[dict] = field(default_factory=list)


def _ribbon(strip: Strip) -> Polygon | None:
    c, w = strip.center, strip.widths
    seg = np.diff(c, axis=0)
    ok = np.linalg.norm(seg, axis=1) > 1e-6
    if not ok.any():
        return None
    seg = seg[ok] / np.linalg.norm(seg[ok], axis=1)[:, None]
    nrm = np.stack([-seg[:, 1], seg[:, 0]], axis=1)
    vn = np.vstack([nrm[:1], nrm[:-1] + nrm[1:], nrm[-1:]])
    vn /= np.maximum(np.linalg.norm(vn, axis=1), 1e-9)[:, None]
    pts, width = c[np.r_[True, ok]], w[np.r_[True, ok]]
    ring = np.vstack([pts + vn * (width / 2)[:, None], (pts - vn * (width / 2)[:, None])[::-1]])
    poly = Polygon(ring)
    return poly if poly.is_valid else poly.buffer(0)


def paved_area(sections: list[Section]):
    """Union of every drawn strip (roads, shoulders, sidewalks, medians, parking)."""
    polys = [p for sec in sections for st in sec.strips if (p := _ribbon(st)) is not None and not p.is_empty]
    return unary_union(polys)


def _downtown(sections: list[Section]) -> bool:
    """Multi-lane avenues make a downtown: more than a fifth of the routed length has 2+ lanes each way."""
    multi = total = 0.0
    for sec in sections:
        if sec.junction is not None:
            continue
        drive = [st for st in sec.strips if st.kind == "driving"]
        length = sum(st.length for st in drive)
        total += length
        if max(sum(st.lane < 0 for st in drive), sum(st.lane > 0 for st in drive), 0) >= 2:
            multi += length
    return total > 0 and multi / total > 0.2


class _Taken:
    """Footprints placed so far, hashed on a 30 m grid for overlap tests."""

    CELL = 30.0

    def __init__(self) -> None:
        self.cells: dict[tuple[int, int], list[Polygon]] = {}
        self.all: list[Polygon] = []

    def _keys(self, poly: Polygon) -> list[tuple[int, int]]:
        x0, y0, x1, y1 = (int(np.floor(v / self.CELL)) for v in poly.bounds)
        return [(i, j) for i in range(x0, x1 + 1) for j in range(y0, y1 + 1)]

    def free(self, poly: Polygon) -> bool:
        return not any(poly.intersects(o) for k in self._keys(poly) for o in self.cells.get(k, ()))

    def add(self, poly: Polygon) -> None:
        self.all.append(poly)
        for k in self._keys(poly):
            self.cells.setdefault(k, []).append(poly)


def _buildings(block: Polygon, rng: np.random.Generator, downtown: bool, taken: _Taken, frame) -> list[dict]:
    out = []
    block = orient(block.simplify(0.2), 1.0)  # interior on the left of every ring's direction
    rings = [block.exterior, *block.interiors]
    if np.allclose(block.exterior.bounds, frame.bounds):
        rings = rings[1:]  # the outer frame of the town faces no road
    prepare(block)
    for ring in rings:
        xy = np.asarray(ring.coords)
        cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]

        def at(t: float, xy=xy, cum=cum) -> np.ndarray:
            return np.array([np.interp(t, cum, xy[:, 0]), np.interp(t, cum, xy[:, 1])])

        t = float(rng.uniform(0.0, 4.0))
        while t < cum[-1] - 6.0:
            if downtown:
                # window bands cost triangles per 3.5 m of height: towers stay few and moderate
                kind = str(rng.choice(["office", "tower", "shop"], p=[0.45, 0.1, 0.45]))
                w, d = rng.uniform(14.0, 26.0), rng.uniform(12.0, 22.0)
                h = rng.uniform(22.0, 36.0) if kind == "tower" else rng.uniform(8.0, 15.0)
            else:
                kind = str(rng.choice(["house", "shop"], p=[0.65, 0.35]))
                w, d, h = rng.uniform(8.0, 15.0), rng.uniform(9.0, 13.0), rng.uniform(5.0, 11.0)
            p0, p1 = at(t), at(t + w)
            u = p1 - p0
            if np.linalg.norm(u) < 0.6 * w:  # a sharp corner of the block: skip past it
                t += 3.0
                continue
            u /= np.linalg.norm(u)
            n = np.array([-u[1], u[0]])
            center = (p0 + p1) / 2 + n * (d / 2 + 0.5)
            yaw = float(np.arctan2(u[1], u[0]))
            corners = [
                center + sx * u * w / 2 + sy * n * d / 2 for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
            ]
            foot = Polygon(corners)
            if block.contains(foot) and taken.free(foot):
                taken.add(foot.buffer(1.0, join_style="mitre"))
                out.append(
                    {
                        "center": [round(float(center[0]), 2), round(float(center[1]), 2)],
                        "size": [round(float(w), 2), round(float(d), 2)],
                        "height": round(float(h), 1),
                        "yaw": round(float(np.degrees(yaw)), 1),
                        "kind": kind,
                    }
                )
                t += w + rng.uniform(1.5, 4.0)
            else:
                t += 3.0
    return out


def _trees(free, paved, taken: _Taken, rng: np.random.Generator, spacing: float) -> list[list[float]]:
    near = paved.buffer(TREE_REACH_M).intersection(free)
    if taken.all:
        near = near.difference(unary_union(taken.all).buffer(1.5))
    near = near.buffer(-1.5)
    if near.is_empty:
        return []
    x0, y0, x1, y1 = near.bounds
    gx, gy = np.meshgrid(np.arange(x0, x1, spacing), np.arange(y0, y1, spacing))
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1) + rng.uniform(-0.35, 0.35, (gx.size, 2)) * spacing
    keep = rng.random(len(pts)) < 0.55
    pts = pts[keep & contains_xy(near, pts[:, 0], pts[:, 1])]
    if len(pts) > MAX_TREES:
        pts = pts[np.sort(rng.choice(len(pts), MAX_TREES, replace=False))]
    return [[round(float(x), 2), round(float(y), 2)] for x, y in pts]


def _poles(sections: list[Section]) -> list[dict]:
    out: list[dict] = []
    placed: list[np.ndarray] = []
    for sec in sections:
        if sec.junction is not None:
            continue
        for st in sec.strips:
            if st.kind != "sidewalk" or st.length < POLE_SPACING_M / 2 or st.widths.mean() < 1.5:
                continue
            line = LineString(st.center)
            for s in np.arange(POLE_SPACING_M / 2, line.length, POLE_SPACING_M):
                a = np.asarray(line.interpolate(s).coords[0])
                b = np.asarray(line.interpolate(min(s + 1.0, line.length)).coords[0])
                u = (b - a) / max(float(np.linalg.norm(b - a)), 1e-9)
                i = int(np.argmin(np.linalg.norm(st.center - a, axis=1)))
                xy = a + np.array([u[1], -u[0]]) * (st.widths[i] / 2 - 0.4)  # outer edge: right of travel
                yaw = float(np.degrees(np.arctan2(u[1], u[0]))) + 90.0
                if any(np.hypot(*(xy - q)) < POLE_SPACING_M / 2 for q in placed):
                    continue  # parallel sidewalk strips of one road: one row of poles
                placed.append(xy)
                out.append(
                    {"type": "pole", "at": [round(float(xy[0]), 2), round(float(xy[1]), 2)], "yaw": yaw}
                )
    return out


def generate_scenery(sections: list[Section], seed: int, margin: float = 40.0) -> GeneratedScenery:
    """Buildings, trees and poles around the paved area of `sections` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    paved = paved_area(sections)
    x0, y0, x1, y1 = paved.bounds
    frame = box(x0 - margin, y0 - margin, x1 + margin, y1 + margin)
    free = frame.difference(paved.buffer(SETBACK_M))
    pieces = list(free.geoms) if isinstance(free, MultiPolygon) else [free]
    downtown = _downtown(sections)
    out = GeneratedScenery()
    taken = _Taken()
    for piece in sorted(pieces, key=lambda p: (round(p.bounds[0], 1), round(p.bounds[1], 1))):
        if piece.area > 60.0:
            out.buildings += _buildings(piece, rng, downtown, taken, frame)
    out.trees = _trees(free, paved, taken, rng, 14.0 if downtown else 10.0)
    out.props = _poles(sections)
    return out
