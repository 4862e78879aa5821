"""The 256-dim features extractor: a small CNN over the segmentation view plus an MLP over vectors.

The view comes in one of two forms (the paper gives no encoder): `seg_camera`, per-pixel class ids, enters
a NatureCNN-like net as one-hot channels (~22 M multiply-adds for a 64 x 128 view, plus building the
one-hot); `seg_grid`, class counts per 4 x 4 cell, enters a lean CNN directly (~2.5 M, nothing to build).
The CNN was ~75 % of RL's training time on a CPU (py-spy, results/README.md §4.7).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from covlm_mj.rl.consistency import REFERENCE_KEY
from covlm_mj.semantics import NUM_CLASSES

IMAGE_KEY = "seg_camera"
GRID_KEY = "seg_grid"
IMAGE_KEYS = (IMAGE_KEY, GRID_KEY)  # never normalised by VecNormalize
NOT_POLICY_INPUTS = (REFERENCE_KEY,)  # what the consistency loss reads; the policy never does


class DrivingExtractor(BaseFeaturesExtractor):
    """Concatenates CNN features of the class image (if any) with MLP features of every vector key.

    `seg_camera` is (K, H, W) uint8 class ids; it enters the CNN as K x C one-hot channels (C = the
    space's classes: its high + 1, 12 by default, 15 with lamp states), so the network never treats class
    ids as intensities. `seg_grid` is (K x C, h, w) pixel counts,
    scaled to fractions. Vector keys are flattened in sorted key order.
    """

    #: the CNN's weights (from the first forward on) and inputs are laid out channels-last: CPU convolutions,
    #: their backward most, run faster so (benchmarks/cnn_layout.py), with the same values to float rounding
    memory_format = th.channels_last

    def __init__(self, observation_space: gym.spaces.Dict, features_dim: int = 256, cnn_dim: int = 128):
        super().__init__(observation_space, features_dim)
        spaces_ = observation_space.spaces
        self.image_key = next((k for k in IMAGE_KEYS if k in spaces_), None)
        self.vector_keys = sorted(k for k in spaces_ if k not in IMAGE_KEYS and k not in NOT_POLICY_INPUTS)
        vec_dim = int(sum(np.prod(spaces_[k].shape) for k in self.vector_keys))
        mlp_dim = features_dim
        if self.image_key is not None:
            shape = spaces_[self.image_key].shape
            if self.image_key == GRID_KEY:
                self.cnn, self.cell_pixels = grid_cnn(shape[0], cnn_dim), float(spaces_[GRID_KEY].high.max())
            else:
                self.classes = int(spaces_[IMAGE_KEY].high.max()) + 1
                self.cnn = nature_cnn(shape[0] * self.classes, cnn_dim)
            mlp_dim = features_dim - cnn_dim
        self.mlp = nn.Sequential(nn.Linear(vec_dim, 256), nn.ReLU(), nn.Linear(256, mlp_dim), nn.ReLU())

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        vec = th.cat([observations[k].flatten(1).float() for k in self.vector_keys], dim=1)
        out = self.mlp(vec)
        if self.image_key is None:
            return out
        image = observations[self.image_key]
        if not self.cnn[0].weight.is_contiguous(memory_format=self.memory_format):
            self.cnn.to(memory_format=self.memory_format)  # here, not at build: SB3's init wants contiguous
        if self.image_key == GRID_KEY:
            image = image.float() / self.cell_pixels
        else:
            image = class_onehot(image, self.classes)
        return th.cat([self.cnn(image.contiguous(memory_format=self.memory_format)), out], dim=1)


def nature_cnn(in_channels: int, out_dim: int) -> nn.Sequential:
    """NatureCNN-like strides over one-hot classes at full resolution."""
    return conv_encoder(in_channels, out_dim, [(32, 8, 4, 2), (64, 4, 2, 1), (64, 3, 1, 1)])


def grid_cnn(in_channels: int, out_dim: int) -> nn.Sequential:
    """Over class fractions per cell (a 16 x 32 grid for a 64 x 128 view): one narrow 3 x 3 layer at the
    grid's resolution, then two stride-2 ones to 4 x 8. Forward + backward of 256 grids: ~9x cheaper
    than `nature_cnn` on 256 views (87 vs 750 ms on 2 cores)."""
    return conv_encoder(in_channels, out_dim, [(16, 3, 1, 1), (32, 3, 2, 1), (64, 3, 2, 1)])


def conv_encoder(in_channels: int, out_dim: int, layers: list[tuple[int, int, int, int]]) -> nn.Sequential:
    """ReLU convolutions, `(channels, kernel, stride, padding)` each, pooled to 4 x 8, then a linear layer."""
    modules: list[nn.Module] = []
    for channels, kernel, stride, padding in layers:
        modules += [nn.Conv2d(in_channels, channels, kernel, stride=stride, padding=padding), nn.ReLU()]
        in_channels = channels
    pooled = in_channels * 4 * 8
    return nn.Sequential(
        *modules, nn.AdaptiveAvgPool2d((4, 8)), nn.Flatten(), nn.Linear(pooled, out_dim), nn.ReLU()
    )


def class_onehot(ids: th.Tensor, classes: int = NUM_CLASSES) -> th.Tensor:
    """(B, K, H, W) class ids -> (B, K * classes, H, W) float one-hot, view-major channels.

    A scatter into a zeroed float buffer, instead of `one_hot(...).permute(...).float()`, which built an
    int64 tensor and copied it twice.
    """
    ids = ids.long().clamp_(0, classes - 1)
    batch, views, height, width = ids.shape
    onehot = th.zeros(batch, views, classes, height, width, device=ids.device)
    onehot.scatter_(2, ids.unsqueeze(2), 1.0)
    return onehot.view(batch, views * classes, height, width)
