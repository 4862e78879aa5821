"""Training callbacks: the episode CSV (paper Fig. 4's data) and atomic checkpoints of model + stats."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import signal
import threading
import time
from pathlib import Path
from typing import Any

import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from covlm_mj.atomic import atomic_write

EPISODE_FIELDS = (
    "timesteps",
    "env",
    "reward",
    "steps",
    "speed_mean",
    "distance_m",
    "route_completion",
    "success",
    "termination_reason",
    "cd_mean",
)
CHECKPOINT = "checkpoint.zip"
NORMALIZE_STATS = "vecnormalize.pkl"
STATE = "state.json"


def save_checkpoint(model: Any, run_dir: Path) -> None:
    """Model (with optimizer state), VecNormalize statistics and the step counter, each written atomically."""
    atomic_write(run_dir / CHECKPOINT, model.save, suffix=".zip")
    venv = model.get_env()
    if isinstance(venv, VecNormalize):
        atomic_write(run_dir / NORMALIZE_STATS, venv.save)
    state = {"num_timesteps": int(model.num_timesteps)}
    atomic_write(run_dir / STATE, lambda p: Path(p).write_text(json.dumps(state)))


class EpisodeLogger(BaseCallback):
    """Appends one CSV row per finished episode (reward, speed, survived distance, termination reason)."""

    def __init__(self, path: Path):
        super().__init__()
        self.path = path
        self._file = None
        self._writer = None

    def _on_training_start(self) -> None:
        new = not self.path.exists()
        self._file = self.path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=EPISODE_FIELDS)
        if new:
            self._writer.writeheader()

    def _on_step(self) -> bool:
        for i, info in enumerate(self.locals.get("infos", [])):
            summary = info.get("summary")
            if summary is None:
                continue
            self._writer.writerow(
                {
                    "timesteps": self.num_timesteps,
                    "env": i,
                    "reward": round(summary["reward_total"], 4),
                    "steps": summary["steps"],
                    "speed_mean": round(summary["speed_mean"], 3),
                    "distance_m": round(summary["distance_m"], 2),
                    "route_completion": round(summary["route_completion"], 4),
                    "success": int(summary["success"]),
                    "termination_reason": summary["termination_reason"],
                    "cd_mean": round(summary["cd_mean"], 4),
                }
            )
            self._file.flush()
            self.logger.record_mean("episode/route_completion", summary["route_completion"])
            self.logger.record_mean("episode/speed_kmh", summary["speed_mean"])
            self.logger.record_mean("episode/distance_m", summary["distance_m"])
        return True

    def _on_training_end(self) -> None:
        if self._file is not None:
            self._file.close()


class CheckpointEvery(BaseCallback):
    """Saves a checkpoint every `every` environment steps (counted across all envs) and every `minutes`
    of wall time, whichever comes first, so a killed run loses little however slow its steps are."""

    def __init__(self, run_dir: Path, every: int, minutes: float = 0.0):
        super().__init__()
        self.run_dir, self.every = run_dir, max(int(every), 1)
        self.seconds = minutes * 60.0 if minutes > 0 else float("inf")
        self._next = None
        self._last = 0.0

    def _on_training_start(self) -> None:
        self._next = (self.num_timesteps // self.every + 1) * self.every
        self._last = time.monotonic()

    def _on_step(self) -> bool:
        due_time = time.monotonic() - self._last >= self.seconds
        if self.num_timesteps >= self._next or due_time:
            save_checkpoint(self.model, self.run_dir)
            self._last = time.monotonic()
            while self._next <= self.num_timesteps:
                self._next += self.every
        return True


class TorchThreads(BaseCallback):
    """Few torch threads while collecting rollouts (they contend with the simulator and renderer), all
    cores during the PPO update (when the envs are idle)."""

    def __init__(self, rollout_threads: int = 1, update_threads: int = 0):
        super().__init__()
        self.rollout_threads = max(rollout_threads, 1)
        self.update_threads = update_threads if update_threads > 0 else (os.cpu_count() or 1)

    def _on_rollout_start(self) -> None:
        th.set_num_threads(self.rollout_threads)

    def _on_rollout_end(self) -> None:
        th.set_num_threads(self.update_threads)

    def _on_step(self) -> bool:
        return True


class ActionNoiseSchedule(BaseCallback):
    """Caps the Gaussian policy's action std: `std_start` until `decay_from` of training is done, then
    log-linearly down to `std_end` at the end, so the final policy is trained at low noise and its mean
    (the deterministic action) drives as the sampled policy did. PPO may still lower the std below the cap.

    Why: with a fixed std the mean can rely on the noise. Here braking is stronger than throttle, so noise
    around a small throttle brakes on average and the mean alone drives too fast (results §4.6). Why late:
    PPO's clipped step moves the mean in proportion to the std, so shrinking it early slows learning.
    """

    def __init__(self, std_start: float, std_end: float, decay_from: float = 0.0):
        super().__init__()
        if std_start <= 0 or std_end <= 0:
            raise ValueError(f"action std schedule must be > 0, got {std_start} -> {std_end}")
        if not 0.0 <= decay_from < 1.0:
            raise ValueError(f"ppo.log_std_decay_from must be in [0, 1), got {decay_from}")
        self.log_start, self.log_end, self.decay_from = math.log(std_start), math.log(std_end), decay_from

    def cap(self, progress_remaining: float) -> float:
        """The log-std cap when `progress_remaining` (SB3's 1 -> 0) of training is left."""
        done = min(max(1.0 - progress_remaining, 0.0), 1.0)
        decayed = max(done - self.decay_from, 0.0) / (1.0 - self.decay_from)
        return self.log_start + decayed * (self.log_end - self.log_start)

    def _on_rollout_start(self) -> None:
        log_std = getattr(self.model.policy, "log_std", None)
        if log_std is None:
            return
        cap = self.cap(self.model._current_progress_remaining)
        with th.no_grad():
            log_std.clamp_(max=cap)
        self.logger.record("train/std_cap", math.exp(cap))

    def _on_step(self) -> bool:
        return True


#: Exit codes after a clean stop: the shell's 128 + signal number, as if the signal had killed the process.
STOP_SIGNALS = {signal.SIGINT: 130, signal.SIGTERM: 143}


class TrainingInterrupted(KeyboardInterrupt):
    """Training stopped on a signal after saving its checkpoint; `exit_code` is 130 (SIGINT) or 143
    (SIGTERM)."""

    def __init__(self, message: str, exit_code: int = 130):
        super().__init__(message)
        self.exit_code = exit_code


@contextlib.contextmanager
def sigterm_interrupts():
    """Within the block SIGTERM (`kill`, `timeout`, schedulers) raises TrainingInterrupted with exit code
    143, as SIGINT raises KeyboardInterrupt: for a process that stops by unwinding, such as a sweep, whose
    jobs save their checkpoints as it closes them (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame) -> None:
        raise TrainingInterrupted("stopped by SIGTERM", STOP_SIGNALS[signal.SIGTERM])

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class StopOnSignal(BaseCallback):
    """The first SIGINT (Ctrl-C) or SIGTERM (`timeout`, schedulers, `docker stop`) asks training to stop
    after the current step, so that the run saves a checkpoint and exits cleanly; a second one
    interrupts at once (KeyboardInterrupt)."""

    def __init__(self):
        super().__init__()
        self.signal: signal.Signals | None = None

    @property
    def requested(self) -> bool:
        """Whether a stop signal arrived."""
        return self.signal is not None

    @property
    def exit_code(self) -> int:
        """130 after SIGINT, 143 after SIGTERM."""
        return STOP_SIGNALS.get(self.signal, 130) if self.signal is not None else 0

    def _handler(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.signal = signal.Signals(signum)

    @contextlib.contextmanager
    def installed(self):
        """Install the handlers for the duration of a `with` block (main thread only)."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        previous = {sig: signal.signal(sig, self._handler) for sig in STOP_SIGNALS}
        try:
            yield self
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _on_step(self) -> bool:
        return not self.requested
