"""The 256-dim features extractor: a small CNN over one-hot segmentation classes plus an MLP over vectors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from covlm_mj.rl.consistency import REFERENCE_KEY
from covlm_mj.semantics import NUM_CLASSES

IMAGE_KEY = "seg_camera"
NOT_POLICY_INPUTS = (REFERENCE_KEY,)  # what the consistency loss reads; the policy never does


class DrivingExtractor(BaseFeaturesExtractor):
    """Concatenates CNN features of the class image (if any) with MLP features of every vector key.

    The image is (K, H, W) uint8 class ids; it enters the CNN as K x NUM_CLASSES one-hot channels, so
    the network never treats class ids as intensities. Vector keys are flattened in sorted key order.
    """

    def __init__(self, observation_space: gym.spaces.Dict, features_dim: int = 256, cnn_dim: int = 128):
        super().__init__(observation_space, features_dim)
        spaces_ = observation_space.spaces
        self.image_key = IMAGE_KEY if IMAGE_KEY in spaces_ else None
        self.vector_keys = sorted(k for k in spaces_ if k != self.image_key and k not in NOT_POLICY_INPUTS)
        vec_dim = int(sum(np.prod(spaces_[k].shape) for k in self.vector_keys))
        mlp_dim = features_dim
        if self.image_key is not None:
            views, height, width = spaces_[self.image_key].shape
            # NatureCNN-like strides: a 64 x 128 view costs ~16 M multiply-adds, cheap enough for CPU PPO
            self.cnn = nn.Sequential(
                nn.Conv2d(views * NUM_CLASSES, 32, 8, stride=4, padding=2),
                nn.ReLU(),
                nn.Conv2d(32, 64, 4, stride=2, padding=1),
                nn.ReLU(),
                nn.Conv2d(64, 64, 3, stride=1, padding=1),
                nn.ReLU(),
                nn.AdaptiveAvgPool2d((4, 8)),
                nn.Flatten(),
                nn.Linear(64 * 4 * 8, cnn_dim),
                nn.ReLU(),
            )
            mlp_dim = features_dim - cnn_dim
        self.mlp = nn.Sequential(nn.Linear(vec_dim, 256), nn.ReLU(), nn.Linear(256, mlp_dim), nn.ReLU())

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        vec = th.cat([observations[k].flatten(1).float() for k in self.vector_keys], dim=1)
        out = self.mlp(vec)
        if self.image_key is None:
            return out
        return th.cat([self.cnn(class_onehot(observations[self.image_key])), out], dim=1)


def class_onehot(ids: th.Tensor) -> th.Tensor:
    """(B, K, H, W) class ids -> (B, K * NUM_CLASSES, H, W) float one-hot, view-major channels.

    A scatter into a zeroed float buffer, instead of `one_hot(...).permute(...).float()`, which built an
    int64 tensor and copied it twice.
    """
    ids = ids.long().clamp_(0, NUM_CLASSES - 1)
    batch, views, height, width = ids.shape
    onehot = th.zeros(batch, views, NUM_CLASSES, height, width, device=ids.device)
    onehot.scatter_(2, ids.unsqueeze(2), 1.0)
    return onehot.view(batch, views * NUM_CLASSES, height, width)
