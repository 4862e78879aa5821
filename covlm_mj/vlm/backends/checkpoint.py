"""Hugging Face checkpoint conventions shared by the in-process backends and VLM training: dtypes, offline
loading, our history as chat messages, InternVL's image-token expansion, and where a processor keeps its
chat template."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from covlm_mj.vlm.dialogue import Message

DTYPES = {"float32": torch.float32, "float16": torch.float16, "bfloat16": torch.bfloat16}


def resolve_dtype(dtype: str | torch.dtype, device: str) -> torch.dtype:
    """'auto' -> float32 on CPU, bfloat16 on a GPU that supports it (else float16); names or torch dtypes."""
    if isinstance(dtype, torch.dtype):
        return dtype
    if dtype == "auto":
        if not device.startswith("cuda"):
            return torch.float32
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
    try:
        return DTYPES[dtype]
    except KeyError:
        raise ValueError(f"unknown dtype {dtype!r}; use auto or one of {sorted(DTYPES)}") from None


def offline_default(model: str) -> bool:
    """Load from local files only for a folder, or when the Hub is switched off (`HF_HUB_OFFLINE`)."""
    flag = os.environ.get("HF_HUB_OFFLINE", os.environ.get("TRANSFORMERS_OFFLINE", "")).lower()
    return Path(model).is_dir() or flag in ("1", "true", "yes", "on")


def check_model_path(model: str) -> None:
    """A one-line ValueError for a model given as a local path that does not exist (`results/vlm/model`
    from outside the checkout, `./m`, `/abs/m`), instead of the Hub's "Repo id must be ..." for it; a Hub
    id (`org/name`, one slash) passes."""
    path = Path(model).expanduser()
    looks_local = model.startswith((".", "/", "~")) or model.count("/") >= 2 or "\\" in model
    if looks_local and not path.is_dir():
        where = "is a file, not a model folder" if path.exists() else "does not exist"
        raise ValueError(
            f"hf model {model!r} {where} (a model folder from `covlm vlm train`, or a Hub id 'org/name')"
        )


def chat_messages(history: Sequence[Message]) -> list[dict[str, Any]]:
    """Our history as HF chat messages (list content; the image part goes first in its user message)."""
    out = []
    for m in history:
        parts: list[dict[str, Any]] = [{"type": "image"}] if m.image else []
        parts.append({"type": "text", "text": m.content})
        out.append({"role": m.role, "content": parts})
    return out


def expand_image_token(text: str, token: str, start: str, end: str, n_tokens: int) -> str:
    """InternVLProcessor's expansion of the chat's one image token: `start` + `token` x n + `end`."""
    if text.count(token) != 1:
        raise ValueError(f"expected one {token} in the rendered chat, found {text.count(token)}")
    return text.replace(token, start + token * n_tokens + end, 1)


def image_tokens_per_tile(config: Any) -> int:
    """Visual tokens per tile of an InternVL config: (image size / patch size)^2 * downsample_ratio^2."""
    tile, patch = tile_size(config.vision_config)
    return round((tile // patch) ** 2 * config.downsample_ratio**2)


def tile_size(vision_config: Any) -> tuple[int, int]:
    """(image size, patch size) of a vision config whose sizes may be ints or (h, w) pairs."""
    size, patch = vision_config.image_size, vision_config.patch_size
    size = size[0] if isinstance(size, (list, tuple)) else size
    patch = patch[0] if isinstance(patch, (list, tuple)) else patch
    return int(size), int(patch)


#: Where a processor keeps its chat template when the tokenizer has none (older and newer layouts).
PROCESSOR_TEMPLATE_FILES = ("chat_template.jinja", "chat_template.json", "processor_config.json")


def _model_file(model: str, name: str, common: dict[str, Any]) -> Path | None:
    """A file of a local model folder, or of a Hub checkpoint (cached or fetched), or None if it has none."""
    folder = Path(model).expanduser()
    if folder.is_dir():
        return folder / name if (folder / name).is_file() else None
    try:
        from huggingface_hub import hf_hub_download

        return Path(
            hf_hub_download(
                model, name, revision=common.get("revision"), local_files_only=common["local_files_only"]
            )
        )
    except Exception:  # noqa: BLE001 - missing file, offline cache miss: try the next place
        return None


def processor_chat_template(model: str, common: dict[str, Any]) -> str | None:
    """The chat template saved with the model's processor (`chat_template.jinja`, or the `chat_template`
    key of `chat_template.json` / `processor_config.json`), or None when there is none."""
    for name in PROCESSOR_TEMPLATE_FILES:
        path = _model_file(model, name, common)
        if path is None:
            continue
        text = path.read_text(encoding="utf-8")
        if name.endswith(".jinja"):
            return text
        try:
            template = json.loads(text).get("chat_template")
        except (ValueError, AttributeError):
            continue
        if isinstance(template, str) and template:
            return template
    return None


def pixel_tensor(pixel_values: Sequence[np.ndarray]) -> torch.Tensor:
    """Decisions' (tiles, C, t, t) inputs stacked into one (N, C, t, t) tensor of their values and dtype, laid
    out channels-last in memory: the vision tower runs ~2.5x faster on it on a CPU, as its patch
    convolution reads that layout best (`benchmarks/patch_layout.py`)."""
    parts = [np.asarray(p).transpose(0, 2, 3, 1) for p in pixel_values]
    nhwc = np.empty((sum(len(p) for p in parts), *parts[0].shape[1:]), parts[0].dtype)  # C order, always
    return torch.from_numpy(np.concatenate(parts, out=nhwc)).permute(0, 3, 1, 2)
