"""Sweeps without a shared file system: run directories packed and unpacked, scratch folders, the checks a
node makes, CPUs per job, one sweep per folder, and a sweep on a two-node Ray cluster whose nodes have
scratch folders of their own."""

from __future__ import annotations

import fcntl
import io
import json
import os
import shutil
import sys
import tarfile
import threading
import time
from functools import partial
from pathlib import Path

import pytest
from test_eval import short_routes  # noqa: F401 - a fixture: three short town03 eval routes
from test_sweep import runner, sweep_args
from test_train import TINY

import covlm_mj.experiments.sweep as sweep_module
from covlm_mj.cli.main import app
from covlm_mj.experiments import transfer
from covlm_mj.experiments.sweep import Job, SweepConfig, plan_jobs, run_job, sweep_lock

FILES = {
    "config.yaml": "run:\n  out_dir: {home}\n",
    "episodes.csv": "episode,reward\n0,1.5\n",
    "eval/metrics.json": '{{"run_dir": "{here}", "model": "{here}/model.zip"}}',
    "tb/ppo_1/events": "binary-ish {here}",
    "state.json": '{{"timesteps": 128}}',
    "vecnormalize.pkl": "stats",
    "checkpoint.zip": "zip {here}",  # not a text file: left as it is
    "done.json": "{{}}",
}


def make_run(run_dir: Path, home: str = "/driver/out/runs") -> Path:
    for name, text in FILES.items():
        (run_dir / name).parent.mkdir(parents=True, exist_ok=True)
        (run_dir / name).write_text(text.format(here=run_dir, home=home))
    (run_dir / ".lock").write_text("held")
    (run_dir / ".state.json.tmp123").write_text("half")  # an atomic write in progress
    return run_dir


def test_a_run_directory_travels_as_a_tar_gz_with_its_paths_rewritten(tmp_path):
    here = make_run(tmp_path / "scratch" / "covlm-job-rl-seed0-x" / "rl-seed0")
    home = tmp_path / "out" / "runs" / "rl-seed0"
    blob = transfer.pack(here, (str(here), str(home)))
    with tarfile.open(fileobj=io.BytesIO(blob)) as tar:
        names = tar.getnames()
    # the checkpoint's files first, in the reverse of the order training writes them; no dot files
    assert names[:3] == ["state.json", "vecnormalize.pkl", "checkpoint.zip"]
    assert sorted(names) == sorted(FILES)
    home.mkdir(parents=True)
    (home / ".lock").write_text("the driver's")
    (home / "error.log").write_text("an earlier attempt's")  # not in the snapshot: removed
    (home / "old" / "eval").mkdir(parents=True)
    (home / "old" / "eval" / "x.csv").write_text("stale")
    assert sorted(transfer.unpack(blob, home)) == sorted(FILES)
    files = {p.relative_to(home).as_posix() for p in home.rglob("*") if p.is_file()}
    assert files == {*FILES, ".lock"} and not (home / "old").exists()
    assert (home / ".lock").read_text() == "the driver's"
    metrics = json.loads((home / "eval" / "metrics.json").read_text())
    assert metrics == {"run_dir": str(home), "model": f"{home}/model.zip"}
    assert (home / "checkpoint.zip").read_text() == f"zip {here}"
    assert (home / "config.yaml").read_text() == FILES["config.yaml"].format(home="/driver/out/runs")
    assert [p.name for p in home.parent.iterdir()] == ["rl-seed0"]  # no incoming folder left
    # a snapshot into a folder that does not exist yet (a job's first checkpoint)
    assert sorted(transfer.unpack(blob, tmp_path / "fresh" / "runs" / "rl-seed1")) == sorted(FILES)


