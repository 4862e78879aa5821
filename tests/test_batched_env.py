"""The batched simulator: K worlds in one process give, world for world, the episodes of single envs seeded
alike (bit for bit, through autoresets), as Gymnasium's own sync vector env and SB3's DummyVecEnv do."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

import covlm_mj.env  # noqa: F401  (registers the ids)
from covlm_mj.env.batched_env import BatchedDrivingEnv, DrivingWorlds, merge_infos
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.env.process_batch import ProcessBatchVecEnv
from covlm_mj.env.registration import ENV_IDS, VECTOR_ENTRY_POINT
from covlm_mj.env.vec_env import BatchedVecEnv
from covlm_mj.sim.batch import PhysicsBatch
from covlm_mj.sim.traffic.config import TrafficConfig

# Short episodes in regular traffic: stuck after 1 s standing, a step limit, routes of 40-80 m.
SHORT = dict(
    town="town02",
    route_length_m=(40.0, 80.0),
    max_episode_steps=40,
    stuck_time_s=1.0,
    traffic=TrafficConfig(density="regular"),
)


def actions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Mostly forward with random steering and some braking: collisions, stops, timeouts and successes."""
    a = rng.uniform(-1.0, 1.0, (n, 2)).astype(np.float32)
    a[:, 0] = np.where(rng.random(n) < 0.8, np.abs(a[:, 0]), -np.abs(a[:, 0]))
    a[:, 1] *= 0.3
    return a


def world_info(infos: dict, k: int) -> dict:
    """World k's info out of a vector env's merged info (the keys its `_key` mask sets)."""
    out = {}
    for key, value in infos.items():
        if key.startswith("_") or not infos[f"_{key}"][k]:
            continue
        out[key] = world_info(value, k) if isinstance(value, dict) else value[k]
    return out


def assert_same_info(single: dict, merged: dict) -> None:
    assert set(single) == set(merged)
    for key, value in single.items():
        if isinstance(value, dict):
            assert_same_info(value, merged[key])
        else:
            np.testing.assert_equal(merged[key], value, err_msg=key)


def test_world_k_is_the_single_env_seeded_s_plus_k():
    n, seed, rng = 3, 11, np.random.default_rng(0)
    batch = BatchedDrivingEnv(n, physics_threads=2, **SHORT)
    singles = [DrivingEnv(**SHORT) for _ in range(n)]
    obs, infos = batch.reset(seed=seed)
    for k, env in enumerate(singles):
        o, info = env.reset(seed=seed + k)
        for key in o:
            assert np.array_equal(o[key], obs[key][k])
        assert_same_info(info, world_info(infos, k))
    ended, endings = np.zeros(n, bool), 0
    for _ in range(160):
        a = actions(rng, n)
        obs, rewards, terms, truncs, infos = batch.step(a)
        for k, env in enumerate(singles):
            if ended[k]:  # next-step autoreset: the world resets with its own generator, as sync does
                o, info = env.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, info = env.step(a[k])
            for key in o:
                assert np.array_equal(o[key], obs[key][k]), key
            assert (r, te, tr) == (rewards[k], terms[k], truncs[k])
            assert_same_info(info, world_info(infos, k))
        ended = terms | truncs
        endings += int(ended.sum())
    assert endings >= 6  # every world went through autoresets


def test_batched_env_matches_gymnasiums_sync_vector_env():
    # the env's own step limit, in the config: a `max_episode_steps` keyword would make gym.make (sync)
    # add Gymnasium's TimeLimit instead, which ends episodes without the env's summary
    n, rng, cfg = 2, np.random.default_rng(1), EnvConfig(**SHORT)
    ours = gym.make_vec("covlm/town02-v0", num_envs=n, config=cfg)
    sync = gym.make_vec("covlm/town02-v0", num_envs=n, vectorization_mode="sync", config=cfg)
    assert isinstance(ours.unwrapped, BatchedDrivingEnv)
    assert ours.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"]
    assert ours.observation_space == sync.observation_space
    assert ours.single_action_space == sync.single_action_space
    a_obs, a_info = ours.reset(seed=5)
    b_obs, b_info = sync.reset(seed=5)
    np.testing.assert_equal(a_obs, b_obs)
    np.testing.assert_equal(a_info, b_info)
    for _ in range(120):
        act = actions(rng, n)
        a, b = ours.step(act), sync.step(act)
        assert ours.observation_space.contains(a[0])
        for x, y in zip(a, b, strict=True):
            np.testing.assert_equal(x, y)
    ours.close()
    sync.close()


def test_every_covlm_id_makes_the_batched_env_by_default():
    for env_id in ENV_IDS:
        assert gym.spec(env_id).vector_entry_point == VECTOR_ENTRY_POINT


