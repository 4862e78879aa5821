"""The six-camera rig on the ego car: its configuration, the MjSpec extension that mounts it, and a pinhole
model of each view (pixel <-> ego-frame ground point) that needs no simulator.

Conventions: ego frame x forward, y left, z up (origin on the ground at the footprint centre). A view's
pixel ``(u, v)`` is (column, row) with row 0 at the top; integer values are pixel centres, so pixel
``(i, j)`` covers ``[i - 0.5, i + 0.5] x [j - 0.5, j + 0.5]``. MuJoCo cameras look along their -z axis with
+y up and +x to the right of the image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from covlm_mj.sim.world import SpecExtension

#: The views, in the rig (and panorama) order: top row left to right, then bottom row left to right.
CAMERA_NAMES = ("front_left", "front", "front_right", "rear_left", "rear", "rear_right")
#: Yaw of each view in degrees, left (counter-clockwise seen from above) positive.
CAMERA_YAWS_DEG = (60.0, 0.0, -60.0, 120.0, 180.0, -120.0)
#: Panorama grid: 3 views wide, 2 high; view k sits in row k // 3, column k % 3.
GRID_COLS, GRID_ROWS = 3, 2


@dataclass(frozen=True)
class CameraRigConfig:
    """Image size, field of view and mount geometry shared by the six views (metres, degrees).

    Camera ``k`` sits at ``(forward_offset + radius cos(yaw_k), radius sin(yaw_k), height)`` in the ego
    frame: on a circle around a mount point above the cabin, so that no view looks across the car roof.
    """

    width: int = 128
    height: int = 64
    hfov_deg: float = 90.0  # horizontal; neighbours 60 deg apart overlap by 30 deg
    mount_height: float = 1.6
    forward_offset: float = -0.2  # the cabin centre of the default CarConfig
    radius: float = 1.2  # reaches the front and rear edges of the default cabin roof
    pitch_deg: float = 8.0  # positive = looking down
    zfar: float | None = 100.0  # far clip plane (m): sky beyond; None keeps the model's (1500 m in towns)
    prefix: str = "cam_"  # camera names in the model: prefix + CAMERA_NAMES[k]

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise ValueError(f"view size must be positive, got {self.width} x {self.height}")
        if not 0.0 < self.hfov_deg < 180.0:
            raise ValueError(f"hfov_deg must be in (0, 180), got {self.hfov_deg}")
        if not -90.0 < self.pitch_deg < 90.0:
            raise ValueError(f"pitch_deg must be in (-90, 90), got {self.pitch_deg}")
        if self.zfar is not None and self.zfar <= 0.0:
            raise ValueError(f"zfar must be > 0 or None, got {self.zfar}")

    @property
    def fovy_deg(self) -> float:
        """MuJoCo's vertical field of view, from the horizontal one and the aspect ratio."""
        half = math.tan(math.radians(self.hfov_deg) / 2.0) * self.height / self.width
        return math.degrees(2.0 * math.atan(half))

    @property
    def focal_px(self) -> float:
        """Focal length in pixels (square pixels: the same horizontally and vertically)."""
        return 0.5 * self.width / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def camera_names(self) -> tuple[str, ...]:
        """The model's camera names, in rig order."""
        return tuple(self.prefix + n for n in CAMERA_NAMES)


def camera_pose(cfg: CameraRigConfig, view: int) -> tuple[np.ndarray, np.ndarray]:
    """Position (3,) and rotation matrix (3, 3) of view `view` in the ego frame.

    The matrix's columns are the camera's x (image right), y (image up) and z (backwards) axes.
    """
    yaw = math.radians(CAMERA_YAWS_DEG[view])
    pitch = math.radians(cfg.pitch_deg)
    pos = np.array(
        [cfg.forward_offset + cfg.radius * math.cos(yaw), cfg.radius * math.sin(yaw), cfg.mount_height]
    )
    forward = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), -math.sin(pitch)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    up = np.cross(right, forward)
    return pos, np.column_stack([right, up, -forward])


