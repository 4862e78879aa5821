"""The off-screen GL backend check: it makes a context and explains a failure, whatever PyOpenGL calls things.

PyOpenGL picks one platform per process, and its class names change between releases (3.1's ``EGLPlatform``
is 4.0's ``LinuxPlatform``, which serves EGL and GLX), so nothing here reads them: a backend works when
mujoco's context module imports and its context becomes current. A failure becomes one
:class:`RenderBackendError` line saying why (library missing, PyOpenGL loaded for the other backend) and what
to set and install.
"""

from __future__ import annotations

import contextlib
import ctypes.util
import importlib
import os
import sys
from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np

from covlm_mj.sensors import BACKENDS, GL_LIBRARIES, RenderBackendError, backend_hint, resolve_backend

#: pids of the processes that made a GL context here (a fork child inherits the list: see renderer.py).
CONTEXT_PIDS: list[int] = []
_PROBE_XML = """<mujoco><visual><global offwidth="{s}" offheight="{s}"/></visual>
<worldbody><light pos="0 0 3"/><geom type="box" size="1 1 1" rgba="1 0 0 1"/></worldbody></mujoco>"""


def library_missing(name: str) -> bool:
    """Whether the dynamic loader cannot find `name`'s GL library (libEGL, libOSMesa)."""
    return ctypes.util.find_library(GL_LIBRARIES[name][0]) is None


def loaded_for(name: str) -> str | None:
    """The other backend whose mujoco context module this process already imported (so PyOpenGL is
    pinned to it), or None; used only to word a failure, never to predict one."""
    return next((b for b in BACKENDS if b != name and f"mujoco.{b}" in sys.modules), None)


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return f"{type(err).__name__}: {text.splitlines()[0]}" if text else type(err).__name__


def explain(name: str, err: BaseException, what: str = "rendering is unavailable") -> str:
    """One line for a failed `name` import or context: the most likely cause first, then the fix."""
    if library_missing(name):
        return f"{name} rendering: lib{GL_LIBRARIES[name][0]}.so not found: {backend_hint(name)}"
    other = loaded_for(name)
    if other is not None:
        return (
            f"{name} rendering is impossible in this process: PyOpenGL was already loaded for {other!r} "
            f"(PyOpenGL picks one platform per process): {backend_hint(name)}"
        )
    platform = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if platform and platform != name:
        mismatch = f"PYOPENGL_PLATFORM is {platform!r} (must be unset or {name})"
        return f"{name} rendering: {mismatch}: {backend_hint(name)}"
    return f"{name} {what} ({_first_line(err)}): {backend_hint(name)}"


def context_class(backend: str | None = None) -> tuple[str, type]:
    """The backend name (`backend`, else ``MUJOCO_GL``, else egl) and mujoco's GLContext class for it."""
    name = resolve_backend(backend)
    try:
        return name, importlib.import_module(f"mujoco.{name}").GLContext
    except Exception as err:  # ImportError, OSError, AttributeError from PyOpenGL's loader
        message = explain(name, err)
    raise RenderBackendError(message)


@contextlib.contextmanager
def _quiet_half_built_contexts() -> Iterator[None]:
    """Drops the 'Exception ignored in GLContext.__del__' report of a context whose ``__init__`` failed
    (mujoco's ``free`` reads attributes that were never set), so the error stays one line."""
    hook = sys.unraisablehook

    def skip_del(unraisable: Any) -> None:
        if getattr(unraisable.object, "__qualname__", "") != "GLContext.__del__":
            hook(unraisable)

    sys.unraisablehook = skip_del
    try:
        yield
    finally:
        sys.unraisablehook = hook


def create_context(name: str, context_cls: type, width: int, height: int) -> Any:
    """A `context_cls` context of at least width x height, made current; RenderBackendError if it fails."""
    context = None
    with _quiet_half_built_contexts():
        try:
            context = context_cls(width, height)
            if os.getpid() not in CONTEXT_PIDS:
                CONTEXT_PIDS.append(os.getpid())
            context.make_current()
            return context
        except Exception as err:
            message = explain(name, err, "context creation failed")
            err.__traceback__ = None  # frees a half-built context here, inside the quiet hook
        if context is not None:
            with contextlib.suppress(Exception):
                context.free()
    raise RenderBackendError(message)


def gl_strings() -> dict[str, str]:
    """GL_RENDERER and GL_VERSION of the current context (e.g. llvmpipe), 'unknown' where unreadable."""
    try:
        from OpenGL import GL

        read = {k: GL.glGetString(getattr(GL, f"GL_{k.upper()}")) for k in ("renderer", "version")}
    except Exception as err:  # informational only
        return {"renderer": f"unknown ({type(err).__name__})", "version": "unknown"}
    return {k: v.decode(errors="replace") if v else "unknown" for k, v in read.items()}


def probe(backend: str | None = None, size: int = 16) -> dict[str, Any]:
    """Makes a `backend` context, draws a lit box with mujoco and reads it back: the whole render path,
    in this process. Returns backend, renderer, version and whether the box's pixels came back red."""
    name, context_cls = context_class(backend)
    context = create_context(name, context_cls, size, size)
    mjr = None
    try:
        model = mujoco.MjModel.from_xml_string(_PROBE_XML.format(s=size))
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, mjr)
        scene, camera = mujoco.MjvScene(model, maxgeom=16), mujoco.MjvCamera()
        camera.lookat[:], camera.distance, camera.elevation = (0, 0, 0), 4.0, -30.0
        mujoco.mjv_updateScene(
            model, data, mujoco.MjvOption(), None, camera, mujoco.mjtCatBit.mjCAT_ALL, scene
        )
        rect = mujoco.MjrRect(0, 0, size, size)
        mujoco.mjr_render(rect, scene, mjr)
        pixels = np.zeros((size, size, 3), np.uint8)
        mujoco.mjr_readPixels(pixels, None, rect, mjr)
        centre = pixels[size // 2, size // 2].astype(int)
        return {"backend": name, **gl_strings(), "drew": bool(centre[0] > 2 * max(centre[1], centre[2], 8))}
    except Exception as err:
        raise RenderBackendError(explain(name, err, "rendering failed")) from None
    finally:
        if mjr is not None:
            mjr.free()
        context.free()
