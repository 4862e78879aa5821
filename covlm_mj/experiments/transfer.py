"""A sweep's Ray jobs run in scratch folders on their nodes and send their run directories to the driver.

A job on another machine cannot write into the driver's OUT, and the driver cannot read that machine's
disk: without a shared file system, the run directories would stay scattered over the nodes. So each Ray
job (`remote_job`, run on whichever node Ray picks):

1. makes a scratch folder on its node, `$COVLM_SCRATCH` (else the node's temp dir, `$TMPDIR` or /tmp)
   `/covlm-job-<name>-XXXX/`, and unpacks into it what the driver already has of the run (a checkpoint to
   resume from, or a final model to evaluate again), sent along with the job as a tar.gz in memory;
2. trains and evaluates there (`sweep.run_job`, unchanged);
3. sends the run directory back through Ray: a snapshot to a `Mailbox` actor on the head node, which
   the driver empties every second, each time the training writes a checkpoint (its `state.json`
   changes) and once more if the job fails or is stopped, and the final directory, results included, as
   its return value;
4. deletes its scratch folder (one whose process died is removed by the next job on that node, and by
   the driver on every node at the end of the sweep: `clean_node`).

The driver writes every snapshot into OUT/runs/<job>/ (`unpack`: file by file, each atomically, done.json
last), so OUT ends up exactly as a local sweep leaves it, `covlm report OUT` and a rerun's skipping of
finished jobs work as before, and a job retried on another node after its node was lost resumes from the
last checkpoint that reached the driver (up to `run.checkpoint_every` steps or `run.checkpoint_minutes`
of training are lost, as with a crash). Paths to the scratch folder in the results' text files (an
evaluation's `run_dir` and `model`) are rewritten to the driver's run directory on the way.

Why through Ray and not a `--storage` URI (as Ray Train's storage_path): a small cluster usually has no
shared or object storage that every node can reach with the same credentials, and Ray already connects
every node to the driver. A run directory is small (about 9 MB for the fast preset: model and checkpoint;
a few MB more of episodes and sampled dialogues), so sending it through Ray's object store at each
checkpoint costs little. A shared file system or NFS still works (OUT is written by the driver alone);
object storage is not supported (no pyarrow here, and fsspec without s3fs/gcsfs reaches local paths
only). The local engine has no nodes to cross: its jobs run in OUT/runs directly.

What must be the same on every node: the package and its dependencies (checked: `check_versions`), and
town or eval-routes files given by path, which must exist at the same path on every node (checked:
`check_inputs`); towns given by name (shipped, procedural or in $COVLM_TOWNS_PATH) need nothing.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import io
import os
import shutil
import socket
import sys
import tarfile
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from covlm_mj.provenance import package_versions
from covlm_mj.training.callbacks import CHECKPOINT, NORMALIZE_STATS, STATE

SCRATCH_ENV = "COVLM_SCRATCH"  # a node's scratch root (default: its temp dir)
SCRATCH_PREFIX = "covlm-job-"
BUSY = ".busy"  # flock-ed by the job using a scratch folder: an unlocked one is a dead job's leftovers
SYNC_POLL_S = 2.0  # how often a job looks for a new checkpoint to send
#: Written by training in this order (callbacks.save_checkpoint); read in the reverse order, so that a
#: snapshot taken while a checkpoint is being written is one a crash at that moment could have left.
CHECKPOINT_FILES = (CHECKPOINT, NORMALIZE_STATS, STATE)
MARKERS = ("done.json",)  # land last on the driver: a run with its marker has every other file
TEXT_SUFFIXES = (".json", ".jsonl", ".yaml", ".yml", ".csv", ".md", ".txt", ".log", ".html")


def _files(run_dir: Path) -> list[str]:
    """The run's files as relative POSIX paths, without dot files (the lock, atomic writes' temp files)."""
    found = []
    for root, dirs, names in os.walk(run_dir):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        rel = Path(root).relative_to(run_dir)
        found += [(rel / n).as_posix() for n in sorted(names) if not n.startswith(".")]
    return found


def pack(run_dir: Path, rewrite: tuple[str, str] | None = None) -> bytes:
    """`run_dir`'s files as a tar.gz in memory (checkpoint files first, newest last: see CHECKPOINT_FILES);
    with `rewrite=(old, new)`, `old` is replaced by `new` in the text files (paths to the run)."""
    run_dir = Path(run_dir)
    names = _files(run_dir)
    first = [n for n in reversed(CHECKPOINT_FILES) if n in names]
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz", compresslevel=1) as tar:
        for name in [*first, *(n for n in names if n not in first)]:
            try:
                data = (run_dir / name).read_bytes()
                mtime = (run_dir / name).stat().st_mtime
            except FileNotFoundError:  # removed while packing (a temp file, eval/ being replaced)
                continue
            if rewrite is not None and Path(name).suffix in TEXT_SUFFIXES:
                data = data.replace(rewrite[0].encode(), rewrite[1].encode())
            info = tarfile.TarInfo(name)
            info.size, info.mtime, info.mode = len(data), mtime, 0o644
            tar.addfile(info, io.BytesIO(data))
    return buffer.getvalue()


def unpack(blob: bytes, run_dir: Path) -> list[str]:
    """Make `run_dir` hold exactly the snapshot's files (dot files, such as a lock, are kept): files that
    are not in it are removed first, then each file is replaced atomically, the checkpoint in the order
    training writes it and done.json last, so that a crash part way leaves a run the sweep can continue.
    Returns the snapshot's file names."""
    run_dir = Path(run_dir)
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    incoming = Path(tempfile.mkdtemp(prefix=f".{run_dir.name}.incoming-", dir=run_dir.parent))
    try:
        with tarfile.open(fileobj=io.BytesIO(blob), mode="r:gz") as tar:
            tar.extractall(incoming, filter="data")
        names = _files(incoming)
        if run_dir.is_dir():
            for stale in set(_files(run_dir)) - set(names):
                (run_dir / stale).unlink(missing_ok=True)
        last = [n for n in (*CHECKPOINT_FILES, *MARKERS) if n in names]
        for name in [*(n for n in names if n not in last), *last]:
            (run_dir / name).parent.mkdir(parents=True, exist_ok=True)
            os.replace(incoming / name, run_dir / name)
        for root, dirs, _ in os.walk(run_dir, topdown=False):  # folders emptied by the stale files
            for d in dirs:
                with contextlib.suppress(OSError):
                    (Path(root) / d).rmdir()
        return names
    finally:
        shutil.rmtree(incoming, ignore_errors=True)


