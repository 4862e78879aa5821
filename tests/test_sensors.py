"""Camera rig and batched segmentation renderer: orientation, classes, agreement with mujoco.Renderer,
the pinhole model, determinism, a real town, GL backend errors and process safety."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import ctypes.util
import math
import multiprocessing as mp
import subprocess
import sys
import textwrap

import mujoco
import numpy as np
import pytest

from covlm_mj.semantics import SemanticClass as C
from covlm_mj.sensors import (
    CAMERA_NAMES,
    CameraRig,
    CameraRigConfig,
    RenderBackendError,
    SegmentationRenderer,
    add_camera_rig,
    camera_pose,
    resolve_backend,
    tile_panorama,
)
from covlm_mj.sim.car import Car, add_car

FRONT, REAR = CAMERA_NAMES.index("front"), CAMERA_NAMES.index("rear")
CFG = CameraRigConfig()
EXACT = CameraRigConfig(zfar=None)  # the model's far plane, as mujoco.Renderer uses
MARKER_XY = (6.0, -2.0)


def build_scene(cfg: CameraRigConfig = CFG) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """Ground, the ego car at the origin, a vehicle 10 m ahead, a pedestrian 8 m ahead on the left,
    a barrier 12 m behind and a flat ground marker ahead right; the rig on the car."""
    spec = mujoco.MjSpec()
    spec.nuser_geom = 1
    spec.stat.extent = 100.0
    spec.visual.map.znear, spec.visual.map.zfar = 0.001, 15.0
    box, capsule = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CAPSULE
    visual = dict(contype=0, conaffinity=0)
    world = spec.worldbody
    world.add_geom(name="ground", type=box, size=[200, 200, 0.5], pos=[0, 0, -0.5], userdata=[C.TERRAIN])
    add_car(spec)
    world.add_geom(name="vehicle", type=box, size=[2.25, 0.9, 0.75], pos=[10, 0, 0.75], userdata=[C.VEHICLE])
    world.add_geom(
        name="pedestrian", type=capsule, size=[0.25, 0.6, 0], pos=[8, 1.6, 0.85], userdata=[C.PEDESTRIAN]
    )
    world.add_geom(name="barrier", type=box, size=[0.5, 0.5, 0.5], pos=[-12, 0, 0.5], userdata=[9], **visual)
    world.add_geom(
        name="marker", type=box, size=[0.3, 0.3, 0.005], pos=[*MARKER_XY, 0.005], userdata=[2], **visual
    )
    add_camera_rig(cfg)(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    Car(model).set_pose(data, 0.0, 0.0, 0.0)
    mujoco.mj_forward(model, data)
    return model, data


@pytest.fixture(scope="module")
def scene() -> tuple[mujoco.MjModel, mujoco.MjData]:
    return build_scene()


@pytest.fixture(scope="module")
def views(scene) -> np.ndarray:
    with SegmentationRenderer(scene[0], CFG) as renderer:
        return renderer.render(scene[1])


def _columns(view: np.ndarray, cls: int) -> np.ndarray:
    return np.nonzero(view == cls)[1]


# --- the rig -----------------------------------------------------------------------------------------
def test_config_fov_and_orientation():
    assert CFG.fovy_deg == pytest.approx(math.degrees(2 * math.atan(0.5)))  # 90 deg wide, 2:1
    for k, yaw in enumerate((60, 0, -60, 120, 180, -120)):
        pos, rot = camera_pose(CFG, k)
        forward, up = -rot[:, 2], rot[:, 1]
        p = math.radians(CFG.pitch_deg)
        y = math.radians(yaw)
        assert forward == pytest.approx([math.cos(p) * math.cos(y), math.cos(p) * math.sin(y), -math.sin(p)])
        assert up[2] > 0.9 and np.allclose(rot.T @ rot, np.eye(3))
        assert pos[2] == CFG.mount_height
    with pytest.raises(ValueError):
        CameraRigConfig(hfov_deg=180)


def test_panorama_layout():
    views = np.arange(6)[:, None, None] * np.ones((6, 2, 4), int)
    pano = tile_panorama(views)
    assert pano.shape == (4, 12)
    assert pano[0, 4] == FRONT and pano[3, 4] == REAR and pano[0, 0] == 0 and pano[3, 11] == 5


def test_pixel_ground_round_trip():
    rig = CameraRig(CFG)
    rng = np.random.default_rng(0)
    u = rng.uniform(-0.5, CFG.width - 0.5, 200)
    v = rng.uniform(rig.horizon_row() + 1, CFG.height - 0.5, 200)
    for k in range(6):
        x, y = rig.pixel_to_ground(k, u, v)
        assert np.all(np.isfinite(x))
        u2, v2, visible = rig.ego_to_pixel(k, x, y)
        assert np.allclose(u2, u) and np.allclose(v2, v) and visible.all()
    x, _ = rig.pixel_to_ground(FRONT, CFG.width / 2, 0)  # above the horizon: no ground
    assert np.isnan(x)
    x, y = rig.pixel_to_ground(FRONT, (CFG.width - 1) / 2, CFG.height - 1)
    assert x > CFG.forward_offset + CFG.radius and abs(y) < 1e-9


def test_ground_marker_renders_where_projected(scene, views):
    rig = CameraRig(CFG)
    u, v, visible = rig.ego_to_pixel(FRONT, *MARKER_XY, 0.01)
    assert visible
    rows, cols = np.nonzero(views[FRONT] == 2)
    assert len(rows) > 3
    assert abs(cols.mean() - u) < 1.0 and abs(rows.mean() - v) < 1.0
    gx, gy = rig.pixel_to_ground(FRONT, cols.mean(), rows.mean(), ground_z=0.01)
    assert math.hypot(gx - MARKER_XY[0], gy - MARKER_XY[1]) < 0.3


# --- the renderer --------------------------------------------------------------------------------------
def test_objects_appear_in_the_right_views(views):
    assert views.shape == (6, CFG.height, CFG.width) and views.dtype == np.uint8
    vehicle = _columns(views[FRONT], C.VEHICLE)
    assert len(vehicle) > 50 and abs(vehicle.mean() - (CFG.width - 1) / 2) < 4
    pedestrian = _columns(views[FRONT], C.PEDESTRIAN)
    assert len(pedestrian) > 5 and pedestrian.max() < vehicle.mean()
    for k in range(6):
        if k != FRONT:
            assert not np.any(views[k] == C.VEHICLE), CAMERA_NAMES[k]
        assert np.any(views[k] == 9) == (k == REAR), CAMERA_NAMES[k]


def test_sky_and_ground(views):
    horizon = CameraRig(CFG).horizon_row()
    for k in range(6):
        assert np.all(views[k, : int(horizon) - 1] == C.NONE), CAMERA_NAMES[k]
    side = views[CAMERA_NAMES.index("front_left"), int(horizon) + 3 :]
    assert set(np.unique(side)) <= {C.TERRAIN, C.EGO, C.PEDESTRIAN, 2}
    assert np.mean(side == C.TERRAIN) > 0.8


def test_matches_mujoco_renderer():
    model, data = build_scene(EXACT)
    geom_class = model.geom_user[:, 0].astype(np.uint8)
    with SegmentationRenderer(model, EXACT) as renderer:
        ours = renderer.render(data)
    with mujoco.Renderer(model, EXACT.height, EXACT.width) as reference:
        reference.enable_segmentation_rendering()
        for k, name in enumerate(EXACT.camera_names):
            reference.update_scene(data, camera=name)
            seg = reference.render()
            is_geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
            theirs = np.where(is_geom, geom_class[np.maximum(seg[..., 0], 0)], 0)
            assert np.count_nonzero(theirs != ours[k]) <= 4, name


def test_paths_agree_and_are_deterministic(scene):
    model, data = scene
    outputs = []
    for cull, fast in ((True, True), (False, True), (True, False)):
        with SegmentationRenderer(model, CFG, cull=cull) as renderer:
            renderer._fast = fast  # force the lookup-table path (no numpy view of the scene)
            outputs += [renderer.render(data), renderer.render(data)]
            assert renderer.uses_scene_view == fast
    for out in outputs[1:]:
        assert np.array_equal(out, outputs[0])


@pytest.mark.parametrize("fast", [True, False])
def test_scene_geom_list_changes_are_tracked(fast):
    model, data = build_scene()
    ped = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "pedestrian")
    with SegmentationRenderer(model, CFG) as renderer:
        renderer._fast = fast
        before = renderer.render(data)
        model.geom_group[ped] = 3  # now hidden: every later scene index shifts down by one
        after = renderer.render(data)
    assert np.any(before == C.PEDESTRIAN) and not np.any(after == C.PEDESTRIAN)
    assert np.any(after == 9) and np.any(after == C.VEHICLE)
    assert set(np.unique(after)) <= set(np.unique(before))


def test_rgb_and_large_views(scene):
    cfg = CameraRigConfig(width=896, height=448)  # the VLM's size, from the same 2:1 cameras
    model, data = scene
    offscreen = (model.vis.global_.offwidth, model.vis.global_.offheight)
    with SegmentationRenderer(model, cfg, rgb=True) as renderer:
        seg, rgb = renderer.render(data), renderer.render_rgb(data)
    assert (model.vis.global_.offwidth, model.vis.global_.offheight) == offscreen
    assert seg.shape == (6, 448, 896) and rgb.shape == (6, 448, 896, 3)
    vehicle = _columns(seg[FRONT], C.VEHICLE)
    assert abs(vehicle.mean() - 447.5) < 10 and not np.any(seg[REAR] == C.VEHICLE)
    assert rgb[FRONT].std() > 10 and np.any(rgb[FRONT, 0] != rgb[FRONT, -1])


def test_close_and_errors(scene):
    model, data = scene
    renderer = SegmentationRenderer(model, CFG)
    renderer.close()
    renderer.close()
    with pytest.raises(RuntimeError):
        renderer.render(data)
    with pytest.raises(RuntimeError):
        SegmentationRenderer(model, CFG).render_rgb(data)
    for other in (CameraRigConfig(width=64), CameraRigConfig(pitch_deg=0.0), CameraRigConfig(radius=0.5)):
        with pytest.raises(ValueError):
            SegmentationRenderer(model, other)
    with pytest.raises(KeyError):
        SegmentationRenderer(model, CameraRigConfig(prefix="other_"))


def test_town_front_view_sees_road():
    from covlm_mj.sim.world import World
    from covlm_mj.towns.registry import load_town

    town = load_town("town02")
    world = World(town, extensions=[add_camera_rig(CFG)])
    route = town.planner.random_route(np.random.default_rng(0))
    world.reset(*route.waypoints[0], float(route.headings[0]))
    with SegmentationRenderer(world.model, CFG) as renderer:
        views = renderer.render(world.data)
    with SegmentationRenderer(world.model, CFG, cull=False) as renderer:  # culling changes no pixel
        assert np.array_equal(renderer.render(world.data), views)
    front = views[FRONT]
    v0 = int(CameraRig(CFG).horizon_row()) + 6
    patch = front[v0 : v0 + 14, CFG.width // 2 - 12 : CFG.width // 2 + 12]
    assert np.isin(patch, [C.ROAD, C.LANE_MARKING]).mean() > 0.7


# --- backends and processes --------------------------------------------------------------------------
def test_backend_errors_are_one_clear_line(scene):
    with pytest.raises(RenderBackendError, match="unsupported"):
        resolve_backend("vulkan")
    other = "osmesa" if resolve_backend() == "egl" else "egl"
    with pytest.raises(RenderBackendError) as err:
        SegmentationRenderer(scene[0], CFG, backend=other)
    message = str(err.value)
    assert "\n" not in message and "MUJOCO_GL=" in message and "install" in message


def _run(code: str, **env: str) -> subprocess.CompletedProcess:
    """Runs `code` in a fresh interpreter with `env` added; stdout stays bytes, stderr is text."""
    cmd = [sys.executable, "-c", textwrap.dedent(code)]
    proc = subprocess.run(cmd, env={**os.environ, **env}, capture_output=True, timeout=120)
    proc.stderr = proc.stderr.decode(errors="replace")
    return proc


def test_missing_osmesa_library_fails_before_mujoco_import():
    proc = _run(
        """
        import ctypes.util
        ctypes.util.find_library = lambda name: None
        import covlm_mj.sensors
        """,
        MUJOCO_GL="osmesa",
        PYOPENGL_PLATFORM="osmesa",
    )
    last = proc.stderr.strip().splitlines()[-1]
    assert proc.returncode != 0 and last.startswith("covlm_mj.sensors.RenderBackendError")
    assert "libosmesa6" in last and "PYOPENGL_PLATFORM=osmesa" in last


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is None, reason="libOSMesa absent (apt libosmesa6)")
def test_osmesa_subprocess_matches_egl(views):
    proc = _run(
        f"""
        import sys
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        from test_sensors import CFG, SegmentationRenderer, build_scene
        model, data = build_scene()
        with SegmentationRenderer(model, CFG) as renderer:
            assert renderer.backend == "osmesa"
            sys.stdout.buffer.write(renderer.render(data).tobytes())
        """,
        MUJOCO_GL="osmesa",
        PYOPENGL_PLATFORM="osmesa",
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    theirs = np.frombuffer(proc.stdout, np.uint8)
    assert np.count_nonzero(theirs.reshape(views.shape) != views) <= 4


def _child_renders(model, data, queue) -> None:
    try:
        SegmentationRenderer(model, CFG).render(data)
        queue.put("rendered")
    except RenderBackendError as err:
        queue.put(f"error: {err}")


@pytest.mark.skipif(os.environ.get("LP_NUM_THREADS") == "0", reason="single-threaded llvmpipe forks fine")
def test_fork_after_gl_context_raises_instead_of_hanging(scene, views):
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_child_renders, args=(*scene, queue))
    proc.start()
    result = queue.get(timeout=60)
    proc.join(timeout=30)
    assert result.startswith("error:") and "forkserver" in result
