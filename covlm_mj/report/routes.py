"""The routes and traffic behind each evaluated condition, beside its results: what makes a town hard
(route length, junctions, turns, roundabouts, construction: `evaluation.route_features`) and how crowded
it is (vehicles and pedestrians per km of road lane: a town with the same counts on a larger network
meets fewer of them per km driven)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from covlm_mj.evaluation.route_features import feature_summary, route_features
from covlm_mj.evaluation.routes import EvalRoutesError, load_eval_routes
from covlm_mj.report.collect import Evaluation
from covlm_mj.sim.traffic.config import TrafficConfig, lane_km
from covlm_mj.towns.registry import load_town

CAPTION = "Routes and traffic behind each condition (route features: means over the routes driven)"
HEADER = [
    "condition", "routes", "length (m)", "junctions", "turns", "roundabout entries", "construction (m)",
    "road lane-km", "vehicles", "pedestrians", "vehicles per lane-km",
]  # fmt: skip


def _routes_file(source: str) -> Path | None:
    """The file of a metrics.json `routes` entry (`PATH (v2, selection ...)`), or None (generated)."""
    path = Path(source.split(" (", 1)[0])
    return path if path.is_file() else None


def condition_row(evaluation: Evaluation) -> list[str] | None:
    """One condition's row from one of its evaluations; None when its town or routes file is not here
    (a pooled row, a town file from elsewhere)."""
    m, rows = evaluation.metrics, evaluation.rows
    path = _routes_file(str(m.get("routes") or ""))
    if path is None or not rows:
        return None
    try:
        town = load_town(m["town"])
        routes = load_eval_routes(town, path).routes
        densities = {str(r.get("density") or "regular") for r in rows}
        vehicles, pedestrians = TrafficConfig(density=densities.pop()).counts_in(town.network)
    except (EvalRoutesError, OSError, ValueError, KeyError):
        return None
    if densities:  # mixed densities: no single count to show
        return None
    driven = sorted({int(r["route"]) for r in rows if int(r["route"]) < len(routes)})
    if not driven:
        return None
    s = feature_summary([route_features(town, routes[i].route) for i in driven])
    km = lane_km(town.network)
    return [
        evaluation.condition, str(len(driven)), f"{s['length_m']:.0f}", f"{s['junctions']:.1f}",
        f"{s['turns']:.1f}", f"{s['roundabout_entries']:.2f}", f"{s['construction_m']:.0f}", f"{km:.2f}",
        str(vehicles), str(pedestrians), f"{vehicles / km:.1f}" if km else "",
    ]  # fmt: skip


def route_rows(evaluations: Sequence[Evaluation]) -> tuple[list[str], list[list[str]]]:
    """The table: one row per condition (town, scenario, traffic), from its first evaluation with rows."""
    rows: dict[str, list[str]] = {}
    for evaluation in evaluations:
        if evaluation.condition not in rows and (row := condition_row(evaluation)) is not None:
            rows[evaluation.condition] = row
    return HEADER, [rows[k] for k in sorted(rows)]
