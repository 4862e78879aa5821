"""The privileged expert driver, the surroundings it reads and the stuck-cause records."""

from __future__ import annotations

import numpy as np
import pytest
from stopped_car import stopped_car_ahead

from covlm_mj.env.drivers.expert import ExpertDriver, _time_to_cover
from covlm_mj.env.drivers.registry import driver_name, make_driver
from covlm_mj.env.drivers.rollout import rollout
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.env.surroundings import project_points, stuck_cause, surroundings
from covlm_mj.evaluation.routes import load_eval_routes
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.towns.registry import load_town


def test_registry_names_and_errors():
    assert driver_name("pure-pursuit") == "pure_pursuit"
    assert isinstance(make_driver("expert"), ExpertDriver)
    with pytest.raises(ValueError, match="unknown driver 'autopilot'; choose one of expert, pure_pursuit"):
        make_driver("autopilot")


def test_projection_onto_a_straight_route():
    wps = np.column_stack([np.arange(0.0, 40.0, 2.0), np.zeros(20)])
    s_route = wps[:, 0].copy()
    xy = np.array([[10.0, 1.0], [25.0, -3.0], [60.0, 0.0], [-9.0, 0.0]])
    heading = np.array([0.0, np.pi / 2, 0.0, 0.0])
    hl, hw = np.full(4, 2.25), np.full(4, 0.9)
    vel = np.array([[5.0, 0.0], [0.0, 2.0], [0.0, 0.0], [1.0, 0.0]])
    s, lat, along, across, v_along = project_points(xy, heading, hl, hw, vel, wps, s_route, 0.0, 38.0)
    np.testing.assert_allclose(s[:2], [10.0, 25.0])
    np.testing.assert_allclose(lat[:2], [1.0, -3.0])
    np.testing.assert_allclose(along[:2], [2.25, 0.9], atol=1e-9)  # the crossing car shows its side
    np.testing.assert_allclose(across[:2], [0.9, 2.25], atol=1e-9)
    np.testing.assert_allclose(v_along[:2], [5.0, 0.0], atol=1e-9)
    assert np.isnan(s[2]) and np.isnan(s[3])  # beyond the window's ends


def test_time_to_cover_accelerates_then_cruises():
    t = _time_to_cover(np.array([0.0, 3.0, 100.0]), 0.0, 5.0, accel=1.5)
    assert t[0] == 0.0
    assert t[1] == pytest.approx(2.0)  # 3 m from rest at 1.5 m/s^2
    d_acc = 25.0 / 3.0
    assert t[2] == pytest.approx(5.0 / 1.5 + (100.0 - d_acc) / 5.0)


@pytest.fixture(scope="module")
def town02_env():
    env = DrivingEnv(town="town02", traffic=TrafficConfig(density="regular"))
    yield env
    env.close()


@pytest.mark.parametrize("k", [0, 1])
def test_expert_completes_fixed_routes_in_traffic(town02_env, k):
    entry = load_eval_routes(load_town("town02")).routes[k]
    summary = rollout(town02_env, ExpertDriver(), entry.seed, {"route": entry.route})
    assert summary["termination_reason"] == "success", summary
    assert not summary["collided"]


@pytest.mark.slow
def test_expert_completes_a_dense_route_in_town03():
    env = DrivingEnv(town="town03", traffic=TrafficConfig(density="dense"), stuck_time_s=30.0)
    entry = load_eval_routes(load_town("town03")).routes[1]
    summary = rollout(env, ExpertDriver(), entry.seed, {"route": entry.route})
    assert summary["termination_reason"] == "success", summary


def _stopped_car_ahead(gap: float = 8.0):
    return stopped_car_ahead(gap, stuck_time_s=2.0, n_waypoints=15)


def test_stuck_cause_names_the_stopped_car_ahead():
    env, obs = _stopped_car_ahead(gap=8.0)
    assert env.town.network.lanes[int(env.tracker.route.lanes[0])].kind == "road"
    info = {}
    for _ in range(40):
        obs, _, terminated, _, info = env.step([-1.0, 0.0])
        if terminated:
            break
    assert info["termination_reason"] == "stuck"
    cause = info["stuck_cause"]
    assert cause["ahead"] == "vehicle"
    assert cause["gap_m"] == pytest.approx(8.0, abs=0.6)
    assert cause["ahead_still_s"] >= 2.0
    assert cause["label"] == "vehicle"  # stood still < 10 s: not yet a queue


def test_stuck_cause_with_nothing_ahead_is_the_policys_doing():
    env = DrivingEnv(town="town02", traffic=TrafficConfig(density="empty"), stuck_time_s=1.0)
    env.reset(seed=5)
    info = {}
    for _ in range(20):
        _, _, terminated, _, info = env.step([-1.0, 0.0])
        if terminated:
            break
    assert info["stuck_cause"]["ahead"] == "none"
    assert info["stuck_cause"]["label"] in ("nothing ahead", "nothing ahead, at a junction")
    assert stuck_cause(env)["label"] == info["stuck_cause"]["label"]


def test_expert_keeps_its_distance_to_a_stopped_car():
    env, obs = _stopped_car_ahead(gap=40.0)
    expert = ExpertDriver(env)
    assert len(surroundings(env)) == 1
    for _ in range(150):
        obs, _, terminated, _, info = env.step(expert.act(obs))
        assert not terminated or info["termination_reason"] == "stuck"
        if terminated:
            break
    assert info["collision_with"] == ""  # no collision
    gap = info["stuck_cause"]["gap_m"] if "stuck_cause" in info else None
    assert expert.reason == "leader"
    assert gap is None or 1.5 < gap < 6.0
