"""A run directory on disk: its file names, making it (and removing it again when set-up fails), and
reading what a checkpoint left there, with one-line errors that name the broken file."""

from __future__ import annotations

import contextlib
import json
import pickle
import shutil
import time
from collections.abc import Iterator
from pathlib import Path

from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from covlm_mj.atomic import atomic_write
from covlm_mj.provenance import provenance
from covlm_mj.towns.registry import ALIASES
from covlm_mj.training.callbacks import CHECKPOINT, NORMALIZE_STATS, STATE
from covlm_mj.training.config import ConfigError, TrainConfig, load_run_config

MODEL = "model.zip"
CONFIG = "config.yaml"
GUIDANCE_RECORD = "guidance.json"  # the backend and embedder that actually ran (not just the config)
PROVENANCE = "provenance.json"  # commit, versions and command of each training session (start, resumes)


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


@contextlib.contextmanager
def fresh_run_dir(path: Path) -> Iterator[Path]:
    """Create `path` for a new run; if set-up fails inside the block, remove what it made, so that the
    corrected command can use the same directory."""
    if path.exists() and not path.is_dir():
        raise ConfigError(f"--run-dir {path}: exists and is not a directory")
    if (path / CONFIG).exists():
        raise ConfigError(f"{path} already holds a run: continue it with --resume, or pick a new directory")
    missing = [p for p in (path, *path.parents) if not p.exists()]  # what this call creates
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"--run-dir {path}: cannot create it ({err.strerror})") from None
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
