"""VLM guidance under vectorised envs: every N steps, one batched backend call, keys in the observation."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.sim.traffic_config import TrafficConfig
from covlm_mj.vlm.backends.base import VLMBackend
from covlm_mj.vlm.config import GuidanceConfig
from covlm_mj.vlm.dialogue import converse
from covlm_mj.vlm.embedding import PlanEmbedder
from covlm_mj.vlm.guidance import Guidance, GuidanceVecEnv
from covlm_mj.vlm.meta_actions import MetaAction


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


def make(n_envs: int = 2, every: int = 5):
    env_fn = lambda: DrivingEnv(town="town02", traffic=TrafficConfig(density="empty"))  # noqa: E731
    backend = CountingBackend()
    cfg = GuidanceConfig(
        backend="seg", every_n_steps=every, view_width=128, view_height=64, embedding="hashing"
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
