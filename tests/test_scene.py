"""The static town scene: compile speed, semantic classes, geom budgets, segmentation views, determinism."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from covlm_mj.semantics import SemanticClass as C
from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.registry import Town, available_towns, load_town
from covlm_mj.towns.routing import RoutePlanner
from covlm_mj.towns.scene import build_scene
from covlm_mj.towns.schema import parse_town_spec

GRID = Path(__file__).with_name("grid_town.yaml")
SCENERY = {
    "buildings": [{"center": [40, 150], "size": [24, 16], "height": 10, "kind": "office"}],
    "building_rows": [{"start": [10, 190], "end": [70, 190], "depth": 10}],
    "parks": [{"polygon": [[100, 20], [170, 20], [170, 90], [100, 90]], "trees": 12}],
    "tree_rows": [{"start": [10, 120], "end": [70, 120], "spacing": 10}],
    "props": [
        {"type": "pole", "at": [95, 95]},
        {"type": "cone", "at": [96, 97]},
        {"type": "barrier", "at": [98, 97]},
    ],
    "street_lights": [{"road": "ab", "spacing": 30}],
    "crosswalks": [{"road": "de", "s": 3}, {"road": "ef", "s": -3}],
    "construction_zones": [{"road": "ef", "start": 20, "end": 60, "intrusion": 1.0}],
}


def _scenic_town() -> Town:
    data = yaml.safe_load(GRID.read_text()) | SCENERY
    spec = parse_town_spec(data, "scenic_grid")
    network = RoadNetwork(spec)
    return Town("scenic_grid", GRID, spec, network, RoutePlanner(network))


def _towns() -> dict[str, Town]:
    towns = {"grid": load_town(GRID), "scenic": _scenic_town()}
    for name in ("town02", "town03"):
        if name in available_towns():
            towns[name] = load_town(name)
    return towns


TOWNS = _towns()


@pytest.fixture(scope="module")
def models() -> dict[str, mujoco.MjModel]:
    return {name: build_scene(town).compile() for name, town in TOWNS.items()}


_GL_ERROR: list[str] = []


def _renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A Renderer, or a skip where there is no off-screen OpenGL (a failed GLFW start may abort later)."""
    from mujoco.rendering.classic import gl_context

    if gl_context._MUJOCO_GL in ("", "glfw") and not os.environ.get("DISPLAY"):
        # mujoco was imported (by another test) before MUJOCO_GL=egl was set: use EGL anyway
        try:
            from mujoco.egl import GLContext

            gl_context.GLContext = GLContext
        except Exception as err:
            _GL_ERROR.append(str(err))
    if _GL_ERROR:
        pytest.skip(f"no off-screen rendering: {_GL_ERROR[0]}")
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as err:  # no OpenGL here
        _GL_ERROR.append(str(err))
        pytest.skip(f"no off-screen rendering: {err}")


