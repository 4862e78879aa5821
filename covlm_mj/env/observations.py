"""Observation terms: each adds one key of the Dict observation, switched on by the env config.

The paper's state is s_t = [tau_t, delta_t, alpha_t, v_t, m_t]: route waypoints (`waypoints`), steering,
throttle and speed (`vehicle_measures`), plus keys that later stages add (maneuver prior for M-RL,
meta-action and plan embedding for COVLM-RL, segmentation images for RL).
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np
from gymnasium import spaces

from covlm_mj.semantics import BASE_CLASS_OF, BASE_CLASSES, NUM_CLASSES
from covlm_mj.sensors.cameras import CAMERA_NAMES, CameraRigConfig
from covlm_mj.towns.network import RoadOption

#: A DrivingEnv, typed loosely: driving_env imports this module, so it cannot import driving_env back.
DrivingEnv = Any

MAX_SPEED_KMH = 200.0
MANEUVER_HORIZON_M = 100.0


class ObservationTerm(Protocol):
    """One key of the observation: its space and how to read it off the env after a step or reset."""

    key: str

    def space(self) -> spaces.Box: ...

    def __call__(self, env: DrivingEnv) -> np.ndarray: ...


class Waypoints:
    """The next n route waypoints in the ego frame (x forward, y left), metres, (n, 2)."""

    key = "waypoints"

    def __init__(self, n: int = 15):
        self.n = n

    def space(self) -> spaces.Box:
        return spaces.Box(-100.0, 100.0, (self.n, 2), np.float32)

    def __call__(self, env: DrivingEnv) -> np.ndarray:
        x, y, yaw = env.ego_pose
        rel = env.tracker.waypoints_ahead(self.n) - (x, y)
        c, s = math.cos(yaw), math.sin(yaw)
        out = np.empty((self.n, 2), np.float32)
        out[:, 0] = c * rel[:, 0] + s * rel[:, 1]
        out[:, 1] = -s * rel[:, 0] + c * rel[:, 1]
        return np.clip(out, -100.0, 100.0, out=out)


class VehicleMeasures:
    """The paper's s_phys: applied steering and throttle commands ([-1, 1]) and speed (km/h)."""

    key = "vehicle_measures"

    def space(self) -> spaces.Box:
        low = np.array([-1.0, -1.0, -MAX_SPEED_KMH], np.float32)
        return spaces.Box(low, -low, (3,), np.float32)

    def __call__(self, env: DrivingEnv) -> np.ndarray:
        speed = min(max(env.speed_kmh, -MAX_SPEED_KMH), MAX_SPEED_KMH)
        return np.array([env.last_action[1], env.last_action[0], speed], np.float32)


class ManeuverPrior:
    """M-RL's map-topology prior: one-hot of the next junction maneuver and its distance / 100 m."""

    key = "maneuver_prior"

    def space(self) -> spaces.Box:
        return spaces.Box(0.0, 1.0, (len(RoadOption) + 1,), np.float32)

    def __call__(self, env: DrivingEnv) -> np.ndarray:
        option, distance = env.tracker.route.maneuver_ahead(env.tracker.index)
        out = np.zeros(len(RoadOption) + 1, np.float32)
        out[int(option)] = 1.0
        out[-1] = min(distance / MANEUVER_HORIZON_M, 1.0)
        return out


class SegCamera:
    """The RL baseline's image: class ids (uint8) of the front view (1, H, W) or of all six (6, H, W).
    With `classes` = BASE_CLASSES (the default) a traffic light's lamp shows as POLE, as in CARLA's
    semantic camera; NUM_CLASSES shows its state (LIGHT_RED, LIGHT_YELLOW, LIGHT_GREEN)."""

    key = "seg_camera"

    def __init__(self, camera: CameraRigConfig, mode: str = "front", classes: int = BASE_CLASSES):
        if classes not in (BASE_CLASSES, NUM_CLASSES):
            raise ValueError(f"classes must be {BASE_CLASSES} or {NUM_CLASSES}, got {classes}")
        self.camera, self.mode, self.classes = camera, mode, classes
        self.n = 1 if mode == "front" else len(CAMERA_NAMES)

    def space(self) -> spaces.Box:
        return spaces.Box(0, self.classes - 1, (self.n, self.camera.height, self.camera.width), np.uint8)

    def __call__(self, env: DrivingEnv) -> np.ndarray:
        ids = env.views(which=(1,)) if self.mode == "front" else env.views()
        if self.classes == BASE_CLASSES and env.lights is not None and env.lights.enabled:
            return BASE_CLASS_OF[ids]
        return ids


class SegGrid:
    """The RL baseline's image, coarse: per view and class, how many pixels of each `cell` x `cell` block
    show that class (uint8, (K * NUM_CLASSES, H / cell, W / cell)). Counts, not a subsampled image, so a
    pedestrian a few pixels wide still shows; about 20 % smaller than the ids, and no one-hot to build."""

    key = "seg_grid"

    def __init__(
        self, camera: CameraRigConfig, mode: str = "front", cell: int = 4, classes: int = BASE_CLASSES
    ):
        if camera.height % cell or camera.width % cell:
            raise ValueError(
                f"seg_cell {cell} must divide the camera's {camera.width} x {camera.height} pixels"
            )
        self.ids = SegCamera(camera, mode, classes)
        self.cell = cell
        self.rows, self.cols = camera.height // cell, camera.width // cell
        rows = np.arange(camera.height) // cell
        cols = np.arange(camera.width) // cell
        self._cell_index = (rows[:, None] * self.cols + cols[None, :]).astype(np.int64)
        self.shape = (self.ids.n * classes, self.rows, self.cols)

    def space(self) -> spaces.Box:
        return spaces.Box(0, self.cell * self.cell, self.shape, np.uint8)

    def __call__(self, env: DrivingEnv) -> np.ndarray:
        counts = class_counts(self.ids(env), self._cell_index, self.rows * self.cols, self.ids.classes)
        return counts.reshape(self.shape)


def class_counts(
    ids: np.ndarray, cell_index: np.ndarray, n_cells: int, classes: int = NUM_CLASSES
) -> np.ndarray:
    """(K, H, W) class ids (< `classes`) -> (K, classes, n_cells) pixel counts per class and cell, uint8."""
    views = ids.shape[0]
    plane = classes * n_cells
    index = ids.astype(np.int64) * n_cells + cell_index + (np.arange(views) * plane)[:, None, None]
    counts = np.bincount(index.ravel(), minlength=views * plane)
    return counts.astype(np.uint8).reshape(views, classes, n_cells)
