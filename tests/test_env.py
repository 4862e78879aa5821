"""The Gymnasium driving environment: API conformance, determinism, terminations and bad input."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import covlm_mj  # noqa: F401  (registers the ids)
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.drivers.rollout import rollout
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.towns.registry import UnknownTownError

TOWNS = ["town02", "town03"]


@pytest.fixture(scope="module", params=TOWNS)
def env(request) -> DrivingEnv:
    return DrivingEnv(town=request.param)


def test_gymnasium_and_sb3_env_checkers(env):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=True)


def test_registered_ids_make_the_right_town():
    from covlm_mj.env.registration import ENV_IDS

    assert {"covlm/carla_town02-v0", "covlm/carla_town03-v0", "covlm/town02-v0"} <= set(ENV_IDS)
    for env_id, town in ENV_IDS.items():
        made = gym.make(env_id)
        assert made.unwrapped.town.name == town
        made.close()


def test_same_seed_same_episode_bit_for_bit(env):
    def run(seed: int) -> tuple[list[np.ndarray], list[float]]:
        obs, _ = env.reset(seed=seed)
        action_rng = np.random.default_rng(123)
        observations, rewards = [obs["waypoints"].copy()], []
        for _ in range(200):
            action = np.array([0.6, 0.0]) + action_rng.normal(0, 0.3, 2)
            obs, reward, terminated, truncated, _ = env.step(action)
            observations.append(np.concatenate([obs["waypoints"].ravel(), obs["vehicle_measures"]]))
            rewards.append(reward)
            if terminated or truncated:
                env.reset(seed=seed + 1000)  # keep stepping deterministically
        return observations, rewards

    obs_a, rew_a = run(5)
    obs_b, rew_b = run(5)
    assert rew_a == rew_b
    for a, b in zip(obs_a, obs_b, strict=True):
        np.testing.assert_array_equal(a, b)
    obs_c, _ = run(6)
    assert not np.array_equal(obs_a[0], obs_c[0])


def test_observation_frames_and_measures(env):
    obs, info = env.reset(seed=1)
    wps = obs["waypoints"]
    assert wps.shape == (15, 2) and wps.dtype == np.float32
    # the route starts at the ego, heading along it: waypoints lie ahead, about 2 m apart
    assert (wps[:, 0] > 0).all()
    assert np.abs(np.diff(wps[:5, 0])).mean() == pytest.approx(2.0, abs=0.3)
    assert info["termination_reason"] == "running" and info["route_completion"] < 0.02
    obs, *_ = env.step(np.array([0.5, -0.25]))
    steer, throttle, speed = obs["vehicle_measures"]
    assert (steer, throttle) == pytest.approx((-0.25, 0.5))
    assert speed > 0.0


def test_actions_are_clipped_and_nan_rejected(env):
    env.reset(seed=2)
    obs, *_ = env.step(np.array([5.0, -3.0]))
    assert tuple(obs["vehicle_measures"][:2]) == (-1.0, 1.0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))


def test_braking_from_rest_gets_stuck():
    env = DrivingEnv(town="town02", stuck_time_s=2.0)
    env.reset(seed=0)
    for _ in range(100):
        _, reward, terminated, truncated, info = env.step(np.array([-1.0, 0.0]))
        if terminated:
            break
    assert info["termination_reason"] == "stuck"
    assert reward == -10.0
    assert info["summary"]["success"] is False


def test_hard_steering_leaves_the_route():
    env = DrivingEnv(town="town02")
    env.reset(seed=3)
    for _ in range(300):
        _, reward, terminated, _, info = env.step(np.array([1.0, 1.0]))
        if terminated:
            break
    assert info["termination_reason"] in ("off_route", "heading", "collision")
    assert reward == -10.0


def test_timeout_truncates():
    env = DrivingEnv(town="town02", max_episode_steps=5)
    env.reset(seed=0)
    for _ in range(5):
        _, _, terminated, truncated, info = env.step(np.array([0.3, 0.0]))
    assert truncated and not terminated and info["termination_reason"] == "timeout"


def test_maneuver_prior_switch():
    env = DrivingEnv(town="town02", maneuver_prior=True)
    obs, _ = env.reset(seed=4)
    prior = obs["maneuver_prior"]
    assert prior.shape == (5,) and prior[:4].sum() == 1.0 and 0.0 <= prior[4] <= 1.0
    assert "maneuver_prior" not in DrivingEnv(town="town02").observation_space.spaces


def test_bad_config_and_town():
    with pytest.raises(UnknownTownError, match="valid names"):
        DrivingEnv(town="nowhere")
    with pytest.raises(ValueError, match="route_length_m"):
        EnvConfig(route_length_m=(300.0, 100.0))


@pytest.mark.parametrize("town", TOWNS)
def test_pure_pursuit_completes_routes(town):
    """The scripted driver finishes seeded random routes near 25 km/h, centred, with reward ~1 per step."""
    env = DrivingEnv(town=town, traffic=TrafficConfig(density="empty"))
    agent = PurePursuitAgent()
    summaries = [rollout(env, agent.act, seed) for seed in range(10)]
    successes = [s for s in summaries if s["success"]]
    assert len(successes) >= 9, [s["termination_reason"] for s in summaries]
    assert not any(s["collided"] for s in summaries)
    for s in successes:
        assert 19.0 <= s["speed_mean"] <= 26.5
        assert s["cd_mean"] < 0.5
        assert s["reward_mean"] > 0.7  # < 1 only below the 15 km/h minimum speed: the start, tight bends
        assert math.isclose(s["route_completion"], 1.0, abs_tol=0.03)


def test_seg_camera_observation_is_the_front_view():
    env = DrivingEnv(town="town02", seg_camera="front", traffic=TrafficConfig(density="empty"))
    obs, _ = env.reset(seed=1)
    image = obs["seg_camera"]
    assert image.shape == (1, 64, 128) and image.dtype == np.uint8
    np.testing.assert_array_equal(image[0], env.views()[1])
    assert env.observation_space["seg_camera"].contains(image)
    road = (image[0, 40:, 40:88] == 1).mean()  # the lane ahead, below the horizon
    assert road > 0.5
    all_views = DrivingEnv(town="town02", seg_camera="all", traffic=TrafficConfig(density="empty"))
    assert all_views.reset(seed=1)[0]["seg_camera"].shape == (6, 64, 128)


@pytest.mark.slow
def test_thousand_resets_do_not_leak():
    import os

    def rss_mb() -> float:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20

    env = DrivingEnv(town="town03")
    env.reset(seed=0)
    before = rss_mb()
    for seed in range(1000):
        env.reset(seed=seed)
    assert rss_mb() - before < 50.0
