"""Scenery of a procedural town: the blocks between its roads filled with buildings, parks and trees, plus
street lights, poles and crosswalks, so that the six segmentation cameras see a town.

The blocks are the faces of the planar road graph (shapely's `polygonize` of the road centre lines), so
curved roads, rounded corners and merged blocks need no special cases. Every building, tree and pole is
kept clear of all lanes (junction connectors and roundabout rings included) and their sidewalks.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely import LineString, Point, Polygon, STRtree
from shapely.geometry.polygon import orient
from shapely.ops import polygonize, unary_union

from covlm_mj.towns.geometry import catmull_rom
from covlm_mj.towns.meshes import simplify
from covlm_mj.towns.network import RoadNetwork

ROAD_MARGIN_M = 1.0  # buildings stand at least this far beyond a lane's sidewalk


@dataclass(frozen=True)
class SceneryStyle:
    """What a style puts into its blocks."""

    kinds: tuple[str, ...]  # building kinds, drawn uniformly
    width_m: tuple[float, float]
    depth_m: tuple[float, float]
    height_m: tuple[float, float]
    gap_m: tuple[float, float]
    park: float  # probability a block is a park
    m2_per_tree: float  # park tree density
    yard_m: float  # front yard between the sidewalk and the buildings (trees in it when > 3 m)
    street_lights: float  # probability a road has street lights
    crosswalk: float  # probability a junction approach has a crosswalk
    pole: float  # probability a block corner has a sign pole


STYLE_SCENERY: dict[str, SceneryStyle] = {
    "grid": SceneryStyle(
        ("house", "house", "shop"), (8, 14), (10, 13), (5, 12), (1.5, 3), 0.25, 220, 0.0, 0.4, 0.3, 0.3
    ),
    "suburb": SceneryStyle(("house",), (9, 14), (9, 12), (4, 8), (5, 9), 0.35, 200, 5.0, 0.25, 0.15, 0.2),
    "downtown": SceneryStyle(
        ("office", "tower", "shop"), (14, 20), (14, 18), (15, 35), (3, 5), 0.1, 250, 0.0, 0.7, 0.5, 0.4
    ),
}


def _r(v: float) -> float:
    return round(float(v), 2)


def _xy(p: np.ndarray) -> list[float]:
    return [_r(p[0]), _r(p[1])]


def _road_lines(network: RoadNetwork) -> list[LineString]:
    """Each road's full centre line, node to node (what the network trims at the junctions)."""
    spec = network.spec
    out = []
    for road in spec.roads:
        pts = np.array([spec.nodes[road.start], *road.via, spec.nodes[road.end]], dtype=float)
        line = catmull_rom(pts, 2.0) if road.via else pts
        line[0], line[-1] = pts[0], pts[-1]  # exactly the nodes: the faces close only where lines meet
        out.append(LineString(line))
    return out


class _Clear:
    """Shapes that scenery must not touch: every lane with its half width, sidewalk and a margin."""

    def __init__(self, network: RoadNetwork, margin: float, sidewalks: bool = True):
        shapes = []
        for lane in network.lanes:
            road = network.roads.get(lane.road) if lane.road else None
            walk = road.sidewalk if road is not None else network.spec.sidewalk_width
            walk = walk if sidewalks else 0.0
            line = LineString(simplify(lane.centerline.points, tol=0.2))
            shapes.append(line.buffer(lane.width / 2 + walk + margin, quad_segs=2))
        for j in network.junctions.values():
            if j.kind == "roundabout":
                walk = network.spec.sidewalk_width if sidewalks else 0.0
                reach = j.ring_radius + j.ring_width / 2 + walk + margin
                shapes.append(Point(j.center).buffer(reach))
        self.tree = STRtree(shapes)
        self.shapes = shapes

    def free(self, geom: Any) -> bool:
        """Whether `geom` touches no lane band."""
        return len(self.tree.query(geom, predicate="intersects")) == 0


def _rect(center: np.ndarray, u: np.ndarray, length: float, depth: float) -> Polygon:
    n = np.array([-u[1], u[0]])
    hl, hd = u * length / 2, n * depth / 2
    return Polygon([center - hl - hd, center + hl - hd, center + hl + hd, center - hl + hd])


class _Placer:
    """Buildings laid along rings, each clear of the roads and of the buildings before it."""

    def __init__(
        self, style: SceneryStyle, clear: _Clear, rng: np.random.Generator, share: _Placer | None = None
    ):
        self.style, self.clear, self.rng = style, clear, rng
        self.buildings: list[dict[str, Any]] = share.buildings if share else []  # `share`: one town's list
        self._shapes: list[Polygon] = share._shapes if share else []

    def frontage(self, ring: np.ndarray, inside: Polygon | None, kind: str) -> None:
        """Buildings right of each side of `ring` (closed, points in order), fronts on the side."""
        s = self.style
        grown = None if inside is None else inside.buffer(0.5, join_style="mitre")
        for a, b in zip(ring[:-1], ring[1:], strict=True):
            length = float(np.linalg.norm(b - a))
            if length < s.width_m[0]:
                continue
            u = (b - a) / length
            right = np.array([u[1], -u[0]])
            t = float(self.rng.uniform(0.0, 2.0))
            while t < length:
                w = float(self.rng.uniform(*s.width_m))
                d = float(self.rng.uniform(*s.depth_m))
                w = min(w, length - t)
                if w < s.width_m[0] * 0.6:
                    break
                center = a + u * (t + w / 2) + right * (d / 2)
                if self._try(_rect(center, u, w, d), center, u, w, d, grown, kind):
                    t += w + float(self.rng.uniform(*s.gap_m))
                else:
                    t += 3.0  # slide along until a building fits

    def _try(self, shape: Polygon, center, u, w, d, inside: Polygon | None, kind: str) -> bool:
        """Place the building if it fits (inside the block, off the roads, apart from the others)."""
        if inside is not None and not inside.contains(shape):
            return False
        if not self.clear.free(shape):
            return False
        if self._shapes and shapely.intersects(shape.buffer(0.5, join_style="mitre"), self._shapes).any():
            return False
        self._shapes.append(shape)
        height = float(self.rng.uniform(*self.style.height_m))
        yaw = float(np.degrees(np.arctan2(u[1], u[0])))
        self.buildings.append(
            {
                "center": _xy(center),
                "size": [_r(w), _r(d)],
                "height": _r(height),
                "yaw": _r(yaw),
                "kind": kind,
            }
        )
        return True


