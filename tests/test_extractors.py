"""The features extractor: one-hot class ids, class-count fractions, and nothing else leaks in."""

import gymnasium as gym
import numpy as np
import torch as th

from covlm_mj.env.observations import class_counts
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


def test_class_counts_are_the_pixels_of_each_class_per_cell():
    rng = np.random.default_rng(0)
    ids = rng.integers(0, NUM_CLASSES, (2, 8, 12)).astype(np.uint8)
    cell = 4
    rows, cols = np.arange(8) // cell, np.arange(12) // cell
    counts = class_counts(ids, rows[:, None] * 3 + cols[None, :], 6)
    assert counts.shape == (2, NUM_CLASSES, 6) and counts.dtype == np.uint8
    assert (counts.sum(axis=1) == cell * cell).all()  # every pixel counted once
    for view, c, r, k in [(0, 3, 0, 1), (1, 5, 1, 2), (1, 0, 0, 0)]:
        block = ids[view, r * cell : (r + 1) * cell, k * cell : (k + 1) * cell]
        assert counts[view, c, r * 3 + k] == (block == c).sum()


def test_grid_extractor_sees_class_fractions():
    space = gym.spaces.Dict(
        {
            "seg_grid": gym.spaces.Box(0, 16, (NUM_CLASSES, 16, 32), np.uint8),
            "vehicle_measures": gym.spaces.Box(-1, 1, (3,), np.float32),
        }
    )
    th.manual_seed(0)
    net = DrivingExtractor(space, features_dim=64, cnn_dim=32)
    assert net.image_key == "seg_grid" and net.vector_keys == ["vehicle_measures"]
    road = th.zeros(2, NUM_CLASSES, 16, 32)
    road[:, 1] = 16.0
    car = road.clone()
    car[:, 1, 6:8, 14:18], car[:, 4, 6:8, 14:18] = 8.0, 8.0  # half of eight cells now show class 4
    obs = {"seg_grid": road, "vehicle_measures": th.zeros(2, 3)}
    base = net(obs)
    assert not th.allclose(net(dict(obs, seg_grid=car))[:, :32], base[:, :32])
    assert th.allclose(net(dict(obs, seg_grid=car))[:, 32:], base[:, 32:])


def test_cnn_runs_channels_last_with_the_contiguous_values():
    space = gym.spaces.Dict(
        {
            "seg_grid": gym.spaces.Box(0, 16, (NUM_CLASSES, 16, 32), np.uint8),
            "vehicle_measures": gym.spaces.Box(-1, 1, (3,), np.float32),
        }
    )
    th.manual_seed(1)
    net = DrivingExtractor(space, features_dim=64, cnn_dim=32)
    obs = {"seg_grid": th.randint(0, 17, (4, NUM_CLASSES, 16, 32)), "vehicle_measures": th.rand(4, 3)}
    fast = net(obs)
    assert net.cnn[0].weight.is_contiguous(memory_format=th.channels_last)
    net.memory_format = th.contiguous_format
    slow = net(obs)
    assert net.cnn[0].weight.is_contiguous()
    assert th.allclose(fast, slow, atol=1e-6)
    fast.sum().backward()  # and the gradient flows in either layout
    assert net.cnn[0].weight.grad is not None
