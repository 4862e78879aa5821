"""Where a town's scenery stands: buildings (rows filled with seeded sizes), trees, street lights and props.

:func:`place_scenery` is deterministic for a town file (``numpy.random.default_rng(spec.seed)``); the 3-D
scene (:mod:`covlm_mj.towns.scene`) and the 2-D map (:mod:`covlm_mj.towns.mapview`) draw the same layout.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from covlm_mj.towns.geometry import bezier_connector, point_in_polygon
from covlm_mj.towns.meshes import circle, convex_hull, signed_area, simplify
from covlm_mj.towns.network import Junction, Road
from covlm_mj.towns.registry import Town
from covlm_mj.towns.schema import ConstructionZoneSpec

ISLAND_Z = 0.15  # roundabout islands are kerbed like sidewalks


class _Clearance:
    """Distance from points to the drivable area (lane centrelines grown by half a lane and the sidewalk)."""

    def __init__(self, town: Town):
        starts, dirs, lens, keep = [], [], [], []
        for lane in town.network.lanes:
            pts = simplify(lane.centerline.points, tol=0.1)
            seg = np.diff(pts, axis=0)
            length = np.linalg.norm(seg, axis=1)
            road = town.network.roads.get(lane.road) if lane.road else None
            sidewalk = road.sidewalk if road else town.spec.sidewalk_width
            starts.append(pts[:-1])
            dirs.append(seg / length[:, None])
            lens.append(length)
            keep.append(np.full(len(length), lane.width / 2 + sidewalk))
        self.start, self.dir = np.vstack(starts), np.vstack(dirs)
        self.len, self.keep = np.concatenate(lens), np.concatenate(keep)

    def ok(self, points: np.ndarray, margin: float) -> np.ndarray:
        """Which points lie at least `margin` m outside every lane's road + sidewalk band."""
        rel = points[:, None, :] - self.start[None]
        t = np.clip(np.einsum("psk,sk->ps", rel, self.dir), 0.0, self.len)
        dist = np.linalg.norm(rel - self.dir[None] * t[..., None], axis=2)
        return np.all(dist - self.keep > margin, axis=1)


class Building(NamedTuple):
    center: np.ndarray
    length: float  # along `yaw`
    width: float
    yaw: float  # rad
    height: float
    kind: str


class Tree(NamedTuple):
    xy: np.ndarray
    radius: float  # trunk
    trunk: float  # trunk height below the canopy
    crown: float  # canopy radius
    z0: float  # ground level (raised on roundabout islands)


class Prop(NamedTuple):
    xy: np.ndarray
    yaw: float  # rad; for street lights, the direction the lamp arm points (towards the road)


@dataclass
class Scenery:
    """Where every building, tree and prop of a town stands (seeded by the town's seed)."""

    buildings: list[Building] = field(default_factory=list)
    trees: list[Tree] = field(default_factory=list)
    street_lights: list[Prop] = field(default_factory=list)
    signs: list[Prop] = field(default_factory=list)
    cones: list[Prop] = field(default_factory=list)
    barriers: list[Prop] = field(default_factory=list)


