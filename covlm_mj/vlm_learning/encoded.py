"""A dataset split encoded for teacher forcing: dialogues tokenised once, images decoded and tiled per batch
exactly as the `hf` backend serves them at query time, so training and inference see the same pixels."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from covlm_mj.vlm.backends.checkpoint import tile_size
from covlm_mj.vlm.panorama import (
    class_input,
    class_pixel_values,
    compose_panorama,
    dynamic_tiles,
    to_pixel_values,
)
from covlm_mj.vlm_learning.aux_target import head_targets
from covlm_mj.vlm_learning.dataset import read_records, read_views
from covlm_mj.vlm_learning.model import collate, encode_dialogue, image_seq_length, token_weights


class Encoded:
    """A split's dialogues, tokenised once; the images are decoded and tiled per batch."""

    def __init__(self, root: Path, records: list[dict[str, Any]], tokenizer: Any, system: str, model: Any,
                 max_tiles: int, plan_weight: float, digit_weight: float):  # fmt: skip
        self.root, self.records, self.max_tiles = root, records, max_tiles
        self.tile = tile_size(model.config.vision_config)[0]
        self._tiles: dict[int, np.ndarray] = {}  # uint8 RGB tiles, decoded once
        self._views: dict[str, np.ndarray] = {}  # class views by path, decoded once
        self.frames, self.n_classes = class_input(int(getattr(model.config.vision_config, "num_channels", 3)))
        # a two-moment tower's second input: each moment's previous one among all recorded moments
        self.previous = previous_moments(records, read_records(root)) if self.frames == 2 else []
        self.n_image = n_image = image_seq_length(model) * len(self.pixel_values(0))
        self.aux = torch.tensor([head_targets(r["label"]) for r in records], dtype=torch.float32)
        self.rows, self.turns = [], []
        for r in records:
            ids, labels, turns = encode_dialogue(tokenizer, system, r["messages"], n_image)
            weights = token_weights(tokenizer, ids, turns, plan_weight, digit_weight)
            self.rows.append((ids, labels, weights))
            self.turns.append(turns)

    def tiles(self, i: int) -> np.ndarray:
        """The (n, tile, tile, 3) uint8 tiles of sample i (the hf backend's panorama and tiling)."""
        if i not in self._tiles:
            views = read_views(self.root / self.records[i]["views"])
            pano = compose_panorama(views, self.tile)
            self._tiles[i] = dynamic_tiles(pano, self.tile, self.max_tiles)
        return self._tiles[i]

    def pixel_values(self, i: int) -> np.ndarray:
        """Sample i's model input, as the hf backend makes it: RGB tiles, or class fractions (of this
        moment, and of the one before for a two-moment tower)."""
        if self.frames:
            previous = self.views(self.previous[i]) if self.frames == 2 else None
            return class_pixel_values(self.views(self.records[i]["views"]), self.tile, self.max_tiles,
                                      self.n_classes, previous)  # fmt: skip
        return to_pixel_values(self.tiles(i))

    def views(self, path: str) -> np.ndarray:
        """The six class views of the moment recorded at `path`, decoded once."""
        if path not in self._views:
            self._views[path] = read_views(self.root / path)
        return self._views[path]

    def batch(
        self, indices: list[int], pad_id: int, first_turn_only: bool = False
    ) -> dict[str, torch.Tensor]:
        """Model inputs of some samples (with loss weights on the Identification answer only, if asked)."""
        pvs = [self.pixel_values(i) for i in indices]
        rows = [self.rows[i] for i in indices]
        if first_turn_only:
            rows = [(ids, lab, [w * (t == 0) for w, t in zip(ws, self.turns[i], strict=True)])
                    for i, (ids, lab, ws) in zip(indices, rows, strict=True)]  # fmt: skip
        return collate(rows, pad_id, pvs)


def previous_moments(records: list[dict[str, Any]], recorded: list[dict[str, Any]]) -> list[str]:
    """The views path of each record's previous moment in its episode among all `recorded` ones (its own
    at the episode's first), as the hf backend pairs a query with its stream's previous one."""
    steps: dict[str, list[tuple[int, str]]] = {}
    for r in recorded:
        steps.setdefault(r["episode"], []).append((r["step"], r["views"]))
    out = []
    for r in records:
        earlier = [(step, path) for step, path in steps.get(r["episode"], []) if step < r["step"]]
        out.append(max(earlier)[1] if earlier else r["views"])
    return out