def test_a_batch_mixes_towns():
    batch = BatchedDrivingEnv(2, towns=["town02", "town03"], route_length_m=(40.0, 80.0))
    batch.reset(seed=3)
    assert [env.town.name for env in batch.envs] == ["town02", "town03"]
    single = DrivingEnv(town="town03", route_length_m=(40.0, 80.0))
    o, _ = single.reset(seed=4)
    for _ in range(20):
        obs, *_ = batch.step(np.tile([0.5, 0.0], (2, 1)))
        o, *_ = single.step([0.5, 0.0])
    assert np.array_equal(obs["waypoints"][1], o["waypoints"])


def test_reset_mask_seeds_and_bad_input():
    batch = BatchedDrivingEnv(3, **SHORT)
    batch.reset(seed=[7, None, 9])
    for _ in range(5):
        batch.step(np.zeros((3, 2)))
    times = [float(e.world.data.time) for e in batch.envs]
    batch.reset(options={"reset_mask": np.array([False, True, False])})
    assert [float(e.world.data.time) for e in batch.envs] == [times[0], 0.0, times[2]]
    with pytest.raises(ValueError, match="reset_mask"):
        batch.reset(options={"reset_mask": [True, True, True]})
    with pytest.raises(ValueError, match="3 seeds|seeds for 3"):
        batch.reset(seed=[1, 2])
    with pytest.raises(ValueError, match=r"shape \(3, 2\)"):
        batch.step(np.zeros((2, 2)))
    bad = np.zeros((3, 2))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        batch.step(bad)
    assert [float(e.world.data.time) for e in batch.envs] == [times[0], 0.0, times[2]]  # none moved


def assert_steps_like_dummy(ours, n: int, seed: int, steps: int) -> DummyVecEnv:
    """Step `ours` and a DummyVecEnv of n single envs alike: equal obs, rewards, dones and infos
    (terminal_observation included) through at least six episode ends; returns the DummyVecEnv."""
    rng = np.random.default_rng(seed)
    dummy = DummyVecEnv([lambda: DrivingEnv(**SHORT) for _ in range(n)])
    ours.seed(seed)
    dummy.seed(seed)
    np.testing.assert_equal(ours.reset(), dummy.reset())
    dones = 0
    for _ in range(steps):
        act = actions(rng, n)
        a, b = ours.step(act), dummy.step(act)
        for x, y in zip(a, b, strict=True):
            np.testing.assert_equal(x, y)
        dones += int(a[2].sum())
    assert dones >= 6
    return dummy


def test_sb3_batched_vec_env_matches_dummy_vec_env():
    ours = BatchedVecEnv([DrivingEnv(**SHORT) for _ in range(3)], physics_threads=2)
    dummy = assert_steps_like_dummy(ours, 3, seed=3, steps=150)
    assert ours.env_method("step_info", indices=[1])[0] == dummy.env_method("step_info", indices=[1])[0]
    ours.close()


def test_worlds_of_a_town_share_one_renderer_and_draw_their_own_state():
    batch = BatchedDrivingEnv(2, town="town02")
    batch.reset(seed=[1, 2])
    for _ in range(10):
        batch.step(np.array([[0.6, 0.0], [0.6, 0.2]]))
    views = [env.views(64, 32) for env in batch.envs]
    assert batch.envs[0]._renderers is batch.envs[1]._renderers
    assert len(batch.envs[0]._renderers) == 1
    single = DrivingEnv(town="town02")
    single.reset(seed=2)
    for _ in range(10):
        single.step([0.6, 0.2])
    assert np.array_equal(single.views(64, 32), views[1])
    assert not np.array_equal(views[0], views[1])
    batch.close()
    single.close()


def test_physics_batch_threads_give_the_inline_result():
    worlds = [DrivingEnv(town="town02") for _ in range(2)]  # two copies of each seed's world
    copies = [DrivingEnv(town="town02") for _ in range(2)]
    for k in range(2):
        for env in (worlds[k], copies[k]):
            env.reset(seed=k)
            env.world.apply_control(0.8, 0.1 * k)
    threaded, inline = PhysicsBatch(threads=2, chunk=1), PhysicsBatch(threads=1)
    threaded.plan(2)
    inline.plan(2)
    for _ in range(5):
        for env in worlds:
            threaded.submit(env.world)
        assert [w is env.world for w, env in zip(threaded.wait(), worlds, strict=True)] == [True, True]
        for env in copies:
            inline.submit(env.world)
        list(inline.wait())
    for a, b in zip(worlds, copies, strict=True):
        assert np.array_equal(a.world.data.qpos, b.world.data.qpos)
        assert np.array_equal(a.world.data.qvel, b.world.data.qvel)
    threaded.close()
    with pytest.raises(ValueError, match="threads"):
        PhysicsBatch(threads=-1)
    with pytest.raises(ValueError, match="at least one world"):
        DrivingWorlds([])


