"""Scenarios inside the env: critical objects in info (never in the observation), seeded events."""

from __future__ import annotations

import numpy as np

from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.oracle import OracleBackend
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.prompts import DrivingContext


def drive_until_critical(env: DrivingEnv, seed: int, steps: int = 600, within_m: float = 1e9):
    """Pure pursuit until a critical object is reported within `within_m` of the ego."""
    agent = PurePursuitAgent()
    obs, info = env.reset(seed=seed)
    for _ in range(steps):
        near = [
            c for c in info["critical_objects"] if np.hypot(*(np.array(c.xy) - env.ego_pose[:2])) < within_m
        ]
        if near:
            return info
        obs, _, terminated, truncated, info = env.step(agent.act(obs))
        if terminated or truncated:
            break
    return info


def test_stopped_vehicle_is_named_and_the_oracle_slows_down():
    env = DrivingEnv(town="town02", scenario="stopped_vehicle", traffic=TrafficConfig(density="empty"))
    info = drive_until_critical(env, seed=1, within_m=28.0)
    (critical,) = [c for c in info["critical_objects"] if c.role == "stopped"]
    assert critical.kind == "vehicle"
    assert "critical_objects" not in env.observation_space.spaces
    x = env.vlm_inputs(256, 128, privileged=True)
    ctx = DrivingContext(25.0, x["context"]["next_option"], x["context"]["distance_m"])
    d = OracleBackend().query([Query(x["views"], ctx, 0, 0.0, x["privileged"], x["rig"])])[0]
    assert d.critical_object == "vehicle"
    assert d.meta_action == MetaAction.SLOW


def test_scenarios_are_seeded():
    env = DrivingEnv(town="town03", scenario="construction", traffic=TrafficConfig(density="empty"))
    a = drive_until_critical(env, seed=4)
    b = drive_until_critical(env, seed=4)
    assert a["critical_objects"] and [c.xy for c in a["critical_objects"]] == [
        c.xy for c in b["critical_objects"]
    ]
