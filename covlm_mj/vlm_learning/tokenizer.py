"""A tokenizer trained on the dialogue corpus, with InternVL-hf's special tokens and chat template.

Byte-level BPE (every byte is in the alphabet, so any text encodes and decodes exactly) whose
pre-tokenizer splits only at digits and newlines: merges may cross spaces, so the prompts' and answers'
recurring phrases become a few tokens each ("Meta-action: SLOW" can be one token) while numbers stay
digit by digit. Short sequences make training and batched inference cheap on a CPU.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

IMAGE_TOKENS = {
    "start_image_token": "<img>",
    "end_image_token": "</img>",
    "context_image_token": "<IMG_CONTEXT>",
}
SPECIAL_TOKENS = ["<|endoftext|>", "<|im_start|>", "<|im_end|>", *IMAGE_TOKENS.values()]
#: InternVL-hf's chat template (ChatML; one <IMG_CONTEXT> per image part, expanded by the backend).
CHAT_TEMPLATE = (
    "{% for message in messages %}{{'<|im_start|>' + message['role'] + '\n'}}"
    "{% if message['content'] is string %}{{ message['content'] }}{% else %}"
    "{% for content in message['content'] %}{% if content['type'] == 'image' %}{{ '<IMG_CONTEXT>\n' }}"
    "{% elif content['type'] == 'text' %}{{ content['text'] }}{% endif %}{% endfor %}{% endif %}"
    "{{'<|im_end|>\n'}}{% endfor %}{% if add_generation_prompt %}{{'<|im_start|>assistant\n' }}{% endif %}"
)


def corpus(records: Iterable[dict[str, Any]], system: str) -> list[str]:
    """The texts a tokenizer learns from: every message of every record, and the system prompt once per
    record (as often as the model sees it, so that it merges like the other prompts)."""
    texts = []
    for r in records:
        texts += [system, *(m["content"] for m in r["messages"])]
    return texts


def train_tokenizer(texts: Iterable[str], vocab_size: int = 1024, min_frequency: int = 2) -> Any:
    """A `PreTrainedTokenizerFast` (BPE as in the module docstring) trained on `texts`."""
    from tokenizers import Regex, Tokenizer, decoders, models, pre_tokenizers, trainers
    from transformers import PreTrainedTokenizerFast

    bpe = Tokenizer(models.BPE())
    bpe.pre_tokenizer = pre_tokenizers.Sequence([
        pre_tokenizers.Split(Regex(r"\d|\n"), behavior="isolated"),
        pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False),
    ])  # fmt: skip
    bpe.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(
        vocab_size=vocab_size, min_frequency=min_frequency, special_tokens=SPECIAL_TOKENS,
        initial_alphabet=pre_tokenizers.ByteLevel.alphabet(), show_progress=False,
    )  # fmt: skip
    bpe.train_from_iterator(list(texts), trainer)
    return PreTrainedTokenizerFast(
        tokenizer_object=bpe, pad_token="<|endoftext|>", eos_token="<|im_end|>",
        extra_special_tokens=dict(IMAGE_TOKENS), chat_template=CHAT_TEMPLATE,
    )  # fmt: skip