def _classes_below(model: mujoco.MjModel, xy, distance: float) -> np.ndarray:
    """Class image (64 x 64) of a camera looking straight down at `xy` from `distance` m."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = [xy[0], xy[1], 0.0]
    cam.distance, cam.azimuth, cam.elevation = distance, 90.0, -90.0
    with _renderer(model, 64, 64) as renderer:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, cam)
        seg = renderer.render()[..., 0]
    lut = np.r_[model.geom_user[:, 0].astype(int), 0]  # id -1 (nothing) -> class 0
    return lut[seg]


@pytest.mark.parametrize("name", list(TOWNS))
def test_builds_and_compiles(name: str) -> None:
    """The scene compiles (its build time is printed; speed is measured in benchmarks/, not asserted)."""
    t0 = time.perf_counter()
    spec = build_scene(TOWNS[name])
    t1 = time.perf_counter()
    model = spec.compile()
    t2 = time.perf_counter()
    assert model.nuser_geom == 1 and model.ngeom > 0
    print(f"{name}: build {t1 - t0:.3f} s, compile {t2 - t1:.3f} s, ngeom {model.ngeom}, nmesh {model.nmesh}")


@pytest.mark.parametrize("name", list(TOWNS))
def test_classes_groups_and_budgets(name: str, models) -> None:
    model = models[name]
    cls = model.geom_user[:, 0]
    assert np.all(cls == np.round(cls)) and cls.min() >= 0 and cls.max() <= 11
    ground = model.geom("ground").id
    assert (
        cls[ground] == C.TERRAIN and model.geom_contype[ground] == 1 and model.geom_conaffinity[ground] == 1
    )
    assert model.geom_pos[ground][2] + model.geom_size[ground][2] == pytest.approx(0.0)
    visual = (model.geom_contype == 0) & (model.geom_conaffinity == 0)
    obstacles = ~visual & (np.arange(model.ngeom) != ground)
    assert np.all(model.geom_group[visual] == 0)
    assert np.all(model.geom_type[visual] == mujoco.mjtGeom.mjGEOM_MESH)
    assert np.all(model.geom_contype[obstacles] == 0) and np.all(model.geom_conaffinity[obstacles] == 2)
    assert np.all(model.geom_group[obstacles] == 3)
    assert visual.sum() < 400 and obstacles.sum() < 600
    assert np.all(model.geom_bodyid == 0)
    assert set(np.unique(cls[visual])) >= {C.ROAD, C.LANE_MARKING}


def test_scenery_classes_present(models) -> None:
    model = models["scenic"]
    cls = model.geom_user[:, 0].astype(int)
    visual = (model.geom_contype == 0) & (model.geom_conaffinity == 0)
    assert set(cls[visual]) >= {C.ROAD, C.LANE_MARKING, C.SIDEWALK, C.BUILDING, C.VEGETATION, C.POLE}
    assert set(cls[visual]) >= {C.STATIC_OBSTACLE, C.TERRAIN}
    obstacles = cls[~visual]
    # 1 + 6 buildings, 12 park + 7 row + island trees, street lights and the sign pole, cones and barriers
    assert (obstacles == C.BUILDING).sum() >= 5
    assert (obstacles == C.VEGETATION).sum() >= 12 + 7
    assert (obstacles == C.STATIC_OBSTACLE).sum() >= 20


def test_construction_zone_narrows_the_lane(models) -> None:
    town, model = TOWNS["scenic"], models["scenic"]
    road = town.network.roads["ef"]
    cones = [
        i
        for i in range(model.ngeom)
        if model.geom_user[i, 0] == C.STATIC_OBSTACLE and model.geom_type[i] == mujoco.mjtGeom.mjGEOM_CYLINDER
    ]
    offsets = [road.centerline.project(model.geom_pos[i][:2]) for i in cones]
    inside = [p.d for p in offsets if 25.0 < p.s < 55.0]
    assert inside and np.allclose(inside, -(road.right_width - 1.0), atol=0.05)


@pytest.mark.parametrize("name", ["scenic", *[n for n in ("town02", "town03") if n in TOWNS]])
def test_segmentation_from_above(name: str, models) -> None:
    town, model = TOWNS[name], models[name]
    lane = next(ln for ln in town.network.road_lanes() if ln.length > 30)
    img = _classes_below(model, lane.centerline.point_at(lane.length / 2), 6.0)
    assert np.mean(img == C.ROAD) > 0.5 and np.mean((img == C.ROAD) | (img == C.LANE_MARKING)) > 0.8
    if town.spec.buildings:
        b = town.spec.buildings[0]
        img = _classes_below(model, b.center, b.height + 12.0)
        assert np.mean(img == C.BUILDING) > 0.6
    if town.spec.parks:
        poly = np.array(town.spec.parks[0].polygon)
        img = _classes_below(model, poly.mean(axis=0), 12.0)
        assert np.mean((img == C.TERRAIN) | (img == C.VEGETATION)) > 0.8


def test_segmentation_from_car_height_is_fast(models) -> None:
    """A 128 x 64 view along a road from 1.5 m: sky above, road ahead; prints the render time."""
    town = TOWNS["town03"] if "town03" in TOWNS else TOWNS["scenic"]
    lane = max(town.network.road_lanes(), key=lambda ln: ln.length)
    xy, h = lane.centerline.point_at(5.0), float(lane.centerline.heading_at(5.0))
    spec = build_scene(town)
    mat = np.array([[np.sin(h), 0.0, -np.cos(h)], [-np.cos(h), 0.0, -np.sin(h)], [0.0, 1.0, 0.0]])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.ravel())
    spec.worldbody.add_camera(name="probe", pos=[xy[0], xy[1], 1.5], quat=quat, fovy=90.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with _renderer(model, 64, 128) as renderer:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, "probe")
        renderer.render()
        t0 = time.perf_counter()
        for _ in range(10):
            renderer.update_scene(data, "probe")
            seg = renderer.render()[..., 0]
        dt = (time.perf_counter() - t0) / 10
    cls = np.r_[model.geom_user[:, 0].astype(int), 0][seg]
    assert np.mean(cls[:20] == C.NONE) > 0.3  # sky at the top
    assert np.mean(cls[-10:, 40:88] == C.ROAD) > 0.5  # road right ahead, at the bottom centre
    print(f"128x64 segmentation render from car height: {dt * 1e3:.2f} ms")
    assert dt < 0.2


def test_deterministic() -> None:
    town = TOWNS["scenic"]
    a, b = build_scene(town).compile(), build_scene(town).compile()
    for field in (
        "geom_type",
        "geom_pos",
        "geom_quat",
        "geom_size",
        "geom_user",
        "geom_dataid",
        "geom_matid",
    ):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    for field in ("mesh_vert", "mesh_face", "mesh_vertadr", "mesh_faceadr"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


@pytest.mark.parametrize("name,budget", [("town02", 10_000), ("town03", 16_000)])
def test_triangle_budget(name: str, budget: int, models) -> None:
    """The renderer's cost is its triangles: thin pieces have no walls, curves are simplified to 5 cm."""
    assert models[name].nmeshface < budget


