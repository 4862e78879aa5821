"""`covlm sweep`: jobs on local processes and Ray, combined tables, restarts, retries and bad input."""

from __future__ import annotations

import csv
import json
import os
import shutil
import sys
from functools import partial
from pathlib import Path

import pytest
from test_eval import short_routes  # noqa: F401 - a fixture: three short town03 eval routes
from test_train import TINY
from typer.testing import CliRunner

import covlm_mj.experiments.sweep as sweep_module
from covlm_mj.cli.main import app
from covlm_mj.experiments.engines import resolve_engine
from covlm_mj.experiments.sweep import Job, parse_seeds, run_job, split_list

runner = CliRunner()


def sweep_args(out: Path, routes: Path, methods: str = "mrl", seeds: str = "0-1", *extra: str) -> list[str]:
    """A tiny sweep: 128 steps per run, one short eval episode on town03."""
    sets = [a for s in [*TINY, "run.checkpoint_every=128"] for a in ("--set", s)]
    return [
        "sweep", "--methods", methods, "--seeds", seeds, "--towns", "town03", "--routes", str(routes),
        "--episodes", "1", "--timesteps", "128", "--out", str(out), *sets, *extra,
    ]  # fmt: skip


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def swept(tmp_path_factory, short_routes) -> tuple[Path, list[str]]:  # noqa: F811
    """A finished two-job local sweep (mrl, seeds 0 and 1) and the arguments that ran it."""
    args = sweep_args(
        tmp_path_factory.mktemp("sweep") / "out", short_routes, "mrl", "0-1", "--engine", "local"
    )
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "engine: local" in result.output and "by method" in result.output
    return Path(args[args.index("--out") + 1]), args


def test_local_sweep_combines_the_jobs_eval_files(swept):
    out, _ = swept
    combined = json.loads((out / "metrics.json").read_text())
    rows = read_csv(out / "episodes.csv")
    assert [e["run"] for e in combined["evaluations"]] == ["mrl-seed0", "mrl-seed1"]
    for evaluation in combined["evaluations"]:
        job_dir = out / "runs" / evaluation["run"] / "eval"
        (own,) = json.loads((job_dir / "metrics.json").read_text())["evaluations"]
        assert evaluation == own
        own_rows = read_csv(job_dir / "episodes.csv")
        mine = [r for r in rows if r["run"] == evaluation["run"]]
        assert [{k: r[k] for k in own_rows[0]} for r in mine] == own_rows
    (group,) = combined["methods"]
    assert group["seeds"] == 2 and group["runs"] == ["mrl-seed0", "mrl-seed1"]
    paper = (out / "metrics.md").read_text().split("Outcomes")[0]
    assert paper.count("| mrl |") == 3 and (out / "metrics.png").is_file()
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["engine"] == "local" and meta["commit"] and meta["finished"]
    assert [(j["name"], j["status"], j["attempts"], j["train"]) for j in meta["jobs"]] == [
        ("mrl-seed0", "done", 1, "trained"),
        ("mrl-seed1", "done", 1, "trained"),
    ]
    assert all(j["wall_s"] > 0 for j in meta["jobs"])


def test_restart_skips_finished_jobs_and_continues_the_others(swept, tmp_path):
    source, args = swept
    out = tmp_path / "out"
    shutil.copytree(source, out)
    args = [out.as_posix() if a == str(source) else a for a in args]
    runs = out / "runs"
    stamps = {p: p.stat().st_mtime_ns for p in runs.glob("*/*") if p.name in ("done.json", "model.zip")}
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "2 skipped (done), 0 to run" in result.output and "by method" in result.output
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert [j["status"] for j in json.loads((out / "sweep.json").read_text())["jobs"]] == ["skipped"] * 2
    # seed 0: trained but not evaluated -> evaluated only; seed 1: only a checkpoint -> resumed from it
    (runs / "mrl-seed0" / "done.json").unlink()
    (runs / "mrl-seed1" / "done.json").unlink()
    (runs / "mrl-seed1" / "model.zip").unlink()
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "0 skipped (done), 2 to run" in result.output
    jobs = json.loads((out / "sweep.json").read_text())["jobs"]
    assert [(j["status"], j["train"]) for j in jobs] == [("done", "reused"), ("done", "resumed")]
    assert (runs / "mrl-seed0" / "model.zip").stat().st_mtime_ns == stamps[runs / "mrl-seed0" / "model.zip"]
    assert (runs / "mrl-seed1" / "model.zip").is_file() and (runs / "mrl-seed1" / "done.json").is_file()
    # another training config in the same folder is refused before anything runs
    longer = [*args[: args.index("--timesteps") + 1], "256", *args[args.index("--timesteps") + 2 :]]
    result = runner.invoke(app, longer)
    assert result.exit_code == 2 and "run.timesteps: 128 -> 256" in result.output, result.output


def flaky_job(job: Job) -> dict:
    """Seed 0's process dies on its first attempt (then it runs), seed 1 raises on every attempt."""
    flag = job.run_dir.parent.parent / f"tried-{job.name}"
    first = not flag.exists()
    flag.write_text("tried")
    if job.seed == 1:
        raise RuntimeError("injected failure, every attempt")
    if first:
        os._exit(3)
    return run_job(job)


