"""PPO training throughput per method on this machine: one rollout of n_steps and one update.

    python benchmarks/train_steps.py [--methods rl mrl covlm] [--preset fast] [--n-steps 1024]

Prints steps/s of collection (env + policy, one torch thread), of the update (all cores) and of both
together, which is what `covlm train` sees with one env.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import configure_logger

from covlm_mj.agents.config import resolve_config
from covlm_mj.agents.train import build_model, make_vec_env


class _Noop(BaseCallback):
    def _on_step(self) -> bool:
        return True


def measure(method: str, preset: str, n_steps: int) -> dict[str, float]:
    """Seconds of one rollout and one PPO update for `method`."""
    cfg = resolve_config(method, preset, sets=[f"ppo.n_steps={n_steps}"])
    torch.set_num_threads(1)
    venv = make_vec_env(cfg)
    model = build_model(cfg, venv)
    model._logger = configure_logger(0, None, "", False)
    _, callback = model._setup_learn(n_steps, _Noop())
    model.collect_rollouts(venv, callback, model.rollout_buffer, n_rollout_steps=n_steps)  # warm-up
    t0 = time.perf_counter()
    model.collect_rollouts(venv, callback, model.rollout_buffer, n_rollout_steps=n_steps)
    collect = time.perf_counter() - t0
    torch.set_num_threads(os.cpu_count() or 1)
    t0 = time.perf_counter()
    model.train()
    update = time.perf_counter() - t0
    venv.close()
    return {
        "method": method,
        "collect_steps_per_s": round(n_steps / collect, 1),
        "update_s": round(update, 2),
        "train_steps_per_s": round(n_steps / (collect + update), 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=["rl", "mrl", "covlm"])
    parser.add_argument("--preset", default="fast")
    parser.add_argument("--n-steps", type=int, default=1024)
    args = parser.parse_args()
    for method in args.methods:
        print(json.dumps(measure(method, args.preset, args.n_steps)))


if __name__ == "__main__":
    main()
