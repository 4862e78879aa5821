"""A training-only auxiliary target for the learned VLM: linear heads that read the critical object's class
and camera view straight from the projected image tokens.

A decoder trained from scratch learns the text prior long before the image path carries anything (the
tiny model names a vehicle whatever the image shows, `results/vlm/README.md`); these heads give the
vision tower and projector a gradient of their own. They are not part of the saved model: the `hf`
backend loads the folder unchanged.
"""

from __future__ import annotations

from typing import Any

import torch

from covlm_mj.sensors.cameras import CAMERA_NAMES

CLASSES = ("none", "vehicle", "pedestrian", "obstacle")
VIEWS = ("none", *CAMERA_NAMES)


def aux_targets(label: dict[str, Any]) -> tuple[int, int]:
    """(class index, view index) of a moment's oracle label; no critical object (or an unknown kind) is
    'none'."""
    kind, view = label.get("critical_class") or "none", label.get("critical_view") or "none"
    return (CLASSES.index(kind) if kind in CLASSES else 0, VIEWS.index(view) if view in VIEWS else 0)


def _projector(model: Any) -> torch.nn.Module:
    """The multimodal projector of an InternVL model (plain or wrapped by peft)."""
    for name, module in model.named_modules():
        if name.endswith("multi_modal_projector"):
            return module
    raise ValueError("the model has no multi_modal_projector: the auxiliary target needs an InternVL model")


class AuxTarget(torch.nn.Module):
    """The heads, and a hook that keeps the projector's output of the last forward pass.

    `tokens` is the number of image tokens per sample (tiles x tokens per tile), `hidden` their width."""

    def __init__(self, model: Any, tokens: int, hidden: int):
        super().__init__()
        self.tokens = tokens
        self.kind = torch.nn.Linear(tokens * hidden, len(CLASSES))
        self.view = torch.nn.Linear(tokens * hidden, len(VIEWS))
        self._features: torch.Tensor | None = None
        self._hook = _projector(model).register_forward_hook(self._keep)

    def _keep(self, module: Any, inputs: Any, output: torch.Tensor) -> None:
        self._features = output

    def loss(self, targets: torch.Tensor) -> torch.Tensor:
        """Cross-entropy of class and view, summed, for the samples of the last forward pass; `targets`
        is (batch, 2) of `aux_targets`."""
        if self._features is None:
            raise RuntimeError("no forward pass with images since the hook was attached")
        flat = self._features.reshape(len(targets), -1).float()
        ce = torch.nn.functional.cross_entropy
        return ce(self.kind(flat), targets[:, 0]) + ce(self.view(flat), targets[:, 1])

    def detach(self) -> None:
        """Remove the hook (the model is then as it was)."""
        self._hook.remove()
