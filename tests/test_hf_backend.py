"""HFBackend end to end on a tiny random-weight InternVL built here, offline, in a tmp folder."""

from __future__ import annotations

import importlib
import re

import numpy as np
import pytest

torch = pytest.importorskip("torch")
transformers = pytest.importorskip("transformers")
tokenizers = pytest.importorskip("tokenizers")

SPECIAL = ["<unk>", "<|endoftext|>", "<|im_start|>", "<|im_end|>", "<img>", "</img>", "<IMG_CONTEXT>"]
#: Syllables without the letters e, f, g, i, l, r, s, t: the random model's words can never spell a
#: meta-action (slow, fast, left, right, idle) or any driving verb, so its plan must come out unparsed.
SYLLABLES = "ka mu bo zu na ha ya da pa wu ku ju ma nu du ba hu za yu pu an am ax uz ub".split()
TEMPLATE = (
    "{% for message in messages %}{{'<|im_start|>' + message['role'] + '\n'}}"
    "{% if message['content'] is string %}{{ message['content'] }}{% else %}"
    "{% for content in message['content'] %}{% if content['type'] == 'image' %}{{ '<IMG_CONTEXT>\n' }}"
    "{% elif content['type'] == 'text' %}{{ content['text'] }}{% endif %}{% endfor %}{% endif %}"
    "{{'<|im_end|>\n'}}{% endfor %}{% if add_generation_prompt %}{{'<|im_start|>assistant\n' }}{% endif %}"
)  # InternVL-hf's chat template


@pytest.fixture
def hf():
    """The hf backend module."""
    return importlib.import_module("covlm_mj.vlm.backends.hf")


