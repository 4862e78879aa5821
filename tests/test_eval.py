"""Evaluation: fixed eval routes, several models, workers, bootstrap CIs, plots and clear errors."""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from test_train import tiny_config
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.env.metrics import METRIC_COLUMNS, EpisodeSummary, aggregate
from covlm_mj.evaluation.evaluate import evaluate
from covlm_mj.evaluation.results import collision_rows
from covlm_mj.evaluation.route_features import (
    at_least_as_hard,
    feature_summary,
    route_features,
    route_set_features,
)
from covlm_mj.evaluation.routes import (
    ROUTES_SEED,
    VALIDATION_SEED,
    EvalRoutesError,
    generate_entries,
    generate_eval_routes,
    load_eval_routes,
    route_file_data,
    routes_path,
    write_routes,
)
from covlm_mj.evaluation.runner import plan_tasks, town_routes
from covlm_mj.evaluation.stats import bootstrap_ci, bootstrap_metrics, episode_intervals, seed_intervals
from covlm_mj.towns.network import RoadOption
from covlm_mj.towns.registry import ALIASES, load_town
from covlm_mj.towns.routing import junctions_crossed, roundabout_lanes
from covlm_mj.training.train import run_config, train
from covlm_mj.viz.eval_plots import plot_metrics

SUMMARY_FIELDS = [f for f in EpisodeSummary.__dataclass_fields__]


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """One tiny trained mrl run for the whole module."""
    return train(tiny_config("mrl", tmp_path_factory.mktemp("runs"), timesteps=128), progress=False)


@pytest.fixture(scope="module")
def short_routes(tmp_path_factory) -> Path:
    """A town03 eval-routes file of three short routes in empty traffic."""
    town = load_town("town03")
    entries = generate_entries(town, 3, route_length_m=(20.0, 40.0), density="empty", selection={})
    path = tmp_path_factory.mktemp("routes") / "short03.yaml"
    return write_routes(path, route_file_data(town, entries, ROUTES_SEED, {}))


def _edited(tmp_path: Path, source: Path, edit) -> Path:
    data = yaml.safe_load(source.read_text())
    edit(data)
    path = tmp_path / source.name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# --- eval routes ----------------------------------------------------------------------------------
@pytest.mark.parametrize("town", ["town02", "town03", "carla_town02", "carla_town03"])
def test_shipped_routes_load_and_equal_the_generator(town):
    shipped = load_eval_routes(town)
    assert shipped.version == 2 and len(shipped) == 50 and shipped.path == routes_path(town)
    again = generate_eval_routes(town, n=50, selection=shipped.selection)
    seeds = [e.seed for e in shipped.routes]
    assert seeds == sorted(seeds) and seeds[0] >= ROUTES_SEED  # disjoint from training seeds
    for a, b in zip(shipped.routes, again.routes, strict=True):
        assert a.route.lane_path == b.route.lane_path and (a.start, a.goal, a.seed) == (
            b.start,
            b.goal,
            b.seed,
        )
        np.testing.assert_array_equal(a.route.waypoints, b.route.waypoints)
        assert 150.0 <= a.length_m <= 400.0 and a.density == "regular" and a.scenario is None
        crossed = junctions_crossed(load_town(town).network, a.route)
        assert len(crossed) >= shipped.selection["min_junctions"]
    alias = {name: alias for alias, name in ALIASES.items()}.get(town, town)
    assert town_routes(alias).path == routes_path(town)


@pytest.mark.parametrize("town", ["town02", "carla_town02"])
def test_validation_routes_of_the_training_towns_share_no_seed_or_route_with_the_eval_routes(town):
    validation = town_routes(town, split="validation")
    test = town_routes(town)
    assert validation.path == routes_path(town, split="validation") and len(validation) == 50
    seeds = [e.seed for e in validation.routes]
    assert seeds[0] >= VALIDATION_SEED and not set(seeds) & {e.seed for e in test.routes}
    assert not {(e.start, e.goal) for e in validation.routes} & {(e.start, e.goal) for e in test.routes}
    assert validation.selection == test.selection  # drawn the same way, so equally hard
    again = generate_eval_routes(town, n=50, seed=VALIDATION_SEED, selection=validation.selection)
    assert [e.start for e in again.routes] == [e.start for e in validation.routes]


