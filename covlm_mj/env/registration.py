"""Gymnasium ids: `covlm/town02-v0` (seen) and `covlm/town03-v0` (unseen), registered on import."""

from __future__ import annotations

import gymnasium as gym

ENTRY_POINT = "covlm_mj.env.driving_env:DrivingEnv"
ENV_IDS = {"covlm/town02-v0": "town02", "covlm/town03-v0": "town03"}


def register_envs() -> None:
    """Register the shipped towns with Gymnasium (idempotent)."""
    for env_id, town in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=ENTRY_POINT, kwargs={"town": town})
