"""What a DrivingEnv holds per town, and a small LRU of them, so that an env whose town changes between
episodes (`town="procedural:<style>[:<N>]"`) rebuilds everything that depends on the town consistently
and returns to an already-built town cheaply.

Per town: the town, the compiled World (scene, ego car, camera rig, road-user and scenario slots), the road
users, the static-obstacle arrays read from the model and the GL renderers made for that model. The
tracker, reward and recorder are per episode and are rebuilt by reset() anyway.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.road_users import RoadUsers
from covlm_mj.sim.world import World
from covlm_mj.towns.registry import Town

WORLD_CACHE_SIZE = 8  # compiled worlds kept per env (a town02-sized world is ~10-20 MB)


@dataclass
class TownWorld:
    """One town's world with everything built from its model."""

    town: Town
    world: World
    road_users: RoadUsers | None
    static_obstacles: np.ndarray  # (N, 2) world xy of cones and barriers
    static_obstacle_heading: np.ndarray  # (N,)
    static_obstacle_half_size: np.ndarray  # (N, 2) half length, half width (m)
    renderers: dict[tuple[int, int], Any] = field(default_factory=dict)
    lamp_geoms: np.ndarray = field(default_factory=lambda: np.zeros(0, np.intp))  # traffic lights' lamps

    def close(self) -> None:
        """Free the GL renderers made for this world."""
        for renderer in self.renderers.values():
            renderer.close()
        self.renderers.clear()


def static_obstacles(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xy, heading, half size) of the model's static obstacles (collidable world-body cones, barriers)."""
    obstacle = model.geom_user[:, 0] == SemanticClass.STATIC_OBSTACLE
    collider = (model.geom_bodyid == 0) & (model.geom_group == 3)  # world-body geoms: pos is world
    ids = np.flatnonzero(obstacle & collider)
    quat = model.geom_quat[ids]
    heading = 2.0 * np.arctan2(quat[:, 3], quat[:, 0])  # z rotations only
    box = model.geom_type[ids] == mujoco.mjtGeom.mjGEOM_BOX
    size = model.geom_size[ids, :2].copy()
    size[~box, 1] = size[~box, 0]  # a cylinder (cone): its radius both ways
    return model.geom_pos[ids, :2].copy(), heading, size


class TownWorldCache:
    """The last `maxsize` towns' worlds, least recently used evicted first (its renderers closed).

    `share_renderers(pool)` makes the worlds of one town in several caches (the worlds of a batch) draw
    with one set of renderers: a renderer reads only the model's visual data, which every compiled copy
    of a town has alike (collision culling writes contact masks only), so one GL context serves them all
    instead of one per world (~110 MB each for the six views)."""

    def __init__(self, build: Callable[[Town], TownWorld], maxsize: int = WORLD_CACHE_SIZE):
        self._build, self.maxsize = build, maxsize
        self._items: OrderedDict[str, TownWorld] = OrderedDict()
        self._renderer_pool: dict[str, dict] | None = None
        self.builds = 0  # how many worlds were compiled (tests and benchmarks read it)

    def share_renderers(self, pool: dict[str, dict]) -> None:
        """Draw every town of this cache, now and later, with the renderers kept in `pool` per town."""
        self._renderer_pool = pool
        for key, item in self._items.items():
            item.renderers = pool.setdefault(key, item.renderers)

    def get(self, town: Town) -> TownWorld:
        """The town's world, built on first use."""
        key = f"{town.name}@{town.path}"
        if key in self._items:
            self._items.move_to_end(key)
            return self._items[key]
        item = self._build(town)
        self.builds += 1
        if self._renderer_pool is not None:
            item.renderers = self._renderer_pool.setdefault(key, item.renderers)
        self._items[key] = item
        while len(self._items) > self.maxsize:
            _, old = self._items.popitem(last=False)
            old.close()
        return item

    def close(self) -> None:
        """Free every cached world's renderers (the worlds stay)."""
        for item in self._items.values():
            item.close()