def build_tiny_internvl(folder, image_size: int = 28, seed: int = 0) -> int:
    """Save a random-weight InternVL (BPE tokenizer, InternViT + Qwen2 towers) to `folder`; its size."""
    from tokenizers import Tokenizer, models, pre_tokenizers, trainers
    from transformers import InternVLConfig, InternVLForConditionalGeneration, PreTrainedTokenizerFast

    rng = np.random.default_rng(seed)
    sentences = [" ".join(rng.choice(SYLLABLES, 8)) for _ in range(200)]
    bpe = Tokenizer(models.BPE(unk_token="<unk>"))
    bpe.pre_tokenizer = pre_tokenizers.Whitespace()
    bpe.train_from_iterator(
        sentences, trainers.BpeTrainer(vocab_size=96, special_tokens=SPECIAL, show_progress=False)
    )
    tokenizer = PreTrainedTokenizerFast(
        tokenizer_object=bpe, unk_token="<unk>", pad_token="<|endoftext|>", eos_token="<|im_end|>",
        extra_special_tokens={
            "start_image_token": "<img>", "end_image_token": "</img>", "context_image_token": "<IMG_CONTEXT>"
        },
        chat_template=TEMPLATE,
    )  # fmt: skip
    image_token = tokenizer.convert_tokens_to_ids("<IMG_CONTEXT>")
    config = InternVLConfig(
        vision_config=dict(hidden_size=32, num_hidden_layers=2, num_attention_heads=2, intermediate_size=64,
                           image_size=image_size, patch_size=14),
        text_config=dict(model_type="qwen2", vocab_size=len(tokenizer), hidden_size=64, intermediate_size=128,
                         num_hidden_layers=2, num_attention_heads=4, num_key_value_heads=2,
                         max_position_embeddings=1024, tie_word_embeddings=False, initializer_range=0.3),
        image_token_id=image_token, image_seq_length=(image_size // 14) ** 2 // 4, tie_word_embeddings=False,
    )  # fmt: skip
    torch.manual_seed(seed)
    model = InternVLForConditionalGeneration(config)
    model.generation_config.eos_token_id = tokenizer.eos_token_id
    model.generation_config.pad_token_id = tokenizer.pad_token_id
    model.save_pretrained(folder)
    tokenizer.save_pretrained(folder)
    return sum(p.numel() for p in model.parameters())


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tiny-internvl")
    n_params = build_tiny_internvl(folder)
    assert 50_000 < n_params < 300_000
    return folder


def make_queries(n: int):
    from covlm_mj.vlm.backends.base import Query
    from covlm_mj.vlm.prompts import DrivingContext

    rng = np.random.default_rng(3)
    return [
        Query(
            rng.integers(0, 12, (6, 32, 64), dtype=np.uint8), DrivingContext(20.0 + k, "LEFT", 15.0), stream=k
        )
        for k in range(n)
    ]


def test_tiny_internvl_end_to_end(hf, tiny_model, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    backend = hf.HFBackend(str(tiny_model), max_new_tokens=8)
    assert backend.internvl and backend.tile == 28 and backend.image_seq_length == 1
    dialogues = backend.query(make_queries(2))
    assert len(dialogues) == 2
    for d in dialogues:
        assert not d.fallback, d.error
        assert [m.role for m in d.messages] == ["user", "assistant"] * 3
        assert [m.image for m in d.messages] == [True] + [False] * 5
        assert d.backend == "hf" and len(d.turn_seconds) == 3
        assert not d.parsed and d.choice["free"] is None  # gibberish: the free text reads as nothing
        assert (
            d.meta_action.name
            == d.choice["constrained"]
            == max(d.choice["scores"], key=d.choice["scores"].get)
        )
        assert not re.search(r"(?i)slow|fast|left|right|idle", " ".join(d.answers()))
    assert any(a for d in dialogues for a in d.answers())  # the model did say something
    assert backend.stats.queries == 2 and backend.stats.fallbacks == 0 and backend.stats.unparsed == 2
    assert backend.stats.constrained == 2
    free = hf.HFBackend(str(tiny_model), max_new_tokens=8, constrained=False).query(make_queries(2))
    assert all(d.meta_action.name == "IDLE" and d.choice is None for d in free)  # unparsed free text: IDLE


def test_prompt_expands_image_tokens_like_internvl_processor(hf, tiny_model):
    from covlm_mj.vlm.dialogue import Message

    backend = hf.HFBackend(str(tiny_model), max_new_tokens=2)
    q = make_queries(1)[0]
    pv = backend.pixel_values(q)
    assert pv.shape == (13, 3, 28, 28)  # 12 tiles + thumbnail at the model's tile size
    history = [Message("system", "ka"), Message("user", "mu", image=True), Message("assistant", "bo"),
               Message("user", "zu")]  # fmt: skip
    text = backend.prompt(history, len(pv))
    assert text.count("<img>") == 1 and text.count("</img>") == 1
    assert "<img>" + "<IMG_CONTEXT>" * 13 + "</img>\nmu" in text
    assert text.index("<img>") > text.index("<|im_start|>user")  # in the first user message
    assert text.endswith("<|im_start|>assistant\n")
    ids = backend.tokenizer(text, add_special_tokens=False)["input_ids"]
    assert ids.count(backend.model.config.image_token_id) == 13 * backend.image_seq_length


def test_pixel_tensor_stacks_the_values_channels_last_and_the_tower_reads_them_alike(hf, tiny_model):
    from covlm_mj.vlm.backends.checkpoint import pixel_tensor

    backend = hf.HFBackend(str(tiny_model), max_new_tokens=2)
    pvs = [backend.pixel_values(q) for q in make_queries(2)]
    stacked = pixel_tensor(pvs)
    assert stacked.is_contiguous(memory_format=torch.channels_last) and stacked.shape == (26, 3, 28, 28)
    np.testing.assert_array_equal(stacked.numpy(), np.concatenate(pvs))

    def features(pixels):
        with torch.inference_mode():
            return backend.model.get_image_features(pixel_values=pixels, return_dict=True).pooler_output

    torch.testing.assert_close(features(stacked), features(torch.from_numpy(np.concatenate(pvs))))


def test_batched_answers_match_one_by_one_and_feature_reuse(hf, tiny_model):
    queries = make_queries(3)
    batched = hf.HFBackend(str(tiny_model), max_new_tokens=6, batch_size=3)
    single = hf.HFBackend(str(tiny_model), max_new_tokens=6, batch_size=1, reuse_image_features=False)
    assert batched.reuse_features and not single.reuse_features
    a = [d.answers() for d in batched.query(queries)]
    b = [d.answers() for d in single.query(queries)]
    assert a == b  # left padding and cached vision features change nothing under greedy decoding


def test_turns_continued_from_the_cache_answer_exactly_as_read_afresh(hf, tiny_model):
    queries = make_queries(5)  # batch 3: a chunk of 3 and one of 2, rows of different lengths
    cached = hf.HFBackend(str(tiny_model), max_new_tokens=7, batch_size=3)
    fresh = hf.HFBackend(str(tiny_model), max_new_tokens=7, batch_size=3, reuse_cache=False)
    a, b = cached.query(queries), fresh.query(queries)
    assert [d.answers() for d in a] == [d.answers() for d in b]
    for x, y in zip(a, b, strict=True):  # the choice scored on the planning turn's cache: the same scores
        assert x.choice["scores"] == pytest.approx(y.choice["scores"], abs=2e-4)  # float order differs
        best, second = sorted(y.choice["scores"].values())[::-1][:2]
        assert best - second < 1e-3 or x.choice["constrained"] == y.choice["constrained"]
    assert cached.cache_turns == 4 and fresh.cache_turns == 0  # turns 2 and 3 of both chunks
    assert cached.cache_choices == 2 and fresh.cache_choices == 0  # both chunks' choices
    assert cached._turns == {}  # nothing is kept between batches of queries


def test_answer_mask_ends_after_the_first_end_token():
    from covlm_mj.vlm.backends.turn_cache import answer_mask, end_token_ids

    new = torch.tensor([[5, 9, 2, 2], [5, 6, 7, 8], [2, 2, 2, 2]])
    assert answer_mask(new, [2]).tolist() == [[1, 1, 1, 0], [1, 1, 1, 1], [1, 0, 0, 0]]
    assert end_token_ids([3, 2], 2) == [2, 3] and end_token_ids(None, None) == []


def test_model_errors_become_fallbacks(hf, tiny_model):
    backend = hf.HFBackend(str(tiny_model), max_new_tokens=2)
    bad = make_queries(2)
    bad[0].views = np.zeros((5, 8, 8), np.uint8)  # not six views
    dialogues = backend.query(bad)
    assert all(d.fallback for d in dialogues) and backend.stats.fallbacks == 2


def strip_tokenizer_template(folder) -> None:
    """Leave the checkpoint with no chat template in its tokenizer files."""
    import json

    (folder / "chat_template.jinja").unlink(missing_ok=True)
    config = json.loads((folder / "tokenizer_config.json").read_text())
    config.pop("chat_template", None)
    (folder / "tokenizer_config.json").write_text(json.dumps(config))


def test_chat_template_from_the_processor_files(hf, tiny_model, tmp_path):
    import json
    import shutil

    folder = tmp_path / "processor-template"
    shutil.copytree(tiny_model, folder)
    strip_tokenizer_template(folder)
    (folder / "chat_template.json").write_text(json.dumps({"chat_template": TEMPLATE}))
    backend = hf.HFBackend(str(folder), max_new_tokens=4)
    assert backend.tokenizer.chat_template == TEMPLATE
    dialogues = backend.query(make_queries(2))
    assert not any(d.fallback for d in dialogues) and backend.stats.fallbacks == 0


def test_no_chat_template_anywhere_is_an_error_at_load(hf, tiny_model, tmp_path):
    import shutil

    folder = tmp_path / "no-template"
    shutil.copytree(tiny_model, folder)
    strip_tokenizer_template(folder)
    with pytest.raises(ValueError, match="no chat template"):
        hf.HFBackend(str(folder), max_new_tokens=4)


def test_options(hf):
    assert hf.resolve_dtype("auto", "cpu") == torch.float32
    assert hf.resolve_dtype("bfloat16", "cpu") == torch.bfloat16
    with pytest.raises(ValueError):
        hf.resolve_dtype("int3", "cpu")
    with pytest.raises(OSError):  # nothing to download offline, and no such folder
        hf.HFBackend("no-such-org/no-such-model", local_files_only=True)


def test_a_missing_model_folder_is_named_in_one_line(tmp_path):
    from covlm_mj.vlm.backends.checkpoint import check_model_path

    for path in ("results/vlm/nope", "./nope", str(tmp_path / "nope")):
        with pytest.raises(ValueError, match=f"hf model '{path}' does not exist"):
            check_model_path(path)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="is a file, not a model folder"):
        check_model_path(str(tmp_path / "file"))
    check_model_path("OpenGVLab/InternVL3-1B-hf")  # a Hub id: the Hub decides
    check_model_path(str(tmp_path))  # an existing folder
