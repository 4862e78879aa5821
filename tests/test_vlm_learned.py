"""The learned CO-CoT VLM: dataset round trip, tokenizer, encoding, evaluation counts, training, choice."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

pytest.importorskip("transformers")
pytest.importorskip("tokenizers")

from covlm_mj.evaluation.stats import grouped_bootstrap_ci  # noqa: E402
from covlm_mj.vlm_learning import dataset as ds  # noqa: E402
from covlm_mj.vlm_learning.evaluate import (  # noqa: E402
    confusions,
    per_meta_action,
    per_sample,
    read_identification,
)
from covlm_mj.vlm_learning.model import TinyConfig  # noqa: E402

#: A model small enough to train in seconds: 32 px tiles of 16 px patches (1 visual token per tile).
MICRO = TinyConfig(tile=32, patch=16, vision_hidden=16, vision_layers=1, vision_heads=1,
                   vision_intermediate=32, hidden=48, layers=2, heads=2, kv_heads=1,
                   intermediate=96)  # fmt: skip


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """Two short seen-town episodes (seeds 0, 1: train), cut_in, 64 x 32 views, a moment every 10 steps."""
    root = tmp_path_factory.mktemp("vlm-data")
    cfg = ds.DatasetConfig(episodes=2, unseen_town=None, scenario="cut_in", every=10, max_steps=40,
                           view_width=64, view_height=32, command="covlm vlm dataset --test")  # fmt: skip
    summary = ds.record_dataset(cfg, root, progress=False)
    assert summary["recorded"] == 2 and summary["moments"] > 4
    return root


def test_dataset_round_trip_replays_bit_for_bit(data):
    from covlm_mj.env.drivers.registry import bind, make_driver
    from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
    from covlm_mj.vlm.prompts import Prompts

    samples = ds.load_samples(data, "train")
    first = [s for s in samples if s.episode == samples[0].episode]
    env = DrivingEnv(EnvConfig(), town="seen", scenario="cut_in")
    obs, _ = env.reset(seed=0)
    agent = make_driver("expert")  # the default driver
    bind(agent, env)
    for k, sample in enumerate(first):  # same seed, same town -> the same moments
        x = env.vlm_inputs(64, 32, privileged=True)
        messages, label = ds.oracle_moment(x, Prompts())
        assert sample.views.dtype == np.uint8 and sample.views.shape == (6, 32, 64)
        assert np.array_equal(sample.views, x["views"]), k
        assert sample.messages == messages and sample.label == label
        assert sample.context.speed_kmh == x["context"]["speed_kmh"]
        for _ in range(10):
            obs, _, terminated, truncated, _ = env.step(agent.act(obs))
            if terminated or truncated:
                break
    env.close()


def test_dataset_labels_splits_card_and_resume(data):
    from covlm_mj.vlm.parser import parse_plan

    records = ds.read_records(data)
    assert {r["split"] for r in records} == {"train"}
    for r in records:
        answers = [m["content"] for m in r["messages"] if m["role"] == "assistant"]
        assert parse_plan(answers[2]).meta_action.name == r["label"]["meta_action"]
        cls, view, _ = read_identification(answers[0])
        assert cls == (r["label"]["critical_class"] or "none") and view == r["label"]["critical_view"]
    card = (data / "README.md").read_text()
    assert "covlm vlm dataset --test" in card and "per meta-action" in card and "per scenario" in card
    assert "per driver" in card and {r["driver"] for r in records} == {"expert"}
    cfg = ds.DatasetConfig(**json.loads((data / "manifest.json").read_text())["config"])
    assert ds.record_dataset(cfg, data, progress=False)["recorded"] == 0  # finished episodes are skipped
    for key, value in (("reasoner", "v2"), ("every", 5)):  # other labels or moments: not into this folder
        with pytest.raises(ValueError, match=f"recorded with {key}=.*asks {key}={value!r}"):
            ds.record_dataset(dataclasses.replace(cfg, **{key: value}), data, progress=False)
    assert [ds.split_of(s) for s in (0, 7, 8, 9, 10)] == ["train", "train", "val", "test", "train"]
    plan = ds.DatasetConfig(episodes=10, scenario="all").episode_plan()
    assert [e["split"] for e in plan] == ["train"] * 8 + ["val", "test"] + ["unseen"] * 2
    assert [e["scenario"] for e in plan[:7]] == [*ds.ALL_SCENARIOS, None]
    assert (
        ds.view_of(10, 0) == "front" and ds.view_of(-10, 0.5) == "rear" and ds.view_of(3, 5) == "front_left"
    )


def test_views_png_is_lossless():
    views = np.random.default_rng(0).integers(0, 12, (6, 16, 32), dtype=np.uint8)
    import cv2

    image = cv2.imdecode(np.frombuffer(ds.encode_views(views), np.uint8), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(image.reshape(6, 16, 32), views)


def test_dataset_drivers_come_from_the_env_registry():
    from covlm_mj.env.drivers.expert import ExpertDriver
    from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
    from covlm_mj.env.drivers.registry import make_driver

    assert ds.DatasetConfig().policy == "expert"  # traffic-aware by default
    assert isinstance(make_driver(ds.DatasetConfig().driver_of(0)), ExpertDriver)
    assert isinstance(make_driver(ds.DatasetConfig(policy="pure-pursuit").driver_of(0)), PurePursuitAgent)
    mix = ds.DatasetConfig(policy="mix", episodes=8, unseen_episodes=4, mix_every=4).episode_plan()
    assert [e["driver"] for e in mix] == (["expert"] * 3 + ["pure_pursuit"]) * 3
    with pytest.raises(ValueError, match="unknown driver"):
        ds.DatasetConfig(policy="nope").episode_plan()


def test_training_towns_add_only_training_episodes():
    base = ds.DatasetConfig(episodes=20, unseen_episodes=3).episode_plan()
    more = ds.DatasetConfig(episodes=20, unseen_episodes=3, train_towns=("a.yaml", "b"),
                            train_town_episodes=4).episode_plan()  # fmt: skip
    assert more[: len(base)] == base  # an existing recording resumes: its episodes are unchanged
    extra = more[len(base) :]
    assert [e["town"] for e in extra] == ["a.yaml"] * 4 + ["b"] * 4
    assert {e["split"] for e in extra} == {"train"} and len({e["id"] for e in more}) == len(more)
    assert extra[0]["id"] == "a-traffic-s0" and extra[1]["scenario"] == "cut_in"
    default = ds.DatasetConfig(episodes=20, train_towns=("a",)).episode_plan()
    assert sum(e["town"] == "a" for e in default) == 4  # a fifth of --episodes
    ds.check_towns(ds.DatasetConfig(train_towns=("carla_town01", "proc_grid_1")))
    for towns, match in ((("carla_town03",), "'carla_town03' is the unseen town"),
                         (("seen",), "'seen' is the seen town"),
                         (("proc_grid_1", "proc_grid_1"), "given twice")):  # fmt: skip
        with pytest.raises(ValueError, match=match):
            ds.check_towns(ds.DatasetConfig(train_towns=towns))


def test_tokenizer_and_encoding_label_exactly_the_answers(data):
    from covlm_mj.vlm_learning.model import encode_dialogue
    from covlm_mj.vlm_learning.tokenizer import corpus, train_tokenizer

    manifest = json.loads((data / "manifest.json").read_text())
    records = ds.read_records(data)
    tok = train_tokenizer(corpus(records, manifest["system"]), vocab_size=1024)
    r = records[1]
    for m in r["messages"]:
        ids = tok(m["content"], add_special_tokens=False)["input_ids"]
        assert tok.decode(ids) == m["content"]  # byte-level: exact round trip
    assert len(tok(manifest["system"], add_special_tokens=False)["input_ids"]) < 10  # phrases merge
    ids, labels, _ = encode_dialogue(tok, manifest["system"], r["messages"], n_image_tokens=13)
    assert ids.count(tok.convert_tokens_to_ids("<IMG_CONTEXT>")) == 13
    learned = tok.decode([i for i, lab in zip(ids, labels, strict=True) if lab != -100])
    answers = [m["content"] for m in r["messages"] if m["role"] == "assistant"]
    assert learned == "".join(a + "<|im_end|>" for a in answers)


def test_evaluation_matches_hand_counts():
    from covlm_mj.vlm.dialogue import Dialogue, Message
    from covlm_mj.vlm.meta_actions import MetaAction
    from covlm_mj.vlm.prompts import DrivingContext

    ctx = DrivingContext(20.0)

    def sample(episode, action, cls, view, dist):
        label = {"meta_action": action, "critical_class": cls, "critical_view": view,
                 "critical_distance_m": dist}  # fmt: skip
        return ds.Sample("x", episode, "test", None, 0.0, np.zeros((6, 2, 4), np.uint8), ctx, [], label)

    def dialogue(ident, action, parsed=True, choice=None):
        msgs = [Message("user", "q"), Message("assistant", ident)] * 3
        return Dialogue("hf", ctx, msgs, [0, 0, 0], MetaAction[action], parsed, "", choice=choice)

    samples = [
        sample("a", "SLOW", "vehicle", "front", 10.0),
        sample("a", "IDLE", None, None, None),
        sample("b", "LEFT", "pedestrian", "front_left", 5.0),
        sample("b", "FAST", "vehicle", "rear", 30.0),
    ]
    dialogues = [
        dialogue("The most critical object is a vehicle in the front view, about 12 m ahead.", "SLOW"),
        dialogue("The road is clear: nothing.", "FAST", choice={"free": "IDLE", "constrained": "FAST"}),
        dialogue("The most critical object is a pedestrian in the front view, about 5 m ahead.", "LEFT"),
        dialogue("gibberish", "IDLE", parsed=False),
    ]  # fmt: skip
    out = per_sample(samples, dialogues)
    assert out["meta_action"].tolist() == [1, 0, 1, 0]
    assert out["critical_class"].tolist() == [1, 1, 1, 0]
    assert np.nanmean(out["view"]) == 0.5 and np.nanmean(out["distance_error_m"]) == 1.0  # (2 + 0) / 2
    assert out["parsed"].tolist() == [1, 1, 1, 0] and np.nansum(out["disagree"]) == 1
    mean, lo, hi = grouped_bootstrap_ci(out["meta_action"], [s.episode for s in samples])
    assert mean == 0.5 and lo <= mean <= hi
    meta, classes = confusions(samples, dialogues)
    assert meta == {"FAST->IDLE": 1, "IDLE->FAST": 1, "LEFT->LEFT": 1, "SLOW->SLOW": 1}
    counts = per_meta_action({**meta, "SLOW->IDLE": 2})  # 3 SLOW moments, 1 answered SLOW; 3 IDLE answers
    assert counts["SLOW"] == {"moments": 3, "answered": 1, "right": 1}
    assert counts["IDLE"] == {"moments": 1, "answered": 3, "right": 0}
    assert counts["RIGHT"] == {"moments": 0, "answered": 0, "right": 0}
    assert classes == {"none->none": 1, "pedestrian->pedestrian": 1, "vehicle->None": 1,
                       "vehicle->vehicle": 1}  # fmt: skip


def test_seg_reasoner_report(data):
    from covlm_mj.vlm_learning.evaluate import EvalConfig, evaluate

    report = evaluate("seg", data, EvalConfig(split="train", n_resamples=100))
    assert report["moments"] > 0 and report["metrics"]["parsed"][0] == 1.0
    assert 0.0 <= report["metrics"]["meta_action"][0] <= 1.0 and report["dialogues_per_s"] > 0
    assert report["labels_reasoner"] == "v1"


def test_seg_reasons_with_the_rules_that_labelled_the_data():
    """seg against v4 labels must run v4's rules (v1's would understate its SLOW recall)."""
    from covlm_mj.vlm.reasoning import reasoner_rules
    from covlm_mj.vlm_learning.dataset import manifest_reasoner
    from covlm_mj.vlm_learning.evaluate import EvalConfig, make_eval_backend

    assert manifest_reasoner({"config": {"reasoner": "v4"}}) == "v4"
    assert manifest_reasoner({"config": {}}) == "v1"  # recorded before the key: v1's labels
    assert make_eval_backend("seg", EvalConfig(), "v4").cfg == reasoner_rules("v4") != reasoner_rules("v1")


def test_cli_evaluate_and_bad_input(data, tmp_path):
    from typer.testing import CliRunner

    from covlm_mj.cli.main import app

    runner = CliRunner()
    out = tmp_path / "report"
    result = runner.invoke(app, ["vlm", "evaluate", "--model", "seg", "--data", str(data), "--split", "train",
                                 "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    report = json.loads((out / "report.json").read_text())
    assert report["model"] == "seg" and "meta_action" in (out / "report.md").read_text()
    bad = runner.invoke(app, ["vlm", "evaluate", "--model", "seg", "--data", str(data), "--split", "nope"])
    assert bad.exit_code == 2 and "unknown split" in bad.output
    bad = runner.invoke(app, ["vlm", "dataset", "--out", str(tmp_path / "x"), "--policy", "nope"])
    assert bad.exit_code == 2 and "unknown driver" in bad.output
    bad = runner.invoke(app, ["vlm", "train", "--data", str(data), "--out", str(tmp_path / "m"),
                              "--image-input", "depth"])  # fmt: skip
    assert (
        bad.exit_code == 2 and "--image-input must be one of rgb, classes, motion, not 'depth'" in bad.output
    )
    assert not (tmp_path / "m").exists()


def test_dataset_bad_input_writes_nothing(tmp_path):
    for bad in ({"town": "town99"}, {"scenario": "no_such_event"}, {"policy": "nope"}, {"reasoner": "v9"}):
        with pytest.raises(ValueError):
            ds.record_dataset(ds.DatasetConfig(**bad), tmp_path / "x", progress=False)
    assert not (tmp_path / "x").exists()


def test_the_shipped_model_plans_like_the_oracle_on_simulator_moments():
    """The packaged model (the hf backend's default, no path) loads and, on seeded moments of the seen
    town with its traffic lights, writes a plan that parses to the oracle's meta-action (no fallback),
    a red light's SLOW included (run AA1, which never saw a lamp, answers IDLE there)."""
    from covlm_mj.evaluation.episodes import ask_once
    from covlm_mj.vlm.config import GuidanceConfig

    learned, oracle = GuidanceConfig(backend="hf"), GuidanceConfig(backend="oracle")
    for seed, step in ((3, 0), (5, 60), (1, 60), (4, 120)):  # the oracle: FAST, IDLE, SLOW (red), RIGHT
        ours = ask_once("seen", seed, learned, step)[0]
        truth = ask_once("seen", seed, oracle, step)[0]
        assert ours.parsed and not ours.fallback and ours.plan.strip()
        assert ours.meta_action == truth.meta_action, (seed, step, ours.answers(), truth.answers())
