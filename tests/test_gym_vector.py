"""Gymnasium's own vector envs (`gym.make_vec`, sync and async) through many autoresets: every info key
keeps one type at every step, reset included, so Gymnasium can merge a world that just reset with the
others (`VectorEnv._add_info` builds a key's array from the first world's value)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import covlm_mj.env  # noqa: F401  (registers the ids)
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.env.reward import RewardTerms
from covlm_mj.sim.scenarios.base import CriticalObject
from covlm_mj.sim.traffic.config import TrafficConfig

# Short episodes that end every way cheaply: braking gets stuck after 0.5 s, steering hard leaves the route,
# pure pursuit drives into the scenario's stopped car, reaches the goal or runs out of steps.
CHEAP = dict(
    town="town02",
    route_length_m=(60.0, 100.0),
    max_episode_steps=200,
    stuck_time_s=0.5,
    traffic=TrafficConfig(density="empty"),
    scenario="stopped_vehicle",
)
END_KEYS = ("summary", "stuck_cause", "collision", "npc_deadlocks", "impact_speed_kmh")  # some endings
RESET_ACTION = np.array([0.7, -0.7], np.float32)  # sent to a world that resets this step: ignored


def kind(value):
    """A value's type as a vector env's array sees it (numpy scalars as their Python kind)."""
    if isinstance(value, (bool, np.bool_)):
        return "bool"
    if isinstance(value, (int, np.integer)):
        return "int"
    if isinstance(value, (float, np.floating)):
        return "float"
    if isinstance(value, dict):
        return {k: kind(v) for k, v in value.items()}
    return type(value).__name__


class Merger(gym.vector.VectorEnv):
    """Just Gymnasium's info merging (`_add_info`) for two worlds."""

    def __init__(self, num_envs: int = 2):
        self.num_envs = num_envs

    def merge(self, *infos: dict) -> dict:
        out: dict = {}
        for i, info in enumerate(infos):
            out = self._add_info(out, info, i)
        return out


class Driver:
    """Per world and episode one way of driving, drawn from a seeded generator."""

    def __init__(self, num_envs: int, seed: int = 0):
        self.rng = np.random.default_rng(seed)
        self.agent = PurePursuitAgent()
        self.modes = [self._draw() for _ in range(num_envs)]

    def _draw(self) -> str:
        return str(self.rng.choice(["brake", "steer", "pursue", "pursue"]))

    def new_episode(self, k: int) -> None:
        self.modes[k] = self._draw()

    def act(self, obs: dict, k: int) -> np.ndarray:
        mode = self.modes[k]
        if mode == "brake":
            return np.array([-1.0, 0.0], np.float32)
        if mode == "steer":
            return np.array([1.0, 1.0], np.float32)
        return self.agent.act({key: v[k] for key, v in obs.items()}).astype(np.float32)


def episode_infos(episodes: int = 9, seed: int = 0) -> list[list[dict]]:
    """The infos (reset first) of `episodes` single-env episodes, driven in turn by pursuit, braking and
    steering."""
    env = DrivingEnv(EnvConfig(**CHEAP))
    driver = Driver(1, seed)
    out = []
    for e in range(episodes):
        driver.modes[0] = ("pursue", "brake", "steer")[e % 3]
        obs, info = env.reset(seed=seed + e)
        infos = [info]
        while True:
            batched = {key: v[None] for key, v in obs.items()}  # the Driver reads vector-env observations
            obs, _, terminated, truncated, info = env.step(driver.act(batched, 0))
            infos.append(info)
            if terminated or truncated:
                break
        out.append(infos)
    env.close()
    return out


@pytest.fixture(scope="module")
def episodes() -> list[list[dict]]:
    return episode_infos()


