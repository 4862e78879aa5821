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
from covlm_mj.towns.geometry import Polyline
from covlm_mj.towns.meshes import (
    Layer,
    MeshAccumulator,
    barrier_parts,
    building_parts,
    circle,
    cone_parts,
    offset_ribbon,
    polygon_prism,
    ribbon,
    sign_parts,
    simplify,
    street_light_parts,
    tree_parts,
)
from covlm_mj.towns.network import Junction, Road
from covlm_mj.towns.registry import Town
from covlm_mj.towns.scenery import (
    ISLAND_Z,
    bend_path,
    crosswalk_spans,
    junction_polygons,
    place_scenery,
    road_ends,
    town_bounds,
)
from covlm_mj.towns.strips import add_strip_meshes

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
    ground_margin: float = 80.0  # ground extends this far beyond the town's content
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
    # capsules / cylinders (pedestrians, wheels) as 12 x 6 facets instead of MuJoCo's 28 x 16: fewer
    # triangles per pedestrian in traffic scenes, and 12 facets stay round at camera resolutions
    primitive_slices: tuple[int, int] = (12, 6)


def build_scene(town: Town, cfg: SceneConfig = SceneConfig()) -> mujoco.MjSpec:
    """The static world of `town` (see the module docstring); the sim layer adds cars and physics options.
    Each call returns a fresh copy of a scene built once per (town, config) in this process: building an
    imported town's meshes takes seconds, copying the spec milliseconds."""
    key = (id(town), cfg)
    if key not in _SCENES:
        while len(_SCENES) >= _MAX_SCENES:
            _SCENES.pop(next(iter(_SCENES)))
        _SCENES[key] = (town, _build_scene(town, cfg))  # the town is kept: its id stays its own
    return _SCENES[key][1].copy()


_MAX_SCENES = 8
_SCENES: dict[tuple[int, SceneConfig], tuple[Town, mujoco.MjSpec]] = {}


def _build_scene(town: Town, cfg: SceneConfig) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = f"town_{town.name}"
    spec.nuser_geom = 1
    net = town.network
    x0, y0, x1, y1 = town_bounds(town, cfg.ground_margin)
    acc = MeshAccumulator(cfg.chunk, origin=(x0, y0))
    colliders: list[Collider] = []
    spans = crosswalk_spans(town)
    if town.spec.lane_roads:  # lanes given one by one (imported towns): draw them as they are
        z = (cfg.road_z, cfg.sidewalk_z, cfg.marking_z, cfg.marking_width, cfg.dash)
        add_strip_meshes(acc, town.spec, *z)
    explicit = {lr.id for lr in town.spec.lane_roads}
    for road in net.roads.values():
        if road.spec.id in explicit:
            continue
        _road(acc, road, spans.get(road.spec.id, []), cfg)
        for span in spans.get(road.spec.id, []):
            _crosswalk(acc, road, span, cfg)
    for lane in net.lanes:
        if lane.kind == "connector" and lane.key.split(":")[0] not in explicit:
            pts = simplify(lane.centerline.points)
            acc.add("road", offset_ribbon(pts, -lane.width / 2, lane.width / 2, 0.0, cfg.road_z), split=True)
    for junction in net.junctions.values():
        if junction.roads:  # imported junctions have no node roads: their lanes are drawn above
            _junction(acc, town, junction, spans, cfg)
    _add_scenery(acc, colliders, town, cfg)
    _materials(spec)
    _ground(spec, (x0, y0, x1, y1))
    acc.emit(spec, LAYERS, group=VISUAL_GROUP)
    for col in colliders:
        _collider(spec, col)
    _visual(spec, (x0, y0, x1, y1), cfg)
    return spec


# --- roads and junctions ---------------------------------------------------------------------------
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
        # kerb walls on the road side only: the outer wall is always hidden behind the sidewalk's top
        right = offset_ribbon(pts, -rw - sidewalk, -rw, 0.0, cfg.sidewalk_z, walls="left")
        acc.add("sidewalk", right, split=True)
        acc.add(
            "sidewalk", offset_ribbon(pts, lw, lw + sidewalk, 0.0, cfg.sidewalk_z, walls="right"), split=True
        )


def _junction(acc: MeshAccumulator, town: Town, junction: Junction, spans, cfg: SceneConfig) -> None:
    if junction.kind == "dead_end":
        return
    ends = road_ends(town, junction)
    if junction.kind == "bend":
        pts, lw, rw, sidewalk = bend_path(ends)
        pts = simplify(pts)
        _carriageway(acc, pts, rw, lw, sidewalk, cfg)
        _solid_lines(acc, pts, rw, lw, cfg, edges=True, centre=True)
        return
    if junction.kind == "roundabout":
        c, r, w = junction.center, junction.ring_radius, junction.ring_width
        ring = circle(c, 1.0, 72)
        ring = np.vstack([ring, ring[:1]]) - c
        acc.add("road", ribbon(c + ring * (r - w / 2), c + ring * (r + w / 2), 0.0, cfg.road_z), split=True)
        acc.add("island", polygon_prism(circle(c, r - w / 2, 48), 0.0, ISLAND_Z))
    roads, sidewalks = junction_polygons(junction, ends)
    for poly in roads:
        acc.add("road", polygon_prism(poly, 0.0, cfg.road_z), split=True)
    for poly in sidewalks:
        acc.add("sidewalk", polygon_prism(poly, 0.0, cfg.sidewalk_z))
    for end in ends:
        _stop_line(acc, town.network.roads[end.road], end.at_start, spans.get(end.road, []), cfg)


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


def _add_scenery(acc: MeshAccumulator, cols: list[Collider], town: Town, cfg: SceneConfig) -> None:
    for park in town.spec.parks:
        acc.add("park", polygon_prism(np.array(park.polygon, float), 0.0, cfg.park_z), split=True)
    sc = place_scenery(town)
    for b in sc.buildings:
        acc.add_parts(building_parts(*b))
        half = (b.length / 2, b.width / 2, b.height / 2)
        cols.append(Collider("box", half, (*b.center, b.height / 2), b.yaw, C.BUILDING))
    for t in sc.trees:
        acc.add_parts(tree_parts(*t))
        cols.append(
            Collider("cylinder", (t.radius, t.trunk / 2, 0.0), (*t.xy, t.z0 + t.trunk / 2), 0.0, C.VEGETATION)
        )
    for p in sc.street_lights:
        acc.add_parts(street_light_parts(p.xy, np.array([np.cos(p.yaw), np.sin(p.yaw)])))
        cols.append(Collider("cylinder", (0.12, 3.25, 0.0), (*p.xy, 3.25), 0.0, C.POLE))
    for p in sc.signs:
        acc.add_parts(sign_parts(p.xy, p.yaw))
        cols.append(Collider("cylinder", (0.1, 1.6, 0.0), (*p.xy, 1.6), 0.0, C.POLE))
    for p in sc.cones:
        acc.add_parts(cone_parts(p.xy, p.yaw))
        cols.append(Collider("cylinder", (0.2, 0.35, 0.0), (*p.xy, 0.35), 0.0, C.STATIC_OBSTACLE))
    for p in sc.barriers:
        acc.add_parts(barrier_parts(p.xy, p.yaw))
        cols.append(Collider("box", (0.8, 0.175, 0.45), (*p.xy, 0.45), p.yaw, C.STATIC_OBSTACLE))


# --- ground, materials, colliders, visual options --------------------------------------------------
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
    vis.quality.numslices, vis.quality.numstacks = cfg.primitive_slices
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
