"""The GL backend check makes a context instead of reading PyOpenGL's class names: it passes under PyOpenGL
3.1's (EGLPlatform) and 4.x's (LinuxPlatform) layouts, and a missing library, a platform mismatch or a fork
after a context are still one-line errors."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import ctypes.util
import json
import subprocess
import sys
import textwrap

import mujoco
import numpy as np
import OpenGL.platform
import pytest
from hide_libs import hiding_env

from covlm_mj.semantics import SemanticClass as C
from covlm_mj.sensors import CameraRigConfig, RenderBackendError, SegmentationRenderer
from covlm_mj.sensors.gl_backend import context_class, explain, probe

CFG = CameraRigConfig()

# A terrain box and the rig on a body named "ego": the smallest model SegmentationRenderer accepts.
SCENE = """
import mujoco
from covlm_mj.semantics import SemanticClass as C
from covlm_mj.sensors import CameraRigConfig, SegmentationRenderer, add_camera_rig
spec = mujoco.MjSpec()
spec.nuser_geom = 1
box = mujoco.mjtGeom.mjGEOM_BOX
spec.worldbody.add_geom(type=box, size=[50, 50, 0.5], pos=[0, 0, -0.5], userdata=[C.TERRAIN])
spec.worldbody.add_body(name="ego", pos=[0, 0, 0])
add_camera_rig(CameraRigConfig())(spec)
model = spec.compile()
data = mujoco.MjData(model)
mujoco.mj_forward(model, data)
"""


def _run(code: str, env: dict[str, str | None]) -> subprocess.CompletedProcess:
    """`code` in a fresh interpreter; `env` entries set (None: removed); text output."""
    full = {k: v for k, v in {**os.environ, **env}.items() if v is not None}
    cmd = [sys.executable, "-c", code]
    return subprocess.run(cmd, env=full, capture_output=True, text=True, timeout=180)


def _last_error(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode != 0, proc.stdout
    assert "Exception ignored" not in proc.stderr, proc.stderr
    return proc.stderr.strip().splitlines()[-1]


def _scene() -> tuple[mujoco.MjModel, mujoco.MjData]:
    namespace: dict = {}
    exec(SCENE, namespace)
    return namespace["model"], namespace["data"]


# --- both PyOpenGL layouts ---------------------------------------------------------------------------
@pytest.mark.parametrize("mujoco_gl", ["egl", None], ids=["MUJOCO_GL=egl", "MUJOCO_GL-unset"])
def test_egl_renders_in_a_fresh_process(mujoco_gl):
    proc = _run(
        SCENE
        + textwrap.dedent(
            """
        import json, OpenGL.platform
        with SegmentationRenderer(model) as renderer:
            views = renderer.render(data)
        platform = type(OpenGL.platform.PLATFORM)
        print(json.dumps({"backend": renderer.backend, "ground": int((views == C.TERRAIN).sum()),
                          "platform": platform.__module__ + "." + platform.__name__}))
        """
        ),
        {"MUJOCO_GL": mujoco_gl, "PYOPENGL_PLATFORM": None},
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # whatever PyOpenGL calls its platform: 3.1 EGLPlatform (GLXPlatform when MUJOCO_GL is unset, because
    # mujoco then loads it for GLFW first), 4.x LinuxPlatform
    assert out["backend"] == "egl" and out["ground"] > 0, out


@pytest.mark.parametrize(
    "module, name",
    [("OpenGL.platform.egl", "EGLPlatform"), ("OpenGL.platform.linux", "LinuxPlatform")],
    ids=["pyopengl-3.1-names", "pyopengl-4-names"],
)
def test_check_ignores_pyopengl_class_names(module, name):
    """The working platform object under either release's class name: the check still passes."""
    model, data = _scene()
    with SegmentationRenderer(model, CFG) as renderer:  # PyOpenGL loaded for this process's backend
        expected = renderer.render(data)
    platform_cls = type(OpenGL.platform.PLATFORM)
    saved = platform_cls.__module__, platform_cls.__name__
    platform_cls.__module__, platform_cls.__name__ = module, name
    try:
        assert context_class()[0] == renderer.backend
        with SegmentationRenderer(model, CFG) as renderer:
            assert np.array_equal(renderer.render(data), expected) and (expected == C.TERRAIN).any()
    finally:
        platform_cls.__module__, platform_cls.__name__ = saved