def test_single_env_info_keys_keep_their_type_at_every_step(episodes):
    reasons = {infos[-1]["termination_reason"] for infos in episodes}
    assert {"stuck", "off_route", "collision"} <= reasons, reasons  # the endings with their own keys
    reset, mid = episodes[0][0], episodes[0][1]
    assert set(reset) == set(mid)
    for key in reset:
        assert kind(reset[key]) == kind(mid[key]), key
    assert reset["reward_terms"] == RewardTerms().to_dict()  # the zero terms, same keys as a step's
    assert reset["collision_with"] == "" and "impact_speed_kmh" not in reset
    kinds: dict[str, set] = {}
    for infos in episodes:
        for info in infos:
            for key, value in info.items():
                kinds.setdefault(key, set()).add(repr(kind(value)))
        for info in infos[:-1]:
            assert not set(END_KEYS) & set(info)  # end-of-episode keys only on the last step
        end = infos[-1]
        assert {"summary", "npc_deadlocks"} <= set(end)
        for key, reason in [
            ("stuck_cause", "stuck"),
            ("collision", "collision"),
            ("impact_speed_kmh", "collision"),
        ]:
            assert (key in end) == (end["termination_reason"] == reason), key
    # stuck_cause and collision: dicts whose values may be None or a number (they merge: see below)
    one_kind = {k for k in kinds if k not in ("stuck_cause", "collision")}
    assert all(len(kinds[k]) == 1 for k in one_kind), {k: kinds[k] for k in one_kind if len(kinds[k]) > 1}
    for key in ("stuck_cause", "collision", "summary", "reward_terms"):
        assert all(v.startswith("{") for v in kinds[key]), key  # dicts whenever present
    end = next(infos[-1] for infos in episodes if infos[-1]["termination_reason"] == "collision")
    assert end["collision_with"] == "vehicle" and end["impact_speed_kmh"] > 0.0
    assert all(isinstance(c, CriticalObject) for c in end["critical_objects"]) and end["critical_objects"]


def test_reset_and_end_infos_merge_in_either_order(episodes):
    merger = Merger()
    reset, mid = episodes[0][0], episodes[0][1]
    ends = {infos[-1]["termination_reason"]: infos[-1] for infos in episodes}
    stuck, crash = ends["stuck"], ends["collision"]
    assert stuck["stuck_cause"]["gap_m"] is None  # braked with nothing ahead: nested None values
    ahead = {**stuck, "stuck_cause": {**stuck["stuck_cause"], "gap_m": 3.5, "ahead": "vehicle"}}
    for a, b in [(reset, mid), (mid, reset), (reset, crash), (crash, reset), (stuck, ahead), (ahead, stuck)]:
        merged = merger.merge(a, b)
        assert merged["_reward_terms"].all() and merged["reward_terms"]["_speed"].all()
        assert merged["reward_terms"]["failed"].dtype == np.bool_
        assert merged["reward_terms"]["speed"].dtype == np.float64
        for key in END_KEYS:
            assert merged.get(f"_{key}", np.zeros(2, bool)).tolist() == [key in a, key in b], key
    merged = merger.merge(stuck, ahead)  # float after None: an object array of both
    assert merged["stuck_cause"]["gap_m"].tolist() == [None, 3.5]
    merged = merger.merge(ahead, stuck)  # None after a float: NaN in the float array
    gap = merged["stuck_cause"]["gap_m"]
    assert gap.dtype == np.float64 and gap[0] == 3.5 and math.isnan(gap[1])
    merged = merger.merge(crash, reset)
    assert merged["collision_with"].tolist() == ["vehicle", ""]
    assert merged["impact_speed_kmh"].dtype == np.float64 and merged["impact_speed_kmh"][0] > 0
    assert merged["_impact_speed_kmh"].tolist() == [True, False]
    assert merged["summary"]["steps"].dtype.kind == "i" and merged["summary"]["success"].dtype == np.bool_
    assert merged["summary"]["_steps"].tolist() == [True, False]
    objects = merged["critical_objects"]
    assert objects.dtype == object and all(isinstance(o, list) for o in objects)
    assert objects[0] == crash["critical_objects"]


