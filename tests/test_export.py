"""`covlm export`: an evaluation-only copy of a run, a third of the size, that drives the same episodes."""

from __future__ import annotations

import json

from test_eval import run, short_routes  # noqa: F401  (fixtures)
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.evaluation.evaluate import evaluate, evaluate_many
from covlm_mj.provenance import git_commit


def test_the_exported_run_is_smaller_and_drives_the_same_episodes(run, short_routes, tmp_path):  # noqa: F811
    out = tmp_path / "shipped"
    result = CliRunner().invoke(app, ["export", str(run), "--out", str(out)])
    assert result.exit_code == 0, result.output
    record = json.loads((out / "export.json").read_text())
    assert record["model_bytes"] == (out / "model.zip").stat().st_size < 0.5 * record["source_model_bytes"]
    assert not (out / "checkpoint.zip").exists() and (out / "vecnormalize.pkl").is_file()
    original, _ = evaluate(run, "town03", 2, routes=short_routes)
    shipped, _ = evaluate(out, "town03", 2, routes=short_routes)
    assert shipped == original
    # where the policy came from travels with it, and every evaluation of it names that commit
    assert (out / "provenance.json").read_bytes() == (run / "provenance.json").read_bytes()
    assert record["exported_by"]["packages"]["torch"]
    metrics = evaluate_many([out], ["town03"], 1, routes=short_routes)[0][1]
    assert metrics["trained_at_commits"] == [git_commit()["commit"]]


def test_export_refuses_an_unfinished_run_and_a_used_directory(run, tmp_path):  # noqa: F811
    unfinished = tmp_path / "unfinished"
    unfinished.mkdir()
    (unfinished / "config.yaml").write_text((run / "config.yaml").read_text())
    (unfinished / "checkpoint.zip").write_bytes((run / "model.zip").read_bytes())
    for source, out, message in (
        (unfinished, tmp_path / "a", "no model.zip (an interrupted run)"),
        (run, run, "already holds a run"),
    ):
        result = CliRunner().invoke(app, ["export", str(source), "--out", str(out)])
        assert result.exit_code == 2 and message in result.output, result.output