def scratch_root() -> Path:
    """Where this node's jobs make their scratch folders: $COVLM_SCRATCH, else the temp dir."""
    return Path(os.environ.get(SCRATCH_ENV) or tempfile.gettempdir())


def _try_lock(path: Path) -> int | None:
    """An exclusive flock on `path` (created if missing), or None if another process holds it."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def clean_stale(root: Path) -> list[Path]:
    """Remove the scratch folders of jobs whose process died (their BUSY lock went with it)."""
    removed = []
    for folder in sorted(root.glob(f"{SCRATCH_PREFIX}*")):
        if not (folder / BUSY).is_file():
            continue  # being set up by a live job (or not ours)
        fd = _try_lock(folder / BUSY)
        if fd is not None:
            shutil.rmtree(folder, ignore_errors=True)
            os.close(fd)
            removed.append(folder)
    return removed


def clean_node() -> int:
    """`clean_stale` in this node's scratch root (a Ray task the driver runs on each node at the end)."""
    root = scratch_root()
    return len(clean_stale(root)) if root.is_dir() else 0


@contextlib.contextmanager
def scratch_dir(name: str, root: Path | None = None) -> Iterator[Path]:
    """A new scratch folder for job `name` under `root` (default: `scratch_root()`), locked while in use
    and removed after the block, however it ends; dead jobs' folders found there are removed first."""
    root = Path(root or scratch_root())
    root.mkdir(parents=True, exist_ok=True)
    clean_stale(root)
    folder = Path(tempfile.mkdtemp(prefix=f"{SCRATCH_PREFIX}{name}-", dir=root)).resolve()
    fd = _try_lock(folder / BUSY)
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)
        if fd is not None:
            os.close(fd)


class Mailbox:
    """A Ray actor on the head node: jobs put snapshots of their run directories, the driver takes
    them. Only the newest snapshot of each (job, attempt) is kept until taken."""

    def __init__(self) -> None:
        """An empty box."""
        self.box: dict[tuple[str, str], tuple[int, bytes]] = {}

    def put(self, name: str, token: str, seq: int, blob: bytes) -> None:
        """Keep snapshot `seq` of job `name`'s attempt `token` unless a newer one is waiting."""
        held = self.box.get((name, token))
        if held is None or held[0] < seq:
            self.box[(name, token)] = (seq, blob)

    def take(self) -> list[tuple[str, str, int, bytes]]:
        """Every waiting snapshot, as (job, attempt token, sequence number, tar.gz); the box is emptied."""
        out = [(name, token, seq, blob) for (name, token), (seq, blob) in self.box.items()]
        self.box.clear()
        return out


