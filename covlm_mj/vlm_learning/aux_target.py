"""A training-only auxiliary target for the learned VLM: linear heads that read the critical object's class,
camera view and distance, and the meta-action, straight from the projected image tokens.

A decoder trained from scratch learns the text prior long before the image path carries anything (the
tiny model names a vehicle whatever the image shows, `results/vlm/README.md`); these heads give the
vision tower and projector a gradient of their own. They are not part of the saved model: the `hf`
backend loads the folder unchanged. The distance and meta-action heads ask the tower for the geometry
that decides SLOW (a stopped car 5 m ahead), which the class and view alone do not.
"""

from __future__ import annotations

import math
from typing import Any

import torch

from covlm_mj.sensors.cameras import CAMERA_NAMES
from covlm_mj.vlm.meta_actions import MetaAction

CLASSES = ("none", "vehicle", "pedestrian", "obstacle")
VIEWS = ("none", *CAMERA_NAMES)
META_ACTIONS = tuple(m.name for m in MetaAction)
#: The heads by name, in the column order of `head_targets`.
HEADS = ("class", "view", "meta_action", "distance")
DEFAULT_HEADS = ("class", "view")


def aux_targets(label: dict[str, Any]) -> tuple[int, int]:
    """(class index, view index) of a moment's oracle label; no critical object (or an unknown kind) is
    'none'."""
    kind, view = label.get("critical_class") or "none", label.get("critical_view") or "none"
    return (CLASSES.index(kind) if kind in CLASSES else 0, VIEWS.index(view) if view in VIEWS else 0)


def head_targets(label: dict[str, Any]) -> tuple[float, float, float, float]:
    """One row per moment, a column per head of `HEADS`: class, view and meta-action indices, and
    log(1 + distance m) of the critical object (NaN where there is none: that sample's distance is not
    scored)."""
    kind, view = aux_targets(label)
    meta = label.get("meta_action")
    dist = label.get("critical_distance_m")
    log_dist = math.log1p(float(dist)) if kind and dist is not None else math.nan
    return float(kind), float(view), float(META_ACTIONS.index(meta) if meta in META_ACTIONS else 0), log_dist


def check_heads(heads: tuple[str, ...]) -> tuple[str, ...]:
    """`heads`, each named once and known; else one error naming the bad one and the allowed."""
    for h in heads:
        if h not in HEADS:
            raise ValueError(f"unknown auxiliary head {h!r}; use any of {', '.join(HEADS)}")
    if len(set(heads)) != len(heads) or not heads:
        named = ", ".join(heads) or "(none)"
        raise ValueError(f"auxiliary heads {named}: name each of {', '.join(HEADS)} at most once")
    return heads


def _projector(model: Any) -> torch.nn.Module:
    """The multimodal projector of an InternVL model (plain or wrapped by peft)."""
    for name, module in model.named_modules():
        if name.endswith("multi_modal_projector"):
            return module
    raise ValueError("the model has no multi_modal_projector: the auxiliary target needs an InternVL model")


class AuxTarget(torch.nn.Module):
    """The heads, and a hook that keeps the projector's output of the last forward pass.

    `tokens` is the number of image tokens per sample (tiles x tokens per tile), `hidden` their width;
    `heads` names which of `HEADS` to train."""

    def __init__(self, model: Any, tokens: int, hidden: int, heads: tuple[str, ...] = DEFAULT_HEADS):
        super().__init__()
        self.tokens, self.heads = tokens, check_heads(tuple(heads))
        sizes = {"class": len(CLASSES), "view": len(VIEWS), "meta_action": len(META_ACTIONS), "distance": 1}
        self.out = torch.nn.ModuleDict({h: torch.nn.Linear(tokens * hidden, sizes[h]) for h in self.heads})
        self._features: torch.Tensor | None = None
        self._hook = _projector(model).register_forward_hook(self._keep)

    def _keep(self, module: Any, inputs: Any, output: torch.Tensor) -> None:
        self._features = output

    def loss(self, targets: torch.Tensor) -> torch.Tensor:
        """Cross-entropy of each index head plus the smooth-L1 error of log distance (where an object
        is named), summed, for the samples of the last forward pass; `targets` is (batch, 4) of
        `head_targets`."""
        if self._features is None:
            raise RuntimeError("no forward pass with images since the hook was attached")
        flat = self._features.reshape(len(targets), -1).float()
        total = flat.new_zeros(())
        for h, layer in self.out.items():
            y = targets[:, HEADS.index(h)]
            if h != "distance":
                total = total + torch.nn.functional.cross_entropy(layer(flat), y.long())
            elif (named := ~torch.isnan(y)).any():
                total = total + torch.nn.functional.smooth_l1_loss(layer(flat[named]).squeeze(1), y[named])
        return total

    def detach(self) -> None:
        """Remove the hook (the model is then as it was)."""
        self._hook.remove()
