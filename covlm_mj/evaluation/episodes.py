"""One-env runners for videos and evaluation: a policy (scripted, random or trained) with its VecEnv, and the
episodes of `covlm drive` with the paper's and the CARLA leaderboard's metrics."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.drivers.rollout import Policy, run_episodes
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.evaluation.leaderboard import episode_scores, leaderboard_metrics
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.training.train import guided_vec_env, load_run
from covlm_mj.vlm.config import GuidanceConfig


def build_episode_runner(
    policy: str, town: str, density: str | None, scenario: str | None, backend: str | None, seed: int
) -> tuple[VecEnv, Policy]:
    """(one-env VecEnv, vectorised policy) for `policy` = scripted | random | a run directory / model zip."""
    overrides: dict[str, Any] = {}
    if density is not None:
        overrides["traffic"] = TrafficConfig(density=density)
    if scenario is not None:
        overrides["scenario"] = scenario
    if policy not in ("scripted", "random"):
        _, model, venv = load_run(policy, town=town, env_overrides=overrides)
        return venv, lambda obs: model.predict(obs, deterministic=True)[0]
    cfg = dataclasses.replace(EnvConfig(town=town), **overrides)
    venv = guided_vec_env(cfg, GuidanceConfig(backend=backend) if backend is not None else None)
    if policy == "random":
        rng = np.random.default_rng(seed)
        return venv, lambda obs: rng.uniform(-1.0, 1.0, (1, 2)).astype(np.float32)
    agent = PurePursuitAgent()
    return venv, lambda obs: agent.act({k: v[0] for k, v in obs.items()})[None]


def ask_once(
    town: str, seed: int, guidance: GuidanceConfig, step: int = 0, density: str | None = None
) -> tuple[Any, np.ndarray]:
    """Drive `step` steps of a seeded episode with the scripted driver, then ask the VLM once.

    Returns the dialogue and the six views it saw (for the panorama picture)."""
    from covlm_mj.vlm.backends.base import Query
    from covlm_mj.vlm.guidance import make_backend

    overrides: dict[str, Any] = {"traffic": TrafficConfig(density=density)} if density else {}
    env = DrivingEnv(EnvConfig(town=town), **overrides)
    obs, _ = env.reset(seed=seed)
    agent = PurePursuitAgent()
    for _ in range(step):
        obs, _, terminated, truncated, _ = env.step(agent.act(obs))
        if terminated or truncated:
            break
    backend = make_backend(guidance)
    x = env.vlm_inputs(guidance.view_width, guidance.view_height, privileged=backend.name == "oracle")
    query = Query.from_inputs(x)
    dialogue = backend.query([query])[0]
    backend.close()
    env.close()
    return dialogue, x["views"]


def drive_episodes(
    town: str, episodes: int, seed: int = 0, policy: str = "pure_pursuit", density: str | None = None
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """`covlm drive`: seeded random-route episodes (seeds seed, seed+1, ...) of a named scripted driver;
    each episode's summary with the class it hit (`collision_with`) and its leaderboard IS and DS, and the
    paper's metrics with the leaderboard's under `leaderboard`."""
    summaries, paper = run_episodes(town, episodes, seed, policy, density=density, keep=("collision_with",))
    rows = [{**s, "collision_with": s["collision_with"] or None} for s in summaries]
    rows = [{**r, **episode_scores(r)} for r in rows]
    metrics: dict[str, Any] = {**paper, "leaderboard": leaderboard_metrics(rows)}
    return rows, metrics