class Syncer:
    """In a job: send the scratch run directory to the mailbox whenever a checkpoint is written."""

    def __init__(self, local: Path, home: Path, mailbox: Any, name: str, token: str):
        """Watch `local` (the scratch run directory); snapshots name `home` (the driver's) in their text."""
        self.local, self.home, self.mailbox, self.name, self.token = local, home, mailbox, name, token
        self.seq, self.sent = 0, self._signature()
        self.failures = 0  # checkpoints the mailbox did not take (the first one's error is printed)
        self.lock, self.stopping = threading.Lock(), threading.Event()
        self.thread = threading.Thread(target=self._watch, name=f"sync-{name}", daemon=True)

    def _signature(self) -> tuple[int, int, int] | None:
        try:
            st = (self.local / STATE).stat()
        except FileNotFoundError:
            return None
        return st.st_mtime_ns, st.st_size, st.st_ino

    def send(self) -> None:
        """Send a snapshot now and wait until the mailbox has it."""
        import ray

        with self.lock:
            signature = self._signature()
            self.seq += 1
            blob = pack(self.local, (str(self.local), str(self.home)))
            ray.get(self.mailbox.put.remote(self.name, self.token, self.seq, blob))
            self.sent = signature

    def _watch(self) -> None:
        while not self.stopping.wait(SYNC_POLL_S):
            signature = self._signature()
            if signature not in (None, self.sent):
                try:
                    self.send()
                except Exception as err:  # noqa: BLE001 - the next checkpoint tries again
                    self.sent = signature  # not this one again every poll
                    self.failures += 1
                    if self.failures == 1:
                        first = (str(err).splitlines() or [type(err).__name__])[0]
                        print(
                            f"covlm sweep: {self.name}: cannot send a checkpoint ({first}); "
                            "later checkpoints try again, failures are counted",
                            file=sys.stderr,
                        )

    def start(self) -> Syncer:
        """Start watching."""
        self.thread.start()
        return self

    def stop(self) -> None:
        """Stop watching (waits for a snapshot being sent)."""
        self.stopping.set()
        self.thread.join()
        if self.failures:
            print(f"covlm sweep: {self.name}: {self.failures} checkpoint(s) not sent", file=sys.stderr)


#: The running job's syncer in this worker process (one job per Ray worker: max_calls=1).
_ACTIVE: list[Syncer] = []


def sync_now() -> None:
    """Send the running job's run directory to the driver now (what a checkpoint triggers); nothing
    outside a Ray job."""
    for syncer in _ACTIVE:
        syncer.send()


def file_digest(path: str | Path) -> str:
    """sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def check_inputs(inputs: dict[str, str]) -> None:
    """Each file given by path (a town or eval routes) is on this node, with the driver's content."""
    for path, digest in inputs.items():
        where = f"node {socket.gethostname()}"
        if not Path(path).is_file():
            raise FileNotFoundError(
                f"{path}: not on {where}; a town or routes file given by path must be at the same path on "
                "every node (copy it there, or name a town in $COVLM_TOWNS_PATH on every node)"
            )
        if file_digest(path) != digest:
            raise ValueError(f"{path} on {where} differs from the driver's copy: copy the driver's there")


def check_versions(expected: dict[str, str | None]) -> None:
    """This node runs the driver's versions of the package and its key dependencies."""
    here = package_versions()
    differ = [f"{k} {here.get(k)} (driver {v})" for k, v in expected.items() if here.get(k) != v]
    if differ:
        raise RuntimeError(
            f"node {socket.gethostname()} has {', '.join(differ)}: install the same versions on every node"
        )


def node_name() -> str:
    """This machine and, in a Ray worker, its Ray node: `host (ray node 1a2b3c4d)`."""
    try:
        import ray

        node = ray.get_runtime_context().get_node_id()[:8]
    except Exception:  # noqa: BLE001 - not in Ray
        return socket.gethostname()
    return f"{socket.gethostname()} (ray node {node})"


def remote_job(
    job_fn: Callable[[Any], dict[str, Any]],
    job: Any,
    blob: bytes | None,
    mailbox: Any,
    token: str,
    expected: dict[str, Any],
) -> tuple[dict[str, Any], bytes]:
    """A sweep job on a Ray node: `job_fn(job)` in a scratch copy of its run directory; returns its record
    (with the node and scratch folder it ran in) and the finished run directory as a tar.gz. `expected`:
    the driver's package versions and the digests of the files given by path."""
    check_versions(expected["versions"])
    check_inputs(expected["inputs"])
    with scratch_dir(job.name) as scratch:
        local = scratch / job.name
        if blob is not None:
            unpack(blob, local)
        syncer = Syncer(local, job.run_dir, mailbox, job.name, token).start()
        _ACTIVE.append(syncer)
        try:
            record = job_fn(dataclasses.replace(job, run_dir=local))
        except BaseException:
            syncer.stop()
            if local.is_dir():  # what the attempt left (a checkpoint saved on Ctrl-C, error.log) to OUT
                with contextlib.suppress(Exception):
                    syncer.send()
            raise
        finally:
            _ACTIVE.remove(syncer)
        syncer.stop()
        record = {**record, "node": node_name(), "scratch": str(scratch)}
        return record, pack(local, (str(local), str(job.run_dir)))
