"""DrivingEnvs inside SB3 VecEnvs: K worlds in one process with batched physics, and reaching the env under
the wrappers."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from covlm_mj.env.batched_env import DrivingWorlds
from covlm_mj.env.driving_env import DrivingEnv


class BatchedVecEnv(DummyVecEnv):
    """SB3's DummyVecEnv (same-step autoreset, `terminal_observation` in the info) whose step runs the
    worlds' physics together (:class:`~covlm_mj.env.batched_env.DrivingWorlds`): in-process worlds, so
    `env_method` and `get_attr` reach them directly. Wrap it in SB3's VecMonitor for episode statistics."""

    def __init__(self, envs: Sequence[DrivingEnv], physics_threads: int | None = None):
        super().__init__([lambda env=env: env for env in envs])
        self.worlds = DrivingWorlds(envs, physics_threads)

    def step_wait(self) -> VecEnvStepReturn:
        actions = np.asarray(self.actions).reshape(self.num_envs, -1)
        for k, (obs, reward, terminated, truncated, info) in self.worlds.step(actions).items():
            self.buf_rews[k] = reward
            self.buf_dones[k] = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            if self.buf_dones[k]:
                info["terminal_observation"] = obs
                obs, self.reset_infos[k] = self.envs[k].reset()
            self.buf_infos[k] = info
            self._save_obs(k, obs)
        return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), list(self.buf_infos)

    def close(self) -> None:
        self.worlds.close()


def base_env(venv: VecEnv) -> DrivingEnv:
    """The single DrivingEnv at the bottom of a (wrapped) one-env DummyVecEnv."""
    inner = venv
    while hasattr(inner, "venv"):
        inner = inner.venv
    return inner.envs[0].unwrapped
