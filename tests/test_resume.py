"""Stopping and resuming: SIGTERM checkpoints, --resume with a new total, refused identity changes,
no half-made run directories."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest
from test_train import TINY, tiny_config
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.training import train as training
from covlm_mj.training.callbacks import CHECKPOINT, STATE
from covlm_mj.training.config import ConfigError, load_run_config

SETS = [a for s in TINY for a in ("--set", s)]


def steps(run) -> int:
    return json.loads((run / STATE).read_text())["num_timesteps"]


def start_training(run, timesteps: int = 100_000) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "covlm_mj.cli.main", "train", "--method", "mrl"]
    cmd += ["--timesteps", str(timesteps), "--run-dir", str(run), *SETS]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def wait_for_episodes(run, proc: subprocess.Popen) -> None:
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not (run / "episodes.csv").exists():
        time.sleep(0.5)
    time.sleep(2.0)


def test_sigterm_checkpoints_exits_143_and_resume_continues(tmp_path):
    run = tmp_path / "run"
    proc = start_training(run)
    wait_for_episodes(run, proc)
    proc.send_signal(signal.SIGTERM)
    output, _ = proc.communicate(timeout=120)
    assert proc.returncode == 143, output
    assert "interrupted by SIGTERM; checkpoint saved" in output and "Traceback" not in output
    stopped = steps(run)
    assert 0 < stopped < 100_000 and (run / CHECKPOINT).is_file() and not (run / "model.zip").exists()
    total = stopped + 128
    result = CliRunner().invoke(app, ["train", "--resume", str(run), "--timesteps", str(total)])
    assert result.exit_code == 0, result.output
    assert steps(run) == total and (run / "model.zip").is_file()
    assert load_run_config(run / "config.yaml").run.timesteps == total


def test_resume_extends_and_shortens(tmp_path):
    run = training.train(tiny_config("mrl", tmp_path, timesteps=256), progress=False)
    training.resume(run, progress=False, timesteps=384)  # longer than configured: trains on
    assert steps(run) == 384 and load_run_config(run / "config.yaml").run.timesteps == 384
    (run / "model.zip").unlink()
    training.resume(run, progress=False, timesteps=128)  # already past it: stops, writes the model
    assert steps(run) == 384 and (run / "model.zip").is_file()
    assert load_run_config(run / "config.yaml").run.timesteps == 128


def test_resume_refuses_a_changed_identity_unless_overridden(tmp_path):
    run = training.train(tiny_config("mrl", tmp_path, timesteps=128), progress=False)
    before = (run / "config.yaml").read_text()
    with pytest.raises(ConfigError, match=r"method: 'mrl' -> 'rl'.*--override"):
        training.resume_config(run, overrides={"method": "rl"})
    runner = CliRunner()
    for args in (["--method", "rl"], ["--town", "unseen"], ["--set", "ppo.n_epochs=3"], ["--lambda", "0.5"]):
        result = runner.invoke(app, ["train", "--resume", str(run), *args])
        assert result.exit_code == 2, result.output
        assert "would change what it is" in result.output and "--override" in result.output
        assert len(result.output.strip().splitlines()) == 1
    assert (run / "config.yaml").read_text() == before
    result = runner.invoke(app, ["train", "--resume", str(run), "--town", "seen"])  # the run's own value
    assert result.exit_code == 0, result.output
    args = ["train", "--resume", str(run), "--set", "ppo.n_epochs=3", "--timesteps", "256", "--override"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "changed: ppo.n_epochs: 2 -> 3" in result.output
    assert load_run_config(run / "config.yaml").ppo.n_epochs == 3 and steps(run) == 256


def test_failed_setup_leaves_no_run_directory(tmp_path):
    runner = CliRunner()
    run = tmp_path / "run"
    result = runner.invoke(app, ["train", "--run-dir", str(run), "--town", "atlantis", *SETS])
    assert result.exit_code == 2 and "atlantis" in result.output
    assert not run.exists()
    existing = tmp_path / "mine"
    existing.mkdir()
    (existing / "notes.txt").write_text("keep me")
    result = runner.invoke(app, ["train", "--run-dir", str(existing), "--town", "atlantis", *SETS])
    assert result.exit_code == 2 and sorted(p.name for p in existing.iterdir()) == ["notes.txt"]
    a_file = tmp_path / "file"
    a_file.write_text("")
    result = runner.invoke(app, ["train", "--run-dir", str(a_file), *SETS])
    assert result.exit_code == 2 and "is not a directory" in result.output


def test_wall_time_checkpoints(tmp_path):
    cfg = tiny_config("mrl", tmp_path, timesteps=256, extra=["run.checkpoint_every=100000"])
    import dataclasses

    cfg = dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, checkpoint_minutes=1e-9))
    from covlm_mj.training.callbacks import CheckpointEvery

    saves: list[int] = []
    original = CheckpointEvery._on_step

    def spy(self):
        before = (self.run_dir / STATE).stat().st_mtime_ns if (self.run_dir / STATE).exists() else None
        result = original(self)
        if (self.run_dir / STATE).exists() and (self.run_dir / STATE).stat().st_mtime_ns != before:
            saves.append(self.num_timesteps)
        return result

    CheckpointEvery._on_step = spy
    try:
        training.train(cfg, progress=False)
    finally:
        CheckpointEvery._on_step = original
    assert len(saves) >= 100  # every step is past a zero-length wall-time period