def test_a_town_without_validation_routes_generates_them_from_the_validation_seeds():
    routes = town_routes("town03", split="validation")
    assert routes.path is None and routes.routes[0].seed >= VALIDATION_SEED
    with pytest.raises(ValueError, match="unknown route split 'val'; valid splits: test, validation"):
        town_routes("town03", split="val")


@pytest.mark.parametrize("town", ["town02", "town03"])
def test_v1_routes_stay_readable(town):
    v1 = load_eval_routes(town, routes_path(town, 1))
    assert v1.version == 1 and len(v1) == 50 and v1.selection is None
    assert [e.seed for e in v1.routes] == [ROUTES_SEED + k for k in range(50)]


def test_v2_unseen_routes_are_at_least_as_hard_as_the_seen_ones():
    for pair in (("seen", "unseen"), ("town02", "town03")):
        seen, unseen = (load_town(t) for t in pair)
        easy = feature_summary(route_set_features(seen, load_eval_routes(seen)))
        hard = feature_summary(route_set_features(unseen, load_eval_routes(unseen)))
        assert at_least_as_hard(hard, easy) == [], pair
    v1 = [
        feature_summary(route_set_features(t, load_eval_routes(t, routes_path(t.name, 1))))
        for t in (seen, unseen)
    ]
    assert at_least_as_hard(v1[1], v1[0]) == ["junctions", "turns"]  # why v2 exists


def test_route_features_count_junctions_turns_roundabouts_and_construction():
    town = load_town("town03")
    net = town.network
    ring = next(j for j in net.junctions.values() if j.kind == "roundabout")
    for entry in load_eval_routes(town).routes:
        f = route_features(town, entry.route)
        crossed = junctions_crossed(net, entry.route)
        assert f.junctions == len(crossed)
        assert f.turns == sum(o in (RoadOption.LEFT, RoadOption.RIGHT) for _, o in crossed)
        assert f.roundabout_entries == sum(j == ring.node for j, _ in crossed)
        assert f.length_m == pytest.approx(entry.route.length, abs=0.05)
        assert 0.0 <= f.construction_m <= f.length_m and f.lane_changes == 0
    works = [route_features(town, e.route).construction_m for e in load_eval_routes(town).routes]
    assert max(works) > 10.0  # some routes drive past the cones
    summary = feature_summary([route_features(town, e.route) for e in load_eval_routes(town).routes])
    assert summary["with_construction"] == pytest.approx(np.mean([w > 0 for w in works]))


def test_roundabouts_of_imported_towns_are_found_as_rings_of_roads():
    """CARLA's Town03 roundabout is 24 roads and connectors per lane, split over six junctions: it is
    found from the lanes' geometry (one ring per lane, round the same centre); grid towns have none."""
    assert roundabout_lanes(load_town("carla_town02").network) == frozenset()
    net = load_town("carla_town03").network
    ring = roundabout_lanes(net)
    assert len(ring) == 48
    pts = np.vstack([net.lanes[k].centerline.points for k in ring])
    assert np.linalg.norm(pts.mean(axis=0)) < 2.0  # the map's roundabout is round its origin
    assert 18.0 < np.linalg.norm(pts, axis=1).min() and np.linalg.norm(pts, axis=1).max() < 26.0
    hand_made = load_town("town03").network  # a roundabout junction: its lanes, as before
    assert roundabout_lanes(hand_made) == {
        ln.index
        for ln in hand_made.lanes
        if ln.junction and hand_made.junctions[ln.junction].kind == "roundabout"
    }
    town = load_town("carla_town03")
    entries = [route_features(town, e.route).roundabout_entries for e in load_eval_routes(town).routes]
    assert 0 < sum(entries) and max(entries) <= 2


