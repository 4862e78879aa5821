"""CARLA leaderboard metrics (DS, IS, infractions per km) and leaderboard route files in `covlm eval`."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.env.drivers.registry import make_driver
from covlm_mj.env.drivers.rollout import rollout, run_episodes
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.evaluation.episodes import drive_episodes
from covlm_mj.evaluation.leaderboard import (
    LEADERBOARD,
    Penalties,
    driving_score,
    infraction_penalty,
    infractions,
    leaderboard_metrics,
)
from covlm_mj.evaluation.leaderboard_routes import (
    LeaderboardRoute,
    LeaderboardRoutesWarning,
    Waypoint,
    imported_town,
    leaderboard_towns,
    load_leaderboard_routes,
    map_route,
    read_leaderboard_routes,
)
from covlm_mj.evaluation.results import (
    INFRACTIONS_CAPTION,
    LEADERBOARD_CAPTION,
    infraction_rows,
    leaderboard_rows,
)
from covlm_mj.evaluation.routes import EvalRoutesError
from covlm_mj.experiments.sweep import load_results
from covlm_mj.report.html import build_report
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.towns.registry import load_town
from covlm_mj.towns.routing import NoRouteError

ROUTES = Path(__file__).parent / "data" / "leaderboard_town02.xml"
#: the planner's routes the file's waypoints were taken from (every 1/3 or 1/2 of the route, 0.1 m rounded)
LENGTHS = {"0": 124.199, "1": 91.118, "2": 153.115, "3": 124.199}
LANE_PATHS = {"0": (23, 57, 21, 43, 27), "1": (26, 42, 20, 55, 18), "2": (1, 5, 36, 81, 14)}
runner = CliRunner()


def row(rc: float = 1.0, reason: str = "success", **extra) -> dict:
    """An episode row as episodes.csv holds it (route 200 m)."""
    base = {"route_completion": rc, "route_length_m": 200.0, "success": reason == "success"}
    return {**base, "termination_reason": reason, "collided": reason == "collision", **extra}


# --- per-episode scores ---------------------------------------------------------------------------
def test_the_coefficients_are_the_leaderboards():
    assert LEADERBOARD == Penalties(0.50, 0.60, 0.65, 0.70, 0.80)


@pytest.mark.parametrize(
    ("hit", "penalty"),
    [("vehicle", 0.60), ("pedestrian", 0.50), ("static_obstacle", 0.65), ("pole", 0.65), (None, 0.65)],
)
def test_a_collision_at_half_the_route_scores_its_coefficient(hit, penalty):
    r = row(0.5, "collision", collision_with=hit)
    assert infraction_penalty(r) == pytest.approx(penalty)
    assert driving_score(r) == pytest.approx(0.5 * penalty)  # vehicle: IS 0.6, DS 0.3


def test_red_lights_multiply():
    assert infraction_penalty(row(red_lights=2)) == pytest.approx(0.7**2)
    assert driving_score(row(0.8, "timeout", red_lights=2)) == pytest.approx(0.8 * 0.49)
    # a collision and a red light: both coefficients; an episode ended by its red light counts it once
    both = row(0.4, "collision", collision_with="pedestrian", red_lights=1)
    assert infraction_penalty(both) == pytest.approx(0.5 * 0.7)
    assert infraction_penalty(row(0.3, "red_light")) == pytest.approx(0.7)
    assert infraction_penalty(row(0.3, "red_light", red_lights=1)) == pytest.approx(0.7)


def test_off_road_driving_does_not_count_towards_route_completion():
    # 200 m route, half completed (100 m), 25 m of it off-road: IS 0.75, DS = (100 - 25) / 200
    r = row(0.5, "off_route", offroad_m=25.0)
    assert infraction_penalty(r) == pytest.approx(0.75)
    assert driving_score(r) == pytest.approx(75.0 / 200.0)
    hit = row(0.5, "collision", collision_with="vehicle", offroad_m=25.0)
    assert driving_score(hit) == pytest.approx(0.5 * 0.6 * 0.75)


def test_route_ending_infractions_have_no_coefficient():
    for reason, kind in (
        ("off_route", "route_dev"),
        ("heading", "route_dev"),
        ("stuck", "vehicle_blocked"),
        ("timeout", "route_timeout"),
    ):
        r = row(0.25, reason)
        assert infractions(r)[kind] == 1 and sum(infractions(r).values()) == 1
        assert infraction_penalty(r) == 1.0 and driving_score(r) == pytest.approx(0.25)


def test_a_success_completes_the_route_and_old_csv_rows_score():
    assert driving_score(row(0.97)) == 1.0  # the leaderboard's 100% once the end is reached
    # a row read back from an old episodes.csv: strings, no red_lights / offroad_m columns
    old = {"route_completion": "0.5", "route_length_m": "200", "success": "False"}
    old |= {"termination_reason": "collision", "collided": "True", "collision_with": "vehicle"}
    assert driving_score(old) == pytest.approx(0.3)
    assert driving_score({**old, "red_lights": "", "offroad_m": ""}) == pytest.approx(0.3)


def test_other_coefficients_can_be_given():
    strict = Penalties(collision_vehicle=0.5)
    assert driving_score(row(0.5, "collision", collision_with="vehicle"), strict) == pytest.approx(0.25)


# --- aggregation ----------------------------------------------------------------------------------
def test_means_and_infractions_per_km_driven():
    rows = [
        row(0.5, "collision", collision_with="vehicle"),  # 100 m driven, DS 0.3
        {**row(1.0), "route_length_m": 300.0},  # 300 m, DS 1
        {**row(0.25, "stuck"), "route_length_m": 400.0, "red_lights": 1, "offroad_m": 50.0},  # 100 m
    ]
    lb = leaderboard_metrics(rows)
    assert lb["km_driven"] == pytest.approx(0.5)  # sum of route length x RC, as the leaderboard drives it
    assert lb["DS"] == pytest.approx((0.3 + 1.0 + 0.25 * 0.7 * 0.5) / 3)
    assert lb["RC"] == pytest.approx((0.5 + 1.0 + 0.25) / 3)
    assert lb["IS"] == pytest.approx((0.6 + 1.0 + 0.35) / 3)
    assert lb["infractions"]["collisions_vehicle"] == 1 and lb["infractions"]["vehicle_blocked"] == 1
    assert lb["per_km"]["collisions_vehicle"] == pytest.approx(2.0)
    assert lb["per_km"]["red_light"] == pytest.approx(2.0) and lb["per_km"]["route_dev"] == 0.0
    assert lb["offroad_km"] == pytest.approx(0.05)
    lo, hi = lb["ci"]["DS"]
    assert lo <= lb["DS"] <= hi
    assert leaderboard_metrics([row(0.0, "stuck")])["per_km"]["vehicle_blocked"] == pytest.approx(1000.0)
    with pytest.raises(ValueError, match="at least one episode"):
        leaderboard_metrics([])


def test_an_old_result_folder_gets_the_leaderboard_tables(tmp_path):
    old = tmp_path / "old"
    shutil.copytree(Path("results/agents/stopped/mix-v2/eval-stopped_vehicle"), old)
    (result,) = load_results(old)
    assert "leaderboard" not in result[1] and "driving_score" not in result[0][0]  # written before
    expected = np.mean([driving_score(r) for r in result[0]])
    header, (cells,) = leaderboard_rows([result])
    assert header[3:6] == ["DS", "RC-LB", "IS"] and cells[3].startswith(f"{expected:.2f} [")
    collisions = sum(r["termination_reason"] == "collision" for r in result[0])
    assert collisions and infraction_rows([result])[1][0][3:6] != ["0.00", "0.00", "0.00"]
    index = build_report([str(old)], tmp_path / "report")
    html = index.read_text()
    assert 'id="table-leaderboard"' in html and 'id="table-infractions"' in html
    assert "CARLA leaderboard scores" in (tmp_path / "report" / "tables.md").read_text()


# --- route files ----------------------------------------------------------------------------------
def test_town_names_map_to_the_imported_towns():
    assert imported_town("Town02") == "carla_town02" and imported_town("town02") == "carla_town02"
    assert imported_town("Town10HD_Opt") == "carla_town10hd" and imported_town("TOWN10HD") == "carla_town10hd"
    assert imported_town("Town05") is None


def test_both_formats_map_onto_the_network_with_the_planners_lengths():
    routes = read_leaderboard_routes(ROUTES)
    assert [(r.id, r.format, len(r.waypoints)) for r in routes] == [
        ("0", "1.0", 4),
        ("1", "1.0", 3),
        ("2", "2.0", 3),
        ("3", "2.0", 3),
    ]
    assert leaderboard_towns(ROUTES) == ["carla_town02"]
    with pytest.warns(LeaderboardRoutesWarning):
        loaded = load_leaderboard_routes("carla_town02", ROUTES)
    assert loaded.leaderboard == "1.0+2.0" and "CARLA leaderboard 1.0+2.0 routes" in loaded.source
    for entry in loaded.routes:
        assert entry.length_m == pytest.approx(LENGTHS[entry.name], abs=0.5)
        if entry.name in LANE_PATHS:
            assert entry.route.lane_path == LANE_PATHS[entry.name]
    # route 3 is route 0 without its yaws: the lanes are chosen so that the route can be driven
    assert loaded.routes[3].route.lane_path == LANE_PATHS["0"]
    # CARLA's y is OpenDRIVE's flipped: route 2 starts at world (-7.4, 220.0), heading +y in the world
    start = loaded.routes[2].route
    np.testing.assert_allclose(start.waypoints[0], [-7.4, -220.0], atol=0.2)
    assert math.degrees(start.headings[0]) == pytest.approx(-90.0, abs=2.0)
    assert [e.seed for e in loaded.routes] == [1_000_000 + k for k in range(4)]


def test_a_real_leaderboard_waypoint_lands_on_its_lane_heading_its_way():
    # scenario_runner's srunner/data/routes_debug.xml, route 0 (Town02), first waypoint
    town = load_town("carla_town02")
    wp = Waypoint(-3.6973562240600586, 179.0623321533203, -90.06791687011719)
    route = map_route(town, LeaderboardRoute("0", "Town02", (wp, Waypoint(-3.7, 150.0, -90.0)), "1.0"))
    assert town.network.lanes[route.lane_path[0]].key == "1.0:-1"
    np.testing.assert_allclose(route.waypoints[0], [-3.70, -179.06], atol=0.3)
    assert math.degrees(route.headings[0]) == pytest.approx(90.0, abs=2.0)  # world yaw -90 = our +90
    assert route.length == pytest.approx(29.06, abs=0.5)


def test_a_route_file_with_scenarios_warns_that_they_are_not_run():
    with pytest.warns(
        LeaderboardRoutesWarning, match=r"scenarios of 1 route\(s\) of carla_town02 are not run"
    ):
        load_leaderboard_routes("carla_town02", ROUTES)


def _xml(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "routes.xml"
    path.write_text(f"<routes>{body}</routes>")
    return path


def test_bad_route_files_give_one_error_naming_the_route_and_waypoint(tmp_path):
    off = _xml(
        tmp_path,
        '<route id="7" town="Town02"><waypoint x="113.9" y="240.9" z="0" yaw="0"/>'
        '<waypoint x="500" y="500" z="0" yaw="0"/></route>',
    )
    with pytest.raises(EvalRoutesError, match=r"route 7: waypoint 1 \(x=500, y=500, yaw=0\) lies off"):
        load_leaderboard_routes("carla_town02", off)
    town = _xml(
        tmp_path, '<route id="3" town="Town05"><waypoint x="0" y="0"/><waypoint x="1" y="0"/></route>'
    )
    with pytest.raises(
        EvalRoutesError, match=r"route 3: town 'Town05' is not an imported town \(imported: Town01"
    ):
        leaderboard_towns(town)
    (tmp_path / "broken.xml").write_text("<routes><route")
    with pytest.raises(EvalRoutesError, match="not valid XML"):
        read_leaderboard_routes(tmp_path / "broken.xml")
    short = _xml(tmp_path, '<route id="1" town="Town02"><waypoint x="0" y="0"/></route>')
    with pytest.raises(EvalRoutesError, match="route 1: 1 waypoint"):
        read_leaderboard_routes(short)


def test_waypoints_no_lane_joins_are_one_error(tmp_path):
    spec = tmp_path / "two_one_ways.yaml"
    spec.write_text(
        "name: two_one_ways\nnodes: {A: [0, 0], B: [100, 0], C: [0, 50], D: [100, 50]}\nroads:\n"
        "  - {id: ab, from: A, to: B, lanes: [1, 0]}\n  - {id: cd, from: C, to: D, lanes: [1, 0]}\n"
    )
    town = load_town(spec)
    apart = LeaderboardRoute("4", "X", (Waypoint(10, 0, None), Waypoint(50, -50, None)), "2.0")
    with pytest.raises(EvalRoutesError, match=r"route 4: waypoint 1 \(x=50, y=-50\) cannot be reached from"):
        map_route(town, apart)
    wrong_way = LeaderboardRoute("5", "X", (Waypoint(10, 0, 180.0), Waypoint(50, 0, None)), "1.0")
    with pytest.raises(
        EvalRoutesError, match=r"route 5: waypoint 0 .* no driving lane near it heads its way"
    ):
        map_route(town, wrong_way)
    assert map_route(
        town, LeaderboardRoute("6", "X", (Waypoint(10, 0, 0.0), Waypoint(50, 0, None)), "1.0")
    ).length == (pytest.approx(40.0))


def test_route_through_is_the_planners_route_along_given_lanes():
    planner = load_town("carla_town02").planner
    planned = planner.plan((23, 5.0), (27, 10.0))
    through = planner.route_through(planned.lane_path, 5.0, 10.0)
    assert through.lane_path == planned.lane_path == LANE_PATHS["0"]
    np.testing.assert_array_equal(through.waypoints, planned.waypoints)
    np.testing.assert_array_equal(through.lanes, planned.lanes)
    with pytest.raises(NoRouteError, match="lane 27 does not follow lane 23"):
        planner.route_through((23, 27), 5.0, 10.0)
    with pytest.raises(NoRouteError, match="empty lane path"):
        planner.route_through((), 0.0, 1.0)
    with pytest.raises(NoRouteError, match="must lie past the start"):
        planner.route_through((23,), 10.0, 5.0)
    with pytest.raises(NoRouteError, match="lies outside lane 23"):
        planner.route_through((23,), -1.0, 5.0)


def test_leaderboard_routes_are_joined_with_the_public_route_through(monkeypatch):
    town = load_town("carla_town02")
    calls = []
    original = type(town.planner).route_through
    monkeypatch.setattr(
        type(town.planner), "route_through", lambda self, *a: calls.append(a) or original(self, *a)
    )
    route = map_route(town, read_leaderboard_routes(ROUTES)[0])
    assert len(calls) == 1 and tuple(calls[0][0]) == route.lane_path == LANE_PATHS["0"]


# --- covlm drive's episodes -----------------------------------------------------------------------
def test_rollout_keeps_the_last_infos_keys_and_drive_episodes_runs_through_it():
    env = DrivingEnv(EnvConfig(), town="seen", traffic=TrafficConfig(density="dense"))
    try:
        plain = rollout(env, make_driver("pure_pursuit"), 1)
        kept = rollout(env, make_driver("pure_pursuit"), 1, keep=("collision_with", "termination_reason"))
        hit = env.step_info()["collision_with"]  # what drive_episodes read before it used `keep`
    finally:
        env.close()
    assert kept == {**plain, "collision_with": hit} and hit == "vehicle"
    rows, metrics = drive_episodes("seen", 2, 0, "pure_pursuit", density="dense")
    assert [r["collision_with"] for r in rows] == [None, "vehicle"]  # "" (no collision) is None
    assert rows[1]["steps"] == plain["steps"] and rows[1]["driving_score"] == pytest.approx(
        driving_score(rows[1])
    )
    summaries, paper = run_episodes("seen", 2, 0, "pure_pursuit", density="dense")
    assert "collision_with" not in summaries[0] and {k: metrics[k] for k in paper} == paper
    assert metrics["leaderboard"] == leaderboard_metrics(rows)
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        drive_episodes("seen", 0)


# --- the CLI --------------------------------------------------------------------------------------
def test_expert_on_the_leaderboard_routes_through_the_cli(tmp_path):
    out = tmp_path / "eval"
    result = runner.invoke(app, ["eval", "--model", "expert", "--routes", str(ROUTES), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert result.output.count("scenarios of 1 route(s) of carla_town02 are not run") == 1  # one note
    assert "4 episodes per row" in result.output and "RC-LB" in result.output  # every route, once
    assert result.output.count(LEADERBOARD_CAPTION) == result.output.count(INFRACTIONS_CAPTION) == 1
    with (out / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["route_id"] for r in rows] == ["0", "1", "2", "3"] and {r["town"] for r in rows} == {
        "carla_town02"
    }
    for r in rows:
        assert float(r["route_length_m"]) == pytest.approx(LENGTHS[r["route_id"]], abs=0.5)
        assert 0.0 <= float(r["driving_score"]) <= float(r["infraction_penalty"]) <= 1.0
        assert float(r["driving_score"]) == pytest.approx(driving_score(r))
    metrics = json.loads((out / "metrics.json").read_text())
    lb = metrics["leaderboard"]
    assert 0.0 <= lb["DS"] <= 1.0 and lb["DS"] == pytest.approx(
        np.mean([float(r["driving_score"]) for r in rows])
    )
    assert lb["km_driven"] == pytest.approx(sum(LENGTHS.values()) / 1000 * lb["RC"], rel=0.3)
    assert "CARLA leaderboard" in metrics["routes"]


def test_a_leaderboard_file_of_a_town_not_evaluated_is_one_error(tmp_path):
    result = runner.invoke(app, ["eval", "--model", "expert", "--town", "town03", "--routes", str(ROUTES)])
    assert result.exit_code == 2
    assert "leaderboard routes of carla_town02, which is not evaluated here" in result.output
    assert "Traceback" not in result.output


def test_drive_prints_and_writes_the_leaderboard_metrics(tmp_path):
    out = tmp_path / "drive.json"
    args = ["drive", "--town", "seen", "--episodes", "2", "--policy", "pure_pursuit", "--density", "regular"]
    result = runner.invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "DS" in result.output and "veh/km" in result.output
    assert result.output.index("collisions") < result.output.index(LEADERBOARD_CAPTION)  # paper's first
    data = json.loads(out.read_text())
    scores = [e["driving_score"] for e in data["episodes"]]
    assert data["metrics"]["leaderboard"]["DS"] == pytest.approx(np.mean(scores))
    for e in data["episodes"]:
        assert e["driving_score"] == pytest.approx(driving_score(e)) and "collision_with" in e