def run_vector(mode: str, min_ends: int = 8, max_steps: int = 2000) -> dict:
    """Step a 2-world vector env until each world ended `min_ends` episodes, checking every step."""
    venv = gym.make_vec("covlm/town02-v0", num_envs=2, vectorization_mode=mode, config=EnvConfig(**CHEAP))
    try:
        obs, info = venv.reset(seed=0)
        assert info["_reward_terms"].all() and not info["reward_terms"]["speed"].any()
        driver = Driver(2)
        ended = np.zeros(2, bool)  # ended last step: resets this step
        ends, reasons, desynced = np.zeros(2, int), set(), False
        for _ in range(max_steps):
            action = np.stack([RESET_ACTION if ended[k] else driver.act(obs, k) for k in range(2)])
            obs, reward, terminated, truncated, info = venv.step(action)
            assert info["_reward_terms"].all() and info["reward_terms"]["_reward"].all()
            assert info["_termination_reason"].all() and info["_critical_objects"].all()
            done = terminated | truncated
            for k in np.flatnonzero(ended):  # Gymnasium 1.x next-step autoreset: this step is the reset
                assert reward[k] == 0.0 and not terminated[k] and not truncated[k]
                assert obs["vehicle_measures"][k][:2].tolist() == [0.0, 0.0]  # RESET_ACTION ignored
                assert abs(obs["vehicle_measures"][k][2]) < 1e-3 and info["distance"][k] == 0.0
                assert info["termination_reason"][k] == "running" and info["collision_with"][k] == ""
                assert not any(info.get(f"_{key}", np.zeros(2, bool))[k] for key in END_KEYS)
                assert not any(info["reward_terms"][t][k] for t in ("speed", "reward", "failed"))
                driver.new_episode(int(k))
            for key in ("summary", "npc_deadlocks"):
                assert info.get(f"_{key}", np.zeros(2, bool)).tolist() == done.tolist(), key
            for k in np.flatnonzero(done):
                reason = info["termination_reason"][k]
                reasons.add(reason)
                assert info["summary"]["termination_reason"][k] == reason
                assert info.get("_stuck_cause", np.zeros(2, bool))[k] == (reason == "stuck")
                for key in ("collision", "impact_speed_kmh"):
                    assert info.get(f"_{key}", np.zeros(2, bool))[k] == (reason == "collision"), key
                assert (info["collision_with"][k] != "") == (reason == "collision")
            desynced |= bool(done.any() and not done.all())
            ends += done
            ended = done
            if (ends >= min_ends).all():
                break
        assert (ends >= min_ends).all(), ends
        assert desynced  # a world reset while the other drove on: the case that crashed
        return {"reasons": reasons, "ends": ends}
    finally:
        venv.close()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_gymnasium_vector_env_runs_through_many_autoresets(mode):
    out = run_vector(mode)
    assert {"stuck", "off_route"} <= out["reasons"], out


def test_time_limit_of_make_vec_truncates_without_a_summary():
    """`make_vec(..., max_episode_steps=n)` is Gymnasium's TimeLimit (not the env's own limit): worlds are
    truncated with reason `running` and no summary, and still merge with the others."""
    cfg = EnvConfig(**{**CHEAP, "scenario": None})
    venv = gym.make_vec(
        "covlm/town02-v0", num_envs=2, vectorization_mode="sync", config=cfg, max_episode_steps=7
    )
    try:
        venv.reset(seed=1)
        truncations = 0
        for _ in range(40):
            action = np.array([[-1.0, 0.0], [0.4, 0.0]], np.float32)  # world 0 ends stuck at step 5
            _, _, terminated, truncated, info = venv.step(action)
            assert info["_reward_terms"].all()
            truncations += int(truncated[1])
            if truncated[1]:
                assert info["termination_reason"][1] == "running" and not info.get("_summary", [0, 0])[1]
        assert truncations >= 4
    finally:
        venv.close()
