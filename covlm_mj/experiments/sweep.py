"""Sweeps: train and evaluate every (method, seed) as a job, on Ray or in local processes, then one table.

Layout of a sweep folder OUT:

    OUT/sweep.json                 jobs, status, attempts, wall times, engine, commit (rewritten as jobs end)
    OUT/episodes.csv, metrics.*    every finished job's evaluations, by `eval_results.write_results`
    OUT/runs/<method>-seed<k>/     the job's training run (train.py's layout), plus
        eval/                      its evaluations (write_results again: episodes.csv, metrics.*)
        done.json                  written atomically once training and evaluation both finished
        error.log                  the traceback of its last failure, if any
    OUT/.sweep.lock                held (flock) by the sweep running in OUT: a second one is refused

Where jobs run: the local engine runs each in its own process, in OUT/runs/<job> itself; the Ray engine
runs each in a scratch folder on whichever node Ray picks and sends the run directory back to the driver
at every checkpoint and at the end (`covlm_mj.experiments.transfer`), so OUT looks the same either way and
a cluster needs no shared file system.

CPUs: a job asks for `cpus_per_job` CPUs, by default the processes its training runs (`job_processes`:
1 for the batched default of all worlds in one process, run.n_envs / run.worlds_per_process otherwise,
run.n_envs with run.vectorize=subprocess); its PPO update and physics threads are set to match (unless
`--set` says otherwise), so that jobs side by side do not oversubscribe a node.

Restarting the same command skips jobs whose done.json matches the current training config and eval
settings; a job with a final model.zip is only re-evaluated; a job with a checkpoint resumes from it
(`train.resume`); any other partial run directory is trained again from scratch. A run directory trained
with a different config is refused (use another OUT). A failed job (an exception, or its process or Ray
worker dying, its Ray node lost) is retried once, resuming from what the first attempt left (for Ray, what
reached the driver: its last checkpoint); a second sweep in the same OUT is refused (OUT/.sweep.lock), and
a run directory that another live process trains (`covlm train --resume` into it) fails its job.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import json
import os
import shutil
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch as th

from covlm_mj.atomic import atomic_write
from covlm_mj.evaluation.evaluate import evaluate_many
from covlm_mj.evaluation.results import Result, write_results
from covlm_mj.evaluation.rliable_stats import rliable_summary, write_rliable
from covlm_mj.evaluation.routes import routes_town
from covlm_mj.experiments.engines import JobRecord, LocalEngine, RayEngine, drive, resolve_engine
from covlm_mj.experiments.transfer import file_digest
from covlm_mj.owner_lock import describe, owner_lock
from covlm_mj.provenance import provenance
from covlm_mj.towns.registry import load_town
from covlm_mj.training import train as training
from covlm_mj.training.callbacks import CHECKPOINT, sigterm_interrupts
from covlm_mj.training.config import (
    METHODS,
    ConfigError,
    TrainConfig,
    load_run_config,
    parse_set,
    resolve_config,
)
from covlm_mj.training.rundir import run_lock
from covlm_mj.training.train import CONFIG, MODEL

DONE = "done.json"
SWEEP = "sweep.json"
EVAL_DIR = "eval"
ERROR_LOG = "error.log"
#: Config keys that may change between restarts without invalidating a run (where or how fast it runs).
UNCHECKED_KEYS = ("run.out_dir", "run.rollout_threads", "run.update_threads", "run.physics_threads")
LOCK = ".sweep.lock"


@dataclass(frozen=True)
class SweepConfig:
    """What a sweep trains and evaluates, where it writes, and how its jobs are run."""

    methods: tuple[str, ...] = METHODS
    seeds: tuple[int, ...] = (0,)
    out: Path = Path("runs/sweep")
    train_town: str = "seen"
    towns: tuple[str, ...] = ("seen", "unseen")  # evaluation towns
    timesteps: int | None = None  # None: the preset's
    preset: str = "fast"
    episodes: int = 10
    sets: tuple[str, ...] = ()  # `--set key.path=value`, for every job
    routes: tuple[str, ...] = ()  # eval-routes files used instead of the towns' shipped ones
    workers: int | None = None  # evaluation processes per job (None: cpus_per_job)
    engine: str = "auto"
    address: str | None = None  # a Ray cluster to join (None: start a local Ray)
    cpus_per_job: int | None = None  # None: each job's training processes (job_processes)
    parallel: int | None = None  # jobs at once (None: cores // the jobs' CPUs)
    retries: int = 1

    def __post_init__(self) -> None:
        """Reject bad values with one line that names the value and what is allowed."""
        unknown = [m for m in self.methods if m not in METHODS]
        if not self.methods or unknown:
            bad = repr(unknown[0]) if unknown else "none"
            raise ValueError(f"unknown --methods {bad}; choose from {', '.join(METHODS)}")
        if not self.seeds:
            raise ValueError("--seeds: give at least one seed, e.g. 0,1,2 or 0-2")
        if not self.towns:
            raise ValueError("--towns: give at least one evaluation town")
        checks = {
            "--episodes": self.episodes,
            "--cpus-per-job": 1 if self.cpus_per_job is None else self.cpus_per_job,
            "--timesteps": 1 if self.timesteps is None else self.timesteps,
            "--parallel": 1 if self.parallel is None else self.parallel,
            "--workers": 1 if self.workers is None else self.workers,
        }
        for name, value in checks.items():
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        if self.retries < 0:
            raise ValueError(f"retries must be >= 0, got {self.retries}")

    def jobs_at_once(self, cpus_per_job: int) -> int:
        """How many jobs of `cpus_per_job` CPUs run at the same time on this machine."""
        return self.parallel or max((os.cpu_count() or 1) // cpus_per_job, 1)


@dataclass(frozen=True)
class Job:
    """One (method, seed): train `cfg` into `run_dir`, evaluate it on `towns`, mark it done."""

    method: str
    seed: int
    run_dir: Path
    cfg: TrainConfig
    towns: tuple[str, ...]
    episodes: int
    routes: tuple[str, ...]
    workers: int
    cpus: int

    @property
    def name(self) -> str:
        """`<method>-seed<k>`, also the run name in the tables."""
        return self.run_dir.name

    @property
    def eval_dir(self) -> Path:
        """Where the job's evaluations are written."""
        return self.run_dir / EVAL_DIR

    def eval_spec(self) -> dict[str, Any]:
        """The evaluation settings a done marker must match."""
        return {"towns": list(self.towns), "episodes": self.episodes, "routes": list(self.routes)}


