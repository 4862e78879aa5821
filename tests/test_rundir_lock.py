"""One trainer per run directory: a second `covlm train` (new run or --resume) into a directory that a live
process trains is refused with one line naming that process; a lock left by a killed process blocks
nothing (the kernel drops an flock with its process)."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from test_train import TINY
from typer.testing import CliRunner

from covlm_mj import owner_lock
from covlm_mj.cli.main import app
from covlm_mj.training.callbacks import CHECKPOINT, STATE
from covlm_mj.training.config import ConfigError
from covlm_mj.training.rundir import CONFIG, LOCK, fresh_run_dir, run_lock

SETS = [a for s in TINY for a in ("--set", s)]
CLI = [sys.executable, "-m", "covlm_mj.cli.main"]


def hold_lock(run: Path) -> subprocess.Popen:
    """Another process that takes `run`'s lock, says so, and keeps it until it is killed."""
    code = textwrap.dedent(
        f"""
        import sys, time
        from covlm_mj.training.rundir import run_lock
        with run_lock({str(run)!r}):
            print("locked", flush=True)
            time.sleep(600)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


def kill(proc: subprocess.Popen) -> None:
    proc.kill()  # SIGKILL: no handler, no clean-up; the lock file stays behind
    proc.wait(timeout=30)


def test_a_second_process_is_refused_naming_the_owner_until_the_owner_is_killed(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    owner = hold_lock(run)
    try:
        with pytest.raises(ConfigError) as refused, run_lock(run):
            pass
        message = str(refused.value)
        assert "\n" not in message
        assert f"pid {owner.pid} on host {socket.gethostname()}" in message
        assert "-c" in message and f"kill -TERM {owner.pid}" in message
        assert f"covlm train --resume {run}" in message
        # a new run into it is refused the same way, and nothing of the owner's is removed
        with contextlib.ExitStack() as session, pytest.raises(ConfigError, match=f"pid {owner.pid}"):
            with fresh_run_dir(run, session):
                pass
        assert run.is_dir() and (run / LOCK).is_file()
        (run / CONFIG).write_text("method: mrl\n")
        with pytest.raises(ConfigError, match=f"pid {owner.pid}"), fresh_run_dir(run):
            pass
    finally:
        kill(owner)
    assert (run / LOCK).is_file()  # stale: it names a dead process, and blocks nothing
    with run_lock(run):
        assert json.loads((run / LOCK).read_text())["pid"] == os.getpid()
    assert not (run / LOCK).exists() and not owner_lock.held()


def test_the_lock_is_reentrant_and_released_on_exceptions(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    with pytest.raises(KeyboardInterrupt), run_lock(run):
        with run_lock(run):  # the same process again (the CLI's lock around train.resume's own)
            pass
        assert (run / LOCK).is_file()
        raise KeyboardInterrupt  # what a SIGINT/SIGTERM checkpoint exit raises (TrainingInterrupted)
    assert not (run / LOCK).exists() and not owner_lock.held()
    with run_lock(run):  # free again
        pass


@pytest.mark.parametrize("existed", [False, True], ids=["new-dir", "empty-dir"])
def test_a_failed_set_up_removes_what_it_made_and_lets_go(tmp_path, existed):
    run = tmp_path / "parent" / "run"
    if existed:
        run.mkdir(parents=True)
    with contextlib.ExitStack() as session:
        with pytest.raises(RuntimeError), fresh_run_dir(run, session):
            assert (run / LOCK).is_file()
            (run / CONFIG).write_text("method: mrl\n")
            raise RuntimeError("set-up failed")
    assert not owner_lock.held()
    if existed:
        assert run.is_dir() and not list(run.iterdir())
    else:
        assert not (tmp_path / "parent").exists()


def test_training_holds_the_lock_past_set_up_and_lets_go_on_a_signal_stop(tmp_path, monkeypatch):
    from test_train import tiny_config

    from covlm_mj.training import train as training
    from covlm_mj.training.callbacks import TrainingInterrupted

    def learn(model, cfg, run_dir, *args, **kwargs):  # what _learn raises after SIGINT/SIGTERM's checkpoint
        assert json.loads((run_dir / LOCK).read_text())["pid"] == os.getpid()
        model.get_env().close()
        raise TrainingInterrupted(f"interrupted by SIGTERM; checkpoint saved in {run_dir}", 143)

    monkeypatch.setattr(training, "_learn", learn)
    run = tmp_path / "run"
    with pytest.raises(TrainingInterrupted):
        training.train(tiny_config("mrl", tmp_path, timesteps=128), run_dir=run, progress=False)
    assert (run / CONFIG).is_file() and not (run / LOCK).exists() and not owner_lock.held()  # kept; free


def steps(run: Path) -> int:
    return json.loads((run / STATE).read_text())["num_timesteps"]


def test_a_live_trainer_refuses_a_resume_and_a_killed_one_does_not(tmp_path):
    """End to end: `covlm train` in one process; `covlm train --resume` of its directory while it runs is
    one line naming it (exit 2); after a SIGKILL, --resume (and a sweep's retry) continues the run."""
    run = tmp_path / "run"
    cmd = [*CLI, "train", "--method", "mrl", "--timesteps", "100000", "--checkpoint-every", "128"]
    cmd += ["--run-dir", str(run), *SETS]
    log = (tmp_path / "first.log").open("w")  # a file, not a pipe: the progress bar would fill a pipe
    first = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and first.poll() is None and not (run / CHECKPOINT).is_file():
            time.sleep(0.2)
        assert first.poll() is None and (run / CHECKPOINT).is_file(), (tmp_path / "first.log").read_text()
        assert json.loads((run / LOCK).read_text())["pid"] == first.pid
        second = subprocess.run(
            [*CLI, "train", "--resume", str(run)], capture_output=True, text=True, timeout=120
        )
        assert second.returncode == 2, second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:"), second.stderr
        assert f"is being trained by another process: pid {first.pid} on host" in lines[0]
        assert "running: main.py train --method mrl --timesteps 100000" in lines[0], lines[0]
        assert "resuming" not in second.stdout
    finally:
        kill(first)
        log.close()
    assert (run / LOCK).is_file()  # left by the killed process
    stopped = steps(run)

    # a sweep retrying the job of a killed worker resumes it (here in a copy, with its stale lock file)
    import covlm_mj.experiments.sweep as sweep
    from covlm_mj.training.config import load_run_config

    retry = tmp_path / "retry"
    shutil.copytree(run, retry)
    text = (retry / CONFIG).read_text().replace("timesteps: 100000", f"timesteps: {stopped + 128}")
    (retry / CONFIG).write_text(text)
    cfg = load_run_config(retry / CONFIG)
    job = sweep.Job("mrl", 0, retry, cfg, ("seen",), 1, (), 1, 1)
    assert sweep._train_phase(job) == "resumed"
    assert (retry / "model.zip").is_file() and not (retry / LOCK).exists()

    result = CliRunner().invoke(app, ["train", "--resume", str(run), "--timesteps", str(stopped + 128)])
    assert result.exit_code == 0, result.output
    assert f"resuming {run} at step {stopped:,}" in result.output
    assert (run / "model.zip").is_file() and steps(run) >= stopped + 128
    assert not (run / LOCK).exists() and not owner_lock.held()
