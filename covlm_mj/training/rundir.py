"""A run directory on disk: its file names, making it (and removing it again when set-up fails), its
trainer's lock, and reading what a checkpoint left there, with one-line errors that name the broken file."""

from __future__ import annotations

import contextlib
import json
import pickle
import shutil
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from covlm_mj.atomic import atomic_write
from covlm_mj.owner_lock import describe, owner_lock
from covlm_mj.provenance import provenance
from covlm_mj.towns.registry import ALIASES
from covlm_mj.training.callbacks import CHECKPOINT, NORMALIZE_STATS, STATE
from covlm_mj.training.config import ConfigError, TrainConfig, load_run_config

MODEL = "model.zip"
CONFIG = "config.yaml"
GUIDANCE_RECORD = "guidance.json"  # the backend and embedder that actually ran (not just the config)
PROVENANCE = "provenance.json"  # commit, versions and command of each training session (start, resumes)
LOCK = ".lock"  # held (flock) by the process training in the run; it names that process


def record_session(run_dir: Path) -> None:
    """Append this process's provenance to the run's provenance.json: a resumed run may have been
    continued by other code, and the file says which sessions trained it."""
    path = run_dir / PROVENANCE
    try:
        sessions = json.loads(path.read_text())["sessions"] if path.is_file() else []
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ConfigError(f"{path}: not a provenance record ({err})") from None
    text = json.dumps({"sessions": [*sessions, provenance()]}, indent=2)
    atomic_write(path, lambda p: Path(p).write_text(text))


def training_commits(run_dir: Path) -> list[str | None]:
    """The commit of each session that trained the run, oldest first ([] for a run older than the
    record, or a scripted driver)."""
    try:
        return [s.get("commit") for s in json.loads((run_dir / PROVENANCE).read_text())["sessions"]]
    except (OSError, json.JSONDecodeError, KeyError, TypeError, AttributeError):
        return []


def new_run_dir(cfg: TrainConfig) -> Path:
    """runs/<method>-<town>-<seed>-<time>/ with the town's name, not its alias (a suffix keeps two runs
    started in one second apart); not created yet."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    town = Path(ALIASES.get(cfg.env.town, cfg.env.town)).stem
    base = Path(cfg.run.out_dir) / f"{cfg.method}-{town}-{cfg.run.seed}-{stamp}"
    path, k = base, 1
    while path.exists():
        path, k = base.with_name(f"{base.name}-{k}"), k + 1
    return path


def _refusal(run_dir: Path) -> Callable[[dict | None], ConfigError]:
    """The one line a second trainer gets, naming the process that holds the run."""

    def refuse(owner: dict | None) -> ConfigError:
        if owner is None:  # it has the lock but has not written its name yet
            starting = "(starting up, not named yet): wait, then retry"
            return ConfigError(f"{run_dir} is being trained by another process {starting}")
        pid, host = owner["pid"], owner["host"]
        return ConfigError(
            f"{run_dir} is being trained by another process: {describe(owner)}; wait for it to finish, or "
            f"stop it (kill -TERM {pid} on {host} saves a checkpoint) and then continue with covlm train "
            f"--resume {run_dir}"
        )

    return refuse


@contextlib.contextmanager
def run_lock(run_dir: Path | str) -> Iterator[Path]:
    """Hold `run_dir`'s lock for the `with` block: the one process that trains in a run directory (a new
    run or --resume). Another process's attempt raises ConfigError naming this one (pid, host, start,
    command). An owner lock (`covlm_mj.owner_lock`: flock on RUN/.lock, dropped by the kernel when the
    process dies, so a stale file never blocks a later --resume). Re-entrant within a process. Readers
    (eval, export, report) take none."""
    run_dir = Path(run_dir)
    held = contextlib.ExitStack()
    try:
        held.enter_context(owner_lock(run_dir / LOCK, _refusal(run_dir), reentrant=True))
    except FileNotFoundError:
        raise ConfigError(f"{run_dir}: no such run directory") from None
    except ConfigError:
        raise
    except OSError as err:
        raise ConfigError(f"{run_dir / LOCK}: cannot lock the run directory ({err.strerror})") from None
    with held:
        yield run_dir


@contextlib.contextmanager
def fresh_run_dir(path: Path, session: contextlib.ExitStack | None = None) -> Iterator[Path]:
    """Create `path` for a new run; if set-up fails inside the block, remove what it made, so that the
    corrected command can use the same directory. With a `session`, the run's lock (`run_lock`) is taken
    before anything is written and held until the session closes (the whole training, past this block)."""
    if path.exists() and not path.is_dir():
        raise ConfigError(f"--run-dir {path}: exists and is not a directory")
    taken = f"{path} already holds a run: continue it with --resume, or pick a new directory"
    if (path / CONFIG).exists():
        if (path / LOCK).exists():  # a run that another process is training now: say which process
            with run_lock(path):
                pass
        raise ConfigError(taken)
    missing = [p for p in (path, *path.parents) if not p.exists()]  # what this call creates
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"--run-dir {path}: cannot create it ({err.strerror})") from None
    if session is not None:  # refused: the directory is another process's, and nothing here is removed
        session.enter_context(run_lock(path))
        if (path / CONFIG).exists():  # a run started there between the check above and the lock
            raise ConfigError(taken)
    before = set(path.iterdir())
    try:
        yield path
    except BaseException:
        if missing:
            shutil.rmtree(missing[-1], ignore_errors=True)
        else:
            for child in set(path.iterdir()) - before:
                shutil.rmtree(child, ignore_errors=True) if child.is_dir() else child.unlink()
        raise


def steps_done(run_dir: Path) -> int:
    """The step counter of a run's last checkpoint (0 without one)."""
    state = run_dir / STATE
    if not state.exists():
        return 0
    try:
        return int(json.loads(state.read_text())["num_timesteps"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"{state}: not a readable checkpoint state ({type(err).__name__}: {err})") from None


def load_normalize_stats(run_dir: Path, venv: VecEnv) -> VecNormalize:
    """The run's saved observation statistics around `venv`; a missing or corrupt file says which."""
    stats = run_dir / NORMALIZE_STATS
    if not stats.is_file():
        raise ConfigError(f"{stats}: missing (the run was trained with observation normalisation)")
    try:
        return VecNormalize.load(str(stats), venv)
    except (pickle.UnpicklingError, EOFError, AttributeError, ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"{stats}: not readable normalisation statistics ({type(err).__name__})") from None


def run_config(path: Path | str) -> tuple[Path, TrainConfig, Path]:
    """Run directory, config and model file of a run (directory or model zip), checked before any env.
    A directory without model.zip (an interrupted run) gives its checkpoint.zip; see `is_checkpoint`."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: no such run directory or model file")
    run_dir = path if path.is_dir() else path.parent
    if not (run_dir / CONFIG).is_file():
        raise ConfigError(f"{run_dir}: not a run directory (no {CONFIG})")
    cfg = load_run_config(run_dir / CONFIG)
    if path.is_file():
        return run_dir, cfg, path
    model = next((run_dir / n for n in (MODEL, CHECKPOINT) if (run_dir / n).is_file()), None)
    if model is None:
        raise ConfigError(f"{run_dir}: no {MODEL} or {CHECKPOINT} in the run directory")
    return run_dir, cfg, model


def is_checkpoint(model_path: Path) -> bool:
    """True when a run's model file is its last checkpoint, not a final model (the run was interrupted)."""
    return model_path.name == CHECKPOINT
