"""Sensors: the ego car's six-camera rig and a batched off-screen segmentation renderer.

The GL backend check below runs before ``mujoco`` is imported (when it is not yet), because ``import mujoco``
with ``MUJOCO_GL=osmesa`` and no libOSMesa dies deep inside PyOpenGL instead of saying what to install.
"""

from __future__ import annotations

import ctypes.util
import os
import sys

BACKENDS = ("egl", "osmesa")
GL_LIBRARIES = {"egl": ("EGL", "libegl1"), "osmesa": ("OSMesa", "libosmesa6")}
_ENV = {"egl": "MUJOCO_GL=egl", "osmesa": "MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa"}


class RenderBackendError(RuntimeError):
    """The requested off-screen GL backend cannot work in this process; the message says what to change."""


def backend_hint(backend: str) -> str:
    """What to set and install for `backend` (one line)."""
    lib, package = GL_LIBRARIES[backend]
    return f"run with {_ENV[backend]} and install the Debian package {package} (provides lib{lib}.so)"


def resolve_backend(backend: str | None = None) -> str:
    """The backend name: `backend`, else ``MUJOCO_GL``, else ``"egl"``; must be one of :data:`BACKENDS`."""
    name = (backend or os.environ.get("MUJOCO_GL") or "egl").strip().lower()
    if name not in BACKENDS:
        source = "backend argument" if backend else "MUJOCO_GL"
        raise RenderBackendError(
            f"unsupported off-screen GL backend {name!r} ({source}); use one of {BACKENDS}: "
            f"{backend_hint('egl')}"
        )
    return name


def check_gl_backend(backend: str | None = None) -> str:
    """Checks, without importing mujoco or PyOpenGL, that `backend`'s library exists and that
    ``PYOPENGL_PLATFORM`` does not ask for another platform; returns the backend name."""
    name = resolve_backend(backend)
    platform = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if platform and platform != name:
        raise RenderBackendError(
            f"{name} rendering: PYOPENGL_PLATFORM is {platform!r} (must be unset or {name}): "
            + backend_hint(name)
        )
    if ctypes.util.find_library(GL_LIBRARIES[name][0]) is None:
        raise RenderBackendError(
            f"{name} rendering: lib{GL_LIBRARIES[name][0]}.so not found: {backend_hint(name)}"
        )
    return name


if "mujoco" not in sys.modules and os.environ.get("MUJOCO_GL", "").strip().lower() == "osmesa":
    check_gl_backend("osmesa")

from covlm_mj.sensors.cameras import (  # noqa: E402
    CAMERA_NAMES,
    CAMERA_YAWS_DEG,
    CameraRig,
    CameraRigConfig,
    add_camera_rig,
    camera_pose,
    tile_panorama,
)
from covlm_mj.sensors.renderer import SegmentationRenderer  # noqa: E402

__all__ = [
    "BACKENDS",
    "CAMERA_NAMES",
    "CAMERA_YAWS_DEG",
    "CameraRig",
    "CameraRigConfig",
    "RenderBackendError",
    "SegmentationRenderer",
    "add_camera_rig",
    "backend_hint",
    "camera_pose",
    "check_gl_backend",
    "resolve_backend",
    "tile_panorama",
]
