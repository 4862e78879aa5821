"""The privileged reasoner: the same three answers from exact simulator state (upper bound, label source).

`Query.privileged` (from `DrivingEnv.vlm_inputs(..., privileged=True)`) holds the ego pose and speed,
every NPC vehicle (position, heading, speed, size), every pedestrian (position, velocity), the
static obstacles near the ego, in world coordinates, and the next traffic light on the route (its state
and the distance from the ego's front to its stop line). They are turned into ego-frame detections with
velocities relative to the ego (a vehicle at its footprint point nearest to the ego) and judged by the
same rules as the `seg` backend.
"""

from __future__ import annotations

import math

import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.vlm.backends.base import Query, VLMBackend
from covlm_mj.vlm.backends.seg import MAX_RANGE_M, answer_with
from covlm_mj.vlm.dialogue import Dialogue
from covlm_mj.vlm.plan_details import answers
from covlm_mj.vlm.prompts import Prompts
from covlm_mj.vlm.reasoning import Detection, ReasonerConfig, assess


def _to_ego(xy: np.ndarray, ego: np.ndarray) -> np.ndarray:
    c, s = math.cos(ego[2]), math.sin(ego[2])
    rel = np.asarray(xy, float).reshape(-1, 2) - ego[:2]
    return np.stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]], axis=1)


def _vel_to_ego(v: np.ndarray, ego: np.ndarray) -> np.ndarray:
    c, s = math.cos(ego[2]), math.sin(ego[2])
    v = np.asarray(v, float).reshape(-1, 2)
    return np.stack([c * v[:, 0] + s * v[:, 1] - ego[3], -s * v[:, 0] + c * v[:, 1]], axis=1)


def _nearest_footprint_points(xy, yaw, length, width, ego) -> np.ndarray:
    """World points of each vehicle's rectangle nearest to the ego's position."""
    d = ego[:2] - xy
    c, s = np.cos(yaw), np.sin(yaw)
    lon = np.clip(d[:, 0] * c + d[:, 1] * s, -length / 2, length / 2)
    lat = np.clip(-d[:, 0] * s + d[:, 1] * c, -width / 2, width / 2)
    return xy + np.stack([lon * c - lat * s, lon * s + lat * c], axis=1)


def privileged_detections(state: dict, ego_speed: float | None = None) -> list[Detection]:
    """Ego-frame detections (with velocities relative to the ego) from exact world state; `ego_speed`
    (m/s) overrides the state's, so that both reasoners judge the same ego motion."""
    ego = np.asarray(state["ego"], float).copy()  # x, y, yaw, speed (m/s)
    if ego_speed is not None:
        ego[3] = ego_speed
    dets: list[Detection] = []
    veh = state.get("vehicles")
    if veh is not None and len(veh["xy"]):
        xy, yaw = np.asarray(veh["xy"], float), np.asarray(veh["yaw"], float)
        near = _nearest_footprint_points(xy, yaw, np.asarray(veh["length"]), np.asarray(veh["width"]), ego)
        vel = np.stack([np.cos(yaw), np.sin(yaw)], axis=1) * np.asarray(veh["speed"], float)[:, None]
        for p, v in zip(_to_ego(near, ego), _vel_to_ego(vel, ego), strict=True):
            dets.append(
                Detection(
                    SemanticClass.VEHICLE, float(p[0]), float(p[1]), float(v[0]), float(v[1]), tracked=True
                )
            )
    ped = state.get("pedestrians")
    if ped is not None and len(ped["xy"]):
        for p, v in zip(_to_ego(ped["xy"], ego), _vel_to_ego(ped["vel"], ego), strict=True):
            dets.append(
                Detection(
                    SemanticClass.PEDESTRIAN, float(p[0]), float(p[1]), float(v[0]), float(v[1]), tracked=True
                )
            )
    obs = state.get("obstacles")
    if obs is not None and len(obs):
        zero = np.zeros((len(obs), 2))
        for p, v in zip(_to_ego(obs, ego), _vel_to_ego(zero, ego), strict=True):
            dets.append(
                Detection(
                    SemanticClass.STATIC_OBSTACLE,
                    float(p[0]),
                    float(p[1]),
                    float(v[0]),
                    float(v[1]),
                    tracked=True,
                )
            )
    for c in state.get("critical", ()):  # scenario props outside the traffic pools (a parked car)
        if c["role"] == "parked":
            (p,), (v,) = _to_ego(c["xy"], ego), _vel_to_ego(np.zeros(2), ego)
            dets.append(
                Detection(
                    SemanticClass.VEHICLE, float(p[0]), float(p[1]), float(v[0]), float(v[1]), tracked=True
                )
            )
    light = state.get("light")
    if light is not None:  # at its stop line, straight ahead along the route
        kind = (SemanticClass.LIGHT_GREEN, SemanticClass.LIGHT_YELLOW, SemanticClass.LIGHT_RED)[
            light["state"]
        ]
        x = float(light["distance_m"]) + ReasonerConfig.front_m
        dets.append(Detection(kind, x, 0.0, -float(ego[3]), 0.0, tracked=True))
    return [d for d in dets if d.distance < MAX_RANGE_M]


class OracleBackend(VLMBackend):
    """Critical-object reasoning on exact positions and velocities; needs `Query.privileged`."""

    name = "oracle"

    def __init__(self, prompts: Prompts | None = None, cfg: ReasonerConfig | None = None):
        super().__init__(prompts)
        self.cfg = cfg or ReasonerConfig()

    def reason(self, query: Query) -> tuple[tuple[str, str, str], str | None]:
        """The three answers for one query, and the critical object's class name."""
        if query.privileged is None:
            raise ValueError("the oracle backend needs privileged simulator state in the query")
        dets = privileged_detections(query.privileged, query.context.speed_kmh / 3.6)
        assessment = assess(dets, query.context, self.cfg)
        critical = assessment.critical.kind.name.lower() if assessment.critical is not None else None
        return answers(assessment, query.context, self.cfg), critical

    def _query(self, queries: list[Query]) -> list[Dialogue]:
        return answer_with(self, queries)
