"""End-to-end `covlm` commands through Typer's test runner."""

from __future__ import annotations

import json

import cv2
import pytest
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.training.config import resolve_config

runner = CliRunner()


def test_towns_list_names_both_towns_and_aliases():
    result = runner.invoke(app, ["towns", "list"])
    assert result.exit_code == 0, result.output
    assert "town02" in result.output and "town03" in result.output and "unseen" in result.output


def test_towns_show_writes_a_map(tmp_path):
    out = tmp_path / "map.png"
    lanes = tmp_path / "lanes.png"
    args = ["towns", "show", "seen", "--out", str(out), "--route-seed", "1", "--lanes", str(lanes)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    image = cv2.imread(str(out))
    assert image is not None and image.shape[0] > 300 and image.shape[1] > 300
    graph = cv2.imread(str(lanes))  # blue road lanes and orange connectors (BGR)
    assert graph is not None and graph.shape[0] > 300
    blue = (graph[..., 0] > 150) & (graph[..., 2] < 100)
    orange = (graph[..., 2] > 200) & (graph[..., 1] > 100) & (graph[..., 1] < 180) & (graph[..., 0] < 80)
    assert blue.sum() > 1000 and orange.sum() > 200


def test_unknown_town_is_one_clear_error(tmp_path):
    result = runner.invoke(app, ["towns", "show", "town99", "--out", str(tmp_path / "x.png")])
    assert result.exit_code == 2
    assert "unknown town 'town99'" in result.output and "town02" in result.output
    assert "Traceback" not in result.output


def test_drive_prints_the_paper_metrics_and_writes_json(tmp_path):
    out = tmp_path / "drive.json"
    result = runner.invoke(
        app, ["drive", "--town", "unseen", "--episodes", "2", "--seed", "4", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    for column in ("SR", "TD", "AD", "RC", "SM", "SS", "CDM", "CDS", "RM", "RS"):
        assert column in result.output
    data = json.loads(out.read_text())
    assert len(data["episodes"]) == 2
    assert data["metrics"]["TD"] == sum(e["distance_m"] for e in data["episodes"])


def test_train_leaves_the_env_count_to_the_preset_unless_given():
    """`covlm train` without --n-envs trains with the preset's envs (fast: 4), not a CLI default of 1."""
    from covlm_mj.cli.main import _train_overrides

    options = {"town": "seen", "seed": 0, "n_envs": None, "method": "rl"}
    overrides = _train_overrides(options, {"town", "seed", "method"})
    assert "n_envs" not in overrides.get("run", {})
    assert resolve_config("rl", "fast", overrides).run.n_envs == 4
    assert resolve_config("rl", "paper", overrides).run.n_envs == 1
    given = _train_overrides({**options, "n_envs": 2}, {"town", "seed", "n_envs"})
    assert resolve_config("rl", "fast", given).run.n_envs == 2


def test_train_model_option_names_the_vlm_of_the_hf_backend():
    """`covlm train --backend hf --model DIR` puts DIR in guidance.model (the issue's command line)."""
    from covlm_mj.cli.main import _train_overrides

    options = {"backend": "hf", "vlm_model": "results/vlm/model", "method": "covlm"}
    cfg = resolve_config("covlm", "fast", _train_overrides(options, set(options)))
    assert (cfg.guidance.backend, cfg.guidance.model) == ("hf", "results/vlm/model")
    assert resolve_config("covlm", "fast", _train_overrides(options, {"method"})).guidance.backend == "seg"


OLD_EVAL = "results/agents/stopped/mix-v2/eval-stopped_vehicle"  # an eval folder from before the leaderboard


def test_eval_tables_end_with_the_leaderboard_tables(capsys):
    """`print_eval_tables` (eval and sweep) prints the paper's table, then DS / RC-LB / IS and per km."""
    from pathlib import Path

    from covlm_mj.cli.common import print_eval_tables
    from covlm_mj.evaluation.results import INFRACTIONS_CAPTION, LEADERBOARD_CAPTION
    from covlm_mj.experiments.sweep import load_results

    print_eval_tables(load_results(Path(OLD_EVAL)), 10)
    out = capsys.readouterr().out
    paper, board, per_km = (
        out.index(t) for t in ("episodes per row", LEADERBOARD_CAPTION, INFRACTIONS_CAPTION)
    )
    assert paper < board < per_km
    assert "RC-LB" in out[board:per_km] and "veh/km" in out[per_km:] and "off-road km" in out[per_km:]


def test_split_columns_fits_the_width_and_repeats_the_key_columns():
    """Each part of a split table fits the width, starts with the key columns, and together the parts
    hold every other column once, in order; a column wider than the width still gets a part."""
    from covlm_mj.cli.common import split_columns

    header = ["method", "run", "town", *(f"m{i}" for i in range(8)), "x" * 120]
    rows = [["covlm", "covlm-seed0", "carla_town02 (seen)", *(["0.50\n[0.40, 0.60]"] * 8), "1"]]
    parts = split_columns(header, rows, 90)
    assert all(p[:3] == [0, 1, 2] for p in parts)
    assert [i for p in parts for i in p[3:]] == list(range(3, len(header)))
    key = len("carla_town02") + len("covlm-seed0") + len("method") + 9 + 1  # widest words + padding, borders
    assert [len(p) - 3 for p in parts] == [3, 3, 2, 1]  # 39 + 3 x 15 <= 90; the wide column alone
    assert all(key + 15 * (len(p) - 3) <= 90 for p in parts[:-1])
    assert split_columns(header[:3], rows, 90) == [[0, 1, 2]]


@pytest.mark.parametrize("columns", [80, 100])
def test_eval_tables_fit_the_terminal_and_wide_prints_them_whole(capsys, monkeypatch, columns):
    """At COLUMNS=N no line of the eval tables is wider than N and every column still shows; --wide
    prints the paper's table whole, its header on one line."""
    from pathlib import Path

    from covlm_mj.cli.common import print_eval_tables
    from covlm_mj.evaluation.results import run_rows
    from covlm_mj.experiments.sweep import load_results

    results = load_results(Path(OLD_EVAL))
    monkeypatch.setenv("COLUMNS", str(columns))
    print_eval_tables(results, 10)
    out = capsys.readouterr().out
    assert max(len(line) for line in out.splitlines()) <= columns
    assert all(f" {name} " in out for name in run_rows(results)[0])
    print_eval_tables(results, 10, wide=True)
    lines = capsys.readouterr().out.splitlines()
    assert any(all(f" {c} " in line for c in ("method", "SR", "RS", "collisions")) for line in lines)
    assert max(len(line) for line in lines) > columns


def test_eval_tables_show_rliable_over_seeds_within_the_width(capsys, monkeypatch):
    """With several seeds per method, the rliable aggregates and P(COVLM-RL > RL) are printed (and fit)."""
    from pathlib import Path

    from covlm_mj.cli.common import print_eval_tables
    from covlm_mj.evaluation.rliable_stats import RliableConfig, rliable_summary
    from covlm_mj.experiments.sweep import load_results

    results = load_results(Path("results/lights/main"))  # 3 seeds each of covlm, rl, mrl on two towns
    stats = rliable_summary(results, RliableConfig(reps=100), first="covlm")
    monkeypatch.setenv("COLUMNS", "100")
    print_eval_tables(results, 50, stats=stats)
    out = capsys.readouterr().out
    assert "rliable, SR over runs" in out and "probability of improvement" in out
    assert "covlm > rl" in out and "covlm > mrl" in out and "optimality gap" in out
    assert max(len(line) for line in out.splitlines()) <= 100


def test_sweep_prints_the_leaderboard_tables(tmp_path, monkeypatch):
    """`covlm sweep` shows the leaderboard tables in the terminal as `covlm eval` does."""
    from pathlib import Path

    import covlm_mj.experiments.sweep as sweep_module
    from covlm_mj.evaluation.results import INFRACTIONS_CAPTION, LEADERBOARD_CAPTION

    results = sweep_module.load_results(Path(OLD_EVAL))
    report = sweep_module.SweepReport("local", [], results, [tmp_path / "metrics.md"])
    monkeypatch.setattr(sweep_module, "run_sweep", lambda cfg, log: report)
    result = runner.invoke(app, ["sweep", "--methods", "mrl", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert LEADERBOARD_CAPTION in result.output and INFRACTIONS_CAPTION in result.output
    assert "DS" in result.output and "blocked/km" in result.output and "wrote" in result.output


def test_a_usage_error_is_one_line_naming_the_commands_help():
    """A bad option value: one `error:` line on stderr with the subcommand's --help, exit status 2."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "covlm_mj.cli.main", "drive", "--episodes", "0"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "(see covlm drive --help)" in done.stderr
