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
    with pytest.raises(ConfigError, match="unknown reasoner 'v9'"):
        resolve_config("covlm", "fast", sets=["guidance.reasoner=v9"])


def test_seg_image_mix_preset_is_the_recipe_of_its_shipped_policies():
    """`--preset seg-image-mix` resolves to exactly the config the shipped seg-image-mix policies trained
    with (fast + `--set env.scenario=random_default --set env.seg_camera=front` for COVLM-RL)."""
    shipped = (
        Path(__file__).parents[1] / "results/headline/variant-models/seg-image-mix/covlm-seed0/config.yaml"
    )
    run = load_run_config(shipped).to_dict()
    # they trained before the traffic lights (their saved config lacks the key: `off`, LEGACY_DEFAULTS)
    sets = [f"run.{k}={v}" for k, v in run["run"].items()]
    sets += [f"env.town={run['env']['town']}", "env.traffic.lights=off"]
    cfg = resolve_config("covlm", "seg-image-mix", sets=sets).to_dict()
    assert cfg["preset"] == "seg-image-mix" and run["preset"] == "fast"
    assert {k: v for k, v in cfg.items() if k != "preset"} == {k: v for k, v in run.items() if k != "preset"}
    recipe = ["env.scenario=random_default", "env.seg_camera=front", "guidance.reasoner=v1"]
    by_sets = resolve_config("covlm", "fast", sets=[*recipe, "guidance.stop_reference=false"])
    assert resolve_config("covlm", "seg-image-mix").to_dict() == {
        **by_sets.to_dict(),
        "preset": "seg-image-mix",
    }
    rl = resolve_config("rl", "seg-image-mix")  # the view is COVLM-RL's section; the scenario mix is for all
    assert rl.env.scenario == "random_default" and rl.env.seg_camera == "front" and rl.guidance is None


def test_presets_extend_files_beside_them_and_loops_are_named(tmp_path):
    (tmp_path / "base.yaml").write_text(
        "extends: fast\nppo: {n_epochs: 3}\nmethods: {rl: {ppo: {gamma: 0.9}}}\n"
    )
    (tmp_path / "top.yaml").write_text("extends: base.yaml\nppo: {batch_size: 64}\n")
    rl, covlm = (resolve_config(m, str(tmp_path / "top.yaml")) for m in ("rl", "covlm"))
    assert (rl.ppo.n_epochs, rl.ppo.batch_size, rl.ppo.gamma) == (3, 64, 0.9)
    assert covlm.ppo.gamma == resolve_config("covlm", "fast").ppo.gamma and covlm.ppo.learning_rate == 3e-4
    (tmp_path / "a.yaml").write_text("extends: b.yaml\n")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\n")
    with pytest.raises(ConfigError, match="in a loop"):
        resolve_config("rl", str(tmp_path / "a.yaml"))
    (tmp_path / "bad.yaml").write_text("methods: {sac: {}}\n")
    with pytest.raises(ConfigError, match=r"'methods' must map method names \(rl, mrl, covlm\)"):
        resolve_config("rl", str(tmp_path / "bad.yaml"))
