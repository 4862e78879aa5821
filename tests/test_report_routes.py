"""The report's routes-and-traffic table: each condition's route features over the routes it drove, and
its traffic per km of road lane (what tells a larger town with the same counts from a crowded one)."""

from __future__ import annotations

import pytest

from covlm_mj.evaluation.route_features import route_features
from covlm_mj.evaluation.routes import load_eval_routes, routes_path
from covlm_mj.report.collect import Evaluation
from covlm_mj.report.routes import HEADER, route_rows
from covlm_mj.sim.traffic.config import REFERENCE_LANE_KM
from covlm_mj.towns.registry import load_town


def evaluation(town: str, routes: list[int], density: str = "regular", source: str | None = None):
    source = source if source is not None else f"{routes_path(town)} (v2)"
    rows = [{"route": k, "density": density, "scenario": ""} for k in routes]
    return Evaluation({"town": town, "routes": source, "method": "covlm", "run": "r"}, rows, "COVLM-RL")


def test_features_are_the_driven_routes_means_and_traffic_is_per_lane_km():
    evals = [
        evaluation("carla_town02", [0, 1, 1]),
        evaluation("carla_town03", [0, 2]),
        evaluation("carla_town03", [0, 1, 2, 3]),  # the same condition again: its first evaluation counts
        evaluation("carla_town03", [0, 2], density="matched"),
    ]
    header, rows = route_rows(evals)
    assert header == HEADER
    by = {r[0]: dict(zip(HEADER, r, strict=True)) for r in rows}
    assert set(by) == {"carla_town02", "carla_town03", "carla_town03 · matched"}
    town03 = load_town("carla_town03")
    routes = load_eval_routes(town03).routes
    feats = [route_features(town03, routes[i].route) for i in (0, 2)]
    assert by["carla_town03"]["routes"] == "2"
    junctions, length = (sum(getattr(f, k) for f in feats) / 2 for k in ("junctions", "length_m"))
    assert float(by["carla_town03"]["junctions"]) == pytest.approx(junctions, abs=0.05)
    assert float(by["carla_town03"]["length (m)"]) == pytest.approx(length, abs=0.5)
    assert by["carla_town02"]["routes"] == "2"
    assert float(by["carla_town02"]["road lane-km"]) == pytest.approx(REFERENCE_LANE_KM, abs=0.005)
    assert by["carla_town03"]["vehicles"] == "20" and by["carla_town03 · matched"]["vehicles"] == "87"
    # matched traffic: the seen town's crowding, 20 / 2.112 = 9.5 vehicles per lane-km, on both towns
    assert by["carla_town02"]["vehicles per lane-km"] == by["carla_town03 · matched"]["vehicles per lane-km"]
    assert float(by["carla_town03"]["vehicles per lane-km"]) < 3.0


def test_conditions_without_a_routes_file_or_a_town_here_are_left_out(tmp_path):
    evals = [
        evaluation("carla_town02", [0], source="generated"),
        evaluation("carla_town02", [0], source=f"{tmp_path / 'gone.yaml'} (v2)"),
        evaluation("heldout (pooled, unseen town apart)", [0], source=f"{routes_path('carla_town02')} (v2)"),
    ]
    assert route_rows(evals)[1] == []
