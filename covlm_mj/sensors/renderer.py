"""Batched off-screen rendering of the six rig views: one GL context, six viewports, one readback.

Per frame: ``mjv_updateScene`` once (model geoms only: no decor, groups 0-2), then per view
``mjv_updateCamera`` + ``mjr_render`` into its cell of a 3 x 2 grid, then one ``mjr_readPixels``.

Segmentation colours. MuJoCo's ID colour is ``segid + 1`` (R + 256 G + 65536 B), and ``segid`` is the geom's
index in the ``MjvScene``. Where the ``mjvGeom`` array can be viewed as numpy memory (checked against the
bindings at start-up), each frame rewrites ``segid`` to ``class - 1`` so the red channel *is* the class id
(class 0 gets ``segid = 255``: colour 256, red 0, still drawn and occluding), and geoms whose bounding
sphere misses a view's frustum get ``segid = -1``, which the segmentation pass skips: output pixels are
unchanged, llvmpipe does less work. Otherwise a lookup table from scene index + 1 to class (rebuilt from
``scene.geoms[i].objid`` whenever the scene's geom list changes) maps the decoded 16-bit ids.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import sys
import weakref

import mujoco
import numpy as np

from covlm_mj.sensors import RenderBackendError
from covlm_mj.sensors.cameras import (
    CAMERA_NAMES,
    GRID_COLS,
    GRID_ROWS,
    CameraRig,
    CameraRigConfig,
    camera_pose,
)
from covlm_mj.sensors.gl_backend import CONTEXT_PIDS, context_class, create_context, explain

#: numpy mirror of ``mjvGeom`` (mjvisualize.h); validated against the bindings before use.
_MJV_GEOM = np.dtype(
    [
        *[(f, "<i4") for f in ("type", "dataid", "objtype", "objid", "category", "matid", "texid")],
        *[(f, "<i4") for f in ("texuniform", "texcoord", "segid")],
        ("size", "<f4", 3),
        ("pos", "<f4", 3),
        ("mat", "<f4", 9),
        ("rgba", "<f4", 4),
        *[(f, "<f4") for f in ("emission", "specular", "shininess", "reflectance")],
        ("texrepeat", "<f4", 2),
        ("castshadow", "u1"),
        ("label", "S100"),
        ("camdist", "<f4"),
        ("modelrbound", "<f4"),
        ("transparent", "u1"),
    ],
    align=True,
)
_GEOM = int(mujoco.mjtObj.mjOBJ_GEOM)
_CATMASK = int(mujoco.mjtCatBit.mjCAT_STATIC) | int(mujoco.mjtCatBit.mjCAT_DYNAMIC)  # no decor
_NONE_SEGID = 255  # ID colour 256 = (0, 1, 0): red 0 (class NONE) but drawn
_DEFAULT_RIG = CameraRigConfig()
_INT_FIELDS = ("type", "objtype", "objid", "segid", "category")
_LIVE: weakref.WeakSet[SegmentationRenderer] = weakref.WeakSet()
_ATEXIT: list[int] = []  # pids that registered _close_all
_FORKED_WITH_GL: list[int] = []  # set in a fork child whose parent had created a GL context


def _after_fork_in_child() -> None:
    egl = sys.modules.get("mujoco.egl")
    if _ATEXIT or CONTEXT_PIDS or getattr(egl, "EGL_DISPLAY", None) is not None:
        _FORKED_WITH_GL.append(os.getppid())
    _LIVE.clear()


os.register_at_fork(after_in_child=_after_fork_in_child)


def _close_all() -> None:
    """Frees live GL contexts before interpreter teardown breaks PyOpenGL. Registered after the first
    context exists, so it runs before mujoco.egl's own atexit hook terminates the EGL display."""
    for renderer in list(_LIVE):
        try:
            renderer.close()
        except Exception:
            pass


