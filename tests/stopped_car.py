"""A test world with one road user: a car stopped on the ego's lane at a known bumper gap."""

from __future__ import annotations

from typing import Any

import numpy as np

from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.sim.traffic.config import TrafficConfig


def stopped_car_ahead(gap: float, **env_options: Any) -> tuple[DrivingEnv, dict]:
    """An env (Town02, seed 3) whose only road user is a car stopped `gap` m (bumper to bumper) ahead on
    the ego's lane, and the first observation; `env_options` override the env's config."""
    env = DrivingEnv(town="town02", traffic=TrafficConfig(n_vehicles=1, n_pedestrians=0), **env_options)
    obs, _ = env.reset(seed=3)
    tm = env.road_users.vehicles
    for i in np.flatnonzero(tm.active):
        tm.remove(int(i))
    route = env.tracker.route
    lane = int(route.lanes[0])
    s0 = env.town.network.lanes[lane].centerline.project(route.waypoints[0]).s
    tm.set_stopped(tm.spawn_at(lane, s0 + 4.5 + gap))
    env.road_users.write()
    return env, obs
