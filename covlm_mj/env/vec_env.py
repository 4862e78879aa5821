"""DrivingEnvs inside SB3 VecEnvs: reaching the env under the wrappers."""

from __future__ import annotations

from stable_baselines3.common.vec_env import VecEnv

from covlm_mj.env.driving_env import DrivingEnv


def base_env(venv: VecEnv) -> DrivingEnv:
    """The single DrivingEnv at the bottom of a (wrapped) one-env DummyVecEnv."""
    inner = venv
    while hasattr(inner, "venv"):
        inner = inner.venv
    return inner.envs[0].unwrapped
