"""The static world of a town as a ``mujoco.MjSpec``: ground, merged visual scenery, hidden colliders.

:func:`build_scene` turns a :class:`~covlm_mj.towns.registry.Town` into an ``MjSpec`` with

- one ground box (top face at z = 0, class TERRAIN, contype = conaffinity = 1): the only drivable surface;
- visual-only merged meshes (group 0, contype = conaffinity = 0), one per layer (a semantic class with one
  colour) per ``chunk`` x ``chunk`` square, named ``"<layer>@<cx>_<cy>"`` (cull far chunks by
  ``geom_pos`` / ``geom_rbound``): roads, junctions, lane markings, sidewalks, parks, buildings, trees,
  poles, cones and barriers, as thin prisms stacked a few millimetres above the ground;
- hidden colliders (group 3, contype = 0, conaffinity = 2: they touch the car chassis only): one box per
  building and barrier, one cylinder per tree trunk, pole and cone.

Every geom carries its :class:`~covlm_mj.semantics.SemanticClass` in ``userdata[0]`` (``nuser_geom = 1``).
The camera near/far planes are fixed in metres (``spec.stat.extent`` is set, so they do not depend on what
the sim layer adds later). Scenery drawn at random (building rows, park trees) is seeded by the town's seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from covlm_mj.semantics import SemanticClass as C
from covlm_mj.towns.geometry import Polyline, bezier_connector, point_in_polygon
from covlm_mj.towns.meshes import (
    Layer,
    MeshAccumulator,
    barrier_parts,
    building_parts,
    circle,
    cone_parts,
    convex_hull,
    offset_ribbon,
    polygon_prism,
    ribbon,
    sign_parts,
    signed_area,
    simplify,
    street_light_parts,
    tree_parts,
)
from covlm_mj.towns.network import Junction, Road
from covlm_mj.towns.registry import Town

VISUAL_GROUP = 0
COLLISION_GROUP = 3
OBSTACLE_CONTYPE, OBSTACLE_CONAFFINITY = 0, 2
GROUND_CONTYPE, GROUND_CONAFFINITY = 1, 1

#: Layers: (class, rgba). One mesh geom per layer and chunk.
LAYERS: dict[str, Layer] = {
    layer.name: layer
    for layer in (
        Layer("road", C.ROAD, (0.26, 0.26, 0.28, 1.0)),
        Layer("marking", C.LANE_MARKING, (0.93, 0.93, 0.90, 1.0)),
        Layer("marking_yellow", C.LANE_MARKING, (0.95, 0.76, 0.16, 1.0)),
        Layer("sidewalk", C.SIDEWALK, (0.66, 0.64, 0.61, 1.0)),
        Layer("park", C.TERRAIN, (0.36, 0.58, 0.25, 1.0)),
        Layer("island", C.TERRAIN, (0.40, 0.62, 0.28, 1.0)),
        Layer("house", C.BUILDING, (0.86, 0.78, 0.64, 1.0)),
        Layer("shop", C.BUILDING, (0.78, 0.58, 0.44, 1.0)),
        Layer("office", C.BUILDING, (0.62, 0.66, 0.70, 1.0)),
        Layer("tower", C.BUILDING, (0.44, 0.53, 0.63, 1.0), specular=0.4, shininess=0.6),
        Layer("roof", C.BUILDING, (0.58, 0.26, 0.20, 1.0)),
        Layer("glass", C.BUILDING, (0.22, 0.30, 0.38, 1.0), specular=0.6, shininess=0.8),
        Layer("trunk", C.VEGETATION, (0.40, 0.28, 0.16, 1.0)),
        Layer("canopy", C.VEGETATION, (0.20, 0.45, 0.17, 1.0)),
        Layer("pole", C.POLE, (0.33, 0.34, 0.37, 1.0), specular=0.3),
        Layer("cone", C.STATIC_OBSTACLE, (1.00, 0.45, 0.05, 1.0)),
        Layer("barrier", C.STATIC_OBSTACLE, (0.88, 0.22, 0.16, 1.0)),
    )
}
GROUND_RGBA = (0.42, 0.56, 0.30, 1.0)


@dataclass(frozen=True)
class SceneConfig:
    """Scene-building options (metres unless noted)."""

    chunk: float = 100.0  # side of the square chunks the visual meshes are split into
    ground_margin: float = 60.0  # ground extends this far beyond the town's content
    road_z: float = 0.01  # top of road / junction surfaces
    park_z: float = 0.005
    marking_z: float = 0.02
    sidewalk_z: float = 0.15  # kerb height
    marking_width: float = 0.15
    dash: tuple[float, float] = (3.0, 6.0)  # dashed lane divider: dash and gap lengths
    edge_inset: float = 0.25  # edge lines this far inside the carriageway
    znear: float = 0.1  # camera clip planes (m)
    zfar: float = 1500.0
    offscreen: tuple[int, int] = (1920, 1080)
    skybox: bool = True
    shadows: bool = False  # a shadow map pass roughly doubles the cost of an RGB render


def build_scene(town: Town, cfg: SceneConfig = SceneConfig()) -> mujoco.MjSpec:
    """The static world of `town` (see the module docstring); the sim layer adds cars and physics options."""
    spec = mujoco.MjSpec()
    spec.modelname = f"town_{town.name}"
    spec.nuser_geom = 1
    net = town.network
    x0, y0, x1, y1 = _bounds(town, cfg.ground_margin)
    acc = MeshAccumulator(cfg.chunk, origin=(x0, y0))
    colliders: list[Collider] = []
    spans = _crosswalk_spans(town)
    for road in net.roads.values():
        _road(acc, road, spans.get(road.spec.id, []), cfg)
        for span in spans.get(road.spec.id, []):
            _crosswalk(acc, road, span, cfg)
    for lane in net.lanes:
        if lane.kind == "connector":
            pts = simplify(lane.centerline.points)
            acc.add("road", offset_ribbon(pts, -lane.width / 2, lane.width / 2, 0.0, cfg.road_z), split=True)
    for junction in net.junctions.values():
        _junction(acc, town, junction, spans, cfg)
    _scenery(acc, colliders, town, cfg)
    _materials(spec)
    _ground(spec, (x0, y0, x1, y1))
    acc.emit(spec, LAYERS, group=VISUAL_GROUP)
    for col in colliders:
        _collider(spec, col)
    _visual(spec, (x0, y0, x1, y1), cfg)
    return spec


# --- roads and junctions ---------------------------------------------------------------------------
def _crosswalk_spans(town: Town) -> dict[str, list[tuple[float, float]]]:
    """(s0, s1) along each road's centreline covered by crosswalks."""
    spans: dict[str, list[tuple[float, float]]] = {}
    for cw in town.spec.crosswalks:
        length = town.network.roads[cw.road].centerline.length
        s = cw.s if cw.s >= 0 else length + cw.s
        s = float(np.clip(s, cw.width / 2, length - cw.width / 2))
        spans.setdefault(cw.road, []).append((s - cw.width / 2, s + cw.width / 2))
    return spans


