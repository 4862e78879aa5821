"""VLM guidance under vectorised envs: every N steps, one batched backend call, keys in the observation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.vlm.backends.base import VLMBackend
from covlm_mj.vlm.config import GuidanceConfig
from covlm_mj.vlm.dialogue import converse
from covlm_mj.vlm.embedding import PlanEmbedder
from covlm_mj.vlm.guidance import REFERENCE_KEY, Guidance, GuidanceFailure, GuidanceVecEnv, make_backend
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.prompts import NO_ROUTE_HINT
from covlm_mj.vlm.reasoning import REASONER_V2, ReasonerConfig


class CountingBackend(VLMBackend):
    """Says LEFT, records each batch's streams; fails on demand."""

    name = "counting"

    def __init__(self):
        super().__init__()
        self.batches: list[list[int]] = []
        self.fail = False

    def _query(self, queries):
        self.batches.append([q.stream for q in queries])
        assert all(q.views.shape == (6, 64, 128) for q in queries)
        if self.fail:
            raise ConnectionError("server down")
        ask = lambda hs, ims: ["..." if len(h) < 6 else "Steer left. Meta-action: LEFT" for h in hs]  # noqa: E731
        return converse(ask, self.prompts, [q.context for q in queries], [None] * len(queries), self.name)


def make(n_envs: int = 2, every: int = 5, route_hint: bool = True):
    env_fn = lambda: DrivingEnv(town="town02", traffic=TrafficConfig(density="empty"))  # noqa: E731
    backend = CountingBackend()
    cfg = GuidanceConfig(
        backend="seg",
        every_n_steps=every,
        view_width=128,
        view_height=64,
        embedding="hashing",
        route_hint=route_hint,
    )
    venv = GuidanceVecEnv(DummyVecEnv([env_fn] * n_envs), Guidance(cfg, backend, PlanEmbedder(hashing=True)))
    return venv, backend


def test_batched_queries_every_n_steps_and_observation_keys():
    venv, backend = make(n_envs=2, every=5)
    venv.seed(0)
    obs = venv.reset()
    assert backend.batches == [[0, 1]]  # both envs at reset, in one call
    assert obs["meta_action"].shape == (2, 5) and obs["plan_embedding"].shape == (2, 384)
    assert (obs["meta_action"].argmax(1) == MetaAction.LEFT).all()
    assert venv.observation_space.contains({k: v[0] for k, v in obs.items()})
    for _ in range(10):
        obs, _, _, infos = venv.step(np.tile([0.3, 0.0], (2, 1)).astype(np.float32))
    assert backend.batches == [[0, 1], [0, 1], [0, 1]]  # steps 5 and 10: one batched call each
    assert infos[0]["vlm"]["meta_action"] == "LEFT" and not infos[0]["vlm"]["fallback"]
    assert np.allclose(np.linalg.norm(obs["plan_embedding"], axis=1), 1.0, atol=1e-5)
    venv.close()


def test_reference_action_and_route_hint_ablation():
    venv, backend = make(n_envs=1, every=1, route_hint=False)
    seen = []
    query = backend._query
    backend._query = lambda qs: seen.extend(q.context for q in qs) or query(qs)
    venv.seed(4)
    obs = venv.reset()
    raw = venv.venv.env_method("_observation")[0]
    expected = PurePursuitAgent().act(raw)[1]  # the route-following steer
    assert obs[REFERENCE_KEY][0, 0] == pytest.approx(expected, abs=1e-6)
    assert obs[REFERENCE_KEY][0, 1] == pytest.approx(raw["vehicle_measures"][2])
    for _ in range(3):
        venv.step(np.array([[0.5, 0.0]], np.float32))
    assert seen and all(c.next_option == NO_ROUTE_HINT and c.distance_m == 0.0 for c in seen)
    assert all(c.turn_m == 0.0 and c.turn_deg == 0.0 for c in seen)  # nor the turn's shape
    venv.close()


class StopBackend(CountingBackend):
    """Says "stop" (SLOW) to env 0 and SLOW without a stop to the others."""

    def _query(self, queries):
        out = []
        for q in queries:
            plan = (
                "The ego vehicle should stop. Meta-action: SLOW"
                if q.stream == 0
                else "Slow down. Meta-action: SLOW"
            )
            answers = lambda hs, ims, plan=plan: ["..." if len(h) < 6 else plan for h in hs]  # noqa: E731
            out += converse(answers, self.prompts, [q.context], [None], self.name)
        return out


@pytest.mark.parametrize("stop_reference", [False, True])
def test_a_stop_plan_reaches_the_reference_only_when_asked(stop_reference):
    env_fn = lambda: DrivingEnv(town="town02", traffic=TrafficConfig(density="empty"))  # noqa: E731
    cfg = GuidanceConfig(backend="seg", every_n_steps=5, view_width=128, view_height=64, embedding="hashing")
    cfg = dataclasses.replace(cfg, stop_reference=stop_reference)
    venv = GuidanceVecEnv(DummyVecEnv([env_fn] * 2), Guidance(cfg, StopBackend(), PlanEmbedder(hashing=True)))
    venv.seed(0)
    obs = venv.reset()
    width = 3 if stop_reference else 2
    assert obs[REFERENCE_KEY].shape == (2, width) and venv.observation_space[REFERENCE_KEY].shape == (width,)
    if stop_reference:
        assert obs[REFERENCE_KEY][:, 2].tolist() == [1.0, 0.0]
    assert venv.observation_space.contains({k: v[0] for k, v in obs.items()})
    venv.close()


