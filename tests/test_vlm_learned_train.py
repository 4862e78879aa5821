"""Training the learned VLM on a synthetic dataset (no simulator): the loss falls, the folder loads through
the hf backend, resume continues, LoRA fine-tunes a local base, constrained choice scores correctly."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")
pytest.importorskip("tokenizers")

from covlm_mj.semantics import SemanticClass  # noqa: E402
from covlm_mj.vlm.meta_actions import MetaAction  # noqa: E402
from covlm_mj.vlm.prompts import DrivingContext, Prompts  # noqa: E402
from covlm_mj.vlm.reasoning import Assessment, Detection, narrate  # noqa: E402
from covlm_mj.vlm_learning import dataset as ds  # noqa: E402
from covlm_mj.vlm_learning.model import TinyConfig, vision_tower  # noqa: E402
from covlm_mj.vlm_learning.train import VLMTrainConfig, train  # noqa: E402

MICRO = TinyConfig(tile=32, patch=16, vision_hidden=16, vision_layers=1, vision_heads=1,
                   vision_intermediate=32, hidden=48, layers=2, heads=2, kv_heads=1,
                   intermediate=96)  # fmt: skip


def synthetic_moment(rng: np.random.Generator, k: int) -> tuple[np.ndarray, dict, list, dict]:
    """Views with (SLOW) or without (FAST) a vehicle blob in the front view, and the oracle-style answers."""
    views = np.full((6, 16, 32), int(SemanticClass.ROAD), np.uint8)
    blocked = k % 2 == 0
    context = DrivingContext(float(rng.integers(5, 15)), "LANEFOLLOW", 100.0)
    if blocked:
        views[1, 6:12, 12:20] = int(SemanticClass.VEHICLE)
        a = Assessment(
            Detection(SemanticClass.VEHICLE, 8.0, 0.0, -5.0, 0.0, "front", True), 1.0, MetaAction.SLOW
        )
    else:
        a = Assessment(None, float("inf"), MetaAction.FAST)
    messages = []
    for q, ans in zip(Prompts().turns(context), narrate(a, context), strict=True):
        messages += [{"role": "user", "content": q}, {"role": "assistant", "content": ans}]
    label = {
        "meta_action": a.meta_action.name,
        "critical_class": "vehicle" if blocked else None,
        "critical_view": "front" if blocked else None,
        "critical_distance_m": 8.0 if blocked else None,
    }
    ctx = {
        "speed_kmh": context.speed_kmh,
        "next_option": context.next_option,
        "distance_m": context.distance_m,
    }
    return views, ctx, messages, label


def write_synthetic(root, n: int = 16, splits=("train",)) -> None:
    """A dataset folder in the recorder's layout, one episode per split."""
    rng = np.random.default_rng(0)
    cfg = ds.DatasetConfig(episodes=1, view_width=32, view_height=16)
    manifest = {"config": dataclasses.asdict(cfg), "system": Prompts().system, "splits": list(ds.SPLITS)}
    ds.write_json(root / "manifest.json", manifest)
    for split in splits:
        folder = root / "episodes" / f"syn-{split}"
        folder.mkdir(parents=True)
        lines = []
        for k in range(n):
            views, ctx, messages, label = synthetic_moment(rng, k)
            (folder / f"{k:04d}.png").write_bytes(ds.encode_views(views))
            lines.append(json.dumps({"id": f"syn-{split}/{k:04d}", "episode": f"syn-{split}", "split": split,
                                     "town": "syn", "scenario": None, "seed": 0, "step": 10 * k,
                                     "time_s": float(k), "views": f"episodes/syn-{split}/{k:04d}.png",
                                     "context": ctx, "messages": messages, "label": label}))  # fmt: skip
        (folder / "moments.jsonl").write_text("\n".join(lines) + "\n")
        (folder / "done.json").write_text("{}")


