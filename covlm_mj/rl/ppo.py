"""PPO with the paper's consistency loss: L_total = L_RL + lambda * L_Cons, per minibatch.

`ConsistencyPPO.train` is stable-baselines3's `PPO.train` (MIT licence) with one addition: the
consistency loss between the policy's MEAN action (so the gradient reaches the actor) and the VLM's
meta-action stored with each rollout step. With lambda = 0 nothing is added and the update is
bit-identical to stock PPO on the same data and seed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.policies import MultiInputActorCriticPolicy
from stable_baselines3.common.utils import explained_variance
from torch.nn import functional as F

from covlm_mj.rl.buffers import MetaActionRolloutBuffer
from covlm_mj.rl.consistency import ConsistencyHead, PrototypeMode


class ConsistencyPolicy(MultiInputActorCriticPolicy):
    """SB3's multi-input actor-critic plus a consistency head; it can also return mean actions."""

    def __init__(
        self,
        *args: Any,
        prototype_mode: PrototypeMode = "relative",
        text_prototypes: np.ndarray | None = None,
        consistency_temperature: float = 0.5,
        **kwargs: Any,
    ):
        self._head_kwargs = {
            "mode": prototype_mode,
            "text_prototypes": text_prototypes,
            "temperature": consistency_temperature,
        }
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)  # the stock networks first: same initial weights as plain PPO
        action_dim = int(np.prod(self.action_space.shape))
        self.consistency_head = ConsistencyHead(action_dim=action_dim, **self._head_kwargs)
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            prototype_mode=self._head_kwargs["mode"],
            text_prototypes=self._head_kwargs["text_prototypes"],
            consistency_temperature=self._head_kwargs["temperature"],
        )
        return data

    def evaluate_actions_with_mean(self, obs, actions: th.Tensor):
        """Values, log-probabilities, entropy (as `evaluate_actions`) and the distribution's mean action."""
        features = self.extract_features(obs)
        if self.share_features_extractor:
            latent_pi, latent_vf = self.mlp_extractor(features)
        else:
            pi_features, vf_features = features
            latent_pi = self.mlp_extractor.forward_actor(pi_features)
            latent_vf = self.mlp_extractor.forward_critic(vf_features)
        distribution = self._get_action_dist_from_latent(latent_pi)
        log_prob = distribution.log_prob(actions)
        values = self.value_net(latent_vf)
        entropy = distribution.entropy()
        return values, log_prob, entropy, distribution.distribution.mean


class ConsistencyPPO(PPO):
    """PPO whose loss adds `consistency_coef` (the paper's lambda) times the consistency loss."""

    def __init__(
        self, policy: Any = ConsistencyPolicy, env: Any = None, consistency_coef: float = 0.1, **kwargs
    ):
        if consistency_coef < 0:
            raise ValueError(f"consistency_coef (lambda) must be >= 0, got {consistency_coef}")
        self.consistency_coef = float(consistency_coef)
        kwargs.setdefault("rollout_buffer_class", MetaActionRolloutBuffer)
        super().__init__(policy, env, **kwargs)

    def train(self) -> None:
        """Update the policy on the gathered rollout buffer (SB3's PPO.train + lambda * L_Cons)."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)
        if self.clip_range_vf is not None:
            clip_range_vf = self.clip_range_vf(self._current_progress_remaining)

        entropy_losses, pg_losses, value_losses, clip_fractions = [], [], [], []
        cons_losses, agreements = [], []
        continue_training = True
        for epoch in range(self.n_epochs):
            approx_kl_divs = []
            for rollout_data in self.rollout_buffer.get(self.batch_size):
                actions = rollout_data.actions
                if isinstance(self.action_space, spaces.Discrete):
                    actions = rollout_data.actions.long().flatten()
                values, log_prob, entropy, mean_actions = self.policy.evaluate_actions_with_mean(
                    rollout_data.observations, actions
                )
                values = values.flatten()
                advantages = rollout_data.advantages
                if self.normalize_advantage and len(advantages) > 1:
                    advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
                ratio = th.exp(log_prob - rollout_data.old_log_prob)
                policy_loss_1 = advantages * ratio
                policy_loss_2 = advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)
                policy_loss = -th.min(policy_loss_1, policy_loss_2).mean()
                pg_losses.append(policy_loss.item())
                clip_fractions.append(th.mean((th.abs(ratio - 1) > clip_range).float()).item())
                if self.clip_range_vf is None:
                    values_pred = values
                else:
                    values_pred = rollout_data.old_values + th.clamp(
                        values - rollout_data.old_values, -clip_range_vf, clip_range_vf
                    )
                value_loss = F.mse_loss(rollout_data.returns, values_pred)
                value_losses.append(value_loss.item())
                entropy_loss = -th.mean(-log_prob) if entropy is None else -th.mean(entropy)
                entropy_losses.append(entropy_loss.item())

                loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss

                head = self.policy.consistency_head
                targets = (rollout_data.meta_actions, rollout_data.references)
                if self.consistency_coef > 0:
                    cons_loss, agreement = head.loss(mean_actions, *targets)
                    loss = loss + self.consistency_coef * cons_loss
                else:  # lambda = 0: measure only, leave the update exactly as stock PPO's
                    with th.no_grad():
                        cons_loss, agreement = head.loss(mean_actions, *targets)
                cons_losses.append(cons_loss.item())
                agreements.append(agreement.item())

                with th.no_grad():
                    log_ratio = log_prob - rollout_data.old_log_prob
                    approx_kl_div = th.mean((th.exp(log_ratio) - 1) - log_ratio).cpu().numpy()
                    approx_kl_divs.append(approx_kl_div)
                if self.target_kl is not None and approx_kl_div > 1.5 * self.target_kl:
                    continue_training = False
                    if self.verbose >= 1:
                        print(f"Early stopping at step {epoch} due to reaching max kl: {approx_kl_div:.2f}")
                    break

                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()

            self._n_updates += 1
            if not continue_training:
                break

        explained_var = explained_variance(
            self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten()
        )
        self.logger.record("train/entropy_loss", np.mean(entropy_losses))
        self.logger.record("train/policy_gradient_loss", np.mean(pg_losses))
        self.logger.record("train/value_loss", np.mean(value_losses))
        self.logger.record("train/approx_kl", np.mean(approx_kl_divs))
        self.logger.record("train/clip_fraction", np.mean(clip_fractions))
        self.logger.record("train/loss", loss.item())
        self.logger.record("train/explained_variance", explained_var)
        self.logger.record("train/consistency_loss", np.mean(cons_losses))
        self.logger.record("train/meta_action_agreement", np.mean(agreements))
        self.logger.record("train/consistency_lambda", self.consistency_coef)
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        if self.clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)