def test_probe_draws_and_names_the_renderer():
    result = probe()
    assert result["drew"] and result["renderer"] and not result["renderer"].startswith("unknown")


# --- failures stay one line --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "mujoco_gl, prelude",
    [(None, ""), ("osmesa", "import mujoco")],
    ids=["osmesa-requested", "MUJOCO_GL=osmesa-after-import-mujoco"],
)
def test_missing_osmesa_is_one_line(tmp_path, mujoco_gl, prelude):
    """libOSMesa hidden from ctypes (as on a machine without libosmesa6): the renderer's request fails."""
    proc = _run(
        prelude + "\n" + SCENE + "\nSegmentationRenderer(model, backend='osmesa')\n",
        {"MUJOCO_GL": mujoco_gl, "PYOPENGL_PLATFORM": None, **hiding_env(tmp_path / "shim", "OSMesa")},
    )
    if prelude and 'File "<string>", line 1, in <module>' in proc.stderr:
        pytest.skip(
            "import mujoco itself fails here (PyOpenGL 3.1); importing covlm_mj.sensors first says why"
        )
    last = _last_error(proc)
    assert last.startswith("covlm_mj.sensors.RenderBackendError: osmesa rendering: libOSMesa.so not found")
    assert "libosmesa6" in last and "MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa" in last


@pytest.mark.parametrize(
    "drop_variable", [False, True], ids=["as-mujoco-left-it", "PYOPENGL_PLATFORM-removed"]
)
def test_osmesa_after_egl_is_one_line(drop_variable):
    """PyOpenGL pinned to EGL: osmesa fails (on import, or on creating the context once mujoco's own
    variable check is bypassed) and the error says why."""
    drop = "import os; os.environ.pop('PYOPENGL_PLATFORM', None)" if drop_variable else ""
    proc = _run(
        SCENE + f"\nSegmentationRenderer(model, backend='egl').close()\n{drop}\n"
        "SegmentationRenderer(model, backend='osmesa')\n",
        {"MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": None},
    )
    last = _last_error(proc)
    assert last.startswith("covlm_mj.sensors.RenderBackendError: osmesa rendering")
    assert "libosmesa6" in last and "MUJOCO_GL=osmesa" in last
    if ctypes.util.find_library("OSMesa") is not None:
        assert "already loaded for 'egl'" in last


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is None, reason="libOSMesa absent (apt libosmesa6)")
def test_egl_after_osmesa_is_one_line():
    proc = _run(
        SCENE + "\nSegmentationRenderer(model).close()\nSegmentationRenderer(model, backend='egl')\n",
        {"MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"},
    )
    last = _last_error(proc)
    assert "egl rendering is impossible in this process" in last and "already loaded for 'osmesa'" in last


def test_explain_names_the_variable_and_the_package(monkeypatch):
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    line = explain("osmesa", OSError("boom\nsecond line"))
    assert "\n" not in line and "libosmesa6" in line and "MUJOCO_GL=osmesa" in line
    monkeypatch.undo()
    monkeypatch.setenv("PYOPENGL_PLATFORM", "x11")
    line = explain("egl", ImportError("Cannot use EGL rendering platform"))
    assert "PYOPENGL_PLATFORM is 'x11'" in line and "libegl1" in line
    with pytest.raises(RenderBackendError, match="unsupported"):
        context_class("vulkan")


@pytest.mark.skipif(os.environ.get("LP_NUM_THREADS") == "0", reason="single-threaded llvmpipe forks fine")
def test_fork_after_a_probe_context_raises():
    """A context made by the check alone (no renderer) still marks fork children, which then refuse."""
    proc = _run(
        SCENE
        + textwrap.dedent(
            """
        import multiprocessing as mp
        from covlm_mj.sensors import RenderBackendError
        from covlm_mj.sensors.gl_backend import probe
        probe()

        def child(queue):
            try:
                SegmentationRenderer(model)
                queue.put("rendered")
            except RenderBackendError as err:
                queue.put(f"error: {err}")

        ctx = mp.get_context("fork")
        queue = ctx.Queue()
        worker = ctx.Process(target=child, args=(queue,))
        worker.start()
        print(queue.get(timeout=60))
        worker.join(timeout=30)
        """
        ),
        {"MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": None},
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = proc.stdout.strip().splitlines()[-1]
    assert result.startswith("error: this process was forked") and "forkserver" in result