@pytest.mark.parametrize("stop_reference", [False, True])
def test_the_move_off_flag_takes_the_fifth_entry_and_leaves_the_others_as_they_were(stop_reference):
    env_fn = lambda: DrivingEnv(town="town02", traffic=TrafficConfig(density="empty"))  # noqa: E731
    cfg = GuidanceConfig(backend="seg", every_n_steps=5, view_width=128, view_height=64, embedding="hashing")
    cfg = dataclasses.replace(cfg, stop_reference=stop_reference, turn_move_off=True)
    venv = GuidanceVecEnv(DummyVecEnv([env_fn] * 2), Guidance(cfg, StopBackend(), PlanEmbedder(hashing=True)))
    venv.seed(0)
    obs = venv.reset()
    reference = obs[REFERENCE_KEY]
    assert reference.shape == (2, 5) and venv.observation_space[REFERENCE_KEY].shape == (5,)
    assert reference[:, 2].tolist() == ([1.0, 0.0] if stop_reference else [0.0, 0.0])  # 0: no stop asked
    assert reference[:, 3].tolist() == [0.0, 0.0] and reference[:, 4].tolist() == [1.0, 1.0]
    venv.close()


class StopAtBackend(CountingBackend):
    """Says "Stop now" for an object `distance` m ahead and not moving, to every env."""

    distance = 20.0

    def _query(self, queries):
        out = []
        for q in queries:
            plan = f"Stop now: the car is about {self.distance:g} m away and not moving.\nMeta-action: SLOW"
            answers = lambda hs, ims, plan=plan: ["..." if len(h) < 6 else plan for h in hs]  # noqa: E731
            out += converse(answers, self.prompts, [q.context], [None], self.name)
        return out


def test_a_stop_plans_distance_asks_for_the_pedal_that_stops_in_time():
    """guidance.brake_reference: the fourth entry is the pedal whose deceleration, v^2 / 2 gap, stops the
    car 1 m short of the stated distance, the gap counted down by the car's travel since the plan."""
    env_fn = lambda: DrivingEnv(town="town02", traffic=TrafficConfig(density="empty"), initial_speed_kmh=20.0)  # noqa: E731
    cfg = GuidanceConfig(backend="seg", every_n_steps=50, embedding="hashing", stop_reference=True,
                         brake_reference=True, view_width=128, view_height=64)  # fmt: skip
    venv = GuidanceVecEnv(DummyVecEnv([env_fn]), Guidance(cfg, StopAtBackend(), PlanEmbedder(hashing=True)))
    venv.seed(0)
    obs = venv.reset()
    assert venv.observation_space[REFERENCE_KEY].shape == (4,)
    world = EnvConfig().world
    car, dt = world.car, world.physics.control_dt
    gap, travelled = 20.0 - car.length / 2 - 1.0, 0.0
    for _ in range(6):
        ref = obs[REFERENCE_KEY][0]
        v = ref[1] / 3.6
        assert ref[2] == 1.0
        assert ref[3] == pytest.approx(car.pedal_for_decel(v * v / (2 * (gap - travelled))), abs=1e-5)
        obs, *_ = venv.step(np.array([[0.5, 0.0]], np.float32))
        travelled += obs[REFERENCE_KEY][0, 1] / 3.6 * dt
    assert obs[REFERENCE_KEY][0, 3] > ref[3] > 0.05  # closer and faster: a harder brake
    venv.close()
    with pytest.raises(ValueError, match="brake_reference needs guidance.stop_reference"):
        GuidanceConfig(brake_reference=True)


@pytest.mark.parametrize("backend", ["seg", "oracle"])
def test_reasoner_switches_reach_the_reasoner(backend):
    default = make_backend(GuidanceConfig(backend=backend)).cfg
    assert default == ReasonerConfig()  # v1: what every run before reasoner v2 trained with
    assert make_backend(GuidanceConfig(backend=backend, reasoner="v2")).cfg == REASONER_V2
    assert make_backend(GuidanceConfig(backend=backend, reasoner="v3")).cfg.plan_details
    with pytest.raises(ValueError, match="unknown reasoner 'v9'; choose one of v1, v2, v3"):
        GuidanceConfig(reasoner="v9")


def test_failures_become_counted_fallbacks_not_crashes():
    venv, backend = make(n_envs=1, every=2)
    venv.reset()
    backend.fail = True
    for _ in range(4):
        obs, _, _, infos = venv.step(np.array([[0.3, 0.0]], np.float32))
    assert infos[0]["vlm"]["fallback"] and infos[0]["vlm"]["meta_action"] == "LEFT"  # the previous plan
    assert venv.stats()["fallbacks"] == 2 and venv.stats()["fallback_rate"] == 2 / 3
    venv.close()