def losses(folder) -> list[float]:
    with (folder / "metrics.csv").open() as f:
        return [float(r["loss"]) for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("syn-data")
    write_synthetic(root, splits=("train", "test"))
    out = root.parent / (root.name + "-model")
    cfg = VLMTrainConfig(epochs=40, batch_size=8, lr=3e-3, warmup_steps=5, tiny=MICRO, vocab_size=1024,
                      checkpoint_every=1000, threads=1)  # fmt: skip
    summary = train(cfg, root, out, progress=False)
    return root, out, summary


@pytest.mark.slow
def test_tiny_training_lowers_the_loss_and_writes_its_files(trained):
    _, out, summary = trained
    curve = losses(out)
    assert summary["steps"] == len(curve) == 80
    assert np.mean(curve[-5:]) < 0.3 * np.mean(curve[:3])
    for name in ("config.json", "model.safetensors", "tokenizer.json", "trainer_state.pt", "loss.png", "tb"):
        assert (out / name).exists(), name


@pytest.mark.slow
def test_trained_folder_loads_through_the_hf_backend_and_parses(trained):
    from covlm_mj.vlm_learning.evaluate import EvalConfig, evaluate

    root, out, _ = trained
    report = evaluate(str(out), root, EvalConfig(split="test", batch_size=8, n_resamples=100))
    assert report["metrics"]["fallback"][0] == 0.0
    assert report["metrics"]["parsed"][0] == 1.0  # free text reads "Meta-action: X"
    assert set(report["confusion"]) <= {f"{a}->{b}" for a in ("SLOW", "FAST") for b in MetaAction.__members__}
    assert report["backend_stats"]["constrained"] == report["moments"]


@pytest.mark.slow
def test_resume_continues_the_step_count(tmp_path):
    write_synthetic(tmp_path / "d", n=8)
    cfg = VLMTrainConfig(epochs=2, batch_size=4, tiny=MICRO, checkpoint_every=1000, threads=1)
    assert train(cfg, tmp_path / "d", tmp_path / "m", progress=False)["steps"] == 4
    more = VLMTrainConfig(epochs=3, batch_size=4, tiny=MICRO, checkpoint_every=1000, threads=1)
    assert train(more, tmp_path / "d", tmp_path / "m", resume=True, progress=False)["steps"] == 6
    assert len(losses(tmp_path / "m")) == 6


@pytest.mark.slow
def test_lora_fine_tunes_a_local_base(tmp_path):
    pytest.importorskip("peft")
    from covlm_mj.vlm.backends.hf import HFBackend
    from covlm_mj.vlm_learning.model import build_tiny
    from covlm_mj.vlm_learning.tokenizer import corpus, train_tokenizer

    write_synthetic(tmp_path / "d", n=8)
    tok = train_tokenizer(corpus(ds.read_records(tmp_path / "d"), Prompts().system), 512)
    build_tiny(tok, MICRO).save_pretrained(tmp_path / "base")
    tok.save_pretrained(tmp_path / "base")
    cfg = VLMTrainConfig(base=str(tmp_path / "base"), lora=True, epochs=2, batch_size=4, threads=1)
    summary = train(cfg, tmp_path / "d", tmp_path / "m", progress=False)
    assert summary["steps"] == 4 and np.isfinite(summary["last_loss"])
    assert (tmp_path / "m" / "adapter" / "adapter_config.json").is_file()
    backend = HFBackend(str(tmp_path / "m"), max_new_tokens=4)  # merged: a plain InternVL folder
    assert not any("lora" in n for n, _ in backend.model.named_parameters())
    base = HFBackend(str(tmp_path / "base"), max_new_tokens=4)
    changed = [n for n, p in backend.model.named_parameters()
               if not torch.equal(p, dict(base.model.named_parameters())[n])]  # fmt: skip
    assert changed and all("language_model" in n for n in changed)  # only the decoder's projections


@pytest.mark.slow
def test_constrained_choice_scores_match_a_plain_forward(tmp_path):
    from covlm_mj.vlm.backends.base import Query
    from covlm_mj.vlm.backends.constrained import common_prefix_length, plan_prefix
    from covlm_mj.vlm.backends.hf import HFBackend
    from covlm_mj.vlm.dialogue import Message
    from covlm_mj.vlm_learning.model import build_tiny
    from covlm_mj.vlm_learning.tokenizer import corpus, train_tokenizer

    write_synthetic(tmp_path / "d", n=4)
    tok = train_tokenizer(corpus(ds.read_records(tmp_path / "d"), Prompts().system), 512)
    build_tiny(tok, MICRO).save_pretrained(tmp_path / "m")
    tok.save_pretrained(tmp_path / "m")
    backend = HFBackend(str(tmp_path / "m"), max_new_tokens=4)
    samples = ds.load_samples(tmp_path / "d", "train")[:2]
    dialogues = backend.query([Query(s.views, s.context, k) for k, s in enumerate(samples)])
    images = backend._images([Query(s.views, s.context) for s in samples])  # what _query gave the model
    dialogues[1].messages[-1] = Message("assistant", "Slow down.\nMeta-action: FA")  # a cut-off tag
    scores = backend.label_scores(dialogues, images)
    for d, img, row in zip(dialogues, images, scores, strict=True):  # brute force: one full pass per label
        prompt = backend.prompt([Message("system", backend.prompts.system), *d.messages[:-1]], 13)
        ids = tok(prompt, add_special_tokens=False)["input_ids"]
        texts = [plan_prefix(d.plan) + " " + a.name + tok.eos_token for a in MetaAction]
        tails = tok(texts, add_special_tokens=False)["input_ids"]
        n = min(common_prefix_length(tails), min(len(t) for t in tails) - 1)
        for a, tail in zip(MetaAction, tails, strict=True):
            seq = torch.tensor([ids + tail])
            with torch.inference_mode():
                logits = backend.model(
                    input_ids=seq, pixel_values=torch.from_numpy(img["pixel_values"])
                ).logits
            logp = torch.log_softmax(logits[0, :-1].float(), -1)
            start = len(ids) + n
            expect = sum(float(logp[t - 1, seq[0, t]]) for t in range(start, seq.shape[1]))
            assert row[int(a)] == pytest.approx(expect, abs=1e-3)


def test_tree_mask_lets_each_label_see_the_cache_and_only_its_own_earlier_tokens():
    from covlm_mj.vlm.backends.constrained import tree_mask

    mask = tree_mask(torch.tensor([[0, 1, 1], [1, 1, 1]]), labels=2, span=2, dtype=torch.float32)
    assert mask.shape == (2, 1, 4, 7)
    seen = (mask == 0).int()[0, 0].tolist()  # row 0: its first cached column is padding
    assert seen == [[0, 1, 1, 1, 0, 0, 0],  # label 0, token 0: the cache and itself
                    [0, 1, 1, 1, 1, 0, 0],  # label 0, token 1: and label 0's token 0
                    [0, 1, 1, 0, 0, 1, 0],  # label 1, token 0: never label 0's tokens
                    [0, 1, 1, 0, 0, 1, 1]]  # fmt: skip
    assert (mask[1, 0, :, 0] == 0).all() and mask.min() == torch.finfo(torch.float32).min


def test_constrained_choice_takes_the_best_label_and_counts_disagreements():
    from types import SimpleNamespace

    from covlm_mj.vlm.backends.base import BackendStats
    from covlm_mj.vlm.backends.constrained import choose_labels, common_prefix_length, plan_prefix
    from covlm_mj.vlm.dialogue import Dialogue

    assert plan_prefix("Slow down.\nMeta-action: SLOW") == "Slow down.\nMeta-action:"
    assert plan_prefix("Slow down.") == "Slow down.\nMeta-action:" and plan_prefix("") == "Meta-action:"
    assert common_prefix_length([[1, 2, 3], [1, 2, 4], [1, 2]]) == 2
    ctx = DrivingContext(10.0)
    dialogues = [Dialogue("hf", ctx, [], [0, 0, 0], MetaAction.RIGHT, True, ""),
                 Dialogue("hf", ctx, [], [0, 0, 0], MetaAction.IDLE, False, "")]  # fmt: skip
    scores = np.full((2, 5), -9.0)
    scores[0, MetaAction.RIGHT], scores[1, MetaAction.SLOW] = -1.0, -0.5
    backend = SimpleNamespace(stats=BackendStats())
    choose_labels(backend, dialogues, scores)
    assert [d.meta_action.name for d in dialogues] == ["RIGHT", "SLOW"]
    assert [d.choice["free"] for d in dialogues] == ["RIGHT", None]  # unparsed free text: None
    assert dialogues[1].choice["scores"]["SLOW"] == -0.5
    assert backend.stats.constrained == 2 and backend.stats.disagreements == 1
    offsets = np.zeros(5)
    offsets[MetaAction.SLOW] = 8.5  # logit adjustment: SLOW now wins the first moment too
    choose_labels(backend, dialogues, scores, offsets)
    assert [d.meta_action.name for d in dialogues] == ["SLOW", "SLOW"]
    assert dialogues[0].choice["scores"]["SLOW"] == -9.0  # the raw scores are kept


@pytest.mark.slow
def test_class_fraction_model_trains_with_its_own_vision_rate_and_loads(tmp_path):
    from covlm_mj.vlm.backends.hf import HFBackend
    from covlm_mj.vlm_learning.train import param_groups

    write_synthetic(tmp_path / "d", n=8)
    tiny = dataclasses.replace(MICRO, channels=12)
    cfg = VLMTrainConfig(epochs=2, batch_size=4, tiny=tiny, checkpoint_every=1000, threads=1, lr=1e-3,
                      vision_lr_scale=5.0, ident_steps=1)  # fmt: skip
    assert train(cfg, tmp_path / "d", tmp_path / "m", progress=False)["steps"] == 4
    backend = HFBackend(str(tmp_path / "m"), max_new_tokens=8)
    assert backend.frames == 1
    assert backend.pixel_values(ds.load_samples(tmp_path / "d", "train")[0]).shape[1] == 12
    from covlm_mj.vlm_learning.model import build_tiny

    groups = param_groups(build_tiny(backend.tokenizer, tiny), cfg)
    assert [g["lr"] for g in groups] == [1e-3, 5e-3]
    heads = torch.nn.Linear(4, 2)  # the aux heads learn at the base rate, not the vision tower's
    groups = param_groups(build_tiny(backend.tokenizer, tiny), cfg, heads)
    assert [g["lr"] for g in groups] == [1e-3, 5e-3, 1e-3]
    assert groups[-1]["params"] == list(heads.parameters())


@pytest.mark.slow
def test_a_motion_model_sees_the_previous_moment_in_training_and_in_the_backend(tmp_path):
    """Two-moment input: training pairs each moment with the one before in its episode, and the hf
    backend pairs each query with its stream's previous one: the same pixels for the same moments."""
    from covlm_mj.vlm.backends.base import Query
    from covlm_mj.vlm.backends.hf import HFBackend
    from covlm_mj.vlm.panorama import class_pixel_values
    from covlm_mj.vlm_learning.encoded import Encoded, previous_moments

    write_synthetic(tmp_path / "d", n=6)
    tiny = dataclasses.replace(MICRO, channels=24)
    cfg = VLMTrainConfig(epochs=1, batch_size=3, tiny=tiny, checkpoint_every=1000, threads=1)
    assert train(cfg, tmp_path / "d", tmp_path / "m", progress=False)["steps"] == 2
    backend = HFBackend(str(tmp_path / "m"), max_new_tokens=8)
    assert backend.frames == 2
    records = ds.read_records(tmp_path / "d", ("train",))
    enc = Encoded(tmp_path / "d", records, backend.tokenizer, Prompts().system, backend.model,
                  cfg.max_tiles, cfg.plan_weight, cfg.digit_weight)  # fmt: skip
    assert enc.previous == [records[k]["views"] for k in (0, 0, 1, 2, 3, 4)]
    picked = [records[4], records[1]]  # a subsample (--max-samples) still pairs with the recorded moment
    assert previous_moments(picked, records) == [records[3]["views"], records[0]["views"]]
    samples = ds.load_samples(tmp_path / "d", "train")
    for k, s in enumerate(samples):
        served = backend.pixel_values(Query(s.views, s.context, stream=7, time_s=s.time_s))
        np.testing.assert_array_equal(served, enc.pixel_values(k))
        before = samples[max(k - 1, 0)].views
        np.testing.assert_array_equal(served[:, 12:], class_pixel_values(before, backend.tile)[:, :12])
    first = samples[0]  # time goes back on the stream: a new episode, no previous moment
    again = backend.pixel_values(Query(first.views, first.context, stream=7, time_s=0.0))
    np.testing.assert_array_equal(again[:, 12:], again[:, :12])
    backend.reset(7)
    assert 7 not in backend._last_views
    dialogues = backend.query([Query(s.views, s.context, stream=1, time_s=s.time_s) for s in samples[:2]])
    assert backend.stats.fallbacks == 0 and len(dialogues) == 2


def test_aux_targets_index_the_oracle_labels():
    from covlm_mj.vlm_learning.aux_target import CLASSES, VIEWS, aux_targets

    assert aux_targets({"critical_class": "pedestrian", "critical_view": "rear_left"}) == (
        CLASSES.index("pedestrian"),
        VIEWS.index("rear_left"),
    )
    assert aux_targets({"critical_class": None, "critical_view": None}) == (0, 0)
    assert aux_targets({"critical_class": "object", "critical_view": "front"})[0] == 0  # unknown kind


def test_head_targets_give_meta_action_and_log_distance_only_where_an_object_is_named():
    from covlm_mj.vlm_learning.aux_target import CLASSES, META_ACTIONS, VIEWS, head_targets

    row = head_targets({"critical_class": "vehicle", "critical_view": "front", "meta_action": "SLOW",
                        "critical_distance_m": 5.0})  # fmt: skip
    assert row[:3] == (CLASSES.index("vehicle"), VIEWS.index("front"), META_ACTIONS.index("SLOW"))
    assert row[3] == pytest.approx(np.log(6.0))
    clear = head_targets({"critical_class": None, "critical_view": None, "meta_action": "FAST",
                          "critical_distance_m": 30.0})  # fmt: skip
    assert clear[2] == META_ACTIONS.index("FAST") and np.isnan(clear[3])


def test_unknown_or_repeated_aux_heads_are_one_clear_error():
    from covlm_mj.vlm_learning.aux_target import check_heads

    assert check_heads(("class", "distance")) == ("class", "distance")
    with pytest.raises(ValueError, match="unknown auxiliary head 'size'; use any of class, view"):
        check_heads(("class", "size"))
    with pytest.raises(ValueError, match="at most once"):
        check_heads(("view", "view"))


def test_aux_loss_sums_the_heads_and_scores_distance_only_where_named():
    from covlm_mj.vlm_learning.aux_target import AuxTarget

    class Tiny(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.multi_modal_projector = torch.nn.Linear(3, 4)

    model, f = Tiny(), torch.nn.functional
    torch.manual_seed(0)
    aux = AuxTarget(model, tokens=2, hidden=4, heads=("class", "meta_action", "distance"))
    feats = model.multi_modal_projector(torch.randn(3, 2, 3))  # 3 samples x 2 image tokens
    targets = torch.tensor([[1, 0, 0, np.log(6.0)], [0, 0, 1, np.nan], [2, 0, 4, np.log(11.0)]])
    flat = feats.reshape(3, -1)
    named = torch.tensor([0, 2])
    want = (f.cross_entropy(aux.out["class"](flat), targets[:, 0].long())
            + f.cross_entropy(aux.out["meta_action"](flat), targets[:, 2].long())
            + f.smooth_l1_loss(aux.out["distance"](flat[named]).squeeze(1), targets[named, 3]))  # fmt: skip
    got = aux.loss(targets)
    assert torch.isfinite(got) and got.item() == pytest.approx(want.item(), rel=1e-6)
    got.backward()  # the gradient reaches the projector (the image path), not only the heads
    assert model.multi_modal_projector.weight.grad.abs().sum() > 0
    aux.detach()
    assert not model.multi_modal_projector._forward_hooks


@pytest.mark.slow
def test_the_aux_heads_learn_the_image_and_stay_out_of_the_saved_model(tmp_path):
    from safetensors import safe_open

    from covlm_mj.vlm.backends.hf import HFBackend

    write_synthetic(tmp_path / "d", n=16)
    tiny = dataclasses.replace(MICRO, channels=12)
    cfg = VLMTrainConfig(epochs=12, batch_size=8, tiny=tiny, checkpoint_every=1000, threads=1, lr=3e-3,
                      warmup_steps=2, vision_lr_scale=3.0, aux_weight=1.0)  # fmt: skip
    train(cfg, tmp_path / "d", tmp_path / "m", progress=False)
    with (tmp_path / "m" / "metrics.csv").open() as f:
        aux = [float(r["aux_loss"]) for r in csv.DictReader(f)]
    assert len(aux) == 24 and np.mean(aux[-4:]) < 0.5 * np.mean(aux[:4])  # blob -> vehicle/front is learned
    with safe_open(str(tmp_path / "m" / "model.safetensors"), "pt") as f:
        assert not any(k.startswith(("out.", "kind", "view")) for k in f.keys())
    assert HFBackend(str(tmp_path / "m"), max_new_tokens=8).frames == 1
    resumed = dataclasses.replace(cfg, epochs=13)
    assert train(resumed, tmp_path / "d", tmp_path / "m", resume=True, progress=False)["steps"] == 26


def test_the_device_is_resolved_or_refused_by_name(monkeypatch):
    """auto takes a CUDA GPU only when torch sees one; a CUDA device that is not there, or an unknown
    name, is a ValueError naming it (never a silent CPU run)."""
    import torch

    from covlm_mj.vlm_learning.train import resolve_device

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device("auto") == resolve_device("cpu") == torch.device("cpu")
    with pytest.raises(ValueError, match="'cuda:1' asked, but torch sees no CUDA GPU"):
        resolve_device("cuda:1")
    with pytest.raises(ValueError, match="unknown device 'tpu'"):
        resolve_device("tpu")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert resolve_device("auto") == torch.device("cuda")


@pytest.mark.slow
def test_a_run_records_the_device_it_trained_on(trained):
    from covlm_mj.vlm_learning.train import resolve_device

    _, out, _ = trained
    assert json.loads((out / "train_config.json").read_text())["device_used"] == str(resolve_device("auto"))


def test_finer_patches_keep_the_visual_tokens_with_a_stronger_pixel_shuffle(tmp_path):
    from covlm_mj.vlm.backends.hf import HFBackend

    write_synthetic(tmp_path / "d", n=8)
    tiny = dataclasses.replace(MICRO, patch=8, downsample=0.25, channels=12)  # 4 x 4 patches -> 1 token
    cfg = VLMTrainConfig(epochs=1, batch_size=4, tiny=tiny, checkpoint_every=1000, threads=1)
    assert train(cfg, tmp_path / "d", tmp_path / "m", progress=False)["steps"] == 2
    backend = HFBackend(str(tmp_path / "m"), max_new_tokens=8)
    assert backend.image_seq_length == 1 and backend.model.config.downsample_ratio == 0.25
    pixels = torch.from_numpy(backend.pixel_values(ds.load_samples(tmp_path / "d", "train")[0]))
    features = backend.model.model.get_image_features(pixel_values=pixels, vision_feature_layer=-1,
                                                      vision_feature_select_strategy="default")  # fmt: skip
    features = getattr(features, "pooler_output", features)
    assert features.shape == (len(pixels), 1, MICRO.hidden)


def test_vision_tower_sizes_keep_the_default_proportions():
    default = TinyConfig()
    assert TinyConfig(**vision_tower(64, 2)) == default
    assert vision_tower(128, 4) == dict(
        vision_hidden=128, vision_layers=4, vision_heads=4, vision_intermediate=256
    )
    assert vision_tower(48, 1)["vision_heads"] == 1
    with pytest.raises(ValueError, match="--vision-width 100 does not divide into 3 heads"):
        vision_tower(100, 2)
    with pytest.raises(ValueError, match="vision width 30 does not divide into 4 heads"):
        dataclasses.replace(MICRO, vision_hidden=30, vision_heads=4)


def test_a_wider_deeper_vision_tower_trains_and_loads_with_its_sizes(tmp_path):
    from covlm_mj.vlm.backends.hf import HFBackend

    write_synthetic(tmp_path / "d", n=8)
    tiny = dataclasses.replace(MICRO, channels=12, **vision_tower(64, 3))
    cfg = VLMTrainConfig(epochs=1, batch_size=4, tiny=tiny, checkpoint_every=1000, threads=1)
    assert train(cfg, tmp_path / "d", tmp_path / "m", progress=False)["steps"] == 2
    vision = HFBackend(str(tmp_path / "m"), max_new_tokens=8).model.config.vision_config
    sizes = (
        vision.hidden_size,
        vision.num_hidden_layers,
        vision.num_attention_heads,
        vision.intermediate_size,
    )
    assert sizes == (64, 3, 2, 128)


@pytest.mark.parametrize(("patch", "downsample"), [(16, 0.25), (12, 0.5), (32, 0.25)])
def test_tile_patch_and_pixel_shuffle_must_give_whole_tokens(patch, downsample):
    with pytest.raises(ValueError, match=f"tile 32 px / patch {patch} px x downsample {downsample}"):
        dataclasses.replace(MICRO, patch=patch, downsample=downsample)


@pytest.mark.slow
def test_calibration_reaches_segs_recall_on_its_split_and_the_model_applies_it(trained, tmp_path):
    import shutil

    from covlm_mj.vlm_learning.calibrate import CalibrationConfig, calibrate, write_offset
    from covlm_mj.vlm_learning.evaluate import EvalConfig, evaluate

    root, out, _ = trained
    model = tmp_path / "model"
    shutil.copytree(out, model)
    report = calibrate(str(model), root, CalibrationConfig(split="test", batch_size=8))
    assert report["label_moments"] == sum(r["label"]["meta_action"] == "SLOW" for r in _moments(root, "test"))
    assert math.isfinite(report["offset"]) and report["offset"] >= 0.0
    assert report["with"]["right"] >= report["seg"]["right"] >= 1
    write_offset(model, report)
    again = evaluate(str(model), root, EvalConfig(split="test", batch_size=8, n_resamples=100))
    right = again["confusion"].get("SLOW->SLOW", 0)
    assert right == report["with"]["right"]  # the backend applies the stored offset
    assert again["metrics"]["meta_action"][0] == pytest.approx(report["with"]["meta_action"])


def _moments(root, split):
    return [json.loads(line) for f in (root / "episodes").glob(f"*-{split}/moments.jsonl")
            for line in f.read_text().splitlines()]  # fmt: skip