def test_a_missing_lane_key_names_the_file_and_the_entry(tmp_path):
    shipped = routes_path("town02")
    key = yaml.safe_load(shipped.read_text())["routes"][3]["goal"]["lane"]

    def rename(data):
        data["routes"][3]["goal"]["lane"] = "nowhere:f0"

    edited = _edited(tmp_path, shipped, rename)
    with pytest.raises(
        EvalRoutesError, match=rf"{re.escape(str(edited))}: route 3: goal lane 'nowhere:f0' does"
    ):
        load_eval_routes("town02", edited)
    # the town edited instead: a road renamed, so its lane keys no longer exist
    road = key.split(":")[0]
    text = (load_town("town02").path).read_text()
    text = text.replace(f"{{id: {road},", "{id: zz,").replace(f"road: {road},", "road: zz,")
    edited_town = tmp_path / "town02.yaml"
    edited_town.write_text(text)
    with pytest.raises(
        EvalRoutesError, match=rf"{re.escape(str(shipped))}: route \d+: (start|goal) lane '{road}:"
    ):
        load_eval_routes(load_town(edited_town), shipped)


def test_other_bad_route_files_say_what_is_wrong(tmp_path):
    shipped = routes_path("town03")

    def stretch(data):
        data["routes"][1]["length_m"] += 5.0

    with pytest.raises(EvalRoutesError, match=r"route 1: the rebuilt route is .* regenerate"):
        load_eval_routes("town03", _edited(tmp_path, shipped, stretch))
    with pytest.raises(EvalRoutesError, match="routes of town 'town03', not of 'town02'"):
        load_eval_routes("town02", shipped)
    with pytest.raises(EvalRoutesError, match="version 7"):
        load_eval_routes("town03", _edited(tmp_path, shipped, lambda d: d.update(version=7)))
    bad = tmp_path / "bad.yaml"
    bad.write_text("routes: [")
    with pytest.raises(EvalRoutesError, match="bad.yaml: not valid YAML"):
        load_eval_routes("town03", bad)


def test_episodes_past_the_file_cycle_with_new_seeds(short_routes):
    routes = load_eval_routes("town03", short_routes)
    tasks = plan_tasks(routes, 7, seed=10)
    assert [t.entry.index for t in tasks] == [0, 1, 2, 0, 1, 2, 0]
    assert [t.seed for t in tasks] == [ROUTES_SEED + 10 + k for k in range(7)]
    assert [t.density for t in plan_tasks(routes, 2, density="dense")] == ["dense", "dense"]
    with pytest.raises(ValueError, match="--episodes must be >= 1"):
        plan_tasks(routes, 0)


# --- statistics -----------------------------------------------------------------------------------
def test_bootstrap_of_known_samples():
    assert bootstrap_ci([2.5] * 9) == (2.5, 2.5, 2.5)  # a constant: a point
    assert bootstrap_ci([0.0, 1.0]) == (0.5, 0.0, 1.0)  # means 0, .5, 1 with P = 1/4, 1/2, 1/4
    # mean of 4 draws from {0,0,0,1}: P(0) = .32 > .025, P(1) = .004 < .025 < P(>= .75) = .051
    assert bootstrap_ci([0.0, 0.0, 0.0, 1.0]) == (0.25, 0.0, 0.75)
    assert bootstrap_ci([1.0, 2.0, 3.0], seed=3) == bootstrap_ci([1.0, 2.0, 3.0], seed=3)


def _episode(success: bool, distance: float, speed: float = 20.0) -> dict:
    return {
        "success": success,
        "distance_m": distance,
        "route_completion": 1.0 if success else 0.5,
        "speed_mean": speed,
        "speed_std": 1.0,
        "cd_mean": 0.2,
        "cd_std": 0.1,
        "reward_mean": 0.5,
        "reward_std": 0.2,
    }