@dataclass
class SweepReport:
    """A finished sweep: the engine, every job's record, the gathered results and the files written."""

    engine: str
    records: list[JobRecord]
    results: list[Result] = field(default_factory=list)
    paths: list[Path] = field(default_factory=list)
    stats: dict[str, Any] | None = None  # rliable's statistics across the seeds (rliable_stats)

    @property
    def failed(self) -> list[JobRecord]:
        """The jobs that failed every attempt."""
        return [r for r in self.records if r.status == "failed"]


def parse_seeds(spec: str, option: str = "--seeds") -> tuple[int, ...]:
    """`0,1,2`, `0-2` or a mix (`0-2,5`) -> numbers in order, duplicates dropped (seeds, episodes)."""
    seeds: list[int] = []
    for part in (p.strip() for p in spec.split(",")):
        lo, sep, hi = part.partition("-")
        if not (lo.isdigit() and (hi.isdigit() if sep else True)) or (sep and int(hi) < int(lo)):
            raise ValueError(f"bad {option} {spec!r} at {part!r}; use numbers >= 0 as 0,1,2 or a range 0-2")
        seeds += range(int(lo), int(hi) + 1) if sep else [int(lo)]
    return tuple(dict.fromkeys(seeds))


def split_list(values: list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """Repeated options and comma lists alike: `["rl,mrl", "covlm"]` -> `("rl", "mrl", "covlm")`."""
    return tuple(dict.fromkeys(v.strip() for item in values for v in item.split(",") if v.strip()))


def _flat(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def config_difference(saved: dict[str, Any], wanted: dict[str, Any]) -> str | None:
    """The first config key (not one of UNCHECKED_KEYS) whose value differs, as `key: old -> new`."""
    a, b = _flat(json.loads(json.dumps(saved))), _flat(json.loads(json.dumps(wanted)))
    for key in sorted(set(a) | set(b)):
        if key not in UNCHECKED_KEYS and a.get(key) != b.get(key):
            return f"{key}: {a.get(key)!r} -> {b.get(key)!r}"
    return None


def _absolute(town: str) -> str:
    """A town given as a file path made absolute (names and aliases unchanged)."""
    return str(Path(town).resolve()) if Path(town).is_file() else town


def job_processes(cfg: TrainConfig) -> int:
    """The processes a job's training keeps busy: run.n_envs / run.worlds_per_process with batched worlds
    (1 when all worlds are in the training process, worlds_per_process 0), run.n_envs subprocesses."""
    run = cfg.run
    if run.vectorize == "batched":
        return run.n_envs // (run.worlds_per_process or run.n_envs)
    return run.n_envs


def path_inputs(cfg: SweepConfig) -> dict[str, str]:
    """The files given by path that jobs read (towns, eval routes): absolute path -> sha256."""
    paths = [t for t in (cfg.train_town, *cfg.towns) if Path(t).is_file()] + [r for r in cfg.routes]
    return {str(Path(p).resolve()): file_digest(p) for p in paths}


def plan_jobs(cfg: SweepConfig) -> list[Job]:
    """Every job, its config resolved and checked (towns, routes, an existing run's config) up front."""
    for town in (cfg.train_town, *cfg.towns):
        load_town(town)
    evaluated = {load_town(t).name for t in cfg.towns}
    for path in cfg.routes:
        if not Path(path).is_file():
            raise ValueError(f"--routes {path}: no such file")
        if routes_town(path) not in evaluated:
            raise ValueError(
                f"{path}: eval routes of town {routes_town(path)!r}, which is not evaluated here"
            )
    runs = cfg.out.resolve() / "runs"  # absolute: workers (Ray's above all) may run in another folder
    towns = tuple(_absolute(t) for t in cfg.towns)
    jobs = []
    given = parse_set(list(cfg.sets)).get("run")  # threads set by --set are left as they are
    given = given if isinstance(given, dict) else {}
    for method in cfg.methods:
        for seed in cfg.seeds:
            run: dict[str, Any] = {"seed": seed, "out_dir": str(runs)}
            if cfg.timesteps is not None:
                run["timesteps"] = cfg.timesteps
            overrides = {"env": {"town": _absolute(cfg.train_town)}, "run": run}
            train_cfg = resolve_config(method, cfg.preset, overrides, list(cfg.sets))
            processes = job_processes(train_cfg)
            cpus = cfg.cpus_per_job or processes
            threads = {"update_threads": cpus, "physics_threads": max(cpus // processes, 1)}
            threads = {k: v for k, v in threads.items() if k not in given}
            train_cfg = dataclasses.replace(train_cfg, run=dataclasses.replace(train_cfg.run, **threads))
            routes = tuple(str(Path(r).resolve()) for r in cfg.routes)
            workers = cfg.workers or cpus
            run_dir = runs / f"{method}-seed{seed}"
            job = Job(method, seed, run_dir, train_cfg, towns, cfg.episodes, routes, workers, cpus)
            _check_existing(job)
            jobs.append(job)
    return jobs


def _check_existing(job: Job) -> None:
    """Refuse a run directory trained (or being trained) with another config."""
    if not (job.run_dir / CONFIG).is_file():
        return
    try:
        saved = load_run_config(job.run_dir / CONFIG).to_dict()
    except ConfigError as err:
        raise ValueError(f"{err}; remove {job.run_dir} to train that job again") from None
    diff = config_difference(saved, job.cfg.to_dict())
    if diff is not None:
        raise ValueError(
            f"{job.run_dir} was trained with another config ({diff}); use another --out or remove it"
        )


def is_done(job: Job) -> dict[str, Any] | None:
    """The job's done marker when it matches the job (config and eval settings) and its files exist."""
    try:
        data = json.loads((job.run_dir / DONE).read_text())
    except (OSError, ValueError):
        return None
    files = all((job.eval_dir / n).is_file() for n in ("episodes.csv", "metrics.json"))
    same = data.get("eval") == job.eval_spec() and not config_difference(
        data.get("config", {}), job.cfg.to_dict()
    )
    return data if files and same else None


def _train_phase(job: Job) -> str:
    """Reuse a final model, resume from a checkpoint, or train from scratch; says which."""
    if (job.run_dir / MODEL).is_file() and (job.run_dir / CONFIG).is_file():
        return "reused"
    if (job.run_dir / CHECKPOINT).is_file() and (job.run_dir / CONFIG).is_file():
        training.resume(job.run_dir, progress=False)
        return "resumed"
    if job.run_dir.exists():
        with run_lock(job.run_dir):  # not a run that a live process (another sweep) is training
            shutil.rmtree(job.run_dir)  # a run that stopped before its first checkpoint: nothing to keep
    training.train(job.cfg, run_dir=job.run_dir, progress=False)
    return "trained"


def run_job(job: Job) -> dict[str, Any]:
    """Train (or resume, or reuse) and evaluate one job, then write its done.json; returns that record.

    Runs in a worker process (Ray task or spawned process) with torch limited to the job's CPUs."""
    th.set_num_threads(job.cpus)
    try:
        start = time.monotonic()
        phase = _train_phase(job)
        trained = time.monotonic()
        shutil.rmtree(job.eval_dir, ignore_errors=True)  # no stale files of other eval settings
        results = evaluate_many(
            [job.run_dir],
            job.towns,
            job.episodes,
            routes=list(job.routes),
            workers=job.workers,
            out=job.eval_dir,
        )
        write_results(job.eval_dir, results)
        record = {
            "job": job.name,
            "method": job.method,
            "seed": job.seed,
            "train": phase,
            "train_s": round(trained - start, 2),
            "eval_s": round(time.monotonic() - trained, 2),
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
            "eval": job.eval_spec(),
            "config": job.cfg.to_dict(),
        }
        atomic_write(job.run_dir / DONE, lambda p: Path(p).write_text(json.dumps(record, indent=2)))
        (job.run_dir / ERROR_LOG).unlink(missing_ok=True)  # an earlier attempt's failure, now stale
        return record
    except BaseException:
        atomic_write(job.run_dir / ERROR_LOG, lambda p: Path(p).write_text(traceback.format_exc()))
        raise


def _value(text: str) -> Any:
    """A CSV cell back to the value write_results wrote (None, bool, int, float or the string)."""
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def load_results(eval_dir: Path) -> list[Result]:
    """A job's evaluations read back from its write_results files: (episode rows, metrics) pairs."""
    evaluations = json.loads((eval_dir / "metrics.json").read_text())["evaluations"]
    with (eval_dir / "episodes.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    out = []
    for m in evaluations:
        mine = [r for r in rows if r["run"] == m["run"] and r["town"] == m["town"]]
        out.append(([{k: _value(v) for k, v in r.items() if k not in ("run", "method")} for r in mine], m))
    return out


def _write_sweep_json(cfg: SweepConfig, engine: str, why: str, meta: dict, records: list[JobRecord]) -> None:
    data = {
        **meta,
        "engine": engine,
        "engine_reason": why,
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in dataclasses.asdict(cfg).items()},
        "jobs": [dataclasses.asdict(r) for r in records],
    }
    atomic_write(cfg.out / SWEEP, lambda p: Path(p).write_text(json.dumps(data, indent=2)))


def _make_engine(
    name: str, cfg: SweepConfig, job_fn: Callable[[Job], dict], cpus: int
) -> LocalEngine | RayEngine:
    if name == "ray":
        return RayEngine(job_fn, cpus, cfg.jobs_at_once(cpus) * cpus, cfg.address, path_inputs(cfg))
    return LocalEngine(job_fn, cfg.jobs_at_once(cpus))


def _sweep_refusal(out: Path) -> Callable[[dict | None], ValueError]:
    def refuse(owner: dict | None) -> ValueError:
        who = describe(owner) if owner is not None else "a process that is starting up"
        return ValueError(f"{out} is in use by another sweep ({who}); wait for it, or stop it")

    return refuse


def sweep_lock(out: Path) -> contextlib.AbstractContextManager[None]:
    """Hold OUT/.sweep.lock for the block (an owner lock, `covlm_mj.owner_lock`): one sweep at a time in a
    folder; a second one, in this process or another, is refused with a ValueError naming the first."""
    return owner_lock(out / LOCK, _sweep_refusal(out))


def run_sweep(
    cfg: SweepConfig, log: Callable[[str], Any] = print, job_fn: Callable[[Job], dict] = run_job
) -> SweepReport:
    """Run every job not already done (retrying a failed one `cfg.retries` times), then write the
    combined tables of all finished jobs to cfg.out. `job_fn` must be importable by the workers."""
    engine_name, why = resolve_engine(cfg.engine, cfg.address)
    jobs = plan_jobs(cfg)
    cfg.out.mkdir(parents=True, exist_ok=True)
    with sweep_lock(cfg.out):
        return _run_sweep(cfg, jobs, engine_name, why, log, job_fn)


def _run_sweep(
    cfg: SweepConfig,
    jobs: list[Job],
    engine_name: str,
    why: str,
    log: Callable[[str], Any],
    job_fn: Callable[[Job], dict],
) -> SweepReport:
    meta = {**provenance(), "started": time.strftime("%Y-%m-%dT%H:%M:%S")}
    records = {j.name: JobRecord(j.name, j.method, j.seed, str(j.run_dir)) for j in jobs}
    todo: deque[Job] = deque()
    for job in jobs:
        done = is_done(job)
        if done is None:
            todo.append(job)
            continue
        rec = records[job.name]
        rec.status = "skipped"
        rec.train, rec.train_s, rec.eval_s = done["train"], done["train_s"], done["eval_s"]
    skipped = len(jobs) - len(todo)
    log(f"engine: {engine_name} ({why}); {len(jobs)} jobs: {skipped} skipped (done), {len(todo)} to run")
    cpus = max(j.cpus for j in jobs)
    if todo:
        each = sorted({j.cpus for j in todo})
        log(f"{'/'.join(map(str, each))} CPU(s) per job (--cpus-per-job; default: its training processes)")
    save = lambda: _write_sweep_json(cfg, engine_name, why, meta, list(records.values()))  # noqa: E731
    save()
    stopped = True
    try:
        if todo:
            engine = _make_engine(engine_name, cfg, job_fn, cpus)
            with sigterm_interrupts():  # installed after Ray's own handlers, restored after the jobs
                drive(engine, todo, records, cfg.retries, log, save)
        stopped = False
    finally:  # the finished jobs' tables are written even when Ctrl-C (or a crash) stops the sweep
        report = SweepReport(engine_name, list(records.values()))
        for job in jobs:
            if records[job.name].status in ("done", "skipped"):
                report.results += load_results(job.eval_dir)
        if report.results:
            report.stats = rliable_summary(report.results, first="covlm")
            report.paths = write_results(cfg.out, report.results) + write_rliable(cfg.out, report.stats)
        meta["stopped" if stopped else "finished"] = time.strftime("%Y-%m-%dT%H:%M:%S")
        save()
    report.paths.append(cfg.out / SWEEP)
    return report