def test_failed_jobs_are_retried_once_then_reported(tmp_path, short_routes, monkeypatch):  # noqa: F811
    monkeypatch.setattr(sweep_module, "run_sweep", partial(sweep_module.run_sweep, job_fn=flaky_job))
    out = tmp_path / "out"
    result = runner.invoke(
        app, sweep_args(out, short_routes, "rl", "0-1", "--engine", "local", "--parallel", "2")
    )
    assert result.exit_code == 1, result.output
    assert "failed rl-seed0 (attempt 1): the job's process died" in result.output
    assert "failed rl-seed1 (attempt 1): RuntimeError: injected failure, every attempt; retrying" in (
        result.output
    )
    assert "FAILED rl-seed1 after 2 attempts: RuntimeError: injected failure, every attempt" in result.output
    assert "failed: rl-seed1" in result.output.splitlines()[-1]
    jobs = {j["name"]: j for j in json.loads((out / "sweep.json").read_text())["jobs"]}
    assert [(jobs[n]["status"], jobs[n]["attempts"]) for n in ("rl-seed0", "rl-seed1")] == [
        ("done", 2),
        ("failed", 2),
    ]
    evaluations = json.loads((out / "metrics.json").read_text())["evaluations"]
    assert [e["run"] for e in evaluations] == ["rl-seed0"]  # the tables of the jobs that finished
    assert not (out / "runs" / "rl-seed1" / "done.json").exists()


def test_ray_engine_runs_a_job_on_local_ray(tmp_path, short_routes):  # noqa: F811
    pytest.importorskip("ray")
    out = tmp_path / "out"
    result = runner.invoke(
        app, sweep_args(out, short_routes, "rl", "0", "--engine", "ray", "--parallel", "2")
    )
    assert result.exit_code == 0, result.output
    assert "engine: ray" in result.output and "done rl-seed0" in result.output
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["engine"] == "ray" and meta["jobs"][0]["status"] == "done"
    assert json.loads((out / "metrics.json").read_text())["evaluations"][0]["run"] == "rl-seed0"


def test_seed_and_method_lists():
    assert parse_seeds("0,1,2") == parse_seeds("0-2") == (0, 1, 2)
    assert parse_seeds("4, 0-1,1") == (4, 0, 1)
    assert split_list(["rl,mrl", "covlm", "rl"]) == ("rl", "mrl", "covlm")


def test_bad_input_gives_one_clear_error_line(tmp_path, monkeypatch):
    base = ["sweep", "--out", str(tmp_path / "out")]
    cases = [
        (["--methods", "rl,ppo"], "unknown --methods 'ppo'; choose from rl, mrl, covlm"),
        (["--seeds", "0-x"], "bad --seeds '0-x' at '0-x'"),
        (["--seeds", "3-1"], "bad --seeds '3-1'"),
        (["--episodes", "0"], "--episodes must be >= 1, got 0"),
        (["--cpus-per-job", "0"], "--cpus-per-job must be >= 1"),
        (["--engine", "slurm"], "unknown --engine 'slurm'; choose one of auto, ray, local"),
        (["--engine", "local", "--address", "auto"], "needs the ray engine"),
        (["--towns", "town99"], "unknown town 'town99'"),
        (["--set", "ppo.n_stepz=3"], "unknown key(s)"),
    ]
    monkeypatch.setitem(sys.modules, "ray", None)  # as if the ray extra were not installed
    cases.append((["--engine", "ray"], "--engine ray: Ray is not installed; install it with pip install"))
    for args, message in cases:
        result = runner.invoke(app, [*base, *args])
        lines = result.output.strip().splitlines()
        assert result.exit_code == 2 and len(lines) == 1, (args, result.output)
        assert lines[0].startswith("error:") and message in lines[0], (args, result.output)
    assert resolve_engine("auto")[0] == "local"
    assert not (tmp_path / "out").exists()


def interrupted_job(job: Job) -> dict:
    """Seed 0 finishes; seed 1 is stopped as if by Ctrl-C."""
    if job.seed == 1:
        raise KeyboardInterrupt
    return run_job(job)


def test_a_stopped_sweep_still_writes_the_tables_of_its_finished_jobs(tmp_path, short_routes, monkeypatch):  # noqa: F811
    monkeypatch.setattr(sweep_module, "run_sweep", partial(sweep_module.run_sweep, job_fn=interrupted_job))
    out = tmp_path / "out"
    result = runner.invoke(
        app, sweep_args(out, short_routes, "rl", "0-1", "--engine", "local", "--parallel", "1")
    )
    assert result.exit_code == 130, result.output
    evaluations = json.loads((out / "metrics.json").read_text())["evaluations"]
    assert [e["run"] for e in evaluations] == ["rl-seed0"]
    record = json.loads((out / "sweep.json").read_text())
    assert "stopped" in record and "finished" not in record


def test_sigterm_stops_a_local_sweep_after_its_running_job_saves_a_checkpoint(tmp_path, short_routes):  # noqa: F811
    import signal
    import threading
    import time

    out = tmp_path / "out"
    args = sweep_args(out, short_routes, "mrl", "0", "--engine", "local", "--timesteps", "1000000")
    args[args.index("run.checkpoint_every=128")] = "run.checkpoint_every=1000000"  # no periodic checkpoint
    run_dir = out / "runs" / "mrl-seed0"

    def terminate_once_training() -> None:  # as `kill PID` would, to the sweep alone
        deadline = time.monotonic() + 120
        while not (run_dir / "tb").exists() and time.monotonic() < deadline:  # PPO's learn() has begun
            time.sleep(0.1)
        time.sleep(2.0)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=terminate_once_training, daemon=True).start()
    result = runner.invoke(app, args)
    assert result.exit_code == 143, result.output
    steps = json.loads((run_dir / "state.json").read_text())["num_timesteps"]
    assert 0 < steps < 1_000_000 and (run_dir / "checkpoint.zip").is_file()
    (record,) = json.loads((out / "sweep.json").read_text())["jobs"]
    assert record["status"] == "interrupted"
