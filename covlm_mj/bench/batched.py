"""`covlm bench --section batched`: the batched simulator against the single env, in one run.

World-steps/s of K worlds in one process (K = 1, 4, 16, 64) beside the single env, camera-free (regular
traffic) and in covlm mode (VLM guidance: `seg` every 10 steps, 256 x 128 views); the physics floor and
overhead ratio at each K; P processes x K worlds; and training steps/s per method, subprocess against
batched. The scripted pure-pursuit driver's own time is never counted.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from covlm_mj.bench.env import env_config, env_rate, make_env, vec_rate
from covlm_mj.bench.timing import Figure
from covlm_mj.bench.train import training_rate
from covlm_mj.env.process_batch import ProcessBatchVecEnv
from covlm_mj.env.vec_env import BatchedVecEnv
from covlm_mj.sim.batch import default_threads

MODES = ("regular", "covlm")  # camera-free with regular traffic; + VLM guidance


def batched(town: str, k: int, threads: int | None = None) -> Callable[[], VecEnv]:
    return lambda: BatchedVecEnv([make_env(town, "regular") for _ in range(k)], threads)


def single(town: str) -> Callable[[], VecEnv]:
    return lambda: DummyVecEnv([lambda: make_env(town, "regular")])


def processes(town: str, p: int, k: int, threads: int) -> Callable[[], VecEnv]:
    cfg = env_config(town, "regular")
    return lambda: ProcessBatchVecEnv([cfg] * (p * k), p, threads)


def batched_rates(
    town: str,
    ks: Sequence[int] = (1, 4, 16, 64),
    world_steps: int = 2000,
    repeats: int = 3,
    floor_substeps_per_s: float | None = None,
    pk: Sequence[tuple[int, int]] = ((1, 8), (2, 4)),
) -> dict:
    """Env figures of the section: single env, K worlds per process, P x K (medians of `repeats`)."""
    out: dict = {}
    substeps = env_config(town, "regular").world.physics.substeps
    floor_s = substeps / floor_substeps_per_s if floor_substeps_per_s else None
    for mode in MODES:
        rows: dict = {}
        steps = world_steps if mode == "regular" else world_steps // 2
        plain = make_env(town, "regular")
        fig = Figure.of(
            [
                env_rate(plain, steps, 100 * r)
                if mode == "regular"
                else vec_rate(single(town), steps, 100 * r, guided=True)
                for r in range(repeats)
            ]
        )
        plain.close()
        rows["single env"] = {"world_steps_per_s": fig.to_dict()}
        for k in ks:
            n = max(steps // k, 10)
            rates = [vec_rate(batched(town, k), n, 100 * r, mode == "covlm") for r in range(repeats)]
            fig = Figure.of(rates)
            row = {"world_steps_per_s": fig.to_dict()}
            if mode == "regular" and floor_s:
                row["overhead_ratio"] = round((1.0 / fig.median) / floor_s, 2)
            row["x_single"] = round(fig.median / rows["single env"]["world_steps_per_s"]["median"], 2)
            rows[f"K={k}"] = row
        out[mode] = rows
    cores = default_threads()
    scale: dict = {}
    for p, k in pk:
        threads = max(cores // p, 1)
        n = max(world_steps // (p * k), 10)
        fig = Figure.of([vec_rate(processes(town, p, k, threads), n, 100 * r) for r in range(repeats)])
        scale[f"P={p} x K={k}"] = {"world_steps_per_s": fig.to_dict(), "physics_threads": threads}
    out["processes"] = scale
    return out


def training_rates(
    methods: Sequence[str] = ("rl", "mrl", "covlm"), n_envs: int = 4, n_steps: int = 1024, repeats: int = 2
) -> dict:
    """Training steps/s of each method with `n_envs` worlds, subprocess against batched, alternated."""
    out: dict = {}
    for method in methods:
        out[method] = {
            mode: training_rate(
                method, n_envs, max(n_steps // n_envs, 1), repeats=repeats, sets=(f"run.vectorize={mode}",)
            )
            for mode in ("subprocess", "batched")
        }
    return out