def test_metric_intervals_over_episodes_and_seeds():
    same = [_episode(True, 100.0)] * 5
    for column, (mean, lo, hi) in episode_intervals(same).items():
        assert lo == mean == hi, column  # identical episodes: every CI is a point
    ci = episode_intervals([_episode(False, 1.0), _episode(True, 3.0)])
    assert ci["TD"] == (4.0, 2.0, 6.0) and ci["AD"] == (2.0, 1.0, 3.0) and ci["SR"] == (0.5, 0.0, 1.0)
    # seeds: run A always fails, run B always succeeds -> resampling the two seeds gives SR 0, .5 or 1
    ci = seed_intervals([[_episode(False, 1.0)] * 4, [_episode(True, 1.0)] * 6])
    assert ci["SR"] == (0.5, 0.0, 1.0) and ci["SM"] == (20.0, 20.0, 20.0)
    x = np.random.default_rng(0).random((8, len(METRIC_COLUMNS)))
    assert bootstrap_metrics([x]) == bootstrap_metrics([x])  # seeded
    _, lo_apart, hi_apart = bootstrap_metrics([x, x + 0.5])["RC"]  # seeds that disagree widen the CI
    _, lo_same, hi_same = bootstrap_metrics([x, x])["RC"]
    assert hi_apart - lo_apart > 2 * (hi_same - lo_same)


