"""What makes an eval route hard, per route and per route set: length, junctions crossed, turns,
roundabout entries, lane changes, and metres driven past a construction zone.

A junction counts when the route drives one of its connector or ring lanes (bends and dead ends are no
junctions); a turn is a LEFT or RIGHT maneuver at one; a roundabout entry is a drive onto a roundabout's
lanes (`towns.routing.roundabout_lanes`: a roundabout junction's, or an imported town's ring of roads).
Lane changes: the lane graph has no lane-change edges (routes keep their lane between
junctions), so this is always 0 today; the column is kept so that towns with lane-change edges report it.
Construction: route metres on a lane that a construction zone narrows or whose neighbour it narrows.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass

import numpy as np

from covlm_mj.evaluation.routes import READABLE_VERSIONS, EvalRouteSet, load_eval_routes, routes_path
from covlm_mj.towns.network import RoadOption
from covlm_mj.towns.registry import Town, load_town
from covlm_mj.towns.routing import Route, junctions_crossed, narrowed_lanes, roundabout_lanes

FEATURES = ("length_m", "junctions", "turns", "roundabout_entries", "lane_changes", "construction_m")


@dataclass(frozen=True)
class RouteFeatures:
    """The difficulty features of one route."""

    length_m: float
    junctions: int
    turns: int
    roundabout_entries: int
    lane_changes: int
    construction_m: float

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def route_features(town: Town, route: Route) -> RouteFeatures:
    """The features of `route` in `town` (see the module docstring for the definitions)."""
    net = town.network
    crossed = junctions_crossed(net, route)
    turns = sum(option in (RoadOption.LEFT, RoadOption.RIGHT) for _, option in crossed)
    ring = roundabout_lanes(net)
    inside = [k in ring for k in route.lane_path]
    roundabouts = sum(now and not before for before, now in zip([False, *inside], inside, strict=False))
    works = _construction_lanes(town)
    step = np.diff(route.s, prepend=route.s[0])
    construction = float(step[np.isin(route.lanes, list(works))].sum()) if works else 0.0
    length = round(route.length, 1)
    return RouteFeatures(length, len(crossed), turns, roundabouts, 0, round(construction, 1))


def _construction_lanes(town: Town) -> set[int]:
    """Narrowed lanes and the lanes beside them (driving past the cones)."""
    net = town.network
    out = set(narrowed_lanes(net))
    for road in net.roads.values():
        for group in (road.forward, road.backward):
            if any(lane in out for lane in group):
                out.update(group)
    return out


def route_set_features(town: Town, routes: EvalRouteSet) -> list[RouteFeatures]:
    """The features of every route of a set, in order."""
    return [route_features(town, r.route) for r in routes.routes]


def feature_summary(features: list[RouteFeatures]) -> dict[str, float]:
    """Mean of each feature over the routes, plus the share of routes with any construction or roundabout."""
    rows = [f.to_dict() for f in features]
    out = {name: float(np.mean([r[name] for r in rows])) for name in FEATURES}
    out["with_roundabout"] = float(np.mean([r["roundabout_entries"] > 0 for r in rows]))
    out["with_construction"] = float(np.mean([r["construction_m"] > 0 for r in rows]))
    out["routes"] = len(rows)
    return out


def at_least_as_hard(hard: dict[str, float], easy: dict[str, float]) -> list[str]:
    """The features (means) on which `hard` is below `easy`: empty when it is at least as hard on all."""
    return [name for name in FEATURES if hard[name] < easy[name] - 1e-9]


def features_markdown(towns: list[str], versions: tuple[int, ...] = READABLE_VERSIONS) -> str:
    """A markdown table of each town's shipped eval routes per version: feature means over the routes
    (a version a town has no file for is left out: the imported towns have v2 routes only)."""
    header = ["town", "version", "routes", *FEATURES, "with_roundabout", "with_construction"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for version in versions:
        for name in towns:
            town = load_town(name)
            path = routes_path(town.name, version)
            if not path.is_file():
                continue
            summary = feature_summary(route_set_features(town, load_eval_routes(town, path)))
            cells = [town.name, f"v{version}", str(summary["routes"])]
            cells += [f"{summary[k]:.2f}" for k in (*FEATURES, "with_roundabout", "with_construction")]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """`python -m covlm_mj.evaluation.route_features town02 town03`: the feature table of the shipped sets."""
    p = argparse.ArgumentParser(description=main.__doc__)
    p.add_argument("towns", nargs="+")
    args = p.parse_args(argv)
    print(features_markdown(args.towns), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
