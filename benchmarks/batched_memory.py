"""Peak RSS of K worlds of one town in one process after each drew its six 256 x 128 guidance views, with
the batch's shared renderers and with one renderer per world (each world's own, as separate envs have).

    MUJOCO_GL=egl python benchmarks/batched_memory.py --worlds 16

Each case runs in a fresh process; prints MB per case.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import resource


def peak_mb(worlds: int, shared: bool) -> float:
    from covlm_mj.env.batched_env import BatchedDrivingEnv
    from covlm_mj.env.driving_env import DrivingEnv

    if shared:
        envs = BatchedDrivingEnv(worlds, town="seen").envs
    else:
        envs = [DrivingEnv(town="seen") for _ in range(worlds)]
    for k, env in enumerate(envs):
        env.reset(seed=k)
        env.views(256, 128)
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", type=int, default=16)
    args = ap.parse_args()
    ctx = mp.get_context("spawn")
    for shared in (True, False):
        with ctx.Pool(1) as pool:
            mb = pool.apply(peak_mb, (args.worlds, shared))
        label = "shared renderers (a batch)" if shared else "a renderer per world"
        print(f"{args.worlds} worlds, {label}: peak RSS {mb:.0f} MB", flush=True)


if __name__ == "__main__":
    main()
