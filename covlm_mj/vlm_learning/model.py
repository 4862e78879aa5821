"""The learned VLM's model: a scaled-down InternVL built from scratch, or a real checkpoint to fine-tune,
and the teacher-forcing encoding of one recorded dialogue.

The tiny model is transformers' own `InternVLForConditionalGeneration` (InternViT vision tower, pixel
shuffle, MLP projector, Qwen2 decoder) at small sizes and a small tile (64 px, 16 px patches: 4 visual
tokens per tile, 13 tiles per panorama), so the `hf` backend loads it like any InternVL-hf checkpoint.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from covlm_mj.vlm.backends.checkpoint import (
    chat_messages,
    expand_image_token,
    image_tokens_per_tile,
    pixel_tensor,
)
from covlm_mj.vlm.dialogue import Message
from covlm_mj.vlm.panorama import N_CLASSES
from covlm_mj.vlm_learning.tokenizer import IMAGE_TOKENS

#: The tiny model's image inputs, by name: its vision tower's input channels (`panorama.class_frames`).
IMAGE_INPUTS = {"rgb": 3, "classes": N_CLASSES, "motion": 2 * N_CLASSES}


@dataclass(frozen=True)
class TinyConfig:
    """Sizes of the from-scratch InternVL (vision tower, decoder)."""

    tile: int = 64
    patch: int = 16
    downsample: float = 0.5  # InternVL's pixel shuffle: (tile / patch * downsample)^2 tokens per tile
    channels: int = 3  # 3: palette RGB (ImageNet-normalised); 12: one class-fraction channel per class id;
    # 24: the class fractions of this moment and of the stream's previous one
    vision_hidden: int = 64
    vision_layers: int = 2
    vision_heads: int = 2
    vision_intermediate: int = 128
    hidden: int = 128
    layers: int = 4
    heads: int = 4
    kv_heads: int = 2
    intermediate: int = 384
    max_positions: int = 2048

    def __post_init__(self) -> None:
        side = self.tile / self.patch * self.downsample  # visual tokens along a tile's side
        if self.tile % self.patch or side < 1 or side != int(side):
            sizes = f"tile {self.tile} px / patch {self.patch} px x downsample {self.downsample}"
            raise ValueError(f"{sizes} = {side:g} tokens a side: it must be a whole number >= 1")
        if self.vision_hidden % self.vision_heads:
            heads = f"{self.vision_heads} heads"
            raise ValueError(f"vision width {self.vision_hidden} does not divide into {heads}")


def vision_tower(width: int, layers: int) -> dict[str, int]:
    """TinyConfig's vision sizes for a tower `width` wide and `layers` deep: heads of 32 channels (one
    below 64) and an MLP twice the width, the default tower's proportions (64 wide: 2 heads, 128)."""
    heads = max(1, width // 32)
    if width % heads:
        raise ValueError(f"--vision-width {width} does not divide into {heads} heads: use a multiple of 32")
    return dict(vision_hidden=width, vision_layers=layers, vision_heads=heads, vision_intermediate=2 * width)


def build_tiny(tokenizer: Any, cfg: TinyConfig = TinyConfig(), seed: int = 0) -> Any:
    """A random-weight InternVL sized by `cfg`, with the tokenizer's vocabulary and special tokens."""
    from transformers import InternVLConfig, InternVLForConditionalGeneration

    image_token = tokenizer.convert_tokens_to_ids(IMAGE_TOKENS["context_image_token"])
    config = InternVLConfig(
        vision_config=dict(hidden_size=cfg.vision_hidden, num_hidden_layers=cfg.vision_layers,
                           num_attention_heads=cfg.vision_heads, intermediate_size=cfg.vision_intermediate,
                           image_size=cfg.tile, patch_size=cfg.patch, num_channels=cfg.channels),
        text_config=dict(model_type="qwen2", vocab_size=len(tokenizer), hidden_size=cfg.hidden,
                         intermediate_size=cfg.intermediate, num_hidden_layers=cfg.layers,
                         num_attention_heads=cfg.heads, num_key_value_heads=cfg.kv_heads,
                         max_position_embeddings=cfg.max_positions, tie_word_embeddings=True,
                         bos_token_id=None, eos_token_id=tokenizer.eos_token_id,
                         pad_token_id=tokenizer.pad_token_id),
        image_token_id=image_token, downsample_ratio=cfg.downsample, tie_word_embeddings=True,
    )  # fmt: skip
    config.image_seq_length = image_tokens_per_tile(config)  # the count the hf backend derives
    torch.manual_seed(seed)
    model = InternVLForConditionalGeneration(config)
    set_generation_tokens(model, tokenizer)
    return model


def set_generation_tokens(model: Any, tokenizer: Any) -> None:
    """Greedy decoding stops at the end-of-turn token and pads with the tokenizer's pad token."""
    model.generation_config.eos_token_id = tokenizer.eos_token_id
    model.generation_config.pad_token_id = tokenizer.pad_token_id
    model.generation_config.bos_token_id = None


def load_base(path: str, local_files_only: bool | None = None) -> tuple[Any, Any]:
    """(model, tokenizer) of an InternVL-hf checkpoint (Hub id or folder) to fine-tune, in float32."""
    from transformers import AutoModelForImageTextToText, AutoTokenizer

    from covlm_mj.vlm.backends.checkpoint import offline_default

    offline = offline_default(path) if local_files_only is None else local_files_only
    model = AutoModelForImageTextToText.from_pretrained(path, dtype=torch.float32, local_files_only=offline)
    if getattr(model.config, "model_type", "") != "internvl":
        raise ValueError(f"{path}: model type {model.config.model_type!r}; training supports InternVL only")
    tokenizer = AutoTokenizer.from_pretrained(path, local_files_only=offline)
    if not tokenizer.chat_template:  # InternVL-hf keeps it with the processor
        from covlm_mj.vlm.backends.checkpoint import processor_chat_template

        tokenizer.chat_template = processor_chat_template(path, {"local_files_only": offline})
        if not tokenizer.chat_template:
            raise ValueError(f"{path}: no chat template in the tokenizer's or the processor's files")
    if tokenizer.pad_token_id is None:
        tokenizer.pad_token = tokenizer.eos_token
    return model, tokenizer


def add_lora(model: Any, rank: int = 8, alpha: int = 16, dropout: float = 0.0) -> Any:
    """Wrap the decoder's attention and MLP projections with LoRA adapters (peft); the rest is frozen."""
    try:
        from peft import LoraConfig, get_peft_model
    except ImportError as err:
        raise ValueError("--lora needs peft: pip install 'covlm-mj[lora]'") from err
    targets = r".*language_model.*\.(q_proj|k_proj|v_proj|o_proj|gate_proj|up_proj|down_proj)"
    config = LoraConfig(r=rank, lora_alpha=alpha, lora_dropout=dropout, target_modules=targets)
    return get_peft_model(model, config)


def image_seq_length(model: Any) -> int:
    """Visual tokens per tile of an InternVL model (as the hf backend computes it)."""
    return image_tokens_per_tile(model.config)


def encode_dialogue(
    tokenizer: Any, system: str, messages: list[dict[str, str]], n_image_tokens: int
) -> tuple[list[int], list[int], list[int]]:
    """(input ids, labels, turns) of one whole dialogue as the hf backend's prompts render it: labels are
    the ids of the three assistant answers and their end-of-turn token, -100 elsewhere; turns the answer
    (0, 1, 2) each labelled token belongs to, -1 elsewhere."""
    history = [Message("system", system)] + [
        Message(m["role"], m["content"], image=k == 0) for k, m in enumerate(messages)
    ]
    full = tokenizer.apply_chat_template(chat_messages(history), tokenize=False)
    eos = tokenizer.eos_token
    spans = []
    for k in range(1, len(history), 2):  # each user message; its answer follows
        prefix = tokenizer.apply_chat_template(
            chat_messages(history[: k + 1]), tokenize=False, add_generation_prompt=True
        )
        if not full.startswith(prefix):
            raise ValueError("the chat template does not render a conversation as the prefix of a longer one")
        answer = history[k + 1].content + eos
        if full[len(prefix) : len(prefix) + len(answer)] != answer:
            raise ValueError("the chat template changes assistant answers; cannot locate them")
        spans.append((len(prefix), len(prefix) + len(answer)))
    image, start, end = (
        getattr(tokenizer, k, None) or IMAGE_TOKENS[k]
        for k in ("context_image_token", "start_image_token", "end_image_token")
    )
    where = full.index(image)
    text = expand_image_token(full, image, start, end, n_image_tokens)
    shift = len(text) - len(full)
    spans = [(a + shift, b + shift) if a > where else (a, b) for a, b in spans]
    enc = tokenizer(text, add_special_tokens=False, return_offsets_mapping=True)
    ids, labels, turns = enc["input_ids"], [], []
    for i, (start, end) in zip(ids, enc["offset_mapping"], strict=True):
        turn = next((k for k, (a, b) in enumerate(spans) if a <= start and end <= b and end > start), -1)
        labels.append(i if turn >= 0 else -100)
        turns.append(turn)
    return ids, labels, turns


def token_weights(tokenizer: Any, ids: list[int], turns: list[int], plan_weight: float,
                  digit_weight: float) -> list[float]:  # fmt: skip
    """Loss weight of each token: 0 outside the answers, `plan_weight` in the Planning answer (the
    decision is a few tokens among many), `digit_weight` on digits (noisy measurements), else 1."""
    out = []
    for i, turn in zip(ids, turns, strict=True):
        w = 0.0 if turn < 0 else plan_weight if turn == 2 else 1.0
        if w and tokenizer.convert_ids_to_tokens(i).isdigit():
            w *= digit_weight
        out.append(w)
    return out


def collate(
    batch: list[tuple[list[int], list[int], list[float]]], pad_id: int, pixel_values: list[np.ndarray]
) -> dict[str, torch.Tensor]:
    """Right-padded input ids, attention mask, labels and loss weights, and the batch's tiles."""
    n = max(len(ids) for ids, _, _ in batch)
    input_ids = torch.full((len(batch), n), pad_id, dtype=torch.long)
    labels = torch.full((len(batch), n), -100, dtype=torch.long)
    weights = torch.zeros((len(batch), n), dtype=torch.float32)
    mask = torch.zeros((len(batch), n), dtype=torch.long)
    for row, (ids, lab, w) in enumerate(batch):
        input_ids[row, : len(ids)] = torch.tensor(ids)
        labels[row, : len(lab)] = torch.tensor(lab)
        weights[row, : len(w)] = torch.tensor(w)
        mask[row, : len(ids)] = 1
    pv = pixel_tensor(pixel_values)
    return {"input_ids": input_ids, "attention_mask": mask, "labels": labels, "pixel_values": pv,
            "weights": weights}  # fmt: skip


def weighted_loss(model: Any, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """(weighted loss to optimise, plain mean token loss to report) of a collated batch."""
    inputs = {k: v for k, v in batch.items() if k not in ("labels", "weights")}
    logits = model(**inputs).logits[:, :-1].float()
    labels, weights = batch["labels"][:, 1:], batch["weights"][:, 1:]
    ce = torch.nn.functional.cross_entropy(
        logits.reshape(-1, logits.shape[-1]), labels.reshape(-1), ignore_index=-100, reduction="none"
    ).reshape(labels.shape)
    known = (labels != -100).float()
    plain = (ce * known).sum() / known.sum().clamp(min=1)
    return (ce * weights).sum() / weights.sum().clamp(min=1e-6), plain
