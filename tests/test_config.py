"""Training config resolution: presets, method recipes, overrides and clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from covlm_mj.training.config import ConfigError, build_config, load_run_config, resolve_config


def test_paper_preset_has_the_papers_numbers():
    cfg = resolve_config("covlm", "paper")
    p = cfg.ppo
    assert (p.learning_rate, p.learning_rate_end, p.gamma, p.gae_lambda) == (1e-4, 1e-6, 0.98, 0.95)
    assert (p.clip_range, p.ent_coef, p.n_epochs, p.n_steps, p.net_arch) == (0.2, 0.05, 10, 1024, (500, 300))
    assert cfg.guidance is not None and cfg.guidance.every_n_steps == 10


def test_method_recipes():
    rl, mrl, covlm = (resolve_config(m, "fast") for m in ("rl", "mrl", "covlm"))
    assert rl.env.seg_camera == "front" and not rl.env.maneuver_prior and rl.guidance is None
    assert mrl.env.maneuver_prior and mrl.env.seg_camera == "front"
    assert covlm.env.seg_camera is None and covlm.consistency.coef > 0


def test_overrides_and_sets():
    cfg = resolve_config(
        "covlm",
        "fast",
        overrides={"guidance": {"backend": "oracle"}},
        sets=["ppo.n_steps=256", "env.town=unseen"],
    )
    assert cfg.guidance.backend == "oracle" and cfg.ppo.n_steps == 256 and cfg.env.town == "unseen"


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ({"method": "sac"}, r"unknown method 'sac'; choose one of rl, mrl, covlm"),
        ({"method": "rl", "preset": "turbo"}, r"unknown preset 'turbo'.*fast.*paper"),
        ({"method": "rl", "sets": ["ppo.n_stepz=3"]}, r"unknown key"),
        ({"method": "rl", "sets": ["ppo.n_steps"]}, r"key.path=value"),
        ({"method": "covlm", "overrides": {"guidance": {"backend": "gpt"}}}, r"unknown VLM backend 'gpt'"),
    ],
)
def test_bad_input_is_named(args, match):
    with pytest.raises(ConfigError, match=match):
        resolve_config(args.pop("method"), args.pop("preset", "fast"), **args)


def test_saved_config_round_trips(tmp_path):
    cfg = resolve_config("mrl", "fast", sets=["run.seed=7"])
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(cfg.to_dict()))
    assert load_run_config(path) == cfg
    with pytest.raises(ConfigError, match="cannot read"):
        load_run_config(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="unknown key"):
        build_config({**cfg.to_dict(), "extra": 1})


def test_a_run_from_before_reasoner_v2_keeps_reasoner_v1():
    """The shipped policies' configs have no `guidance.reasoner`: they must replay with the rules they
    trained with (v1); a v2 run's config names it."""
    old = Path(__file__).parents[1] / "results/headline/models/covlm-seed0/config.yaml"
    assert "reasoner" not in old.read_text() and load_run_config(old).guidance.reasoner == "v1"
    cfg = resolve_config("covlm", "fast", sets=["guidance.reasoner=v2"])
    assert build_config(cfg.to_dict()).guidance.reasoner == "v2"
    with pytest.raises(ConfigError, match="unknown reasoner 'v3'"):
        resolve_config("covlm", "fast", sets=["guidance.reasoner=v3"])
