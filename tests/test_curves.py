"""Training curves: the trailing mean and the seed band (mean and min-max of several runs on one grid)."""

from __future__ import annotations

import numpy as np
import pytest

from covlm_mj.viz.curves import plot_seed_bands, seed_band, smooth


def write_episodes(path, steps, rewards):
    lines = ["timesteps,reward,speed_mean,distance_m"]
    lines += [f"{s},{r},{r / 10},{r * 2}" for s, r in zip(steps, rewards, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_smooth_is_a_trailing_mean():
    np.testing.assert_allclose(smooth(np.array([1.0, 3.0, 5.0, 7.0]), 2), [1.0, 2.0, 4.0, 6.0])


def test_seed_band_resamples_each_seed_on_one_grid_up_to_the_shortest_run(tmp_path):
    a = write_episodes(tmp_path / "a.csv", [0, 100, 200], [0.0, 10.0, 20.0])  # reward = step / 10
    b = write_episodes(tmp_path / "b.csv", [0, 50, 100, 150], [10.0, 15.0, 20.0, 25.0])  # step / 10 + 10
    steps, mean, lo, hi = seed_band([a, b], "reward", window=1, points=5)
    np.testing.assert_allclose(steps, [0, 37.5, 75, 112.5, 150])  # b is the shorter run
    np.testing.assert_allclose(lo, steps / 10)
    np.testing.assert_allclose(hi, steps / 10 + 10)
    np.testing.assert_allclose(mean, steps / 10 + 5)


def test_seed_band_figure_is_written_as_svg(tmp_path):
    a = write_episodes(tmp_path / "a.csv", [0, 100, 200], [0.0, 10.0, 20.0])
    out = plot_seed_bands({"RL": [a, a]}, tmp_path / "fig.svg")
    assert out.read_text().lstrip().startswith("<?xml") and "RL (2 seeds)" in out.read_text()
    assert seed_band([], "reward", 1)[0].size == 0
    with pytest.raises(KeyError):
        seed_band([a], "no_such_column", 1)
