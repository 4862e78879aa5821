"""Run a policy for whole episodes and collect the paper's per-episode summaries and aggregate metrics."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from rich.progress import track

from covlm_mj.env.drivers.registry import bind, make_driver
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.env.metrics import EpisodeSummary, aggregate
from covlm_mj.sim.traffic.config import TrafficConfig

#: Observation (dict of arrays, batched for VecEnvs) -> action.
Policy = Callable[[dict[str, np.ndarray]], np.ndarray]


def rollout(
    env: DrivingEnv, policy: Policy | Any, seed: int, options: dict | None = None, keep: Sequence[str] = ()
) -> dict[str, Any]:
    """One episode from `env.reset(seed=seed, options=options)` to its end with a policy function or a
    driver (`act(obs)`, optional `reset(env)`); returns the episode summary as a dict, with the `keep` keys
    of the last step's info beside it (e.g. `collision_with`, the class hit, for the leaderboard)."""
    obs, _ = env.reset(seed=seed, options=options)
    bind(policy, env)
    act = getattr(policy, "act", policy)
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        if terminated or truncated:
            return {**info["summary"], **{k: info[k] for k in keep}}


def run_episodes(
    town: str,
    episodes: int,
    seed: int = 0,
    policy: Policy | str = "pure_pursuit",
    config: EnvConfig | None = None,
    progress: bool = False,
    density: str | None = None,
    keep: Sequence[str] = (),
) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """`episodes` seeded episodes (seeds seed, seed+1, ...) in `town` with a policy function or a named
    driver (`covlm_mj.env.drivers.registry`): each episode's summary (with the `keep` keys of its last
    info, as `rollout` gives them) and the paper's aggregate metrics."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    overrides: dict[str, Any] = {"town": town}
    if density is not None:
        overrides["traffic"] = TrafficConfig(density=density)
    act = make_driver(policy) if isinstance(policy, str) else policy
    env = DrivingEnv(config or EnvConfig(), **overrides)
    seeds = range(seed, seed + episodes)
    try:
        rows = [
            rollout(env, act, s, keep=keep)
            for s in (track(seeds, description="episodes") if progress else seeds)
        ]
    finally:
        env.close()
    fields = [f.name for f in dataclasses.fields(EpisodeSummary)]
    return rows, aggregate([EpisodeSummary(**{k: r[k] for k in fields}) for r in rows])
