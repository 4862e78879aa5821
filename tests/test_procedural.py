"""Procedural towns (`covlm towns generate`, `proc_<style>_<seed>`, `procedural:<style>[:N]`) and the
held-out split (`--town heldout`)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from typer.testing import CliRunner

from covlm_mj.towns.layout_checks import overlapping_roads
from covlm_mj.towns.procedural import (
    MIN_RADIUS_M,
    STYLES,
    generate_town_data,
    min_lane_radius,
    parse_family,
    town_name,
)
from covlm_mj.towns.registry import UnknownTownError, load_town


def check_town(name: str) -> None:
    """Strongly connected lanes, no overlapping roads, no bend under MIN_RADIUS_M, routes exist."""
    town = load_town(name)
    spec = town.spec
    assert nx.is_strongly_connected(town.planner.graph), name
    shapes = [
        (r.id, r.start, r.end, [spec.nodes[r.start], *r.via, spec.nodes[r.end]], sum(r.lanes) * 1.75)
        for r in spec.roads
    ]
    assert overlapping_roads(shapes) is None, name
    radius, key = min_lane_radius(town.network)
    assert radius >= MIN_RADIUS_M, (name, key, radius)
    rng = np.random.default_rng(0)
    for _ in range(3):
        assert 150 <= town.planner.random_route(rng, 150, 400).length <= 400
    kinds = {j.kind for j in town.network.junctions.values()}
    assert kinds & {"T", "4-way", "roundabout"}, (name, kinds)
    assert spec.buildings or spec.parks, name


@pytest.mark.parametrize("seed", range(5))
def test_generated_towns_are_valid(seed):
    check_town(town_name(STYLES[seed % 3], seed))


@pytest.mark.slow
def test_hundred_generated_towns_are_valid():
    for seed in range(100):
        check_town(town_name(STYLES[seed % 3], seed))


def test_same_seed_same_town_and_the_styles_differ():
    a, b = generate_town_data(7, style="downtown"), generate_town_data(7, style="downtown")
    assert a.data == b.data
    assert generate_town_data(8, style="downtown").data != a.data
    down = load_town("proc_downtown_7").spec
    assert any(r.lanes == (2, 2) for r in down.roads) and down.construction_zones
    assert all(max(r.lanes) == 1 for r in load_town("proc_suburb_7").spec.roads)
    assert load_town("proc_grid_4_m2").network.bounds()[2] < load_town("proc_grid_4").network.bounds()[2]


def test_generate_cli_writes_a_town_file_that_loads_unchanged(tmp_path):
    from covlm_mj.cli.main import app

    out = tmp_path / "g.yaml"
    res = CliRunner().invoke(
        app, ["towns", "generate", "--seed", "3", "--style", "suburb", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    assert load_town(out).spec == load_town("proc_suburb_3").spec
    bad = CliRunner().invoke(app, ["towns", "generate", "--seed", "3", "--style", "x", "--out", str(out)])
    assert bad.exit_code == 2 and "unknown style" in bad.output


def test_family_names():
    assert parse_family("procedural:grid").pool is None
    assert parse_family("procedural:suburb:4").pool == 4 and parse_family("town02") is None
    assert load_town("procedural:downtown:3").name == "proc_downtown_0"
    with pytest.raises(UnknownTownError):
        load_town("procedural:moon")


def test_reset_on_a_procedural_pool_changes_town_and_a_seed_repeats_its_episode():
    from covlm_mj.env.driving_env import DrivingEnv
    from covlm_mj.sim.traffic.config import TrafficConfig

    env = DrivingEnv(town="procedural:grid:3", traffic=TrafficConfig(density="empty"))
    seen = {}
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        seen.setdefault(env.town.name, (seed, obs["waypoints"].copy()))
    assert len(seen) >= 2  # the town changes between episodes
    builds = env._worlds.builds
    assert builds <= len(seen) + 1  # each town's world is built once (plus the seed-0 town at init)
    for name, (seed, waypoints) in seen.items():
        obs, _ = env.reset(seed=seed)
        assert env.town.name == name and np.array_equal(obs["waypoints"], waypoints)
        for _ in range(3):
            env.step([0.5, 0.0])
        assert env.world.town is env.town and env.tracker.route is not None
    assert env._worlds.builds == builds  # an already-built town is reused
    env.close()


def test_heldout_split_has_routes_and_pools():
    from covlm_mj.evaluation.heldout import HELDOUT_TOWNS, POOLED_TOWN, expand_towns, pooled, pooled_towns
    from covlm_mj.evaluation.routes import load_eval_routes

    assert expand_towns(["seen", "heldout", "carla_town01"]) == ["seen", *HELDOUT_TOWNS]
    for town in HELDOUT_TOWNS:
        assert len(load_eval_routes(town)) >= 20, town  # carla_town03, the unseen town, has 50
    from covlm_mj.env.metrics import EpisodeSummary

    def fake(town: str, success: bool):
        summary = EpisodeSummary(10, 50.0, 100.0, 0.5, success, "success", False, *([1.0] * 7))
        row = {**summary.to_dict(), "town": town}
        counts = {"stuck_causes": {"x": 1}, "collision_classes": {"vehicle": 1}}
        return [row], {"method": "expert", "run": "expert", "town": town, **counts}

    from covlm_mj.evaluation.heldout import with_pooled

    assert "carla_town03" in HELDOUT_TOWNS and "carla_town03" not in pooled_towns()  # the unseen town
    per_town = [fake(t, True) for t in HELDOUT_TOWNS]
    *_, (pool_rows, pool) = with_pooled(per_town, ["heldout"])
    assert pool["town"] == POOLED_TOWN and len(pool_rows) == len(HELDOUT_TOWNS) - 1
    assert "carla_town03" not in pool["routes"] and {r["town"] for r in pool_rows} == set(pooled_towns())
    rows, m = pooled([fake("carla_town01", True), fake("proc_grid_1000000", False)])
    assert m["town"] == POOLED_TOWN and len(rows) == 2 and m["stuck_causes"] == {"x": 2}
    assert m["collision_classes"] == {"vehicle": 2}
    assert m["SR"] == pytest.approx(0.5)
