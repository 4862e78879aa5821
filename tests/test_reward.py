"""Unit tests for the paper's lane reward (covlm_mj.env.reward)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from covlm_mj.env.reward import (
    LaneReward,
    RewardConfig,
    RewardTerms,
    angle_factor,
    centering_factor,
    speed_factor,
    std_factor,
)

CFG = RewardConfig(min_speed_kmh=0.0)  # the paper's parameters exactly (configs/paper.yaml)


def test_defaults_are_the_papers_but_the_minimum_speed() -> None:
    assert RewardConfig() == RewardConfig(**{**CFG.__dict__, "min_speed_kmh": 15.0})
    assert CFG.max_speed_kmh == 28.8
    assert CFG.target_speed_kmh == 25.0
    assert CFG.max_distance_m == 4.0
    assert CFG.max_std_center_lane_m == 0.4
    assert CFG.max_angle_center_lane_deg == 90.0
    assert CFG.penalty == -10.0
    assert CFG.std_window == 30


@pytest.mark.parametrize(
    ("v", "expected"),
    [(0.0, 1.0), (10.0, 1.0), (25.0, 1.0), (26.9, 0.5), (28.8, 0.0), (32.6, -1.0)],
)
def test_speed_factor_defaults(v: float, expected: float) -> None:
    assert speed_factor(v, CFG) == pytest.approx(expected)


def test_speed_factor_below_min_when_min_positive() -> None:
    cfg = RewardConfig(min_speed_kmh=10.0)
    assert speed_factor(5.0, cfg) == pytest.approx(0.5)
    assert speed_factor(0.0, cfg) == 0.0
    assert speed_factor(10.0, cfg) == 1.0
    assert speed_factor(20.0, cfg) == 1.0


def test_speed_factor_min_zero_never_divides() -> None:
    assert speed_factor(-3.0, CFG) == 1.0


@pytest.mark.parametrize(("d", "expected"), [(0.0, 1.0), (2.0, 0.5), (-2.0, 0.5), (4.0, 0.0), (9.0, 0.0)])
def test_centering_factor(d: float, expected: float) -> None:
    assert centering_factor(d, CFG) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("deg", "expected"), [(0.0, 1.0), (45.0, 0.5), (-45.0, 0.5), (90.0, 0.0), (180.0, 0.0), (9.0, 0.9)]
)
def test_angle_factor(deg: float, expected: float) -> None:
    assert angle_factor(math.radians(deg), CFG) == pytest.approx(expected)


@pytest.mark.parametrize(("s", "expected"), [(0.0, 1.0), (0.1, 0.75), (0.2, 0.5), (0.4, 0.0), (1.0, 0.0)])
def test_std_factor(s: float, expected: float) -> None:
    assert std_factor(s, CFG) == pytest.approx(expected)


def test_perfect_step_is_one() -> None:
    r = LaneReward()
    assert r(25.0, 0.0, 0.0, False) == 1.0
    assert r.terms == RewardTerms(1.0, 1.0, 1.0, 1.0, 0.0, False, 1.0)


def test_product_of_factors() -> None:
    r = LaneReward()
    # first step: a single deviation has std 0
    got = r(26.9, 2.0, math.radians(45.0), False)
    assert got == pytest.approx(0.5 * 0.5 * 0.5 * 1.0)
    t = r.terms
    assert (t.speed, t.centering, t.angle, t.std) == pytest.approx((0.5, 0.5, 0.5, 1.0))
    assert t.r_eff == pytest.approx(0.5)
    assert t.r_lane == pytest.approx(0.25)
    assert t.reward == got


def test_std_of_known_sequence() -> None:
    r = LaneReward()
    r(25.0, 0.0, 0.0, False)
    got = r(25.0, 0.2, 0.0, False)  # |devs| = [0, 0.2]: population std 0.1
    assert r.terms.deviation_std_m == pytest.approx(0.1)
    assert r.terms.std == pytest.approx(0.75)
    assert got == pytest.approx(1.0 * 0.95 * 1.0 * 0.75)


def test_std_uses_absolute_deviations() -> None:
    r = LaneReward()
    for d in (0.3, -0.3, 0.3, -0.3):
        r(25.0, d, 0.0, False)
    assert r.terms.deviation_std_m == 0.0
    assert r.terms.std == 1.0
    np.testing.assert_allclose(r.history(), [0.3] * 4)


def test_failed_step_gives_penalty_and_still_records() -> None:
    r = LaneReward()
    assert r(25.0, 0.0, 0.0, True) == -10.0
    assert r.terms.failed is True
    assert r.terms.reward == -10.0
    assert r.terms.speed == 1.0  # the factors are still reported
    assert r.history_len == 1
    assert LaneReward(RewardConfig(penalty=-3.0))(25.0, 0.0, 0.0, True) == -3.0


def test_window_rolls_over_after_30() -> None:
    r = LaneReward()
    devs = [0.01 * i for i in range(45)]
    for d in devs:
        r(25.0, d, 0.0, False)
    assert r.history_len == 30
    np.testing.assert_allclose(r.history(), devs[-30:])
    assert r.terms.deviation_std_m == pytest.approx(float(np.std(devs[-30:])))
    # a window that has rolled over completely forgets old spread
    for _ in range(30):
        r(25.0, 1.0, 0.0, False)
    assert r.terms.deviation_std_m == pytest.approx(0.0, abs=1e-12)
    assert r.terms.std == pytest.approx(1.0)


def test_window_before_full_uses_min_n_window() -> None:
    r = LaneReward(RewardConfig(std_window=5))
    seq = [0.1, 0.5, 0.2]
    for d in seq:
        r(25.0, d, 0.0, False)
    assert r.history_len == 3
    assert r.terms.deviation_std_m == pytest.approx(float(np.std(seq)))


def test_window_of_one_has_zero_std() -> None:
    r = LaneReward(RewardConfig(std_window=1))
    for d in (0.0, 3.0, 1.0):
        r(25.0, d, 0.0, False)
        assert r.terms.std == 1.0
    np.testing.assert_allclose(r.history(), [1.0])


def test_reset_clears() -> None:
    r = LaneReward()
    for d in (0.0, 0.4, 0.0, 0.4):
        r(25.0, d, 0.0, False)
    assert r.terms.std < 1.0
    r.reset()
    assert r.history_len == 0
    assert r.history().shape == (0,)
    assert r.terms == RewardTerms()
    assert r(25.0, 0.0, 0.0, False) == 1.0


def test_terms_to_dict() -> None:
    r = LaneReward()
    r(26.9, 2.0, 0.0, False)
    d = r.terms.to_dict()
    assert set(d) == {
        "speed",
        "centering",
        "angle",
        "std",
        "deviation_std_m",
        "failed",
        "reward",
        "r_eff",
        "r_lane",
    }
    assert d["r_eff"] == pytest.approx(0.5)
    assert d["r_lane"] == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"max_speed_kmh": 25.0}, "max_speed_kmh"),
        ({"max_speed_kmh": 20.0}, "max_speed_kmh"),
        ({"min_speed_kmh": -1.0}, "min_speed_kmh"),
        ({"min_speed_kmh": 26.0}, "target_speed_kmh"),
        ({"max_distance_m": 0.0}, "max_distance_m"),
        ({"max_distance_m": -4.0}, "max_distance_m"),
        ({"max_std_center_lane_m": 0.0}, "max_std_center_lane_m"),
        ({"max_angle_center_lane_deg": -90.0}, "max_angle_center_lane_deg"),
        ({"std_window": 0}, "std_window"),
        ({"std_window": 2.5}, "std_window"),
        ({"penalty": math.nan}, "penalty"),
        ({"max_distance_m": math.inf}, "max_distance_m"),
        ({"hazard_decel": 0.0}, "hazard_decel"),
        ({"hazard_margin_m": -1.0}, "hazard_margin_m"),
        ({"hazard_speed": "yes"}, "hazard_speed"),
    ],
)
def test_config_validation(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ValueError) as exc:
        RewardConfig(**kwargs)
    msg = str(exc.value)
    assert field in msg
    assert repr(next(iter(kwargs.values()))) in msg


@settings(max_examples=200, deadline=None)
@given(
    v=st.floats(0.0, 200.0),
    d=st.floats(-50.0, 50.0),
    a=st.floats(-math.pi, math.pi),
    failed=st.booleans(),
)
def test_reward_bounded(v: float, d: float, a: float, failed: bool) -> None:
    r = LaneReward()
    got = r(v, d, a, failed)
    if failed:
        assert got == -10.0
    else:
        assert math.isfinite(got)
        assert got <= 1.0
        if v <= CFG.max_speed_kmh:
            assert 0.0 <= got


def test_step_is_cheap() -> None:
    r = LaneReward()
    n = 2000
    t0 = time.perf_counter()
    for i in range(n):
        r(24.0, 0.01 * (i % 17), 0.05, False)
    per_step = (time.perf_counter() - t0) / n
    assert per_step < 2e-4  # generous: the env's whole step budget is ~1 ms


def test_standing_still_scores_less_than_following_the_lane() -> None:
    """Under the registered env's defaults (what rl-zoo3 and gym.make users train on)."""
    import gymnasium as gym

    import covlm_mj  # noqa: F401 - registers the ids
    from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
    from covlm_mj.sim.traffic.config import TrafficConfig

    def episode_return(act, seed: int) -> float:
        env = gym.make("covlm/town02-v0", traffic=TrafficConfig(density="empty"))
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(act(obs))
            total, done = total + float(reward), terminated or truncated
        env.close()
        return total

    brake = lambda obs: np.array([-1.0, 0.0], np.float32)  # noqa: E731
    driver = PurePursuitAgent()
    for seed in (0, 1):
        still, driving = episode_return(brake, seed), episode_return(driver.act, seed)
        assert still < 0.0 < driving, (seed, still, driving)