def _ring(poly: Polygon, clockwise: bool) -> np.ndarray:
    """The polygon's exterior, simplified, oriented (clockwise: the interior is on the right)."""
    poly = orient(poly.simplify(1.0), sign=-1.0 if clockwise else 1.0)
    return np.asarray(poly.exterior.coords, float)


def _largest(geom: Any) -> Polygon | None:
    """The largest polygon of a (multi)polygon result, or None when it is empty."""
    if geom.is_empty:
        return None
    parts = list(getattr(geom, "geoms", [geom]))
    parts = [p for p in parts if isinstance(p, Polygon)]
    return max(parts, key=lambda p: p.area) if parts else None


def add_scenery(network: RoadNetwork, style: SceneryStyle, rng: np.random.Generator) -> dict[str, Any]:
    """The scenery keys of a town mapping (buildings, parks, trees, props, street lights, crosswalks)."""
    spec = network.spec
    half = max(max(r.spec.lanes) * r.lane_width for r in network.roads.values())
    setback = half + spec.sidewalk_width + ROAD_MARGIN_M
    clear = _Clear(network, ROAD_MARGIN_M)
    kerb = _Clear(network, 0.5, sidewalks=False)  # poles stand on the sidewalk, off every carriageway
    placer = _Placer(style, clear, rng)
    parks: list[dict[str, Any]] = []
    trees: list[list[float]] = []
    props: list[dict[str, Any]] = []
    faces = sorted(polygonize(unary_union(_road_lines(network))), key=lambda f: (f.centroid.x, f.centroid.y))
    town = unary_union(faces)
    for face in faces:
        block = _largest(face.buffer(-setback, join_style="mitre"))
        if block is None or block.area < 150.0:
            continue
        if rng.random() < style.park:
            n = int(min(60, block.area / style.m2_per_tree))
            parks.append({"polygon": [_xy(p) for p in _ring(block, False)[:-1]], "trees": n})
        else:
            front = _largest(block.buffer(-style.yard_m, join_style="mitre")) if style.yard_m else block
            if front is None:
                continue
            kind = str(rng.choice(style.kinds))
            placer.frontage(_ring(front, True), front, kind)
            if style.yard_m > 3.0:
                trees += _yard_trees(block, clear, rng)
            core = _largest(front.buffer(-(style.depth_m[1] + 4.0), join_style="mitre"))
            if core is not None and core.area > 300.0:
                n = int(min(20, core.area / style.m2_per_tree))
                parks.append({"polygon": [_xy(p) for p in _ring(core, False)[:-1]], "trees": n})
        corners = _largest(face.buffer(-(half + spec.sidewalk_width * 0.5), join_style="mitre"))
        if corners is not None:
            for p in _ring(corners, False)[:-1]:
                if rng.random() < style.pole and kerb.free(Point(p)):
                    props.append({"type": "pole", "at": _xy(p)})
    outer = _largest(town.buffer(setback + style.yard_m, join_style="mitre"))
    if outer is not None:  # the outskirts: low buildings
        low = dataclasses.replace(style, height_m=(min(style.height_m[0], 6.0), 12.0))
        _Placer(low, clear, rng, placer).frontage(
            _ring(outer, False), None, "shop" if style.kinds[0] != "house" else "house"
        )
    lights = [
        {"road": r.id, "spacing": float(rng.choice([25.0, 30.0, 35.0]))}
        for r in spec.roads
        if rng.random() < style.street_lights and network.roads[r.id].centerline.length > 30.0
    ]
    return {
        "buildings": placer.buildings,
        "parks": parks,
        "trees": trees,
        "props": props,
        "street_lights": lights,
        "crosswalks": _crosswalks(network, style, rng),
    }


def _yard_trees(block: Polygon, clear: _Clear, rng: np.random.Generator) -> list[list[float]]:
    """Trees every ~12 m just inside a block's front line (suburban front yards)."""
    line = block.exterior
    out = []
    for s in np.arange(float(rng.uniform(3, 9)), line.length, float(rng.uniform(10, 14))):
        p = line.interpolate(s)
        inner = block.buffer(-1.5)
        if inner.is_empty:
            break
        q = inner.exterior.interpolate(inner.exterior.project(p)) if hasattr(inner, "exterior") else p
        if clear.free(q.buffer(1.0)):
            out.append(_xy(np.array([q.x, q.y])))
    return out


def _crosswalks(network: RoadNetwork, style: SceneryStyle, rng: np.random.Generator) -> list[dict[str, Any]]:
    """Crosswalks on some approaches of T, 4-way and roundabout junctions."""
    out = []
    for road in network.spec.roads:
        length = network.roads[road.id].centerline.length
        for node, s in ((road.start, 2.5), (road.end, -2.5)):
            kind = network.junctions[node].kind
            if (
                kind in ("T", "4-way", "multi", "roundabout")
                and length > 20
                and rng.random() < style.crosswalk
            ):
                out.append({"road": road.id, "s": s})
    return out