def _free_intervals(length: float, spans: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out, s = [], 0.0
    for s0, s1 in sorted(spans):
        if s0 - 0.3 > s + 2.0:
            out.append((s, s0 - 0.3))
        s = max(s, s1 + 0.3)
    if length - s > 2.0:
        out.append((s, length))
    return out


def _road(acc: MeshAccumulator, road: Road, spans: list[tuple[float, float]], cfg: SceneConfig) -> None:
    pts = simplify(road.centerline.points)
    rw, lw, z = road.right_width, road.left_width, cfg.marking_z
    _carriageway(acc, pts, rw, lw, road.sidewalk, cfg)
    line = Polyline(pts)
    half = cfg.marking_width / 2
    _solid_lines(acc, pts, rw, lw, cfg, edges=True, centre=False)
    for s0, s1 in _free_intervals(line.length, spans):
        sub = line.trimmed(s0, s1).points
        _solid_lines(acc, sub, rw, lw, cfg, edges=False, centre=True)
        dividers = [-k * road.lane_width for k in range(1, road.spec.lanes[0])]
        dividers += [k * road.lane_width for k in range(1, road.spec.lanes[1])]
        dash, gap = cfg.dash
        for d in dividers:
            for a in np.arange(s0 + gap / 2, s1 - dash, dash + gap):
                dash_pts = line.trimmed(a, a + dash).points
                acc.add("marking", offset_ribbon(dash_pts, d - half, d + half, 0.0, z))


def _solid_lines(
    acc, pts: np.ndarray, rw: float, lw: float, cfg: SceneConfig, edges: bool, centre: bool
) -> None:
    """Solid edge lines inside both carriageway edges and a yellow centre line between the directions."""
    half, z = cfg.marking_width / 2, cfg.marking_z
    if edges:
        for d in (-rw + cfg.edge_inset, lw - cfg.edge_inset):
            acc.add("marking", offset_ribbon(pts, d - half, d + half, 0.0, z), split=True)
    if centre and rw > 0 and lw > 0:
        acc.add("marking_yellow", offset_ribbon(pts, -half, half, 0.0, z), split=True)


def _carriageway(acc, pts: np.ndarray, rw: float, lw: float, sidewalk: float, cfg: SceneConfig) -> None:
    """Road surface from -rw to +lw (left +) along `pts`, with kerbed sidewalks of width `sidewalk`."""
    acc.add("road", offset_ribbon(pts, -rw, lw, 0.0, cfg.road_z), split=True)
    if sidewalk > 0:
        acc.add("sidewalk", offset_ribbon(pts, -rw - sidewalk, -rw, 0.0, cfg.sidewalk_z), split=True)
        acc.add("sidewalk", offset_ribbon(pts, lw, lw + sidewalk, 0.0, cfg.sidewalk_z), split=True)


def _road_end(road: Road, at_start: bool) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(end point, unit direction away from the junction, width left of it, width right of it)."""
    cl = road.centerline
    if at_start:
        return cl.points[0], cl.seg_dir[0], road.left_width, road.right_width
    return cl.points[-1], -cl.seg_dir[-1], road.right_width, road.left_width


def _junction(acc: MeshAccumulator, town: Town, junction: Junction, spans, cfg: SceneConfig) -> None:
    roads = town.network.roads
    ends = []
    for road_id, at_start in junction.roads:
        p, u, wl, wr = _road_end(roads[road_id], at_start)
        ends.append((float(np.arctan2(u[1], u[0])), road_id, at_start, p, u, np.array([-u[1], u[0]]), wl, wr))
    ends.sort(key=lambda e: e[0])
    if junction.kind == "dead_end":
        return
    if junction.kind == "bend":
        (_, ra, _, pa, ua, _, wla, wra), (_, _, _, pb, ub, _, _, _) = ends
        h0, h1 = float(np.arctan2(-ua[1], -ua[0])), float(np.arctan2(ub[1], ub[0]))
        pts = bezier_connector(pa + ua * 0.3, h0, pb + ub * 0.3, h1, step=1.0)
        pts = simplify(pts)
        _carriageway(acc, pts, wla, wra, roads[ra].sidewalk, cfg)
        _solid_lines(acc, pts, wla, wra, cfg, edges=True, centre=True)
        return
    if junction.kind == "roundabout":
        c, r, w = junction.center, junction.ring_radius, junction.ring_width
        ring = circle(c, 1.0, 72)
        ring = np.vstack([ring, ring[:1]]) - c
        acc.add("road", ribbon(c + ring * (r - w / 2), c + ring * (r + w / 2), 0.0, cfg.road_z), split=True)
        acc.add("island", polygon_prism(circle(c, r - w / 2, 48), 0.0, cfg.sidewalk_z))
        for _, _, _, p, u, n, wl, wr in ends:
            apron = convex_hull(np.array([p + u * 0.3 + n * wl, p + u * 0.3 - n * wr, p - u * 3.0]))
            acc.add("road", polygon_prism(apron, 0.0, cfg.road_z))
    else:
        corners = [p + u * 0.3 + n * wl for _, _, _, p, u, n, wl, _ in ends]
        corners += [p + u * 0.3 - n * wr for _, _, _, p, u, n, _, wr in ends]
        hull = convex_hull(np.array(corners))
        if len(hull) >= 3:
            acc.add("road", polygon_prism(hull, 0.0, cfg.road_z), split=True)
        for k, a in enumerate(ends):  # kerbed corners between angularly adjacent roads
            b = ends[(k + 1) % len(ends)]
            sa, sb = roads[a[1]].sidewalk, roads[b[1]].sidewalk
            if sa <= 0 or sb <= 0:
                continue
            (pa, na, wla), (pb, nb, wrb) = (a[3], a[5], a[6]), (b[3], b[5], b[7])
            quad = np.array([pa + na * wla, pa + na * (wla + sa), pb - nb * (wrb + sb), pb - nb * wrb])
            if abs(signed_area(quad)) > 1e-3:
                acc.add("sidewalk", polygon_prism(quad, 0.0, cfg.sidewalk_z))
    for _, road_id, at_start, *_ in ends:
        _stop_line(acc, roads[road_id], at_start, spans.get(road_id, []), cfg)


def _stop_line(acc: MeshAccumulator, road: Road, at_start: bool, spans, cfg: SceneConfig) -> None:
    """A 0.4 m bar across the lanes that enter the junction, 1 m before the road's end (or a crosswalk)."""
    line = road.centerline
    width = road.left_width if at_start else road.right_width
    if width <= 0:
        return
    if at_start:
        s0 = max([1.0] + [s1 + 0.8 for s0, s1 in spans if s0 < 3.0])
        d0, d1 = 0.1, width - 0.1
    else:
        s0 = min([line.length - 1.4] + [s0 - 1.2 for s0, s1 in spans if s1 > line.length - 3.0])
        d0, d1 = -width + 0.1, -0.1
    if 0.0 < s0 < line.length - 0.4:
        acc.add("marking", offset_ribbon(line.trimmed(s0, s0 + 0.4).points, d0, d1, 0.0, cfg.marking_z))


def _crosswalk(acc: MeshAccumulator, road: Road, span: tuple[float, float], cfg: SceneConfig) -> None:
    """Zebra stripes (0.5 m wide, 0.6 m apart) across the carriageway over `span` along the road."""
    sub = road.centerline.trimmed(*span).points
    for d in np.arange(-road.right_width + 0.3, road.left_width - 0.3 - 0.5 + 1e-6, 1.1):
        acc.add("marking", offset_ribbon(sub, d, d + 0.5, 0.0, cfg.marking_z))


# --- scenery ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Collider:
    """A hidden static obstacle primitive: a box (half sizes) or a cylinder (radius, half height, 0)."""

    kind: str
    size: tuple[float, float, float]
    pos: tuple[float, float, float]
    yaw: float
    cls: int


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


def _scenery(acc: MeshAccumulator, cols: list[Collider], town: Town, cfg: SceneConfig) -> None:
    spec, net = town.spec, town.network
    rng = np.random.default_rng(spec.seed)
    for b in spec.buildings:
        _building(acc, cols, np.array(b.center, float), *b.size, np.deg2rad(b.yaw), b.height, b.kind)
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
            _building(acc, cols, a + u * (t + w / 2) + right * row.depth / 2, w, row.depth, yaw, h, row.kind)
            t += w + row.gap
    clear = _Clearance(town)
    for park in spec.parks:
        poly = np.array(park.polygon, float)
        acc.add("park", polygon_prism(poly, 0.0, cfg.park_z), split=True)
        for xy in _scatter(poly, park.trees, rng, clear):
            _tree(acc, cols, xy, rng)
    for junction in net.junctions.values():
        if junction.kind == "roundabout":
            island = junction.ring_radius - junction.ring_width / 2
            disc = circle(junction.center, 0.6 * island, 16)
            for xy in _scatter(disc, max(1, int(island / 4)), rng, None, spacing=4.0):
                _tree(acc, cols, xy, rng, z0=cfg.sidewalk_z)
    for row in spec.tree_rows:
        a, e = np.array(row.start, float), np.array(row.end, float)
        n = int(np.floor(np.linalg.norm(e - a) / row.spacing + 1e-9))
        for f in np.linspace(0.0, 1.0, n + 1) if n else [0.0]:
            _tree(acc, cols, a + (e - a) * f, rng)
    for lights in spec.street_lights:
        road = net.roads[lights.road]
        d = -(road.right_width + (min(0.6, road.sidewalk / 2) if road.sidewalk > 0 else 0.8))
        for s in np.arange(lights.spacing / 2, road.centerline.length - 1.0, lights.spacing):
            h = float(road.centerline.heading_at(s))
            left = np.array([-np.sin(h), np.cos(h)])
            xy = road.centerline.point_at(s) + left * d
            acc.add_parts(street_light_parts(xy, left))
            cols.append(Collider("cylinder", (0.12, 3.25, 0.0), (*xy, 3.25), 0.0, C.POLE))
    for prop in spec.props:
        xy, yaw = np.array(prop.at, float), np.deg2rad(prop.yaw)
        if prop.type == "pole":
            acc.add_parts(sign_parts(xy, yaw))
            cols.append(Collider("cylinder", (0.1, 1.6, 0.0), (*xy, 1.6), 0.0, C.POLE))
        else:
            (_cone if prop.type == "cone" else _barrier)(acc, cols, xy, yaw)
    for zone in spec.construction_zones:
        _construction(acc, cols, net.roads[zone.road], zone)


def _building(acc, cols, center, length, width, yaw, height, kind) -> None:
    acc.add_parts(building_parts(center, length, width, yaw, height, kind))
    cols.append(Collider("box", (length / 2, width / 2, height / 2), (*center, height / 2), yaw, C.BUILDING))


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


def _tree(acc, cols, xy, rng, z0: float = 0.0) -> None:
    r, trunk, crown = rng.uniform(0.15, 0.25), rng.uniform(2.0, 3.2), rng.uniform(1.6, 2.6)
    acc.add_parts(tree_parts(xy, r, trunk, crown, z0))
    cols.append(Collider("cylinder", (r, trunk / 2, 0.0), (*xy, z0 + trunk / 2), 0.0, C.VEGETATION))


def _cone(acc, cols, xy, yaw) -> None:
    acc.add_parts(cone_parts(xy, yaw))
    cols.append(Collider("cylinder", (0.2, 0.35, 0.0), (*xy, 0.35), 0.0, C.STATIC_OBSTACLE))


def _barrier(acc, cols, xy, yaw, length: float = 1.6) -> None:
    acc.add_parts(barrier_parts(xy, yaw, length))
    cols.append(Collider("box", (length / 2, 0.175, 0.45), (*xy, 0.45), yaw, C.STATIC_OBSTACLE))


def _construction(acc, cols, road: Road, zone) -> None:
    """Cones tapering into the outermost lane by `intrusion`, barriers on the road edge behind them.

    `start` / `end` are arc lengths along the road's (trimmed) centreline from its `from` end, whatever
    the direction of the narrowed lane."""
    line = road.centerline
    start, end = max(zone.start, 0.0), min(zone.end, line.length)
    side, edge = (-1.0, road.right_width) if zone.direction == "forward" else (1.0, road.left_width)
    taper = min(6.0, (end - start) / 3)

    def at(s: float, d: float) -> tuple[np.ndarray, float]:
        h = float(line.heading_at(s))
        return line.point_at(s) + d * np.array([-np.sin(h), np.cos(h)]), h

    for s in np.arange(start, end + 1e-6, 2.0):
        f = float(np.clip(min(s - start, end - s) / max(taper, 1e-6), 0.0, 1.0))
        _cone(acc, cols, *at(s, side * (edge - zone.intrusion * f)))
    inset = min(0.3, zone.intrusion / 2)
    for s in np.arange(start + taper, end - taper - 1.6 + 1e-6, 1.8):
        _barrier(acc, cols, *at(s + 0.8, side * (edge - inset)))


# --- ground, materials, colliders, visual options --------------------------------------------------
def _bounds(town: Town, margin: float) -> tuple[float, float, float, float]:
    """The town's network and scenery extent, grown by `margin`."""
    spec = town.spec
    x0, y0, x1, y1 = town.network.bounds()
    pts = [(x0, y0), (x1, y1)]
    pts += [b.center for b in spec.buildings] + [p for r in spec.building_rows for p in (r.start, r.end)]
    pts += [p for park in spec.parks for p in park.polygon] + [p.at for p in spec.props]
    pts += [p for r in spec.tree_rows for p in (r.start, r.end)]
    arr = np.array(pts, dtype=float)
    lo, hi = arr.min(axis=0) - margin - 20.0, arr.max(axis=0) + margin + 20.0
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def _ground(spec: mujoco.MjSpec, bounds: tuple[float, float, float, float]) -> None:
    x0, y0, x1, y1 = bounds
    spec.worldbody.add_geom(
        name="ground",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[(x1 - x0) / 2, (y1 - y0) / 2, 0.5],
        pos=[(x0 + x1) / 2, (y0 + y1) / 2, -0.5],
        material="mat_ground",
        contype=GROUND_CONTYPE,
        conaffinity=GROUND_CONAFFINITY,
        friction=[1.0, 0.005, 0.0001],
        group=VISUAL_GROUP,
        userdata=[float(C.TERRAIN)],
    )


def _materials(spec: mujoco.MjSpec) -> None:
    spec.add_material(name="mat_ground", rgba=list(GROUND_RGBA), specular=0.05, shininess=0.05)
    for ly in LAYERS.values():
        mat = spec.add_material(name=f"mat_{ly.name}", rgba=list(ly.rgba))
        mat.specular, mat.shininess = ly.specular, ly.shininess


def _collider(spec: mujoco.MjSpec, col: Collider) -> None:
    geom_type = mujoco.mjtGeom.mjGEOM_BOX if col.kind == "box" else mujoco.mjtGeom.mjGEOM_CYLINDER
    spec.worldbody.add_geom(
        type=geom_type,
        size=list(col.size),
        pos=list(col.pos),
        quat=[np.cos(col.yaw / 2), 0.0, 0.0, np.sin(col.yaw / 2)],
        contype=OBSTACLE_CONTYPE,
        conaffinity=OBSTACLE_CONAFFINITY,
        group=COLLISION_GROUP,
        rgba=[0.9, 0.2, 0.2, 0.4],
        userdata=[float(col.cls)],
    )


def _visual(spec: mujoco.MjSpec, bounds: tuple[float, float, float, float], cfg: SceneConfig) -> None:
    x0, y0, x1, y1 = bounds
    extent = 0.5 * float(np.hypot(x1 - x0, y1 - y0))
    spec.stat.center = [(x0 + x1) / 2, (y0 + y1) / 2, 0.0]
    spec.stat.extent = extent
    vis = spec.visual
    vis.map.znear = cfg.znear / extent
    vis.map.zfar = cfg.zfar / extent
    vis.global_.offwidth, vis.global_.offheight = cfg.offscreen
    vis.headlight.ambient = [0.38, 0.38, 0.38]
    vis.headlight.diffuse = [0.35, 0.35, 0.35]
    vis.headlight.specular = [0.05, 0.05, 0.05]
    vis.rgba.haze = [0.78, 0.86, 0.95, 1.0]
    spec.worldbody.add_light(
        name="sun",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        pos=[(x0 + x1) / 2, (y0 + y1) / 2, 200.0],
        dir=list(np.array([0.35, 0.25, -1.0]) / np.linalg.norm([0.35, 0.25, -1.0])),
        diffuse=[0.55, 0.55, 0.5],
        specular=[0.1, 0.1, 0.1],
        ambient=[0.05, 0.05, 0.05],
        castshadow=cfg.shadows,
    )
    if cfg.skybox:
        spec.add_texture(
            name="sky",
            type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            rgb1=[0.45, 0.65, 0.92],
            rgb2=[0.92, 0.95, 1.0],
            width=64,
            height=384,
        )
