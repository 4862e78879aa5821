"""PPO training steps/s per method: one rollout of n_steps (one torch thread) and one update (all cores)."""

from __future__ import annotations

import dataclasses
import os
import time

import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger

from covlm_mj.bench.timing import Figure
from covlm_mj.training.config import resolve_config
from covlm_mj.training.train import build_model, make_vec_env


class _Noop(BaseCallback):
    def _on_step(self) -> bool:
        return True


def training_rate(
    method: str,
    n_envs: int = 1,
    n_steps: int = 1024,
    preset: str = "fast",
    repeats: int = 1,
    sets: tuple[str, ...] = (),
) -> dict:
    """Rollouts of n_steps per env (one torch thread) and PPO updates (all cores) of `method`, after a
    warm-up rollout; medians over `repeats` rollout + update pairs on the same model.

    `train_steps_per_s` = env steps of a rollout / (collect + update): what `covlm train` sees. `sets`
    are extra `key.path=value` overrides (e.g. `env.seg_cell=1` for the one-hot encoder).
    """
    cfg = resolve_config(method, preset, sets=[f"ppo.n_steps={n_steps}", f"run.n_envs={n_envs}", *sets])
    batch = min(cfg.ppo.batch_size, n_steps * n_envs)  # tiny budgets: one full minibatch, no warning
    cfg = dataclasses.replace(cfg, ppo=dataclasses.replace(cfg.ppo, batch_size=batch))
    threads = torch.get_num_threads()
    steps = n_steps * n_envs
    collect, update = [], []
    venv = make_vec_env(cfg)
    try:
        torch.set_num_threads(1)
        model = build_model(cfg, venv)
        model.set_logger(Logger(None, []))  # logs nothing (SB3's own default makes a /tmp/SB3-* folder)
        _, callback = model._setup_learn(n_steps, _Noop())
        model.collect_rollouts(venv, callback, model.rollout_buffer, n_rollout_steps=n_steps)  # warm-up
        for _ in range(max(repeats, 1)):
            torch.set_num_threads(1)
            t0 = time.perf_counter()
            model.collect_rollouts(venv, callback, model.rollout_buffer, n_rollout_steps=n_steps)
            collect.append(time.perf_counter() - t0)
            torch.set_num_threads(os.cpu_count() or 1)
            t0 = time.perf_counter()
            model.train()
            update.append(time.perf_counter() - t0)
    finally:
        venv.close()
        torch.set_num_threads(threads)
    total = Figure.of([steps / (c + u) for c, u in zip(collect, update, strict=True)])
    return {
        "collect_steps_per_s": round(steps / Figure.of(collect).median, 1),
        "update_s": round(Figure.of(update).median, 3),
        "train_steps_per_s": total.to_dict(),
    }