def test_scratch_folders_are_removed_after_the_job_and_after_dead_jobs(tmp_path, monkeypatch):
    monkeypatch.setenv(transfer.SCRATCH_ENV, str(tmp_path / "node"))
    root = transfer.scratch_root()
    assert root == tmp_path / "node"
    dead, live, starting = (root / f"covlm-job-{n}" for n in ("dead", "live", "starting"))
    for folder in (dead, live, starting):
        folder.mkdir(parents=True)
    (dead / transfer.BUSY).touch()  # its job died: nothing holds the lock
    fd = os.open(live / transfer.BUSY, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)  # a live job (another open file: flock conflicts in one process too)
    try:
        with transfer.scratch_dir("rl-seed0") as scratch:
            assert scratch.parent == root and scratch.name.startswith("covlm-job-rl-seed0-")
            (scratch / "rl-seed0").mkdir()
            assert not dead.exists() and live.exists() and starting.exists()
            assert transfer.clean_node() == 0  # its own folder is locked
        assert not scratch.exists()
        with pytest.raises(RuntimeError), transfer.scratch_dir("rl-seed1") as scratch:
            raise RuntimeError("a failing job")
        assert not scratch.exists()
    finally:
        os.close(fd)
    assert transfer.clean_node() == 1 and not live.exists() and starting.exists()


def test_the_mailbox_keeps_the_newest_snapshot_of_each_attempt():
    box = transfer.Mailbox()
    box.put("rl-seed0", "a", 2, b"two")
    box.put("rl-seed0", "a", 1, b"one (late)")
    box.put("rl-seed0", "b", 1, b"retry")
    assert sorted(box.take()) == [("rl-seed0", "a", 2, b"two"), ("rl-seed0", "b", 1, b"retry")]
    assert box.take() == []


def test_a_node_without_the_drivers_files_or_versions_says_so(tmp_path):
    town = tmp_path / "mytown.yaml"
    town.write_text("town")
    transfer.check_inputs({str(town): transfer.file_digest(town)})
    with pytest.raises(FileNotFoundError, match="must be at the same path on every node"):
        transfer.check_inputs({str(tmp_path / "missing.yaml"): "0"})
    with pytest.raises(ValueError, match="differs from the driver's copy"):
        transfer.check_inputs({str(town): "0" * 64})
    here = transfer.package_versions()
    transfer.check_versions(here)
    with pytest.raises(RuntimeError, match=r"torch .* \(driver 0\.0\): install the same versions"):
        transfer.check_versions({**here, "torch": "0.0"})


def plan(routes: Path, *sets: str, cpus: int | None = None) -> Job:
    cfg = SweepConfig(
        methods=("rl",), towns=("town03",), routes=(str(routes),), sets=sets, cpus_per_job=cpus, out=Path("x")
    )
    (job,) = plan_jobs(cfg)
    return job


def test_cpus_per_job_default_to_the_processes_a_job_trains_in(short_routes):  # noqa: F811
    def cpus(job: Job) -> tuple[int, int, int, int]:
        return job.cpus, job.workers, job.cfg.run.update_threads, job.cfg.run.physics_threads

    assert cpus(plan(short_routes)) == (1, 1, 1, 1)  # the fast preset: 4 batched worlds in one process
    assert cpus(plan(short_routes, "run.worlds_per_process=2")) == (2, 2, 2, 1)  # 4 / 2 processes
    assert cpus(plan(short_routes, "run.n_envs=8", "run.worlds_per_process=2", cpus=8)) == (8, 8, 8, 2)
    assert cpus(plan(short_routes, "run.vectorize=subprocess", "run.n_envs=3")) == (3, 3, 3, 1)
    assert cpus(plan(short_routes, "run.physics_threads=3", cpus=2)) == (2, 2, 2, 3)  # --set wins
    assert cpus(plan(short_routes, cpus=2)) == (2, 2, 2, 2)


def test_one_sweep_at_a_time_in_a_folder(tmp_path):
    with sweep_lock(tmp_path):
        with pytest.raises(
            ValueError, match=rf"{tmp_path} is in use by another sweep \(pid {os.getpid()} on"
        ):
            with sweep_lock(tmp_path):
                pass
    with sweep_lock(tmp_path):  # free again
        pass


