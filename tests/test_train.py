"""Training runs end to end: run directory contents, checkpoints, resume mechanics and bad input."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
import torch as th
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.provenance import git_commit
from covlm_mj.semantics import BASE_CLASSES
from covlm_mj.training.callbacks import CHECKPOINT, NORMALIZE_STATS, STATE
from covlm_mj.training.config import ConfigError, resolve_config
from covlm_mj.training.train import GUIDANCE_RECORD, load_model, load_run, resume, train

TINY = [
    "run.n_envs=1",  # the fast preset's 4 subprocess envs are for throughput, not for tests
    "ppo.n_steps=128",
    "ppo.batch_size=64",
    "ppo.n_epochs=2",
    "ppo.net_arch=[32, 32]",
    "env.traffic.density=empty",
    "env.max_episode_steps=200",  # untrained policies stand still: evaluated episodes end in 20 s, not 45
]


def tiny_config(method: str, tmp_path, timesteps: int = 256, extra: list[str] | None = None):
    sets = [*TINY, f"run.timesteps={timesteps}", f"run.out_dir={tmp_path}", "run.checkpoint_every=128"]
    if method == "covlm":
        sets.append("guidance.embedding=hashing")  # the MiniLM path is covered by the embedding tests
    return resolve_config(method, "fast", sets=sets + (extra or []))


def test_covlm_run_directory_has_everything(tmp_path):
    run = train(tiny_config("covlm", tmp_path), progress=False)
    assert run.name.startswith("covlm-carla_town02-0-")  # the alias seen, named
    for name in (
        "config.yaml",
        "model.zip",
        CHECKPOINT,
        NORMALIZE_STATS,
        STATE,
        "episodes.csv",
        "curves.png",
    ):
        assert (run / name).is_file(), name
    assert any((run / "tb").rglob("events.out.tfevents*"))
    assert (run / "dialogues.jsonl").stat().st_size > 0
    cfg, model, venv = load_run(run)
    obs = venv.reset()
    assert set(obs) >= {"waypoints", "vehicle_measures", "meta_action", "plan_embedding"}
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (1, 2) and cfg.method == "covlm"
    venv.close()


def test_covlm_with_truncated_episodes_finishes(tmp_path):
    """Time-limit truncations make SB3 bootstrap from the terminal observation, guidance keys included."""
    run = train(tiny_config("covlm", tmp_path, extra=["env.max_episode_steps=15"]), progress=False)
    rows = (run / "episodes.csv").read_text().splitlines()[1:]
    assert len(rows) >= 256 // 15 and all(",timeout," in r for r in rows)
    assert json.loads((run / STATE).read_text())["num_timesteps"] == 256


def test_run_records_the_embedder_that_ran(tmp_path):
    run = train(tiny_config("covlm", tmp_path, timesteps=128), progress=False)
    record = json.loads((run / GUIDANCE_RECORD).read_text())
    assert record["backend"] == "seg" and record["embedder"] == "hashing"
    minilm = [s for s in TINY] + ["run.timesteps=128", f"run.out_dir={tmp_path}", "guidance.embedding=minilm"]
    run = train(resolve_config("covlm", "fast", sets=minilm), progress=False)
    record = json.loads((run / GUIDANCE_RECORD).read_text())
    assert record["embedder"] == "all-MiniLM-L6-v2" and record["embedding_dim"] == 384
    assert "minilm" in record["embedder_dir"].lower()


def test_cli_says_when_timesteps_round_up_to_whole_rollouts(tmp_path):
    run = tmp_path / "run"
    sets = [a for s in TINY for a in ("--set", s)]
    args = ["train", "--method", "mrl", "--timesteps", "100", "--run-dir", str(run), *sets]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "for 128 steps" in result.output
    assert "100 steps asked" in result.output and "rollouts of 128 steps" in result.output
    assert json.loads((run / STATE).read_text())["num_timesteps"] == 128


def test_rl_sees_the_segmentation_camera(tmp_path):
    """The fast preset's RL sees class counts per 4 x 4 cell; `env.seg_cell=1` gives the per-pixel ids."""
    run = train(tiny_config("rl", tmp_path, timesteps=128), progress=False)
    _, model, venv = load_run(run)
    assert model.observation_space["seg_grid"].shape == (BASE_CLASSES, 16, 32)  # lamps count as POLE
    assert model.policy.features_extractor.image_key == "seg_grid"
    venv.close()
    cfg = tiny_config("rl", tmp_path / "ids", timesteps=128, extra=["env.seg_cell=1"])
    _, model, venv = load_run(train(cfg, progress=False))
    assert model.observation_space["seg_camera"].shape == (1, 64, 128)
    venv.close()


