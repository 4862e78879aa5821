"""Where sweep jobs run: Ray tasks (local Ray or a cluster) or spawned local processes.

Both engines have the same small interface: `submit(job)` while `has_slot()`, then `wait()` for the next
job to finish, as it happens, with its result or the exception that ended it (a crashed worker included).
`drive` keeps an engine busy, records each job and retries failures the same way for both engines.

Local jobs run in the sweep's OUT/runs; Ray jobs run in a scratch folder on their node and send their run
directories back through Ray (`transfer`), so a cluster needs no shared file system.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
import socket
import time
import uuid
from collections import deque
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from covlm_mj.training.callbacks import STOP_SIGNALS

ENGINES = ("auto", "ray", "local")
RAY_HINT = "install it with pip install 'covlm-mj[ray]'"
HEAD = "node:__internal_head__"  # the resource that Ray gives the head node only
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
        if isinstance(outcome, dict):
            outcome = {**outcome, "node": socket.gethostname()}
        return job, outcome, time.monotonic() - started

    def close(self, terminated: bool = False) -> None:
        """Stop waiting for running jobs. Each process still finishes what a Ctrl-C asked of it (the
        terminal sends it to the whole process group); after a SIGTERM, which reaches the sweep alone,
        pass it on to every job and wait until they have saved their checkpoints."""
        for _, executor, _ in self.running.values():
            if terminated:  # the job's training stops after its step and saves its checkpoint
                for process in list(getattr(executor, "_processes", {}).values()):
                    process.terminate()
            executor.shutdown(wait=terminated, cancel_futures=True)
        self.running.clear()


class RayEngine:
    """Jobs as Ray tasks of `job.cpus` CPUs each (`cpus_per_job` for a job without its own): a local Ray of
    `num_cpus` CPUs, or the cluster at `address`. Ray's own retries are off (the sweep retries once, the
    same way for both engines). Each task runs `transfer.remote_job`: the job in a scratch folder on its
    node, whose run directory comes back to the driver's `job.run_dir` at each checkpoint (through a
    `transfer.Mailbox` actor on the head node) and when the task ends."""

    name = "ray"

    def __init__(
        self,
        job_fn: JobFn,
        cpus_per_job: int,
        num_cpus: int,
        address: str | None = None,
        inputs: dict[str, str] | None = None,
    ):
        """Start (or join) Ray unless this process already did. `inputs`: the files given by path (towns,
        routes) with their sha256, which every node must have at the same path."""
        import ray

        from covlm_mj.experiments import transfer
        from covlm_mj.provenance import package_versions

        self.ray, self.transfer, self.job_fn = ray, transfer, job_fn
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
        self.expected = {"versions": package_versions(), "inputs": dict(inputs or {})}
        # a fresh worker process per job (max_calls=1), as with the local engine
        self.remote = ray.remote(num_cpus=cpus_per_job, max_retries=0, max_calls=1)(transfer.remote_job)
        self.mailbox = self._mailbox()
        self.running: dict[Any, tuple[Any, float]] = {}
        self.tokens: dict[str, tuple[str, int]] = {}  # job -> (its current attempt, last snapshot applied)

    def _mailbox(self) -> Any:
        """The snapshot mailbox, on the head node (which a cluster cannot lose and go on), else this one."""
        options: dict[str, Any] = {"num_cpus": 0, "max_restarts": 0}
        try:
            from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

            heads = [
                n["NodeID"] for n in self.ray.nodes() if n.get("Alive") and HEAD in n.get("Resources", {})
            ]
            node = heads[0] if heads else self.ray.get_runtime_context().get_node_id()
            options["scheduling_strategy"] = NodeAffinitySchedulingStrategy(node, soft=True)
        except Exception:  # noqa: BLE001 - Ray Client, or an older Ray: wherever Ray puts it
            pass
        return self.ray.remote(self.transfer.Mailbox).options(**options).remote()

    def has_slot(self) -> bool:
        """Always: Ray queues the tasks until CPUs are free."""
        return True

    def busy(self) -> bool:
        """Whether a task is still pending or running."""
        return bool(self.running)

    def submit(self, job: Any) -> None:
        """Queue `job` as a Ray task, with what the driver has of its run directory (to resume from)."""
        run_dir = Path(job.run_dir)
        blob = self.transfer.pack(run_dir) if run_dir.is_dir() and any(run_dir.iterdir()) else None
        token = uuid.uuid4().hex
        self.tokens[job.name] = (token, 0)
        cpus = getattr(job, "cpus", None)
        remote = self.remote.options(num_cpus=cpus) if cpus else self.remote
        ref = remote.remote(self.job_fn, job, blob, self.mailbox, token, self.expected)
        self.running[ref] = (job, time.monotonic())

    def collect(self) -> int:
        """Write the snapshots waiting in the mailbox into their jobs' run directories (those of a
        current attempt, newer than the last written); how many were written."""
        names = {job.name: job for job, _ in self.running.values()}
        written = 0
        try:
            waiting = self.ray.get(self.mailbox.take.remote())
        except self.ray.exceptions.RayActorError:  # its node was lost: jobs from now on use a new one
            self.mailbox = self._mailbox()
            return 0
        for name, token, seq, blob in waiting:
            current, last = self.tokens.get(name, ("", 0))
            if name in names and token == current and seq > last:
                self.transfer.unpack(blob, Path(names[name].run_dir))
                self.tokens[name] = (token, seq)
                written += 1
        return written

    def wait(self) -> Finished:
        """Block until a task finishes; its record, or the task's error (a worker crash included). The
        job's snapshots and final run directory are in its `run_dir` by then."""
        ready: list = []
        while not ready:  # short waits, so that a Ctrl-C reaches this process between them
            ready, _ = self.ray.wait(list(self.running), num_returns=1, timeout=1.0)
            self.collect()
        job, started = self.running[ready[0]]
        try:
            record, blob = self.ray.get(ready[0])
            self.transfer.unpack(blob, Path(job.run_dir))
            outcome: dict[str, Any] | BaseException = record
        except Exception as err:  # RayTaskError (wraps the job's exception), WorkerCrashedError, ...
            outcome = err
        del self.running[ready[0]]
        self.tokens.pop(job.name, None)
        return job, outcome, time.monotonic() - started

    def _clean_nodes(self, timeout: float = 30.0) -> None:
        """Remove the scratch folders that dead jobs (a worker killed, out of memory) left on the live
        nodes; a job that ends in any other way removes its own."""
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

        clean = self.ray.remote(num_cpus=0, max_retries=0)(self.transfer.clean_node)
        refs = [
            clean.options(
                scheduling_strategy=NodeAffinitySchedulingStrategy(n["NodeID"], soft=False)
            ).remote()
            for n in self.ray.nodes()
            if n.get("Alive")
        ]
        self.ray.wait(refs, num_returns=len(refs), timeout=timeout)

    def close(self, terminated: bool = False) -> None:
        """Interrupt what still runs (a KeyboardInterrupt in each task, so that training saves its
        checkpoint and sends it here), wait for that, clean the nodes' scratch folders, then shut Ray down
        if this engine started it. The same after Ctrl-C or SIGTERM (`terminated`)."""
        for ref in self.running:
            self.ray.cancel(ref)
        if self.running:
            self.ray.wait(list(self.running), num_returns=len(self.running), timeout=CANCEL_WAIT_S)
            with contextlib.suppress(Exception):
                self.collect()
        self.running.clear()
        with contextlib.suppress(Exception):
            self.ray.kill(self.mailbox)
        with contextlib.suppress(Exception):
            self._clean_nodes()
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
    node: str | None = None  # where its last attempt ran (a Ray node, or this host)


def drive(
    engine: LocalEngine | RayEngine,
    todo: deque,
    records: dict[str, JobRecord],
    retries: int,
    log: Callable[[str], Any],
    save: Callable[[], None],
) -> None:
    """Keep the engine busy with `todo`, record each job as it ends, retry failures; Ctrl-C or SIGTERM
    stops it, and its running jobs save their checkpoints first."""
    total, ended, terminated = len(todo), 0, False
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
                rec.node = outcome.get("node", rec.node)
                log(
                    f"[{ended}/{total}] done {job.name} in {wall:.0f} s ({rec.train} {rec.train_s:.0f} s, "
                    f"eval {rec.eval_s:.0f} s)"
                )
            save()
    except KeyboardInterrupt as err:
        terminated = getattr(err, "exit_code", 130) == STOP_SIGNALS[signal.SIGTERM]
        for rec in records.values():
            if rec.status in ("running", "pending") and rec.attempts:
                rec.status = "interrupted"
        save()
        raise
    finally:
        engine.close(terminated)
