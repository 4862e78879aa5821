"""Scripted road users: NPC vehicles (IDM along lane paths, the junction rule) and pedestrians (sidewalks,
crosswalks, jaywalking), each a fixed pool of mocap bodies whose state lives in arrays.

Modules, lowest first: `config` (densities, IDM and pedestrian parameters), `idm` (the car-following
law), `lanetable` (the town's lanes as flat arrays), `state` (the vehicles' named arrays over packed
buffers), `kernels` (the numba plan and move of one step: leaders, junction rule, IDM, poses), `step`
(a step of the vehicles: the kernels plus the rare Python bookkeeping), `manager` (spawning, scenario
controls, mocap writes) and `pedestrians`. `covlm_mj.sim.road_users` binds both to a World.
"""

from covlm_mj.sim.traffic.config import DENSITIES, IDMParams, PedestrianParams, TrafficConfig
from covlm_mj.sim.traffic.manager import TrafficManager, VehicleStates, add_traffic_bodies
from covlm_mj.sim.traffic.pedestrians import PedestrianManager

__all__ = [
    "DENSITIES",
    "IDMParams",
    "PedestrianManager",
    "PedestrianParams",
    "TrafficConfig",
    "TrafficManager",
    "VehicleStates",
    "add_traffic_bodies",
]