def crash_after_a_checkpoint(job: Job) -> dict:
    """Every attempt notes the scratch folder it ran in. rl-seed1's first attempt trains, sends the driver
    its run as it was at its last checkpoint (no final model yet), then its worker dies."""
    out = Path(job.cfg.run.out_dir).parent  # the driver's OUT: here the same disk, for this note only
    attempts = sorted(out.glob(f"ran-{job.name}-*"))
    (out / f"ran-{job.name}-{len(attempts)}").write_text(str(job.run_dir))
    if job.seed == 1 and not attempts:
        run_job(job)
        for name in ("model.zip", "done.json"):
            (job.run_dir / name).unlink()
        shutil.rmtree(job.run_dir / "eval")
        transfer.sync_now()
        os._exit(3)
    return run_job(job)


RUN_FILES = (
    *("model.zip", "checkpoint.zip", "vecnormalize.pkl", "state.json", "config.yaml", "episodes.csv"),
    *("curves.png", "provenance.json", "done.json", "eval/metrics.json", "eval/episodes.csv"),
)


@pytest.mark.slow
def test_a_sweep_on_two_nodes_with_their_own_scratch_folders(tmp_path, short_routes, monkeypatch):  # noqa: F811
    """Two Ray nodes of one CPU, each with its own scratch root; one job dies after its checkpoint reached
    the driver and resumes from it. OUT gets every job's files; the scratch folders are gone."""
    ray = pytest.importorskip("ray")
    from ray import cloudpickle  # Ray's own copy: the one that pickles the tasks
    from ray.cluster_utils import Cluster

    roots = {name: tmp_path / f"scratch-{name}" for name in ("head", "worker")}
    env = {name: {transfer.SCRATCH_ENV: str(root)} for name, root in roots.items()}
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "env_vars": env["head"]})
    cluster.add_node(num_cpus=1, env_vars=env["worker"])
    cluster.wait_for_nodes()
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import tests/
    monkeypatch.setattr(
        sweep_module, "run_sweep", partial(sweep_module.run_sweep, job_fn=crash_after_a_checkpoint)
    )
    out = tmp_path / "out"
    try:
        ray.init(address=cluster.address, logging_level="WARNING")
        args = sweep_args(out, short_routes, "rl", "0-1", "--engine", "ray", "--address", cluster.address)
        result = runner.invoke(app, args)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
        ray.shutdown()
        cluster.shutdown()
    assert result.exit_code == 0, result.output
    assert "failed rl-seed1 (attempt 1): " in result.output and "retrying" in result.output
    jobs = {j["name"]: j for j in json.loads((out / "sweep.json").read_text())["jobs"]}
    assert [(jobs[n]["status"], jobs[n]["attempts"], jobs[n]["train"]) for n in sorted(jobs)] == [
        ("done", 1, "trained"),
        ("done", 2, "resumed"),  # from the checkpoint that reached the driver before its worker died
    ]
    assert all("ray node" in j["node"] for j in jobs.values())
    # the first attempts ran at once, one on each node, in that node's scratch root
    first = [Path((out / f"ran-rl-seed{k}-0").read_text()) for k in (0, 1)]
    assert {p.parents[1] for p in first} == set(roots.values())
    for name in ("rl-seed0", "rl-seed1"):
        run = out / "runs" / name
        for file in RUN_FILES:
            assert (run / file).is_file(), (run, file)
        metrics = json.loads((run / "eval" / "metrics.json").read_text())
        assert metrics["run_dir"] == str(run) and metrics["model"] == str(run / "model.zip")
    evaluations = json.loads((out / "metrics.json").read_text())["evaluations"]
    assert [e["run"] for e in evaluations] == ["rl-seed0", "rl-seed1"]
    for root in roots.values():  # the crashed attempt's folder too (removed at the end of the sweep)
        assert root.is_dir() and list(root.iterdir()) == [], list(root.iterdir())
    rerun = runner.invoke(app, [*sweep_args(out, short_routes, "rl", "0-1", "--engine", "local")])
    assert rerun.exit_code == 0 and "2 skipped (done), 0 to run" in rerun.output, rerun.output


