"""Where sweep jobs run: Ray tasks (local Ray or a cluster) or spawned local processes.

Both engines have the same small interface: `submit(job)` while `has_slot()`, then `wait()` for the next
job to finish, as it happens, with its result or the exception that ended it (a crashed worker included).
`drive` keeps an engine busy, records each job and retries failures the same way for both engines.
"""

from __future__ import annotations

import multiprocessing
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

ENGINES = ("auto", "ray", "local")
RAY_HINT = "install it with pip install 'covlm-mj[ray]'"
CANCEL_WAIT_S = 120.0  # how long an interrupted Ray sweep waits for its tasks to save their checkpoints

JobFn = Callable[[Any], dict[str, Any]]
Finished = tuple[Any, "dict[str, Any] | BaseException", float]  # job, its record or error, wall seconds


def ray_available() -> bool:
    """Whether Ray can be imported (the optional `ray` extra)."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def resolve_engine(engine: str, address: str | None = None) -> tuple[str, str]:
    """The engine to use (`ray` or `local`) and why; a ValueError names a bad or unusable choice."""
    if engine not in ENGINES:
        raise ValueError(f"unknown --engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if engine == "local" and address is not None:
        raise ValueError(f"--address {address!r} needs the ray engine, not --engine local")
    has_ray = ray_available() if engine != "local" else False
    if engine == "ray" and not has_ray:
        raise ValueError(f"--engine ray: Ray is not installed; {RAY_HINT}, or use --engine local")
    if engine == "auto" and not has_ray:
        if address is not None:
            raise ValueError(f"--address {address!r} needs Ray, which is not installed; {RAY_HINT}")
        return "local", "auto: Ray is not installed, so local processes"
    if engine == "auto":
        return "ray", "auto: Ray is installed"
    return engine, "asked for"


def error_line(err: BaseException) -> str:
    """`Type: first line of the message`, of the job's own exception where Ray wrapped it."""
    cause = getattr(err, "cause", None)
    err = cause if isinstance(cause, BaseException) else err
    if isinstance(err, BrokenProcessPool):
        return "the job's process died (killed, out of memory or crashed)"
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0]}" if text else type(err).__name__


class LocalEngine:
    """Each job in its own spawned process (a one-worker pool per job, so that a crash fails that job
    only, and every job starts from a fresh interpreter), at most `parallel` at once."""

    name = "local"

    def __init__(self, job_fn: JobFn, parallel: int):
        """Nothing starts until the first submit."""
        self.job_fn, self.parallel = job_fn, max(parallel, 1)
        self.context = multiprocessing.get_context("spawn")
        self.running: dict[Future, tuple[Any, ProcessPoolExecutor, float]] = {}

    def has_slot(self) -> bool:
        """Whether another job may start now."""
        return len(self.running) < self.parallel

    def busy(self) -> bool:
        """Whether a job is still running."""
        return bool(self.running)

    def submit(self, job: Any) -> None:
        """Start `job` in a new process."""
        executor = ProcessPoolExecutor(max_workers=1, mp_context=self.context)
        self.running[executor.submit(self.job_fn, job)] = (job, executor, time.monotonic())

    def wait(self) -> Finished:
        """Block until a job finishes; its record, or the exception (or process death) that ended it."""
        done, _ = wait_futures(list(self.running), return_when=FIRST_COMPLETED)
        future = next(iter(done))
        job, executor, started = self.running.pop(future)
        try:
            outcome: dict[str, Any] | BaseException = future.result()
        except BaseException as err:  # noqa: BLE001 - a job's failure is data here, KeyboardInterrupt too
            outcome = err
        executor.shutdown(wait=True)
        return job, outcome, time.monotonic() - started

    def close(self) -> None:
        """Stop waiting for running jobs (each process still finishes what a Ctrl-C asked of it)."""
        for _, executor, _ in self.running.values():
            executor.shutdown(wait=False, cancel_futures=True)
        self.running.clear()