def place_scenery(town: Town) -> Scenery:
    """Lay out the town's scenery: building rows, park trees (clear of roads), lights, props, works."""
    spec, net = town.spec, town.network
    rng = np.random.default_rng(spec.seed)
    out = Scenery()
    for b in spec.buildings:
        out.buildings.append(
            Building(np.array(b.center, float), *b.size, np.deg2rad(b.yaw), b.height, b.kind)
        )
    for row in spec.building_rows:
        a, e = np.array(row.start, float), np.array(row.end, float)
        length = float(np.linalg.norm(e - a))
        u = (e - a) / max(length, 1e-9)
        yaw, right, t = float(np.arctan2(u[1], u[0])), np.array([u[1], -u[0]]), 0.0
        while True:
            w, h = rng.uniform(*row.width), rng.uniform(*row.height)
            if t + w > length:
                w = length - t
                if w < min(row.width) * 0.6:
                    break
            center = a + u * (t + w / 2) + right * row.depth / 2
            out.buildings.append(Building(center, w, row.depth, yaw, h, row.kind))
            t += w + row.gap

    def tree(xy: np.ndarray, z0: float = 0.0) -> Tree:
        return Tree(xy, rng.uniform(0.15, 0.25), rng.uniform(2.0, 3.2), rng.uniform(1.6, 2.6), z0)

    clear = _Clearance(town)
    for park in spec.parks:
        out.trees += [tree(xy) for xy in _scatter(np.array(park.polygon, float), park.trees, rng, clear)]
    for junction in net.junctions.values():
        if junction.kind == "roundabout":
            island = junction.ring_radius - junction.ring_width / 2
            disc = circle(junction.center, 0.6 * island, 16)
            spots = _scatter(disc, max(1, int(island / 4)), rng, None, spacing=4.0)
            out.trees += [tree(xy, ISLAND_Z) for xy in spots]
    out.trees += [tree(np.array(xy, float)) for xy in spec.trees]
    for row in spec.tree_rows:
        a, e = np.array(row.start, float), np.array(row.end, float)
        n = int(np.floor(np.linalg.norm(e - a) / row.spacing + 1e-9))
        out.trees += [tree(a + (e - a) * f) for f in (np.linspace(0.0, 1.0, n + 1) if n else [0.0])]
    for lights in spec.street_lights:
        road = net.roads[lights.road]
        d = -(road.right_width + (min(0.6, road.sidewalk / 2) if road.sidewalk > 0 else 0.8))
        for s in np.arange(lights.spacing / 2, road.centerline.length - 1.0, lights.spacing):
            h = float(road.centerline.heading_at(s))
            xy = road.centerline.point_at(s) + d * np.array([-np.sin(h), np.cos(h)])
            out.street_lights.append(Prop(xy, h + np.pi / 2))
    for prop in spec.props:
        kind = {"pole": out.signs, "cone": out.cones, "barrier": out.barriers}[prop.type]
        kind.append(Prop(np.array(prop.at, float), np.deg2rad(prop.yaw)))
    for zone in spec.construction_zones:
        _construction(out, net.roads[zone.road], zone)
    return out


def _scatter(poly, n, rng, clear, spacing: float = 3.0) -> list[np.ndarray]:
    """Up to n seeded points inside `poly`, clear of roads and at least `spacing` m apart."""
    out: list[np.ndarray] = []
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    for _ in range(20):
        if len(out) >= n:
            break
        cand = rng.uniform(lo, hi, size=(4 * n + 4, 2))
        cand = cand[point_in_polygon(cand, poly)]
        if clear is not None and len(cand):
            cand = cand[clear.ok(cand, 1.5)]
        for p in cand:
            if len(out) < n and all(np.hypot(*(p - q)) >= spacing for q in out):
                out.append(p)
    return out


def _construction(out: Scenery, road: Road, zone: ConstructionZoneSpec) -> None:
    """Cones tapering into the outermost lane by `intrusion`, barriers on the road edge behind them.

    `start` / `end` are arc lengths along the road's (trimmed) centreline from its `from` end, whatever
    the direction of the narrowed lane."""
    line = road.centerline
    start, end = max(zone.start, 0.0), min(zone.end, line.length)
    side, edge = (-1.0, road.right_width) if zone.direction == "forward" else (1.0, road.left_width)
    taper = min(6.0, (end - start) / 3)

    def at(s: float, d: float) -> Prop:
        h = float(line.heading_at(s))
        return Prop(line.point_at(s) + d * np.array([-np.sin(h), np.cos(h)]), h)

    for s in np.arange(start, end + 1e-6, 2.0):
        f = float(np.clip(min(s - start, end - s) / max(taper, 1e-6), 0.0, 1.0))
        out.cones.append(at(s, side * (edge - zone.intrusion * f)))
    inset = min(0.3, zone.intrusion / 2)
    for s in np.arange(start + taper, end - taper - 1.6 + 1e-6, 1.8):
        out.barriers.append(at(s + 0.8, side * (edge - inset)))


def town_bounds(town: Town, margin: float) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of the town's roads, sidewalks and scenery, grown by `margin`."""
    spec, net = town.spec, town.network
    edge = max((max(r.right_width, r.left_width) + r.sidewalk for r in net.roads.values()), default=0.0)
    if spec.lane_roads:
        edge = max(edge, 12.0)  # imported lanes: shoulders and sidewalks reach beyond the driving lanes
    x0, y0, x1, y1 = net.bounds(edge)
    pts = [np.array([(x0, y0), (x1, y1)])]
    for b in spec.buildings:
        pts.append(np.asarray(b.center) + np.hypot(*b.size) / 2 * np.array([[-1, -1], [1, 1]]))
    for r in spec.building_rows:
        a, e = np.array(r.start, float), np.array(r.end, float)
        u = (e - a) / max(float(np.linalg.norm(e - a)), 1e-9)
        pts.append(
            np.array([a, e, a + r.depth * np.array([u[1], -u[0]]), e + r.depth * np.array([u[1], -u[0]])])
        )
    pts += [np.array(park.polygon, float) for park in spec.parks]
    pts += [np.array([p.at], float) for p in spec.props]
    pts += [np.array(spec.trees, float) + s for s in (-3.0, 3.0)] if spec.trees else []
    pts += [np.array([r.start, r.end], float) + s for r in spec.tree_rows for s in (-3.0, 3.0)]
    arr = np.vstack(pts)
    lo, hi = arr.min(axis=0) - margin, arr.max(axis=0) + margin
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


