"""NPC vehicles and pedestrians bound to one :class:`~covlm_mj.sim.world.World`: what an env calls::

    world = World(town, cfg, extensions=[road_users_extension(traffic_cfg)])
    users = RoadUsers(world, traffic_cfg)
    world.reset(x, y, yaw); users.reset(rng, route)   # after world.reset (it resets the mocap poses)
    users.step(); world.step(throttle, steer)          # each control step: traffic first, then physics

Collision culling (`TrafficConfig.collision_radius`) switches `body_conaffinity` / `geom_conaffinity` of
pool bodies far from the ego to 0 in the compiled model at run time (MuJoCo's broad phase then skips them);
near the ego they have their compiled values (contype 0, conaffinity 2: they touch the ego chassis only).
"""

from __future__ import annotations

import mujoco
import numpy as np

from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.sim.traffic.manager import TrafficManager, add_traffic_bodies
from covlm_mj.sim.traffic.pedestrians import PedestrianManager
from covlm_mj.sim.world import SpecExtension, World
from covlm_mj.towns.routing import Route


def road_users_extension(
    cfg: TrafficConfig | None = None, pool: tuple[int, int] | None = None
) -> SpecExtension:
    """The World extension with body pools for `cfg` (or `pool` = (vehicles, pedestrians) slots)."""
    cfg = cfg or TrafficConfig()
    nv, npd = pool or cfg.counts
    p = cfg.pedestrian_params
    return add_traffic_bodies(nv, npd, cfg.vehicle_size, (p.radius, p.height))


class RoadUsers:
    """The vehicles (:class:`TrafficManager`) and pedestrians (:class:`PedestrianManager`) of a world."""

    def __init__(self, world: World, cfg: TrafficConfig | None = None):
        self.world, self.cfg = world, cfg or TrafficConfig()
        self.vehicles = TrafficManager(world.model, world.town.network, self.cfg)
        self.pedestrians = PedestrianManager(world.model, world.town, self.cfg)
        self.pedestrians.attach_lights(self.vehicles.lights)
        self._ego_xy = np.zeros(2)
        # collision culling: bodies (and their geoms) of both pools, and which are collidable now
        model = world.model
        managers = (self.vehicles, self.pedestrians)
        bodies = [np.flatnonzero(np.isin(model.body_mocapid, m.mocap_ids)) for m in managers]
        order = [np.argsort(model.body_mocapid[b]) for b in bodies]
        self._bodies = [b[o] for b, o in zip(bodies, order, strict=True)]  # in slot order
        self._geoms = [np.flatnonzero(np.isin(model.geom_bodyid, b)) for b in self._bodies]
        self._geom_slot = [
            np.searchsorted(b, model.geom_bodyid[g]) for b, g in zip(self._bodies, self._geoms, strict=True)
        ]
        self._affinity = [model.body_conaffinity[b].copy() for b in self._bodies]
        self._geom_affinity = [model.geom_conaffinity[g].copy() for g in self._geoms]
        self._near = [np.ones(len(b), bool) for b in self._bodies]

    def reset(self, rng: np.random.Generator, ego_route: Route | None = None) -> None:
        """Respawns everything (seeded by `rng`), writes the poses and recomputes the kinematics."""
        seeds = rng.integers(0, 2**63 - 1, size=2)
        self.vehicles.reset(np.random.default_rng(int(seeds[0])), ego_route)
        self.pedestrians.reset(np.random.default_rng(int(seeds[1])))
        self.write()
        if self.cfg.collision_radius is not None:
            x, y, _ = self.world.car.pose(self.world.data)
            self._ego_xy[:] = x, y
            self._cull_collisions()
        mujoco.mj_forward(self.world.model, self.world.data)

    def step(self) -> None:
        """Advances pedestrians then vehicles by one control step (reading the ego's pose) and writes the
        mocap poses; call it before ``World.step``."""
        world, veh, ped = self.world, self.vehicles, self.pedestrians
        x, y, yaw = world.car.pose(world.data)
        speed = world.car.speed(world.data)
        self._ego_xy[0], self._ego_xy[1] = x, y
        ped.step(world.dt, self._vehicle_xy)
        veh.step(world.dt, self._ego_xy, yaw, speed, ped.road_positions())
        self.write()
        if self.cfg.collision_radius is not None and veh.plan_phase == 0:  # with the traffic plan
            self._cull_collisions()

    def _cull_collisions(self) -> None:
        """Only bodies within `collision_radius` of the ego can collide until the next check (the others
        cannot reach it within `update_interval` steps); this saves MuJoCo's broad phase ~0.6 us per geom."""
        model, r2 = self.world.model, self.cfg.collision_radius**2
        for k, m in enumerate((self.vehicles, self.pedestrians)):
            d = m.xy - self._ego_xy
            d *= d
            near = d[:, 0] + d[:, 1] < r2
            near &= m.active
            if np.count_nonzero(near != self._near[k]):
                self._near[k] = near
                model.body_conaffinity[self._bodies[k]] = self._affinity[k] * near
                model.geom_conaffinity[self._geoms[k]] = self._geom_affinity[k] * near[self._geom_slot[k]]

    def _vehicle_xy(self) -> np.ndarray:
        """Positions of the active cars and the ego (pedestrians check them before crossing)."""
        v = self.vehicles
        return np.vstack([v.xy[v.active], self._ego_xy[None]])

    def write(self) -> None:
        """Copies vehicle and pedestrian poses into ``world.data.mocap_pos / mocap_quat``."""
        self.vehicles.write(self.world.data)
        self.pedestrians.write(self.world.data)
