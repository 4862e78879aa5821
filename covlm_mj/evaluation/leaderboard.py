"""CARLA leaderboard metrics of episode rows: infractions, infraction penalty (IS), driving score (DS).

As carla-simulator/leaderboard `leaderboard/utils/statistics_manager.py` scores a route (leaderboard 1.0
and 2.0 use the same coefficients; 2.0 lists them in PENALTY_VALUE_DICT):

- driving score DS = route completion RC x infraction penalty IS, per route, then averaged over routes
  (`score_composed = score_route * score_penalty`; the leaderboard's percentages are fractions here);
- IS = product over the route's infractions of their coefficients: collision with a pedestrian 0.50, with
  a vehicle 0.60, with anything else (static objects, the layout) 0.65, red light 0.70, stop sign 0.80;
- off-road driving (OUTSIDE_ROUTE_LANES_INFRACTION, PENALTY_PERC_DICT [0, 'increases']): IS x (1 - the
  share of the completed route driven outside the driving lanes), so that share does not count towards
  the route's completion;
- route deviation, agent blocked and route timeout end the route (no coefficient: RC stops there);
- infractions per km: each type's count over all routes / km driven, km driven = sum of route length x
  RC (floored at 0.001 km); off-road is reported as km driven off-road, as leaderboard 2.0 does.

How this testbed's episode rows map onto it: our env ends an episode at its first collision (at most one per
episode) and names the class hit (`collision_with`: "pedestrian", "vehicle", else a static or layout
class such as "static_obstacle", "pole", "building", "vegetation", "terrain"; unknown counts as layout, as
CARLA counts every collision that is not with a walker or vehicle). Endings "off_route" and "heading" are
route deviations, "stuck" is agent blocked, "timeout" is route timeout, "red_light" one red light (at
least). `red_lights` and `offroad_m` default to 0 for rows written before the env counted them. A success
has RC 1, as the leaderboard gives a route whose end is reached 100%. There are no stop signs in our towns.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from covlm_mj.evaluation.stats import bootstrap_ci

__all__ = [
    "INFRACTIONS",
    "LEADERBOARD",
    "LEADERBOARD_COLUMNS",
    "Penalties",
    "collision_kind",
    "driving_score",
    "episode_scores",
    "infraction_penalty",
    "infractions",
    "leaderboard_metrics",
    "route_completion",
]


@dataclass(frozen=True)
class Penalties:
    """The leaderboard's infraction coefficients (statistics_manager.py, leaderboard 1.0 and 2.0)."""

    collision_pedestrian: float = 0.50
    collision_vehicle: float = 0.60
    collision_layout: float = 0.65  # static objects and the road layout
    red_light: float = 0.70
    stop_sign: float = 0.80


LEADERBOARD = Penalties()
#: the leaderboard's infraction types (its result-file keys), in its table order
INFRACTIONS = (
    "collisions_pedestrian",
    "collisions_vehicle",
    "collisions_layout",
    "red_light",
    "stop_infraction",
    "route_dev",
    "vehicle_blocked",
    "route_timeout",
)
#: the per-evaluation scores: (table header, key of metrics["leaderboard"])
LEADERBOARD_COLUMNS = (("DS", "DS"), ("RC-LB", "RC"), ("IS", "IS"))
ROUTE_DEVIATIONS = ("off_route", "heading")
MIN_KM = 0.001  # the leaderboard's floor on km driven


def _number(value: Any, default: float = 0.0) -> float:
    """A row value as a float: missing or empty cells (old result folders) give `default`."""
    if value is None or value == "":
        return default
    if isinstance(value, str) and value.strip().lower() in ("true", "false"):
        return 1.0 if value.strip().lower() == "true" else 0.0
    return float(value)


def _flag(value: Any) -> bool:
    """A row's boolean (True, "True", 1) as a bool."""
    return bool(_number(value))


def collision_kind(name: Any) -> str:
    """The leaderboard's collision type of a class the ego hit: pedestrian, vehicle, else layout."""
    label = str(name or "").strip().lower()
    if label in ("pedestrian", "walker"):
        return "collisions_pedestrian"
    if label == "vehicle":
        return "collisions_vehicle"
    return "collisions_layout"