def test_resume_continues_the_step_counter_and_keeps_state(tmp_path):
    cfg = tiny_config("mrl", tmp_path, timesteps=256)
    run = train(cfg, progress=False)
    saved = load_model(run / CHECKPOINT, cfg)
    stats_before = (run / NORMALIZE_STATS).read_bytes()
    # pretend the run was configured longer and had stopped at its checkpoint
    text = (run / "config.yaml").read_text().replace("timesteps: 256", "timesteps: 384")
    (run / "config.yaml").write_text(text)
    resume(run, progress=False)
    assert json.loads((run / STATE).read_text())["num_timesteps"] == 384
    sessions = json.loads((run / "provenance.json").read_text())["sessions"]  # the start, then the resume
    assert len(sessions) == 2 and all(s["packages"]["stable-baselines3"] for s in sessions)
    assert sessions[0]["commit"] == git_commit()["commit"] and "python" in sessions[1]
    resumed = load_model(run / CHECKPOINT, cfg)
    assert resumed.num_timesteps == 384 and saved.num_timesteps == 256
    # the optimiser carried on from its saved moments (Adam's step count grew by one update's minibatches)
    steps_before = next(iter(saved.policy.optimizer.state.values()))["step"]
    steps_after = next(iter(resumed.policy.optimizer.state.values()))["step"]
    assert float(steps_after) == float(steps_before) + 2 * (128 // 64)
    assert (
        run / NORMALIZE_STATS
    ).read_bytes() != stats_before  # statistics kept updating from the saved ones
    assert not any(
        th.equal(a, b) for a, b in zip(saved.policy.parameters(), resumed.policy.parameters(), strict=True)
    )


def test_corrupt_or_mismatched_checkpoints_say_which_file(tmp_path):
    cfg = tiny_config("rl", tmp_path, timesteps=128)
    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="broken.zip"):
        load_model(bad, cfg)
    run = train(cfg, progress=False)
    with zipfile.ZipFile(run / "model.zip") as z:
        assert "policy.pth" in z.namelist()
    with pytest.raises(ConfigError, match="model.zip"):
        load_model(run / "model.zip", resolve_config("covlm", "fast"))
    with pytest.raises(ConfigError, match="not a run directory"):
        load_run(tmp_path)


def test_cli_train_bad_input_lists_the_choices(tmp_path):
    runner = CliRunner()
    result = runner.invoke(app, ["train", "--method", "sac", "--out-dir", str(tmp_path)])
    assert result.exit_code == 2 and "rl, mrl, covlm" in result.output
    result = runner.invoke(app, ["train", "--preset", "turbo", "--out-dir", str(tmp_path)])
    assert result.exit_code == 2 and "fast" in result.output and "paper" in result.output
    result = runner.invoke(app, ["train", "--backend", "gpt9", "--out-dir", str(tmp_path)])
    assert result.exit_code == 2 and "seg, oracle, hf, openai" in result.output


@pytest.mark.slow
def test_cli_train_covlm_4096_steps(tmp_path):
    """The issue's end-to-end run: `covlm train --method covlm --town seen --timesteps 4096`."""
    runner = CliRunner()
    args = ["train", "--method", "covlm", "--town", "seen", "--timesteps", "4096", "--out-dir", str(tmp_path)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    (run,) = tmp_path.iterdir()
    assert (run / "model.zip").is_file() and (run / "curves.png").is_file()
    assert np.isfinite(load_model(run / "model.zip", resolve_config("covlm", "fast")).num_timesteps)


def test_eval_prints_all_columns_and_files_agree_with_episodes(tmp_path):
    run = train(tiny_config("mrl", tmp_path, timesteps=128), progress=False)
    out = tmp_path / "eval"
    args = [
        "eval",
        "--model",
        str(run),
        "--town",
        "unseen",
        "--episodes",
        "2",
        "--density",
        "empty",
        "--out",
        str(out),
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    for column in ("SR", "TD", "AD", "RC", "SM", "SS", "CDM", "CDS", "RM", "RS"):
        assert f" {column} " in result.output
    metrics = json.loads((out / "metrics.json").read_text())
    rows = (out / "episodes.csv").read_text().splitlines()[1:]
    assert len(rows) == 2 and metrics["episodes"] == 2
    import csv

    episodes = list(csv.DictReader((out / "episodes.csv").open()))
    assert metrics["TD"] == pytest.approx(sum(float(e["distance_m"]) for e in episodes))
    assert "| mrl |" in (out / "metrics.md").read_text()
    bad = CliRunner().invoke(app, ["eval", "--model", str(run), "--episodes", "0"])
    assert bad.exit_code == 2 and "--episodes must be >= 1" in bad.output


def test_ctrl_c_saves_a_checkpoint_and_exits_cleanly(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    run = tmp_path / "run"
    sets = [a for s in TINY for a in ("--set", s)]
    cmd = [
        sys.executable,
        "-m",
        "covlm_mj.cli.main",
        "train",
        "--method",
        "mrl",
        "--timesteps",
        "100000",
        "--run-dir",
        str(run),
    ]
    proc = subprocess.Popen([*cmd, *sets], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not (run / "episodes.csv").exists():
        time.sleep(0.5)
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    output, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, output
    assert "checkpoint saved" in output and "Traceback" not in output
    state = json.loads((run / STATE).read_text())
    assert 0 < state["num_timesteps"] < 100000 and (run / CHECKPOINT).is_file()
    assert not (run / "model.zip").exists()  # an interrupted run leaves a checkpoint, not a final model
