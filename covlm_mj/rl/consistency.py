"""The consistency loss between the policy's action and the VLM's meta-action, in three prototype modes.

`relative` (the default): each meta-action is a region of the action [throttle u, steer d] relative to
the current state, as Table I words it: the current speed v and the route-following steer d_r of the
pure-pursuit driver at this moment (`action_reference` = [d_r, v km/h] in the observation; the policy
does not see it). Throttle 0 holds the speed (it coasts gently); m_u, m_d are small margins:
- SLOW (reduce speed or keep a lower velocity): u <= -m_u, or u <= m_u when v < 12 km/h; a SLOW plan
  that says "stop" (the reference's optional third entry, `guidance.stop_reference`) keeps the lower
  velocity only below 1 km/h: it asks for the brake until the car stands; and where the plan states
  how far (the optional fourth entry, `guidance.brake_reference`: the pedal p that stops the car there)
  for u <= -max(m_u, p), the brake that stops in time, not any brake;
- FAST (accelerate or keep a higher speed): u >= m_u, or u >= -m_u when v >= 20 km/h;
- LEFT / RIGHT (steer / move left or right): d >= max(d_r - m_d, m_d) / d <= min(d_r + m_d, -m_d): at
  least as far as the route needs now (a left turn), and at least m_d off straight; with the reference's
  optional fifth entry (`guidance.turn_move_off`) also u >= m_u below 5 km/h: a turn plan moves a
  standing car off;
- IDLE (keep the current state): |u| <= 2 m_u and |d - d_r| <= m_d: hold the speed, follow the route.
Each region is two signed margins c >= 0 (`relative_margins`); the loss is the hinge sum of relu(-c)
over the target's margins, which stops pushing once the action is consistent, and agreement is "both
margins of the target >= 0" (`relative_agreement`), the one definition that training and `covlm eval`
share. Any meta-action, IDLE included, can agree, and one action may agree with several (FAST and LEFT).

`action` (the first implementation, kept for ablations): the paper's softmax over fixed directions
(SLOW = brake, FAST = throttle, LEFT / RIGHT = steer, IDLE = zero), cross-entropy L_Cons = -log
exp(omega_j^T a) / sum_i exp(omega_i^T a). `text`: the same softmax over the Table I description
embeddings, with a learned projection of the action into the embedding space.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch as th
from torch import nn

from covlm_mj.vlm.guidance import REFERENCE_KEY
from covlm_mj.vlm.meta_actions import MetaAction

__all__ = ["REFERENCE_KEY", "ConsistencyHead", "relative_agreement", "relative_margins", "action_meta_action"]

PrototypeMode = Literal["relative", "action", "text"]
PROTOTYPE_MODES = ("relative", "action", "text")
MARGIN_THROTTLE, MARGIN_STEER = 0.1, 0.1
SLOW_BELOW_KMH, FAST_ABOVE_KMH = 12.0, 20.0  # "a lower velocity" / "a higher speed" (target 25 km/h)
STOPPED_BELOW_KMH = 1.0  # a stop plan's "lower velocity": standing
MOVE_OFF_BELOW_KMH = 5.0  # guidance.turn_move_off: below this a turn plan asks for throttle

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


def relative_margins(
    actions: th.Tensor, reference: th.Tensor, m_u: float = MARGIN_THROTTLE, m_d: float = MARGIN_STEER
) -> th.Tensor:
    """(B, 5, 2) signed margins (>= 0: satisfied) of each meta-action's region for actions (B, 2) given
    references (B, 2) = [d_r, v km/h], (B, 3) with a stop flag (1: the plan says stop), (B, 4) with
    the brake pedal the stop asks for, or (B, 5) with the move-off flag (1: a turn plan asks a car
    slower than MOVE_OFF_BELOW_KMH for throttle); a meta-action with one condition gets a slack second."""
    u, d = actions[:, 0], actions[:, 1]
    d_r, v = reference[:, 0], reference[:, 1]
    zero = th.zeros_like(u)
    never = zero - 1e3
    low = zero + SLOW_BELOW_KMH
    if reference.shape[1] > 2:
        low = th.where(reference[:, 2] > 0.5, zero + STOPPED_BELOW_KMH, low)
    brake = th.clamp(reference[:, 3], min=m_u) if reference.shape[1] > 3 else zero + m_u
    slow = th.maximum(-brake - u, th.where(v < low, m_u - u, never))
    fast = th.maximum(u - m_u, th.where(v >= FAST_ABOVE_KMH, u + m_u, never))
    left = d - th.maximum(d_r - m_d, zero + m_d)
    right = th.minimum(d_r + m_d, zero - m_d) - d
    idle_u, idle_d = 2 * m_u - u.abs(), m_d - (d - d_r).abs()
    free = zero + 1e3  # the second margin of a one-condition meta-action: always satisfied
    move = free
    if reference.shape[1] > 4:
        move = th.where((reference[:, 4] > 0.5) & (v < MOVE_OFF_BELOW_KMH), u - m_u, free)
    rows = [(slow, free), (fast, free), (left, move), (right, move), (idle_u, idle_d)]
    return th.stack([th.stack(r, dim=1) for r in rows], dim=1)


def relative_agreement(action: np.ndarray, reference: np.ndarray, meta_action: int) -> bool:
    """Whether one action [u, d] lies in `meta_action`'s region given the reference [d_r, v km/h(, stop)]."""
    a = th.as_tensor(np.asarray(action, np.float32).reshape(1, 2))
    r = th.as_tensor(np.asarray(reference, np.float32).reshape(1, -1))
    return bool((relative_margins(a, r)[0, int(meta_action)] >= 0).all())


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
        if mode in ("action", "relative"):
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

    def loss(
        self, actions: th.Tensor, targets: th.Tensor, reference: th.Tensor | None = None
    ) -> tuple[th.Tensor, th.Tensor]:
        """(mean L_Cons, agreement rate). `relative`: the hinge on the target region's margins and the
        share of actions inside it (needs `reference`); else cross-entropy and argmax agreement."""
        if self.mode == "relative":
            if reference is None:
                raise ValueError(f"relative prototypes need the {REFERENCE_KEY!r} observation")
            margins = relative_margins(actions, reference)[th.arange(len(targets)), targets]  # (B, 2)
            loss = th.relu(-margins).sum(dim=1).mean()
            return loss, (margins >= 0).all(dim=1).float().mean()
        logits = self.logits(actions)
        loss = nn.functional.cross_entropy(logits, targets)
        agreement = (logits.argmax(dim=1) == targets).float().mean()
        return loss, agreement
