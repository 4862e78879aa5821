"""The RL / M-RL features extractor's CNN in both memory layouts: one PPO update each, alternated, in one
process (the same model, its CNN switched between layouts between updates).

    MUJOCO_GL=egl python benchmarks/cnn_layout.py --method rl --rounds 3

Prints the update's seconds per layout per round (1024-step rollout, the fast preset's 5 epochs of 256).
"""

from __future__ import annotations

import argparse
import time

import torch
from stable_baselines3.common.utils import configure_logger

from covlm_mj.bench.train import _Noop
from covlm_mj.training.config import resolve_config
from covlm_mj.training.train import build_model, make_vec_env

LAYOUTS = {"contiguous": torch.contiguous_format, "channels_last": torch.channels_last}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--method", default="rl", choices=("rl", "mrl"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    cfg = resolve_config(args.method, "fast", sets=["ppo.n_steps=256", "run.n_envs=4"])
    venv = make_vec_env(cfg)
    model = build_model(cfg, venv)
    model._logger = configure_logger(0, None, "", False)
    _, callback = model._setup_learn(256, _Noop())
    torch.set_num_threads(1)
    model.collect_rollouts(venv, callback, model.rollout_buffer, n_rollout_steps=256)
    torch.set_num_threads(args.threads)
    extractor = model.policy.features_extractor
    model.train()  # warm-up
    for r in range(args.rounds):
        line = []
        for name, layout in LAYOUTS.items():
            extractor.memory_format = layout  # the next forward lays the CNN's weights out so
            t0 = time.perf_counter()
            model.train()
            line.append(f"{name} {time.perf_counter() - t0:.3f} s")
        print(f"round {r}: " + ", ".join(line), flush=True)
    venv.close()


if __name__ == "__main__":
    main()
