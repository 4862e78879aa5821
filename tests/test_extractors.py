"""The features extractor: class ids become one-hot channels, view-major, and nothing else leaks in."""

import gymnasium as gym
import numpy as np
import torch as th

from covlm_mj.rl.extractors import DrivingExtractor, class_onehot
from covlm_mj.semantics import NUM_CLASSES


def test_class_onehot_matches_the_reference_layout():
    ids = th.randint(0, NUM_CLASSES + 3, (5, 6, 9, 11))
    ref = th.nn.functional.one_hot(ids.clamp(0, NUM_CLASSES - 1), NUM_CLASSES)
    ref = ref.permute(0, 1, 4, 2, 3).flatten(1, 2).float()
    out = class_onehot(ids.float())
    assert out.shape == (5, 6 * NUM_CLASSES, 9, 11)
    assert th.equal(out, ref)
    assert th.equal(out.sum(1), th.full((5, 9, 11), 6.0))  # one class per pixel per view


def test_extractor_features_depend_on_the_image_and_the_vectors():
    space = gym.spaces.Dict(
        {
            "seg_camera": gym.spaces.Box(0, NUM_CLASSES - 1, (1, 16, 32), np.uint8),
            "vehicle_measures": gym.spaces.Box(-1, 1, (3,), np.float32),
        }
    )
    th.manual_seed(0)
    net = DrivingExtractor(space, features_dim=64, cnn_dim=32)
    obs = {"seg_camera": th.zeros(2, 1, 16, 32), "vehicle_measures": th.zeros(2, 3)}
    base = net(obs)
    assert base.shape == (2, 64)
    road = dict(obs, seg_camera=th.full((2, 1, 16, 32), 1.0))
    assert not th.allclose(net(road)[:, :32], base[:, :32])  # CNN half sees the classes
    assert th.allclose(net(road)[:, 32:], base[:, 32:])  # MLP half does not
