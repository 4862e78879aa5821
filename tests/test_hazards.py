"""The hazards ahead of the ego (covlm_mj.env.hazards) and the hazard-aware reward they cap."""

from __future__ import annotations

import math

import numpy as np
import pytest
from stopped_car import stopped_car_ahead

from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.env.hazards import hazard_speed_kmh, in_path, leader_gaps
from covlm_mj.env.reward import RewardConfig, hazard_speed_factor, speed_factor
from covlm_mj.env.surroundings import EGO_HALF_LENGTH
from covlm_mj.sim.traffic.config import TrafficConfig

CFG = RewardConfig()


@pytest.mark.parametrize("v", [0.0, 5.0, 20.0, 25.0, 27.0, 40.0])
def test_a_cap_at_or_above_the_target_changes_nothing(v: float) -> None:
    for cap in (CFG.target_speed_kmh, 40.0, math.inf):
        assert hazard_speed_factor(v, cap, CFG) == speed_factor(v, CFG)


def test_any_speed_up_to_the_cap_earns_the_full_factor() -> None:
    assert hazard_speed_factor(0.0, 0.0, CFG) == 1.0  # standing behind a stopped car
    assert speed_factor(0.0, CFG) == 0.0  # ... which the plain reward pays nothing for
    assert hazard_speed_factor(8.0, 12.0, CFG) == 1.0


def test_each_kmh_above_the_cap_costs_one_over_the_target() -> None:
    assert hazard_speed_factor(10.0, 0.0, CFG) == pytest.approx(1.0 - 10.0 / 25.0)
    assert hazard_speed_factor(25.0, 0.0, CFG) == pytest.approx(0.0)
    assert hazard_speed_factor(20.0, 15.0, CFG) == pytest.approx(0.8)
    # never above the plain factor: over the target speed the paper's fall is steeper
    assert hazard_speed_factor(28.0, 20.0, CFG) == pytest.approx(speed_factor(28.0, CFG))


def test_leaders_are_objects_in_the_corridor_ahead_of_the_centre() -> None:
    s = np.array([30.0, 30.0, 8.0, np.nan])
    along, across = np.full(4, 2.25), np.full(4, 0.9)
    lat = np.array([0.5, 3.0, -0.2, 0.0])
    path = in_path(lat, across, 0.5)
    assert path.tolist() == [True, False, True, True]
    gaps, speeds, idx = leader_gaps(s, along, np.array([3.0, 0.0, -1.0, 0.0]), path, s_ego=10.0)
    assert idx.tolist() == [0]  # the one at s = 8 is behind the ego's centre, NaN is off the window
    assert gaps[0] == pytest.approx(30.0 - 2.25 - 10.0 - EGO_HALF_LENGTH)
    assert speeds.tolist() == [3.0]


def _stopped_car_ahead(gap: float, hazard: bool) -> DrivingEnv:
    return stopped_car_ahead(gap, reward=RewardConfig(hazard_speed=hazard))[0]


@pytest.mark.parametrize("gap", [4.0, 10.0, 20.0])
def test_the_cap_is_the_speed_that_stops_short_of_a_stopped_car(gap: float) -> None:
    env = _stopped_car_ahead(gap, hazard=True)
    cfg = env.cfg.reward
    want = 3.6 * math.sqrt(2 * cfg.hazard_decel * (gap - cfg.hazard_margin_m))
    assert hazard_speed_kmh(env, cfg.hazard_decel, cfg.hazard_margin_m) == pytest.approx(want, abs=1.5)
    env.close()


def test_nothing_ahead_caps_nothing() -> None:
    env = DrivingEnv(town="town02", traffic=TrafficConfig(density="empty"))
    env.reset(seed=5)
    assert hazard_speed_kmh(env, 2.5, 2.0) == math.inf
    env.close()


def test_standing_behind_a_stopped_car_pays_only_with_the_hazard_reward() -> None:
    rewards = {}
    for hazard in (False, True):
        env = _stopped_car_ahead(3.0, hazard)
        for _ in range(10):
            _, reward, terminated, _, _ = env.step([-1.0, 0.0])
            assert not terminated
        rewards[hazard] = reward
        env.close()
    assert rewards[False] == pytest.approx(0.0, abs=0.02)
    assert rewards[True] > 0.9