def test_cli_vlm_parse_and_ask(tmp_path):
    runner = CliRunner()
    result = runner.invoke(app, ["vlm", "parse", "There is a pedestrian ahead, the ego should brake."])
    assert result.exit_code == 0 and '"meta_action": "SLOW"' in result.output
    png = tmp_path / "pano.png"
    args = [
        "vlm",
        "ask",
        "--town",
        "seen",
        "--seed",
        "2",
        "--backend",
        "seg",
        "--step",
        "5",
        "--png",
        str(png),
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "Identification" in result.output and "Meta-action:" in result.output and png.is_file()


def test_terminal_observation_carries_the_guidance_it_ended_with():
    env_fn = lambda: DrivingEnv(  # noqa: E731
        town="town02", traffic=TrafficConfig(density="empty"), max_episode_steps=4
    )
    backend = CountingBackend()
    cfg = GuidanceConfig(every_n_steps=100, view_width=128, view_height=64, embedding="hashing")
    venv = GuidanceVecEnv(DummyVecEnv([env_fn]), Guidance(cfg, backend, PlanEmbedder(hashing=True)))
    venv.seed(0)
    obs = venv.reset()
    for _ in range(4):
        _, _, dones, infos = venv.step(np.array([[0.3, 0.0]], np.float32))
    assert dones[0] and infos[0]["TimeLimit.truncated"]
    terminal = infos[0]["terminal_observation"]
    assert set(terminal) == set(venv.observation_space.spaces)  # what SB3 bootstraps a truncation from
    np.testing.assert_array_equal(terminal["meta_action"], obs["meta_action"][0])
    np.testing.assert_array_equal(terminal["plan_embedding"], obs["plan_embedding"][0])
    venv.close()


def test_too_many_fallbacks_abort_with_one_line_naming_the_cause():
    env_fn = lambda: DrivingEnv(town="town02", traffic=TrafficConfig(density="empty"))  # noqa: E731
    backend = CountingBackend()
    cfg = GuidanceConfig(
        every_n_steps=1, view_width=128, view_height=64, embedding="hashing", fallback_window=10
    )
    venv = GuidanceVecEnv(DummyVecEnv([env_fn]), Guidance(cfg, backend, PlanEmbedder(hashing=True)))
    venv.reset()
    backend.fail = True
    action = np.array([[0.3, 0.0]], np.float32)
    for _ in range(2):  # 2 of 3 queries fell back, but the 10-query window is not full yet
        venv.step(action)
    with pytest.raises(GuidanceFailure) as caught:
        for _ in range(8):  # query 10 fills the window: 9 of 10 fell back > 20 %
            venv.step(action)
    assert len(backend.batches) == 10
    message = str(caught.value)
    assert (
        "'counting'" in message
        and "9 of the last 10" in message
        and "ConnectionError: server down" in message
    )
    assert "\n" not in message
    venv.close()


def test_fallbacks_below_the_limit_do_not_abort():
    env_fn = lambda: DrivingEnv(town="town02", traffic=TrafficConfig(density="empty"))  # noqa: E731
    backend = CountingBackend()
    cfg = GuidanceConfig(every_n_steps=1, view_width=128, view_height=64, fallback_window=5)
    venv = GuidanceVecEnv(DummyVecEnv([env_fn]), Guidance(cfg, backend, PlanEmbedder(hashing=True)))
    venv.reset()
    for k in range(20):  # every fifth query fails: 20 % is at the limit, not over it
        backend.fail = k % 5 == 0
        venv.step(np.array([[0.3, 0.0]], np.float32))
    assert venv.stats()["fallbacks"] == 4
    venv.close()


def test_describe_names_what_ran():
    venv, _ = make(n_envs=1)
    assert venv.describe() == {
        "backend": "counting",
        "model": None,
        "embedder": "hashing",
        "embedder_dir": None,
        "embedding_dim": 384,
        "embedding_store": None,  # hashing is computed, never stored
    }
    venv.close()


def test_a_changed_camera_rig_reaches_the_seg_reasoner_in_training(tmp_path, monkeypatch):
    """The seg reasoner's ground model uses the rig the views were rendered with, not the default one."""
    from test_train import tiny_config

    from covlm_mj.training.train import make_vec_env
    from covlm_mj.vlm.backends.seg import SegBackend

    seen = []
    original = SegBackend._rig

    def spy(self, rig_cfg, views):
        seen.append(rig_cfg)
        return original(self, rig_cfg, views)

    monkeypatch.setattr(SegBackend, "_rig", spy)
    cfg = tiny_config("covlm", tmp_path, extra=["env.camera.mount_height=2.4", "env.camera.hfov_deg=100"])
    venv = make_vec_env(cfg)
    venv.reset()
    venv.step(np.zeros((1, 2), np.float32))
    venv.close()
    assert seen and all(r is not None for r in seen)
    assert {(r.mount_height, r.hfov_deg) for r in seen} == {(2.4, 100.0)}
    assert {(r.width, r.height) for r in seen} == {(cfg.guidance.view_width, cfg.guidance.view_height)}
