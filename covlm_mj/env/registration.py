"""Gymnasium ids, registered on import: `covlm/carla_town02-v0` (seen), `covlm/carla_town03-v0` (unseen) and
the hand-made `covlm/town02-v0` and `covlm/town03-v0`. `gym.make_vec(id, num_envs=K)` gives K worlds in one
process with batched physics (`covlm_mj.env.batched_env`); `vectorization_mode="sync"` / `"async"` give
Gymnasium's own vector envs of single envs."""

from __future__ import annotations

import gymnasium as gym

ENTRY_POINT = "covlm_mj.env.driving_env:DrivingEnv"
VECTOR_ENTRY_POINT = "covlm_mj.env.batched_env:BatchedDrivingEnv"  # gym.make_vec's default for our ids
ENV_IDS = {
    "covlm/town02-v0": "town02",
    "covlm/town03-v0": "town03",
    "covlm/carla_town02-v0": "carla_town02",
    "covlm/carla_town03-v0": "carla_town03",
}


def register_envs() -> None:
    """Register the shipped towns with Gymnasium (idempotent)."""
    for env_id, town in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(
                env_id, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT, kwargs={"town": town}
            )
