"""A Dict rollout buffer that also stores the VLM's meta-action of every step, and the route-following
reference action the `relative` prototypes measure against, for the consistency loss."""

from __future__ import annotations

from collections.abc import Generator
from typing import NamedTuple

import numpy as np
import torch as th
from stable_baselines3.common.buffers import DictRolloutBuffer
from stable_baselines3.common.vec_env import VecNormalize

from covlm_mj.rl.consistency import REFERENCE_KEY

META_ACTION_KEY = "meta_action"


class MetaActionRolloutSamples(NamedTuple):
    """SB3's DictRolloutBufferSamples plus the meta-action index of each sample."""

    observations: dict[str, th.Tensor]
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    meta_actions: th.Tensor
    references: th.Tensor  # (B, R) [d_r, speed km/h(, stop)]; zeros when the env gives none


class MetaActionRolloutBuffer(DictRolloutBuffer):
    """Reads the meta-action (argmax of the `meta_action` one-hot) from each stored observation."""

    def reset(self) -> None:
        super().reset()
        self.meta_actions = np.zeros((self.buffer_size, self.n_envs), dtype=np.int64)
        space = getattr(self.observation_space, "spaces", {}).get(REFERENCE_KEY)
        width = int(space.shape[0]) if space is not None else 2
        self.references = np.zeros((self.buffer_size, self.n_envs, width), dtype=np.float32)

    def add(self, obs: dict[str, np.ndarray], *args, **kwargs) -> None:  # type: ignore[override]
        if META_ACTION_KEY not in obs:
            raise KeyError(f"observations need a {META_ACTION_KEY!r} key for the consistency loss")
        self.meta_actions[self.pos] = np.asarray(obs[META_ACTION_KEY]).reshape(self.n_envs, -1).argmax(axis=1)
        if REFERENCE_KEY in obs:
            self.references[self.pos] = np.asarray(obs[REFERENCE_KEY]).reshape(self.n_envs, -1)
        super().add(obs, *args, **kwargs)

    def get(self, batch_size: int | None = None) -> Generator[MetaActionRolloutSamples, None, None]:  # type: ignore[override]
        if not self.generator_ready:
            self.meta_actions = self.swap_and_flatten(self.meta_actions)
            self.references = self.swap_and_flatten(self.references)
        yield from super().get(batch_size)

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> MetaActionRolloutSamples:
        base = super()._get_samples(batch_inds, env)
        meta = self.to_torch(self.meta_actions[batch_inds].flatten()).long()
        refs = self.to_torch(self.references[batch_inds])
        return MetaActionRolloutSamples(*base, meta_actions=meta, references=refs)