def test_p_processes_of_k_worlds_match_one_process_of_all():
    ours = ProcessBatchVecEnv([EnvConfig(**SHORT)] * 4, processes=2)
    try:
        dummy = assert_steps_like_dummy(ours, 4, seed=8, steps=100)
        assert ours.env_method("step_info", indices=[3, 0]) == dummy.env_method("step_info", indices=[3, 0])
        assert ours.get_attr("steps") == dummy.get_attr("steps")
        ours.set_attr("distance", -1.0, indices=[2])
        assert ours.get_attr("distance", indices=[2]) == [-1.0]
    finally:
        ours.close()
    with pytest.raises(ValueError, match="evenly"):
        ProcessBatchVecEnv([EnvConfig(**SHORT)] * 3, processes=2)


def test_training_batched_learns_exactly_what_subprocess_learns(tmp_path):
    """Same seed, same worlds: the batched VecEnv hands PPO the rollouts the subprocess one does, so the
    trained weights are equal, bit for bit."""
    from covlm_mj.training.config import resolve_config
    from covlm_mj.training.train import load_model, train

    tiny = ["run.n_envs=2", "ppo.n_steps=64", "ppo.batch_size=64", "ppo.n_epochs=2", "ppo.net_arch=[32, 32]"]
    tiny += ["env.traffic.density=regular", "env.max_episode_steps=50", "guidance.embedding=hashing"]
    tiny += ["run.timesteps=256", "run.checkpoint_every=128"]
    models = []
    for mode in ("subprocess", "batched"):
        sets = [*tiny, f"run.vectorize={mode}", f"run.out_dir={tmp_path / mode}"]
        cfg = resolve_config("covlm", "fast", sets=sets)
        run = train(cfg, progress=False)
        models.append(load_model(run / "model.zip", cfg).policy.state_dict())
    for key, value in models[0].items():
        assert torch.equal(value, models[1][key]), key


def test_vectorize_settings_are_checked():
    from covlm_mj.training.config import ConfigError, resolve_config

    with pytest.raises((ConfigError, ValueError), match="run.vectorize must be one of subprocess, batched"):
        resolve_config("covlm", "fast", sets=["run.vectorize=threads"])
    with pytest.raises((ConfigError, ValueError), match="multiple of run.worlds_per_process"):
        resolve_config(
            "covlm", "fast", sets=["run.n_envs=4", "run.vectorize=batched", "run.worlds_per_process=3"]
        )


def test_merge_infos_is_gymnasiums_add_info():
    infos = [
        (0, {"a": 1.5, "n": 3, "ok": True, "s": "x", "d": {"u": 1.0, "v": None}, "l": [1, 2]}),
        (2, {"a": 2.5, "n": 4, "ok": False, "s": "", "d": {"u": 2.0}, "l": [], "arr": np.ones(2)}),
        (3, {"n": 5, "end": {"steps": 7}, "arr": np.zeros(2), "s": "y"}),
    ]

    class Folder(gym.vector.VectorEnv):
        num_envs = 4

    expected: dict = {}
    for k, info in infos:
        expected = Folder()._add_info(expected, info, k)
    merged = merge_infos(infos, 4)
    assert list(merged) == list(expected)
    np.testing.assert_equal(merged, expected)
    for key in ("a", "n", "ok", "arr"):
        assert merged[key].dtype == expected[key].dtype


def test_vector_env_checks_seeding_spaces_and_fresh_arrays():
    """What Gymnasium's env checker asks of a single env, asked of the vector env."""
    envs = gym.make_vec("covlm/town02-v0", num_envs=2, config=EnvConfig(**SHORT))
    first, _ = envs.reset(seed=21)
    assert envs.observation_space.contains(first)
    again, _ = envs.reset(seed=21)
    np.testing.assert_equal(first, again)  # the same seed, the same worlds
    other, _ = envs.reset(seed=22)
    assert not np.array_equal(other["waypoints"][0], first["waypoints"][0])
    np.testing.assert_equal(other["waypoints"][0], first["waypoints"][1])  # world 0 at 22 = world 1 at 21
    a, *_ = envs.step(np.zeros((2, 2)))
    b, rewards, terms, truncs, _ = envs.step(np.zeros((2, 2)))
    assert envs.observation_space.contains(b)
    assert rewards.dtype == np.float64 and terms.dtype == np.bool_ and truncs.dtype == np.bool_
    assert all(not np.shares_memory(a[key], b[key]) for key in a)  # returned data is never reused
    envs.close()