class RayEngine:
    """Jobs as Ray tasks of `cpus_per_job` CPUs each: a local Ray of `num_cpus` CPUs, or the cluster at
    `address`. Ray's own retries are off (the sweep retries once, the same way for both engines)."""

    name = "ray"

    def __init__(self, job_fn: JobFn, cpus_per_job: int, num_cpus: int, address: str | None = None):
        """Start (or join) Ray unless this process already did."""
        import ray

        self.ray = ray
        self.started = not ray.is_initialized()
        if self.started:
            local_cpus = None if address else num_cpus
            try:
                ray.init(
                    address=address, num_cpus=local_cpus, include_dashboard=False, logging_level="WARNING"
                )
            except (ConnectionError, RuntimeError) as err:
                where = f"join the Ray cluster at {address!r}" if address else "start a local Ray"
                raise ValueError(f"cannot {where}: {error_line(err)}") from None
        # a fresh worker process per job (max_calls=1), as with the local engine
        self.remote = ray.remote(num_cpus=cpus_per_job, max_retries=0, max_calls=1)(job_fn)
        self.running: dict[Any, tuple[Any, float]] = {}

    def has_slot(self) -> bool:
        """Always: Ray queues the tasks until CPUs are free."""
        return True

    def busy(self) -> bool:
        """Whether a task is still pending or running."""
        return bool(self.running)

    def submit(self, job: Any) -> None:
        """Queue `job` as a Ray task."""
        self.running[self.remote.remote(job)] = (job, time.monotonic())

    def wait(self) -> Finished:
        """Block until a task finishes; its record, or the task's error (a worker crash included)."""
        ready: list = []
        while not ready:  # short waits, so that a Ctrl-C reaches this process between them
            ready, _ = self.ray.wait(list(self.running), num_returns=1, timeout=1.0)
        job, started = self.running.pop(ready[0])
        try:
            outcome: dict[str, Any] | BaseException = self.ray.get(ready[0])
        except Exception as err:  # RayTaskError (wraps the job's exception), WorkerCrashedError, ...
            outcome = err
        return job, outcome, time.monotonic() - started

    def close(self) -> None:
        """Interrupt what still runs (a KeyboardInterrupt in each task, so that training saves its
        checkpoint), wait for that, then shut Ray down if this engine started it."""
        for ref in self.running:
            self.ray.cancel(ref)
        if self.running:
            self.ray.wait(list(self.running), num_returns=len(self.running), timeout=CANCEL_WAIT_S)
        self.running.clear()
        if self.started:
            self.ray.shutdown()


@dataclass
class JobRecord:
    """What happened to a job in this sweep (sweep.json's entries)."""

    name: str
    method: str
    seed: int
    run_dir: str
    status: str = "pending"  # pending, running, done, skipped, failed, interrupted
    attempts: int = 0
    wall_s: float = 0.0
    train: str | None = None  # trained, resumed or reused (an existing model.zip)
    train_s: float | None = None
    eval_s: float | None = None
    error: str | None = None


def drive(
    engine: LocalEngine | RayEngine,
    todo: deque,
    records: dict[str, JobRecord],
    retries: int,
    log: Callable[[str], Any],
    save: Callable[[], None],
) -> None:
    """Keep the engine busy with `todo`, record each job as it ends, retry failures; Ctrl-C stops it."""
    total, ended = len(todo), 0
    try:
        while todo or engine.busy():
            while todo and engine.has_slot():
                job = todo.popleft()
                rec = records[job.name]
                rec.status, rec.attempts = "running", rec.attempts + 1
                engine.submit(job)
                log(f"started {job.name} (attempt {rec.attempts})")
            save()
            job, outcome, wall = engine.wait()
            rec = records[job.name]
            rec.wall_s = round(rec.wall_s + wall, 2)
            if isinstance(outcome, KeyboardInterrupt):
                raise KeyboardInterrupt
            if isinstance(outcome, BaseException):
                rec.error = error_line(outcome)
                if rec.attempts <= retries:
                    log(f"failed {job.name} (attempt {rec.attempts}): {rec.error}; retrying")
                    rec.status = "pending"
                    todo.append(job)
                else:
                    ended += 1
                    rec.status = "failed"
                    log(f"[{ended}/{total}] FAILED {job.name} after {rec.attempts} attempts: {rec.error}")
            else:
                ended += 1
                rec.status = "done"  # error, if any, says why it took a second attempt
                rec.train, rec.train_s, rec.eval_s = outcome["train"], outcome["train_s"], outcome["eval_s"]
                log(
                    f"[{ended}/{total}] done {job.name} in {wall:.0f} s ({rec.train} {rec.train_s:.0f} s, "
                    f"eval {rec.eval_s:.0f} s)"
                )
            save()
    except KeyboardInterrupt:
        for rec in records.values():
            if rec.status in ("running", "pending") and rec.attempts:
                rec.status = "interrupted"
        save()
        raise
    finally:
        engine.close()