def _geom_array(scene: mujoco.MjvScene) -> np.ndarray | None:
    """A writable numpy view of ``scene.geoms`` (maxgeom records), or None if the layout does not match."""
    if scene.maxgeom < 2:
        return None
    pos_offset = _MJV_GEOM.fields["pos"][1]
    base = scene.geoms[0].pos.__array_interface__["data"][0] - pos_offset
    stride = scene.geoms[1].pos.__array_interface__["data"][0] - pos_offset - base
    if stride != _MJV_GEOM.itemsize:
        return None
    buf = (ctypes.c_char * (scene.maxgeom * _MJV_GEOM.itemsize)).from_address(base)
    return np.frombuffer(buf, dtype=_MJV_GEOM)


def _matches_bindings(arr: np.ndarray, scene: mujoco.MjvScene) -> bool:
    """True when the numpy view reads the same fields as the bindings for the geoms in `scene`."""
    n = scene.ngeom
    for i in sorted({0, n // 2, n - 1}) if n else ():
        g, a = scene.geoms[i], arr[i]
        same = (
            (g.type, g.objtype, g.objid, g.segid, g.category) == tuple(int(a[f]) for f in _INT_FIELDS)
            and np.array_equal(g.pos, a["pos"])
            and np.array_equal(g.size, a["size"])
            and float(g.modelrbound) == float(a["modelrbound"])
        )
        if not same:
            return False
    return True


class SegmentationRenderer:
    """Renders the rig's six views of a model (built with :func:`add_camera_rig`) as class-id images.

    Create it in the process that renders (GL contexts do not survive a fork); several may coexist, e.g.
    a 128 x 64 one for the policy and an 896 x 448 one for the VLM on the same model (same rig geometry,
    other size). Call :meth:`render` after ``mj_forward``/``mj_step``: it reads ``geom_xpos``/``cam_xpos``.
    Classes come from ``model.geom_user[:, 0]`` at construction. ``cull=False`` draws every geom in every
    view (same pixels, slower; for tests).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        rig_cfg: CameraRigConfig = _DEFAULT_RIG,
        segmentation: bool = True,
        rgb: bool = False,
        backend: str | None = None,
        cull: bool = True,
    ):
        self._gl = self._ctx = None
        self.model, self.cfg, self.segmentation, self.rgb, self.cull = model, rig_cfg, segmentation, rgb, cull
        if segmentation and model.nuser_geom < 1:
            raise ValueError("segmentation needs geom userdata[0] = class id (spec.nuser_geom >= 1)")
        self.camera_ids = self._camera_ids(model, rig_cfg)
        self.rig = CameraRig(rig_cfg)
        self.geom_class = np.clip(model.geom_user[:, 0], 0, 255).astype(np.uint8) if segmentation else None
        w, h = rig_cfg.width, rig_cfg.height
        self.backend, context_cls = context_class(backend)
        if _FORKED_WITH_GL and os.environ.get("LP_NUM_THREADS") != "0":
            raise RenderBackendError(
                f"this process was forked from pid {_FORKED_WITH_GL[0]} after it created a GL context; "
                "llvmpipe's render threads do not survive fork (rendering would hang): start workers with "
                "'forkserver' or 'spawn', create no renderer before forking, or set LP_NUM_THREADS=0"
            )
        self._pid = os.getpid()
        _LIVE.add(self)
        self._create_contexts(context_cls, GRID_COLS * w, GRID_ROWS * h)

        self._opt = mujoco.MjvOption()
        self._opt.flags[:] = 0
        self._opt.flags[mujoco.mjtVisFlag.mjVIS_STATIC] = 1
        self._opt.geomgroup[:] = [1, 1, 1, 0, 0, 0]  # hide group 3+ (colliders)
        self._opt.sitegroup[:] = 0
        self._scene = mujoco.MjvScene(model, maxgeom=model.ngeom + 8)
        self._rgb_flags = self._scene.flags.copy()
        self._seg_flags = self._rgb_flags.copy()
        self._seg_flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 1
        self._seg_flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        self._glcams = self._scene.camera
        self._cams = []
        for cid in self.camera_ids:
            cam = mujoco.MjvCamera()
            cam.type, cam.fixedcamid = mujoco.mjtCamera.mjCAMERA_FIXED, int(cid)
            self._cams.append(cam)
        self._rects = [
            mujoco.MjrRect((k % GRID_COLS) * w, (GRID_ROWS - 1 - k // GRID_COLS) * h, w, h)
            for k in range(len(CAMERA_NAMES))
        ]
        self._full = mujoco.MjrRect(0, 0, GRID_COLS * w, GRID_ROWS * h)
        self._buf = np.zeros((GRID_ROWS * h, GRID_COLS * w, 3), np.uint8)  # GL rows: bottom first
        grid = self._buf[::-1].reshape(GRID_ROWS, h, GRID_COLS, w, 3).transpose(0, 2, 1, 3, 4)
        self._rgb_views, self._red_views = grid, grid[..., 0]  # (2, 3, H, W[, 3]) views of _buf
        ids = np.ndarray(self._buf.shape[:2], "<u2", self._buf, 0, (self._buf.strides[0], 3))  # R + 256 G
        self._id_views = ids[::-1].reshape(GRID_ROWS, h, GRID_COLS, w).transpose(0, 2, 1, 3)
        self._ids = np.empty((GRID_ROWS, GRID_COLS, h, w), np.uint16)
        self._lut = np.zeros(1 << 16, np.uint8)
        self._geoms: np.ndarray | None = None  # numpy view of the scene's geoms (fast path)
        self._fast = segmentation  # decided after the first update
        self._objid = self._segclass = None
        half_h = np.radians(rig_cfg.hfov_deg) / 2
        half_v = np.radians(rig_cfg.fovy_deg) / 2
        self._trig = (np.cos(half_h), np.sin(half_h), np.cos(half_v), np.sin(half_v))

    # --- set-up ----------------------------------------------------------------------------------
    @staticmethod
    def _camera_ids(model: mujoco.MjModel, cfg: CameraRigConfig) -> np.ndarray:
        """Model ids of the rig cameras; their pose and fovy must be `cfg`'s (the size may differ)."""
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, n) for n in cfg.camera_names]
        if min(ids) < 0:
            missing = [n for n, i in zip(cfg.camera_names, ids, strict=True) if i < 0]
            raise KeyError(f"cameras {missing} not in the model: build it with add_camera_rig(cfg)")
        for k, cid in enumerate(ids):
            pos, rot = camera_pose(cfg, k)
            mat = np.zeros(9)
            mujoco.mju_quat2Mat(mat, model.cam_quat[cid])
            same = np.allclose(model.cam_pos[cid], pos, atol=1e-6) and np.allclose(mat, rot.ravel(), 0, 1e-6)
            if not same or not np.isclose(model.cam_fovy[cid], cfg.fovy_deg):
                raise ValueError(
                    f"camera {cfg.camera_names[k]!r} differs from this CameraRigConfig (mount, pitch, fov or "
                    "aspect): build the model with add_camera_rig of the same geometry"
                )
        return np.array(ids)

    def _create_contexts(self, context_cls: type, width: int, height: int) -> None:
        """GL context + MjrContext with an off-screen buffer of at least width x height."""
        self._gl = create_context(self.backend, context_cls, width, height)
        vis = self.model.vis
        saved = (vis.global_.offwidth, vis.global_.offheight, vis.quality.offsamples, vis.quality.numquads)
        try:
            vis.global_.offwidth, vis.global_.offheight = max(saved[0], width), max(saved[1], height)
            if not self.rgb:  # ids need no anti-aliasing (its resolve blit costs); flat box faces: same
                vis.quality.offsamples, vis.quality.numquads = 0, 1  # pixels, 16x fewer triangles
            self._ctx = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)
            if os.getpid() not in _ATEXIT:
                _ATEXIT.append(os.getpid())
                atexit.register(_close_all)
        except Exception as err:
            self.close()
            raise RenderBackendError(explain(self.backend, err, "context creation failed")) from None
        finally:
            vis.global_.offwidth, vis.global_.offheight = saved[:2]
            vis.quality.offsamples, vis.quality.numquads = saved[2:]
        if self._ctx.offWidth < width or self._ctx.offHeight < height:
            self.close()
            raise RenderBackendError(f"off-screen buffer {width}x{height} unavailable in this GL driver")

    def _make_current(self) -> None:
        if self._ctx is None:
            raise RuntimeError("renderer is closed")
        if os.getpid() != self._pid:
            raise RenderBackendError(
                "this renderer's GL context belongs to another process: create the renderer inside the "
                "process that renders (e.g. lazily in each vector-env worker)"
            )
        self._gl.make_current()

    # --- per-frame -------------------------------------------------------------------------------
    def _update_scene(self, data: mujoco.MjData) -> None:
        mujoco.mjv_updateScene(self.model, data, self._opt, None, self._cams[0], _CATMASK, self._scene)

    def _set_camera(self, data: mujoco.MjData, k: int) -> None:
        if k:
            mujoco.mjv_updateCamera(self.model, data, self._cams[k], self._scene)
        if self.cfg.zfar is not None:
            self._glcams[0].frustum_far = self._glcams[1].frustum_far = self.cfg.zfar

    def _refresh_classes(self) -> None:
        """Per-scene-geom class colours; rebuilt only when the scene's geom list changes."""
        scene, n = self._scene, self._scene.ngeom
        if self._geoms is None and self._fast:
            arr = _geom_array(scene)
            self._fast = arr is not None and _matches_bindings(arr, scene)
            self._geoms = arr if self._fast else None
        if self._fast:
            objid = self._geoms["objid"][:n]
            if self._objid is not None and np.array_equal(objid, self._objid):
                return
            objtype = self._geoms["objtype"][:n]
            model_geom = (objtype == _GEOM) & (objid >= 0)
            cls = np.where(model_geom, self.geom_class[np.where(model_geom, objid, 0)], 0).astype(np.int32)
            self._segclass = np.where(cls > 0, cls - 1, _NONE_SEGID).astype(np.int32)
            self._segbuf = np.empty(n, np.int32)
            self._objid = objid.copy()
            self._scene_index = np.full(self.model.ngeom, -1, np.intp)  # model geom -> scene index
            self._scene_index[objid[model_geom]] = np.flatnonzero(model_geom)
        elif self._objid is None or len(self._objid) != n:
            geoms = scene.geoms[:n]
            objid = np.array([g.objid for g in geoms], np.int64)
            segid = np.array([g.segid for g in geoms], np.int64)
            ok = (np.array([g.objtype for g in geoms]) == _GEOM) & (objid >= 0) & (segid >= 0)
            self._lut[:] = 0
            self._lut[segid[ok] + 1] = self.geom_class[objid[ok]]
            self._objid = objid
            self._scene_index = np.full(self.model.ngeom, -1, np.intp)  # model geom -> its segid
            self._scene_index[objid[ok]] = segid[ok]
            self._lut_base = self._lut.copy()

    def _visibility(self, data: mujoco.MjData) -> np.ndarray:
        """(6, ngeom) bool: whether each scene geom's bounding sphere touches each view's frustum."""
        g = self._geoms[: self._scene.ngeom]
        rel = g["pos"][None].astype(np.float64) - data.cam_xpos[self.camera_ids][:, None]
        cam = np.einsum("vnj,vjk->vnk", rel, data.cam_xmat[self.camera_ids].reshape(-1, 3, 3))
        r = g["modelrbound"].astype(np.float64)
        depth = -cam[..., 2]
        ch, sh, cv, sv = self._trig
        vis = (np.abs(cam[..., 0]) * ch - depth * sh <= r) & (np.abs(cam[..., 1]) * cv - depth * sv <= r)
        vis &= depth >= -r
        if self.cfg.zfar is not None:
            vis &= depth - r <= self.cfg.zfar
        vis |= r <= 0.0  # unbounded (planes) or not a model geom
        return vis

    def _frame_classes(self, geom_classes: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray | None:
        """This frame's class colours (fast path) with `geom_classes` = (model geom ids, their classes now)
        applied, e.g. the lamps of traffic lights; the LUT path rewrites its lookup table instead."""
        if geom_classes is None:
            if not self._fast and getattr(self, "_lut_base", None) is not None:
                np.copyto(self._lut, self._lut_base)
            return self._segclass if self._fast else None
        ids, classes = geom_classes
        pos = self._scene_index[ids]
        shown = pos >= 0
        if not self._fast:
            np.copyto(self._lut, self._lut_base)
            self._lut[pos[shown] + 1] = classes[shown]
            return None
        seg = self._segclass.copy()
        cls = classes[shown].astype(np.int32)
        seg[pos[shown]] = np.where(cls > 0, cls - 1, _NONE_SEGID)
        return seg

    def render(
        self,
        data: mujoco.MjData,
        out: np.ndarray | None = None,
        views: tuple[int, ...] | None = None,
        geom_classes: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """(6, H, W) uint8 class ids of the six views (rig order; 0 = sky) for the state in `data`; with
        `views` (rig indices), only those are drawn and returned, (len(views), H, W). `geom_classes` =
        (model geom ids, classes) overrides those geoms' classes for this frame (the lamps of traffic
        lights show their state: a renderer is shared by worlds whose lights differ)."""
        if not self.segmentation:
            raise RuntimeError("renderer was created with segmentation=False")
        ks = range(len(CAMERA_NAMES)) if views is None else views
        self._make_current()
        self._update_scene(data)
        np.copyto(self._scene.flags, self._seg_flags)
        self._refresh_classes()
        segclass = self._frame_classes(geom_classes)
        g = self._geoms[: self._scene.ngeom] if self._fast else None
        vis = self._visibility(data) if self._fast and self.cull else None
        for k in ks:
            self._set_camera(data, k)
            if g is not None:
                if vis is None:
                    g["segid"] = segclass
                else:
                    self._segbuf.fill(-1)
                    np.copyto(self._segbuf, segclass, where=vis[k])
                    g["segid"] = self._segbuf
            mujoco.mjr_render(self._rects[k], self._scene, self._ctx)
        mujoco.mjr_readPixels(self._buf, None, self._full, self._ctx)
        h, w = self.cfg.height, self.cfg.width
        if views is not None:
            if not self._fast:
                np.copyto(self._ids, self._id_views)
                grid = self._lut[self._ids]
            else:
                grid = self._red_views
            picked = np.stack([grid[k // GRID_COLS, k % GRID_COLS] for k in views])
            if out is None:
                return picked
            np.copyto(out, picked)
            return out
        out = np.empty((len(CAMERA_NAMES), h, w), np.uint8) if out is None else out
        out4 = out.reshape(GRID_ROWS, GRID_COLS, h, w)
        if self._fast:
            np.copyto(out4, self._red_views)
        else:
            np.copyto(self._ids, self._id_views)
            np.take(self._lut, self._ids, out=out4, mode="clip")
        return out

    def render_rgb(self, data: mujoco.MjData, out: np.ndarray | None = None) -> np.ndarray:
        """(6, H, W, 3) uint8 shaded colour views (for videos), same cameras and far plane."""
        if not self.rgb:
            raise RuntimeError("renderer was created with rgb=False")
        self._make_current()
        self._update_scene(data)
        np.copyto(self._scene.flags, self._rgb_flags)
        for k, rect in enumerate(self._rects):
            self._set_camera(data, k)
            mujoco.mjr_render(rect, self._scene, self._ctx)
        mujoco.mjr_readPixels(self._buf, None, self._full, self._ctx)
        h, w = self.cfg.height, self.cfg.width
        out = np.empty((len(CAMERA_NAMES), h, w, 3), np.uint8) if out is None else out
        np.copyto(out.reshape(GRID_ROWS, GRID_COLS, h, w, 3), self._rgb_views)
        return out

    @property
    def uses_scene_view(self) -> bool:
        """Whether the fast path (numpy view of the scene's geoms: class colours + culling) is active."""
        return bool(self._fast)

    # --- teardown --------------------------------------------------------------------------------
    def close(self) -> None:
        """Frees the MjrContext and the GL context (idempotent)."""
        self._geoms = None
        if self._ctx is not None:
            if self._gl is not None and os.getpid() == self._pid:
                self._gl.make_current()
                self._ctx.free()
            self._ctx = None
        if self._gl is not None:
            if os.getpid() == self._pid:
                self._gl.free()
            self._gl = None

    def __enter__(self) -> SegmentationRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