def test_metric_plot_with_two_towns(tmp_path):
    groups = []
    for town in ("town02", "town03"):
        for method, value in (("rl", 0.4), ("covlm", 0.7)):
            g = {"method": method, "town": town, **{c: value for c in METRIC_COLUMNS}}
            g["ci"] = {c: [value - 0.1, value + 0.1] for c in METRIC_COLUMNS}
            groups.append(g)
    out = plot_metrics(groups, tmp_path / "metrics.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --- evaluation runs ------------------------------------------------------------------------------
def test_workers_give_the_same_episodes(run, short_routes):
    one, m1 = evaluate(run, "town03", 2, routes=short_routes, workers=1)
    two, m2 = evaluate(run, "town03", 2, routes=short_routes, workers=2)
    assert one == two and m1 == m2
    assert [r["seed"] for r in one] == [ROUTES_SEED, ROUTES_SEED + 1] and m1["town"] == "town03"


def test_cli_two_models_give_two_rows_and_the_files_agree(run, short_routes, tmp_path):
    other = tmp_path / "mrl-seed1"
    shutil.copytree(run, other)
    out = tmp_path / "eval"
    args = [
        "eval",
        "--model",
        str(run),
        "--model",
        str(other),
        "--town",
        "town03",
        "--routes",
        str(short_routes),
    ]
    result = CliRunner().invoke(app, [*args, "--episodes", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "mrl-seed1" in result.output and "by method" in result.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert [e["run"] for e in metrics["evaluations"]] == [run.name, "mrl-seed1"]
    (group,) = metrics["methods"]
    assert group["seeds"] == 2 and group["episodes"] == 4 and metrics["bootstrap"]["resamples"] == 2000
    assert metrics["provenance"]["command"] and metrics["provenance"]["packages"]["mujoco"]  # who made it
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert len(rows) == 4
    for evaluation in metrics["evaluations"]:
        mine = [r for r in rows if r["run"] == evaluation["run"]]
        summaries = [
            EpisodeSummary(
                **{k: yaml.safe_load(r[k]) if k != "termination_reason" else r[k] for k in SUMMARY_FIELDS}
            )
            for r in mine
        ]
        expected = aggregate(summaries)
        for column in METRIC_COLUMNS:
            assert evaluation[column] == pytest.approx(expected[column])
            lo, hi = evaluation["ci"][column]
            assert lo <= evaluation[column] + 1e-9 and evaluation[column] <= hi + 1e-9
        board = evaluation["leaderboard"]  # CARLA's DS: the mean of the episodes' driving_score column
        assert board["DS"] == pytest.approx(np.mean([float(r["driving_score"]) for r in mine]))
        assert board["IS"] == pytest.approx(np.mean([float(r["infraction_penalty"]) for r in mine]))
        assert 0.0 <= board["DS"] <= board["RC"] <= 1.0
    table = (out / "metrics.md").read_text()
    table, board = table.split("CARLA leaderboard scores")
    paper, outcomes = table.split("Outcomes")
    outcomes = outcomes.split("Why episodes ended stuck")[0]
    assert paper.count("| mrl |") == 3 and "By method" in paper  # two runs, one pooled row
    assert outcomes.count("| mrl |") == 2 and "| - | - |" in outcomes  # no VLM columns for mrl
    scores, per_km = board.split("CARLA leaderboard infractions per km")
    assert scores.count("| mrl |") == 2 and per_km.count("| mrl |") == 2 and "| veh/km |" in per_km
    assert "DS" in result.output and "RC-LB" in result.output and "layout/km" in result.output
    assert "agreement" in result.output and "off-route" in result.output
    assert (out / "metrics.png").read_bytes()[:4] == b"\x89PNG"


def test_identical_episodes_give_point_intervals(run, short_routes, tmp_path):
    data = yaml.safe_load(short_routes.read_text())
    data["routes"] = [data["routes"][0], dict(data["routes"][0])]  # the same route and seed twice
    same = tmp_path / "same.yaml"
    same.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "eval"
    args = [
        "eval",
        "--model",
        str(run),
        "--town",
        "town03",
        "--routes",
        str(same),
        "--episodes",
        "2",
        "--out",
        str(out),
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["episodes"] == 2 and metrics["evaluations"][0]["run"] == run.name
    for column in METRIC_COLUMNS:
        lo, hi = metrics["ci"][column]
        assert lo == hi == pytest.approx(metrics[column]), column


def test_bad_runs_give_one_clear_error_line(run, short_routes, tmp_path):
    no_model = tmp_path / "no-model"
    no_model.mkdir()
    shutil.copy(run / "config.yaml", no_model)
    corrupt = tmp_path / "corrupt-config"
    shutil.copytree(run, corrupt)
    (corrupt / "config.yaml").write_text("method: [rl\n")
    broken = tmp_path / "broken-model"
    shutil.copytree(run, broken)
    (broken / "model.zip").write_bytes(b"not a zip")
    cases = [
        (["--model", str(run), "--episodes", "0"], "--episodes must be >= 1"),
        (["--model", str(no_model)], "no model.zip or checkpoint.zip"),
        (["--model", str(corrupt)], "config.yaml: not valid YAML"),
        (["--model", str(broken)], "model.zip: cannot load a mrl model"),
        (["--model", str(tmp_path / "missing")], "no such run directory"),
        (["--model", str(tmp_path)], "not a run directory"),
        (["--model", str(run), "--town", "seen", "--routes", str(short_routes)], "which is not evaluated"),
        (["--model", str(run), "--density", "heavy"], "unknown traffic density 'heavy'"),
        (["--model", str(run), "--split", "train"], "unknown route split 'train'"),
    ]
    for args, message in cases:
        result = CliRunner().invoke(app, ["eval", *args])
        lines = result.output.strip().splitlines()
        assert result.exit_code == 2 and len(lines) == 1, result.output
        assert lines[0].startswith("error:") and message in lines[0], result.output


def test_plot_curves_overlays_runs(run, tmp_path):
    out = tmp_path / "curves.png"
    result = CliRunner().invoke(app, ["plot-curves", str(run), str(run), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:4] == b"\x89PNG"
    bad = CliRunner().invoke(app, ["plot-curves", str(tmp_path), "--out", str(out)])
    assert bad.exit_code == 2 and "no episodes.csv" in bad.output


def test_action_meta_action_follows_the_prototypes():
    from covlm_mj.rl.consistency import action_meta_action
    from covlm_mj.vlm.meta_actions import MetaAction

    assert action_meta_action([-0.8, 0.1]) == MetaAction.SLOW
    assert action_meta_action([0.9, -0.2]) == MetaAction.FAST
    assert action_meta_action([0.1, 0.7]) == MetaAction.LEFT
    assert action_meta_action([0.1, -0.7]) == MetaAction.RIGHT


def test_covlm_eval_reports_fallbacks_and_agreement(tmp_path, short_routes):
    covlm = train(tiny_config("covlm", tmp_path / "runs", timesteps=128), progress=False)
    rows, metrics = evaluate(covlm, "town03", episodes=2, routes=short_routes)
    assert metrics["vlm_queries"] == sum(r["vlm_queries"] for r in rows) > 0
    assert 0.0 <= metrics["vlm_fallback_rate"] <= 1.0
    per_step = [r["meta_action_agreement"] for r in rows]
    assert all(0.0 <= a <= 1.0 for a in per_step)
    steps = [r["steps"] for r in rows]
    pooled = sum(a * n for a, n in zip(per_step, steps, strict=True)) / sum(steps)
    assert metrics["meta_action_agreement"] == pytest.approx(pooled)
    reasoner = run_config(covlm)[1].guidance.reasoner
    assert metrics["vlm"] == {"backend": "seg", "reasoner": reasoner, "model": None}  # which VLM ran


def test_expert_is_evaluated_like_a_run(short_routes, tmp_path):
    rows, metrics = evaluate("expert", "town03", episodes=3, routes=short_routes)
    assert metrics["method"] == "expert" and metrics["SR"] == 1.0 and metrics["stuck_causes"] == {}
    assert metrics["vlm"] is None
    assert all(r["termination_reason"] == "success" and r["stuck_cause"] is None for r in rows)
    assert all(r["npc_deadlocks"] == 0 for r in rows)
    result = CliRunner().invoke(
        app,
        ["eval", "--model", "expert", "--town", "town03", "--routes", str(short_routes), "--episodes", "1"],
    )
    assert result.exit_code == 0, result.output
    assert "expert" in result.output


def test_eval_routes_drop_the_scenario_a_run_trained_with_unless_one_is_given(tmp_path_factory, short_routes):
    """A run trained with a stopped car in its episodes drives the eval routes as they are (their entries'
    scenario, null: none); `scenario` puts one in every episode."""
    out = tmp_path_factory.mktemp("mixed")
    cfg = tiny_config("mrl", out, timesteps=64, extra=["env.scenario=stopped_vehicle"])
    mixed = train(cfg, progress=False)
    assert yaml.safe_load((mixed / "config.yaml").read_text())["env"]["scenario"] == "stopped_vehicle"
    rows, metrics = evaluate(mixed, "town03", 1, routes=short_routes)
    assert rows[0]["scenario"] is None and metrics["scenario"] is None
    rows, _ = evaluate(mixed, "town03", 1, routes=short_routes, scenario="stopped_vehicle")
    assert rows[0]["scenario"] == "stopped_vehicle"


def test_a_scenario_given_to_eval_puts_its_critical_object_in_every_episode():
    plain, _ = evaluate("expert", "town03", episodes=1)
    rows, metrics = evaluate("expert", "town03", episodes=1, scenario="stopped_vehicle")
    assert metrics["scenario"] == "stopped_vehicle" and rows[0]["scenario"] == "stopped_vehicle"
    assert rows[0]["seed"] == plain[0]["seed"] and rows[0]["steps"] > plain[0]["steps"]  # it waits or passes
    result = CliRunner().invoke(app, ["eval", "--model", "expert", "--scenario", "jaywalk"])
    assert result.exit_code == 2 and "unknown scenario 'jaywalk'; valid scenarios: cut_in" in result.output


def test_eval_records_chosen_episodes_as_browser_videos_with_their_timeline(run, short_routes, tmp_path):
    args = ["eval", "--model", str(run), "--town", "town03", "--routes", str(short_routes), "--episodes", "2"]
    result = CliRunner().invoke(app, [*args, "--video-episodes", "1", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    (video,) = (tmp_path / "videos").glob("*.mp4")
    timeline = json.loads(video.with_name(f"{video.stem}.timeline.json").read_text())
    rows = list(csv.DictReader((tmp_path / "episodes.csv").open()))
    assert [r["video"] for r in rows] == ["", f"videos/{video.name}"] and video.name.endswith("-ep001.mp4")
    cap = cv2.VideoCapture(str(video))
    assert int(cap.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little") in (b"h264", b"avc1")  # plays in browsers
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == timeline["frames"] == len(timeline["steps"])
    assert timeline["frames"] == int(rows[1]["steps"])  # the reset frame, then every step but the last
    assert timeline["summary"]["termination_reason"] == rows[1]["termination_reason"]
    times = [s["t"] for s in timeline["steps"]]
    assert times == sorted(times) and times[1] == pytest.approx(1 / timeline["fps"])
    bad = CliRunner().invoke(app, [*args, "--video-episodes", "2", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "--video-episodes 2: episodes are numbered 0 to 1" in bad.output


def test_collision_endings_name_the_class_hit_and_are_counted_per_class(run, short_routes):
    rows, metrics = evaluate(run, "town03", 3, routes=short_routes, deterministic=False)
    for r in rows:
        assert (r["collision_with"] is not None) == (r["termination_reason"] == "collision"), r
        assert (r["collision_speed_kmh"] is not None) == (r["collision_with"] is not None), r
    hit = [r["collision_with"] for r in rows if r["collision_with"]]
    (blind,), _ = evaluate("pure_pursuit", "town03", 1, scenario="stopped_vehicle")  # ignores traffic
    assert blind["collision_with"] == "vehicle" and blind["collision_speed_kmh"] > 10.0  # drove into it
    assert blind["collision_side"] == "front" and blind["collision_other_speed_kmh"] == 0.0  # a parked car
    assert isinstance(blind["collision_at_junction"], bool)
    assert all(r["collision_side"] is None for r in rows if not r["collision_with"])
    assert metrics["collision_classes"] == {c: hit.count(c) for c in set(hit)}
    sides = [r["collision_side"] for r in rows if r["collision_side"]]
    assert metrics["collision_sides"] == {c: sides.count(c) for c in set(sides)} and len(sides) == len(hit)
    fake = {"method": "rl", "run": "a", "town": "town03", "collision_classes": {"vehicle": 2, "pole": 1}}
    header, table = collision_rows([([], fake), ([], {**fake, "run": "b", "collision_classes": {}})])
    assert header == ["method", "run", "town", "collisions", "pole", "vehicle"]
    assert table == [["rl", "a", "town03", "3", "1", "2"]]


def test_the_contact_side_is_taken_in_the_egos_frame():
    from types import SimpleNamespace

    import numpy as np

    from covlm_mj.env.surroundings import contact_side

    env = SimpleNamespace(ego_pose=(10.0, 5.0, np.pi / 2))  # heading +y: its left is -x
    sides = [contact_side(env, np.array(p)) for p in ((10, 7.2), (10, 2.8), (9.1, 5.3), (10.9, 4.6))]
    assert sides == ["front", "rear", "left", "right"]


def test_sampled_evaluation_is_seeded_and_differs_from_the_mean(run, short_routes):
    a, ma = evaluate(run, "town03", 2, routes=short_routes, deterministic=False)
    b, _ = evaluate(run, "town03", 2, routes=short_routes, deterministic=False)
    det, md = evaluate(run, "town03", 2, routes=short_routes)
    assert a == b and not ma["deterministic"] and md["deterministic"]
    assert [r["reward_total"] for r in a] != [r["reward_total"] for r in det]