def infractions(row: Mapping[str, Any]) -> dict[str, int]:
    """Count per leaderboard infraction type (INFRACTIONS) of one episode row."""
    reason = str(row.get("termination_reason") or "")
    out = dict.fromkeys(INFRACTIONS, 0)
    if reason == "collision" or _flag(row.get("collided")):
        out[collision_kind(row.get("collision_with"))] = 1
    out["red_light"] = int(_number(row.get("red_lights")))
    if reason == "red_light":
        out["red_light"] = max(out["red_light"], 1)
    out["route_dev"] = int(reason in ROUTE_DEVIATIONS)
    out["vehicle_blocked"] = int(reason == "stuck")
    out["route_timeout"] = int(reason == "timeout")
    return out


def route_completion(row: Mapping[str, Any]) -> float:
    """The leaderboard's route completion (0-1): 1 for a success, else the row's route_completion."""
    if _flag(row.get("success")):
        return 1.0
    return min(max(_number(row.get("route_completion")), 0.0), 1.0)


def offroad_share(row: Mapping[str, Any]) -> float:
    """The share (0-1) of the completed route driven off-road: offroad_m / (route length x RC)."""
    offroad = _number(row.get("offroad_m"))
    if offroad <= 0.0:
        return 0.0
    completed = route_completion(row) * _number(row.get("route_length_m"))
    return 1.0 if completed <= 0.0 else min(offroad / completed, 1.0)


def infraction_penalty(row: Mapping[str, Any], penalties: Penalties = LEADERBOARD) -> float:
    """IS of one episode row: the product of its infractions' coefficients and (1 - off-road share)."""
    n = infractions(row)
    factor = (
        penalties.collision_pedestrian ** n["collisions_pedestrian"]
        * penalties.collision_vehicle ** n["collisions_vehicle"]
        * penalties.collision_layout ** n["collisions_layout"]
        * penalties.red_light ** n["red_light"]
        * penalties.stop_sign ** n["stop_infraction"]
    )
    return factor * (1.0 - offroad_share(row))


def driving_score(row: Mapping[str, Any], penalties: Penalties = LEADERBOARD) -> float:
    """DS of one episode row: the leaderboard's route completion x infraction penalty."""
    return max(route_completion(row) * infraction_penalty(row, penalties), 0.0)


def episode_scores(row: Mapping[str, Any], penalties: Penalties = LEADERBOARD) -> dict[str, float]:
    """The per-episode columns of episodes.csv: infraction_penalty and driving_score."""
    return {
        "infraction_penalty": infraction_penalty(row, penalties),
        "driving_score": driving_score(row, penalties),
    }


def leaderboard_metrics(
    rows: Sequence[Mapping[str, Any]], penalties: Penalties = LEADERBOARD
) -> dict[str, Any]:
    """Mean DS, RC and IS (with 95% bootstrap CIs over episodes), infraction counts, infractions per km
    driven, km driven and km driven off-road, of episode rows (old result folders' rows too)."""
    if not rows:
        raise ValueError("leaderboard metrics need at least one episode")
    per_episode = {
        "DS": [driving_score(r, penalties) for r in rows],
        "RC": [route_completion(r) for r in rows],
        "IS": [infraction_penalty(r, penalties) for r in rows],
    }
    counts = dict.fromkeys(INFRACTIONS, 0)
    for r in rows:
        for key, n in infractions(r).items():
            counts[key] += n
    km = max(math.fsum(route_completion(r) * _number(r.get("route_length_m")) for r in rows) / 1000.0, MIN_KM)
    out: dict[str, Any] = {name: math.fsum(v) / len(v) for name, v in per_episode.items()}
    out["ci"] = {name: list(bootstrap_ci(v)[1:]) for name, v in per_episode.items()}
    out["infractions"] = counts
    out["per_km"] = {key: n / km for key, n in counts.items()}
    out["km_driven"] = km
    out["offroad_km"] = math.fsum(_number(r.get("offroad_m")) for r in rows) / 1000.0
    return out