@pytest.mark.slow
def test_a_job_whose_node_is_lost_resumes_on_another_from_its_last_checkpoint(tmp_path, short_routes):  # noqa: F811
    """The worker node is removed once the job on it has sent its first checkpoint: the job is retried on
    the head node and resumes from that checkpoint, in the driver's OUT."""
    ray = pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    roots = {name: tmp_path / f"scratch-{name}" for name in ("head", "worker")}
    env = {name: {transfer.SCRATCH_ENV: str(root)} for name, root in roots.items()}
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "env_vars": env["head"]})
    worker = cluster.add_node(num_cpus=1, env_vars=env["worker"])
    cluster.wait_for_nodes()
    out, lines = tmp_path / "out", []
    cfg = SweepConfig(
        methods=("rl",), seeds=(0, 1), towns=("town03",), routes=(str(short_routes),), episodes=1,
        timesteps=1280, sets=(*TINY, "run.checkpoint_every=128"), out=out, engine="ray",
        address=cluster.address,
    )  # fmt: skip
    sweep = threading.Thread(target=lambda: lines.append(sweep_module.run_sweep(cfg, log=lines.append)))
    try:
        ray.init(address=cluster.address, logging_level="WARNING")
        sweep.start()
        deadline = time.monotonic() + 60
        while not (found := list(roots["worker"].glob("covlm-job-*"))) and time.monotonic() < deadline:
            time.sleep(0.2)
        lost = found[0].name.split("-")[2] + "-" + found[0].name.split("-")[3]  # covlm-job-rl-seedK-XXXX
        while not (out / "runs" / lost / "state.json").is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert (out / "runs" / lost / "checkpoint.zip").is_file(), lines
        cluster.remove_node(worker)
        sweep.join(timeout=120)
    finally:
        ray.shutdown()
        cluster.shutdown()
    assert not sweep.is_alive() and isinstance(lines[-1], sweep_module.SweepReport), lines
    jobs = {j["name"]: j for j in json.loads((out / "sweep.json").read_text())["jobs"]}
    assert (jobs[lost]["status"], jobs[lost]["attempts"], jobs[lost]["train"]) == ("done", 2, "resumed"), (
        lines
    )
    assert "NodeDiedError" in jobs[lost]["error"]
    for name in jobs:
        assert all((out / "runs" / name / file).is_file() for file in RUN_FILES), name
    assert list(roots["head"].iterdir()) == []  # the lost node's folder went with it (here: left on disk)


def test_a_mailbox_that_fails_is_reported_once_and_counted(tmp_path, monkeypatch, capsys):
    """A dead mailbox actor: the first failed checkpoint prints one line, later ones are counted, and the
    same checkpoint is not resent at every poll."""
    monkeypatch.setattr(transfer, "SYNC_POLL_S", 0.01)
    syncer = transfer.Syncer(tmp_path, tmp_path, mailbox=None, name="rl-seed1", token="t")
    calls = []

    def dead_mailbox() -> None:
        calls.append(1)
        raise RuntimeError("The actor died unexpectedly before finishing this task.\n\tclass_name: Mailbox")

    monkeypatch.setattr(syncer, "send", dead_mailbox)
    syncer.start()
    for steps in (1, 2):  # two checkpoints
        (tmp_path / transfer.STATE).write_text(json.dumps({"num_timesteps": steps}) + " " * steps)
        deadline = time.monotonic() + 5
        while len(calls) < steps and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.05)  # more polls: the same checkpoint is not sent again
    syncer.stop()
    err = capsys.readouterr().err.splitlines()
    assert len(calls) == 2 and syncer.failures == 2
    assert err == [
        "covlm sweep: rl-seed1: cannot send a checkpoint (The actor died unexpectedly before finishing this "
        "task.); later checkpoints try again, failures are counted",
        "covlm sweep: rl-seed1: 2 checkpoint(s) not sent",
    ]