# --- junction and crosswalk geometry shared by the scene and the map --------------------------------
class RoadEnd(NamedTuple):
    """Where a road meets a junction: its end point, unit direction away from the junction and widths."""

    road: str
    at_start: bool
    point: np.ndarray
    away: np.ndarray
    normal: np.ndarray  # left of `away`
    left: float  # carriageway width left of `away`
    right: float
    sidewalk: float


def road_ends(town: Town, junction: Junction) -> list[RoadEnd]:
    """The junction's road ends, counter-clockwise by direction."""
    ends = []
    for road_id, at_start in junction.roads:
        road = town.network.roads[road_id]
        cl = road.centerline
        if at_start:
            p, u, wl, wr = cl.points[0], cl.seg_dir[0], road.left_width, road.right_width
        else:
            p, u, wl, wr = cl.points[-1], -cl.seg_dir[-1], road.right_width, road.left_width
        ends.append(RoadEnd(road_id, at_start, p, u, np.array([-u[1], u[0]]), wl, wr, road.sidewalk))
    return sorted(ends, key=lambda e: float(np.arctan2(e.away[1], e.away[0])))


def bend_path(ends: list[RoadEnd]) -> tuple[np.ndarray, float, float, float]:
    """A bend's carriageway centreline (first road into the second), left and right widths and sidewalk."""
    a, b = ends
    h0, h1 = float(np.arctan2(-a.away[1], -a.away[0])), float(np.arctan2(b.away[1], b.away[0]))
    pts = bezier_connector(a.point + a.away * 0.3, h0, b.point + b.away * 0.3, h1, step=1.0)
    return pts, a.right, a.left, a.sidewalk


def junction_polygons(junction: Junction, ends: list[RoadEnd]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(road, sidewalk) polygons paving a junction: the hull of its road ends and kerbed corners between
    neighbouring roads; for a roundabout, an apron from each approach road towards the ring (the ring and
    its island are circles of `ring_radius` +- `ring_width` / 2)."""
    if junction.kind == "roundabout":
        aprons = []
        for e in ends:
            tip = e.point + e.away * 0.3
            aprons.append(
                convex_hull(
                    np.array([tip + e.normal * e.left, tip - e.normal * e.right, e.point - e.away * 3])
                )
            )
        return aprons, []
    if junction.kind not in ("T", "4-way", "multi"):
        return [], []
    corners = [e.point + e.away * 0.3 + e.normal * e.left for e in ends]
    corners += [e.point + e.away * 0.3 - e.normal * e.right for e in ends]
    hull = convex_hull(np.array(corners))
    roads = [hull] if len(hull) >= 3 else []
    sidewalks = []
    for k, a in enumerate(ends):
        b = ends[(k + 1) % len(ends)]
        if a.sidewalk <= 0 or b.sidewalk <= 0:
            continue
        pa, pb = a.point + a.normal * a.left, b.point - b.normal * b.right
        quad = np.array([pa, pa + a.normal * a.sidewalk, pb - b.normal * b.sidewalk, pb])
        if abs(signed_area(quad)) > 1e-3:
            sidewalks.append(quad)
    return roads, sidewalks


def crosswalk_spans(town: Town) -> dict[str, list[tuple[float, float]]]:
    """(s0, s1) along each road's centreline covered by crosswalks."""
    spans: dict[str, list[tuple[float, float]]] = {}
    for cw in town.spec.crosswalks:
        length = town.network.roads[cw.road].centerline.length
        s = cw.s if cw.s >= 0 else length + cw.s
        s = float(np.clip(s, cw.width / 2, length - cw.width / 2))
        spans.setdefault(cw.road, []).append((s - cw.width / 2, s + cw.width / 2))
    return spans