def add_camera_rig(cfg: CameraRigConfig = CameraRigConfig(), body: str = "ego") -> SpecExtension:
    """A World extension that mounts the six cameras of `cfg` on `body` (which must exist by then)."""

    def extend(spec: mujoco.MjSpec) -> None:
        parent = spec.body(body)
        if parent is None:
            raise KeyError(f"body {body!r} not in the spec: add the car before the camera rig")
        for k, name in enumerate(cfg.camera_names):
            pos, rot = camera_pose(cfg, k)
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, rot.reshape(-1))
            cam = parent.add_camera(name=name, pos=pos.tolist(), quat=quat.tolist(), fovy=cfg.fovy_deg)
            cam.resolution = [cfg.width, cfg.height]

    return extend


class CameraRig:
    """Pinhole model of the rig's views, from the config alone: pixel rays, ground points and projections.

    All methods accept scalars or broadcastable numpy arrays for the coordinates.
    """

    def __init__(self, cfg: CameraRigConfig = CameraRigConfig()):
        self.cfg = cfg
        poses = [camera_pose(cfg, k) for k in range(len(CAMERA_NAMES))]
        self.positions = np.stack([p for p, _ in poses])  # (6, 3)
        self.rotations = np.stack([r for _, r in poses])  # (6, 3, 3) camera -> ego
        self.focal = cfg.focal_px
        self.cx, self.cy = 0.5 * cfg.width, 0.5 * cfg.height

    def pixel_ray(self, view: int, u, v) -> np.ndarray:
        """Unit ray directions (..., 3) in the ego frame through pixel coordinates (u, v) of `view`."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        cam = np.stack([(u + 0.5 - self.cx) / self.focal, (self.cy - v - 0.5) / self.focal, -np.ones_like(u)])
        ray = np.einsum("ij,j...->...i", self.rotations[view], cam)
        return ray / np.linalg.norm(ray, axis=-1, keepdims=True)

    def pixel_to_ground(self, view: int, u, v, ground_z: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Ego-frame (x, y) where the ray through pixel (u, v) meets the plane z = ground_z; NaN above the
        horizon (rays that never reach the ground)."""
        ray = self.pixel_ray(view, u, v)
        pos = self.positions[view]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ground_z - pos[2]) / ray[..., 2]
        t = np.where(t > 0.0, t, np.nan)
        return pos[0] + t * ray[..., 0], pos[1] + t * ray[..., 1]

    def ego_to_pixel(self, view: int, x, y, z=0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel coordinates (u, v) of ego-frame points in `view` and whether each lies in front of the
        camera and inside the image."""
        p = np.stack(np.broadcast_arrays(*(np.asarray(a, float) for a in (x, y, z))), axis=-1)
        cam = (p - self.positions[view]) @ self.rotations[view]  # (..., 3) in camera axes
        depth = -cam[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.cx + self.focal * cam[..., 0] / depth - 0.5
            v = self.cy - self.focal * cam[..., 1] / depth - 0.5
        w, h = self.cfg.width, self.cfg.height
        visible = (depth > 0.0) & (u >= -0.5) & (u < w - 0.5) & (v >= -0.5) & (v < h - 0.5)
        return u, v, visible

    def horizon_row(self) -> float:
        """Row (v) of the horizon in every view (all views share the pitch)."""
        return self.cy - 0.5 - self.focal * math.tan(math.radians(self.cfg.pitch_deg))


def tile_panorama(views: np.ndarray) -> np.ndarray:
    """Lays six views (6, H, W, ...) out as the rig's 3 x 2 panorama (2H, 3W, ...): front row on top."""
    if views.shape[0] != GRID_COLS * GRID_ROWS:
        raise ValueError(f"expected {GRID_COLS * GRID_ROWS} views, got {views.shape[0]}")
    _, h, w, *rest = views.shape
    grid = views.reshape(GRID_ROWS, GRID_COLS, h, w, *rest).swapaxes(1, 2)
    return grid.reshape(GRID_ROWS * h, GRID_COLS * w, *rest)
