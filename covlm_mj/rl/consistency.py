"""The paper's consistency loss: a softmax over meta-action prototypes of omega_i^T g(a_t), cross-entropy
against the VLM's meta-action j (L_Cons = -log exp(omega_j^T g(a)) / sum_i exp(omega_i^T g(a))).

Two prototype modes: `action` (fixed directions in action space [throttle, steer]: SLOW = brake, FAST =
throttle, LEFT / RIGHT = steer, IDLE = zero) and `text` (the Table I description embeddings, with `g` a
learned projection of the action into the embedding space).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch as th
from torch import nn

from covlm_mj.vlm.meta_actions import MetaAction

PrototypeMode = Literal["action", "text"]
PROTOTYPE_MODES = ("action", "text")

#: Prototype directions in action space [throttle, steer] in MetaAction order.
ACTION_PROTOTYPES = np.array(
    [
        [-1.0, 0.0],  # SLOW: brake
        [1.0, 0.0],  # FAST: throttle
        [0.0, 1.0],  # LEFT: steer left (+)
        [0.0, -1.0],  # RIGHT: steer right
        [0.0, 0.0],  # IDLE: keep the current state
    ],
    dtype=np.float32,
)
assert [m.name for m in MetaAction] == ["SLOW", "FAST", "LEFT", "RIGHT", "IDLE"]


def action_meta_action(action: np.ndarray) -> int:
    """The meta-action an action [throttle, steer] is closest to: the argmax of its `action`-prototype
    scores (what the `action` head's agreement counts); used to measure agreement in evaluation."""
    return int(np.argmax(ACTION_PROTOTYPES @ np.asarray(action, np.float32).reshape(2)))


class ConsistencyHead(nn.Module):
    """Scores an action against the five meta-action prototypes; the loss and agreement rate come from it."""

    def __init__(
        self,
        mode: PrototypeMode = "action",
        action_dim: int = 2,
        text_prototypes: np.ndarray | None = None,
        temperature: float = 0.5,
        seed: int = 0,
    ):
        super().__init__()
        if mode not in PROTOTYPE_MODES:
            raise ValueError(f"unknown prototype mode {mode!r}; choose one of {PROTOTYPE_MODES}")
        if temperature <= 0:
            raise ValueError(f"temperature must be > 0, got {temperature}")
        self.mode, self.temperature = mode, float(temperature)
        if mode == "action":
            if action_dim != ACTION_PROTOTYPES.shape[1]:
                raise ValueError(f"action prototypes need a 2-d action, got {action_dim}")
            self.register_buffer("prototypes", th.as_tensor(ACTION_PROTOTYPES))
            self.projection = None
        else:
            if text_prototypes is None or np.shape(text_prototypes)[0] != len(MetaAction):
                raise ValueError("text prototypes need a (5, d) array of Table I description embeddings")
            protos = th.as_tensor(np.asarray(text_prototypes, np.float32))
            self.register_buffer("prototypes", nn.functional.normalize(protos, dim=1))
            # built without the default init and seeded privately: the global torch RNG (and so PPO's
            # initial weights and action sampling) stays exactly as in stock PPO
            self.projection = nn.utils.skip_init(nn.Linear, action_dim, protos.shape[1])
            gen = th.Generator().manual_seed(seed)
            with th.no_grad():
                self.projection.weight.copy_(th.randn(self.projection.weight.shape, generator=gen) * 0.5)
                self.projection.bias.zero_()

    def logits(self, actions: th.Tensor) -> th.Tensor:
        """(B, 5) scores omega_i^T g(a) / temperature."""
        g = actions if self.projection is None else nn.functional.normalize(self.projection(actions), dim=1)
        return g @ self.prototypes.T / self.temperature

    def loss(self, actions: th.Tensor, targets: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """(mean cross-entropy L_Cons, agreement rate: how often the argmax prototype is the target)."""
        logits = self.logits(actions)
        loss = nn.functional.cross_entropy(logits, targets)
        agreement = (logits.argmax(dim=1) == targets).float().mean()
        return loss, agreement