def test_thin_pieces_have_no_walls_and_kerbs_keep_the_road_side() -> None:
    from covlm_mj.towns.meshes import offset_ribbon

    pts = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
    _, faces = offset_ribbon(pts, -1.0, 1.0, 0.0, 0.02)
    assert len(faces) == 4  # the top only
    for walls, side in (("left", 1.0), ("right", -1.0)):
        verts, faces = offset_ribbon(pts, -1.0, 1.0, 0.0, 0.15, walls=walls)
        tris = verts[faces]
        upright = tris[np.ptp(tris[:, :, 2], axis=1) > 0]
        along = upright[np.ptp(upright[:, :, 0], axis=1) > 0]  # not the end caps
        assert len(along) == 4 and np.allclose(along[:, :, 1], side)
    with pytest.raises(ValueError, match="walls must be"):
        offset_ribbon(pts, -1.0, 1.0, 0.0, 0.15, walls="top")


def test_scenes_are_built_once_and_handed_out_as_copies():
    """A second build of a town is a copy of the first (milliseconds, not seconds), and what one caller
    adds to its copy (a car, traffic) is not in the next one's."""

    town = load_town("town02")
    first = build_scene(town)
    start = time.perf_counter()
    second = build_scene(town)
    assert time.perf_counter() - start < 0.5
    first.worldbody.add_body(name="extra")
    a, b, c = first.compile(), second.compile(), build_scene(town).compile()
    assert a.nbody == b.nbody + 1 and b.nbody == c.nbody
    assert np.array_equal(b.mesh_vert, c.mesh_vert) and np.array_equal(b.geom_user, c.geom_user)
