"""A real Hugging Face VLM answering the three CO-CoT turns, in-process, through native transformers.

`HFBackend` loads any image-text-to-text checkpoint (`AutoModelForImageTextToText` + `AutoTokenizer`), e.g.
`OpenGVLab/InternVL3-1B-hf` or `OpenGVLab/InternVL3_5-1B-HF`, from a Hub id or a local folder
(`local_files_only` is on by default for folders and under `HF_HUB_OFFLINE=1`); without a model, the tiny
one shipped in the package (`covlm_mj.vlm.shipped`). Per decision it builds the
paper's panorama from `Query.views` at the model's tile size, and for every turn renders the whole history
with the tokenizer's chat template (image part in the first user message only), left-pads the batch of
conversations and decodes greedily.

Which part is generic and which InternVL-specific:
- generic (any model with a chat template): loading, history -> chat template, left-padded batching,
  greedy `generate`, decoding only the new tokens. Non-InternVL models get their image inputs from their
  own `AutoProcessor(text=..., images=...)` (it must work without torchvision here); untested offline.
- InternVL-specific (`config.model_type == "internvl"`): we skip `InternVLProcessor` (its image processor
  needs torchvision, which does not import beside the CPU torch wheel) and feed `pixel_values` from our
  own numpy port of InternVL's dynamic tiling (`covlm_mj.vlm.panorama`: 12 tiles + thumbnail). The chat
  template writes one `<IMG_CONTEXT>` per image; we expand it as InternVLProcessor does to
  `<img>` + `<IMG_CONTEXT>` * (image_seq_length * tiles) + `</img>`, with image_seq_length =
  (image_size / patch_size)^2 * downsample_ratio^2 (256 at 448 / 14 / 0.5) and the token's id equal to
  `config.image_token_id`. Where `generate` accepts `mm_encoder_outputs` (transformers 5) the vision
  tower runs once per decision and its features are reused for all three turns; otherwise `pixel_values`
  go with every turn.

Turns 2 and 3 continue from the previous turn's key/value cache (`reuse_cache=True`, the default;
`covlm_mj.vlm.backends.turn_cache`): only their new tokens are read, and the answers are the same.

Constrained choice (`constrained=True`, the default; `covlm_mj.vlm.backends.constrained`): the five labels
scored as the continuation of the plan's `Meta-action:` decide the meta-action; `Dialogue.choice` keeps
the free-text parse and `stats.disagreements` counts where the two differ.

The paper's own checkpoint, `OpenGVLab/Mini-InternVL2-1B-DA-DriveLM` (InternViT-300M + Qwen2-0.5B,
Hermes-2 template), is remote code: it needs `transformers<4.46`, `trust_remote_code=True` and a GPU
(it calls `.cuda()`); `covlm_mj.vlm.backends.internvl_chat.InternVLChatBackend` serves it through its own
`model.chat(...)` API, with `pixel_values` from our tiling (untested here: no GPU, no weights). In a
separate venv::

    pip install "transformers<4.46" sentencepiece einops timm
    backend = InternVLChatBackend("OpenGVLab/Mini-InternVL2-1B-DA-DriveLM")
"""

from __future__ import annotations

import inspect
import logging
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from covlm_mj.vlm.backends.base import Query, VLMBackend
from covlm_mj.vlm.backends.checkpoint import (
    PROCESSOR_TEMPLATE_FILES,
    chat_messages,
    check_model_path,
    expand_image_token,
    image_tokens_per_tile,
    offline_default,
    pixel_tensor,
    processor_chat_template,
    resolve_dtype,
    tile_size,
)
from covlm_mj.vlm.backends.constrained import choose_labels, label_scores, label_scores_continued
from covlm_mj.vlm.backends.label_offsets import load_label_offsets
from covlm_mj.vlm.backends.turn_cache import (
    TurnState,
    continued_inputs,
    end_token_ids,
    next_state,
    real_tokens,
)
from covlm_mj.vlm.dialogue import Dialogue, Message, converse
from covlm_mj.vlm.panorama import class_input, class_pixel_values, compose_panorama, panorama_pixel_values
from covlm_mj.vlm.prompts import Prompts
from covlm_mj.vlm.shipped import resolve_model

log = logging.getLogger(__name__)


class HFBackend(VLMBackend):
    """In-process transformers VLM: greedy three-turn CO-CoT over the panorama, batched across streams."""

    name = "hf"
    stream_memory = (*VLMBackend.stream_memory, "_last_views")

    def __init__(
        self,
        model: str | None = None,
        prompts: Prompts | None = None,
        *,
        device: str = "cpu",
        dtype: str | torch.dtype = "auto",
        max_new_tokens: int = 128,
        batch_size: int = 8,
        max_tiles: int = 12,
        labels: bool = True,
        local_files_only: bool | None = None,
        trust_remote_code: bool = False,
        revision: str | None = None,
        reuse_image_features: bool = True,
        constrained: bool = True,
        reuse_cache: bool = True,
    ):
        super().__init__(prompts)
        self.constrained = constrained
        from transformers import AutoModelForImageTextToText, AutoTokenizer

        self.model_id = resolve_model(model)  # None: the model shipped in the package
        check_model_path(self.model_id)
        self.label_offsets = load_label_offsets(self.model_id)  # zeros unless the folder calibrated them
        self.device = device
        self.dtype = resolve_dtype(dtype, device)
        self.max_new_tokens = max_new_tokens
        self.batch_size = max(1, batch_size)
        self.max_tiles = max_tiles
        self.labels = labels
        offline = offline_default(self.model_id) if local_files_only is None else local_files_only
        common = {"local_files_only": offline, "trust_remote_code": trust_remote_code, "revision": revision}
        self.model = AutoModelForImageTextToText.from_pretrained(self.model_id, dtype=self.dtype, **common)
        self.model.to(device).eval()
        self.tokenizer = AutoTokenizer.from_pretrained(self.model_id, **common)
        self._ensure_chat_template(common)
        self.tokenizer.padding_side = "left"
        if self.tokenizer.pad_token_id is None:
            self.tokenizer.pad_token = self.tokenizer.eos_token
        config = self.model.config
        self.internvl = getattr(config, "model_type", "") == "internvl"
        self.processor = None
        if self.internvl:
            self._setup_internvl(config)
        else:  # generic path: the model's own processor makes its image inputs
            from transformers import AutoProcessor

            self.processor = AutoProcessor.from_pretrained(self.model_id, **common)
            if not getattr(self.processor, "chat_template", None):
                self.processor.chat_template = self.tokenizer.chat_template
            self.processor.tokenizer.padding_side = "left"
            self.tile = 448
        forward = inspect.signature(self.model.forward).parameters
        self.reuse_features = reuse_image_features and self.internvl and "mm_encoder_outputs" in forward
        self.reuse_cache = reuse_cache and self.internvl
        self.cache_turns = 0  # turns continued from the previous turn's cache (a speed figure)
        self.cache_choices = 0  # constrained choices scored on top of the planning turn's cache
        self._turns: dict[int, TurnState] = {}
        self._last_views: dict[int, tuple[float, np.ndarray]] = {}  # stream -> its last (time, views)
        self.eos_ids = end_token_ids(self.model.generation_config.eos_token_id, self.tokenizer.eos_token_id)

    def _ensure_chat_template(self, common: dict[str, Any]) -> None:
        """Take the processor's chat template when the tokenizer has none; no template at all is an error
        now, not a fallback on every query later."""
        if self.tokenizer.chat_template:
            return
        template = processor_chat_template(self.model_id, common)
        if template is None:
            raise ValueError(
                f"hf model {self.model_id}: no chat template (neither the tokenizer's nor a processor's "
                f"{', '.join(PROCESSOR_TEMPLATE_FILES)}): add one to the checkpoint"
            )
        log.info("hf model %s: chat template taken from the processor's files", self.model_id)
        self.tokenizer.chat_template = template

    def _setup_internvl(self, config: Any) -> None:
        """Image-token convention of transformers' InternVL (as InternVLProcessor expands it)."""
        tok = self.tokenizer
        self.tile, _ = tile_size(config.vision_config)
        # a vision tower with one input channel per semantic class reads class fractions, not palette RGB;
        # with twice that, also the stream's previous query (so it sees how objects move)
        self.frames, self.n_classes = class_input(int(getattr(config.vision_config, "num_channels", 3)))
        self.image_seq_length = image_tokens_per_tile(config)
        if getattr(config, "image_seq_length", self.image_seq_length) != self.image_seq_length:
            log.warning("config.image_seq_length %s != %s from the vision config; using the latter",
                        config.image_seq_length, self.image_seq_length)  # fmt: skip
        self.image_token = getattr(tok, "context_image_token", None) or "<IMG_CONTEXT>"
        self.start_image = getattr(tok, "start_image_token", None) or "<img>"
        self.end_image = getattr(tok, "end_image_token", None) or "</img>"
        token_id = tok.convert_tokens_to_ids(self.image_token)
        expected = getattr(config, "image_token_id", getattr(config, "image_token_index", token_id))
        if token_id != expected:
            raise ValueError(f"tokenizer's {self.image_token} is id {token_id}, model expects {expected}")

    # -- inputs -----------------------------------------------------------------------------------------
    def pixel_values(self, query: Query) -> np.ndarray:
        """One decision's (tiles, 3, tile, tile) float32 input: the panorama at the tile size, tiled (or
        (tiles, C, tile, tile) class fractions for a vision tower with one channel per class, C = 15 or
        12, or twice that with the stream's previous query). Call it once per query, in time order: it
        remembers the views."""
        if self.frames:
            previous = self._previous(query) if self.frames == 2 else None
            return class_pixel_values(query.views, self.tile, self.max_tiles, self.n_classes, previous)
        return panorama_pixel_values(query.views, self.tile, self.max_tiles, self.labels)

    def _previous(self, query: Query) -> np.ndarray:
        """The views of the stream's previous query (its own at a stream's first, or after time went back:
        a new episode), and remember this one's."""
        last = self._last_views.get(query.stream)
        self._last_views[query.stream] = (query.time_s, query.views)
        return last[1] if last is not None and query.time_s > last[0] else query.views

    def prompt(self, history: Sequence[Message], tiles: int) -> str:
        text = self.tokenizer.apply_chat_template(
            chat_messages(history), tokenize=False, add_generation_prompt=True
        )
        n = self.image_seq_length * tiles
        return expand_image_token(text, self.image_token, self.start_image, self.end_image, n)

    def _internvl_inputs(
        self, histories: Sequence[Sequence[Message]], pixel_values: Sequence[np.ndarray]
    ) -> dict:
        texts = [self.prompt(h, len(pv)) for h, pv in zip(histories, pixel_values, strict=True)]
        enc = self.tokenizer(texts, return_tensors="pt", padding=True, add_special_tokens=False)
        return dict(enc)

    def _generic_inputs(
        self, histories: Sequence[Sequence[Message]], panoramas: Sequence[np.ndarray]
    ) -> dict:
        texts = [
            self.processor.apply_chat_template(chat_messages(h), tokenize=False, add_generation_prompt=True)
            for h in histories
        ]
        enc = self.processor(text=texts, images=[[p] for p in panoramas], padding=True, return_tensors="pt")
        return dict(enc)

    def image_features(self, pixel_values: Sequence[np.ndarray]) -> list[torch.Tensor]:
        """Projected vision features of each decision's tiles: (tiles, tokens per tile, hidden) each."""
        pv = pixel_tensor(pixel_values).to(self.device, self.dtype)
        with torch.inference_mode():
            feats = self.model.get_image_features(pixel_values=pv, return_dict=True).pooler_output
        return list(torch.split(feats, [len(p) for p in pixel_values]))

    # -- generation -------------------------------------------------------------------------------------
    def _generate(self, inputs: dict, **extra: Any) -> tuple[list[str], Any]:
        """Greedy answers to left-padded prompts, and generate's output (sequences and cache)."""
        inputs = {k: v.to(self.device) if isinstance(v, torch.Tensor) else v for k, v in inputs.items()}
        if "pixel_values" in inputs:
            inputs["pixel_values"] = inputs["pixel_values"].to(self.dtype)
        with torch.inference_mode():
            out = self.model.generate(
                **inputs, **extra, do_sample=False, max_new_tokens=self.max_new_tokens,
                pad_token_id=self.tokenizer.pad_token_id, return_dict_in_generate=True,
            )  # fmt: skip
        new = out.sequences[:, inputs["input_ids"].shape[1] :]
        return [t.strip() for t in self.tokenizer.batch_decode(new, skip_special_tokens=True)], out

    def _turn(self, start: int, chunk: Sequence[Sequence[Message]], imgs: Sequence[Any]) -> list[str]:
        """One InternVL turn for a chunk: continued from the chunk's previous turn where its cache holds
        the prompts' beginnings (`turn_cache`), else read afresh with the image features."""
        from transformers.modeling_outputs import BaseModelOutputWithPooling

        pixel_values = [img["pixel_values"] for img in imgs]
        inputs = self._internvl_inputs(chunk, pixel_values)
        state = self._turns.get(start)
        if state is not None and state.images is imgs[0]:
            prompts = real_tokens(inputs["input_ids"], inputs["attention_mask"])
            continued = continued_inputs(state, prompts, self.tokenizer.pad_token_id)
            if continued is not None:
                replies, out = self._generate(continued, cache=state.cache)
                self.cache_turns += 1
                self._turns[start] = next_state(imgs[0], continued, out, self.eos_ids)
                return replies
        if self.reuse_features:
            feats = BaseModelOutputWithPooling(pooler_output=torch.cat([img["features"] for img in imgs]))
            replies, out = self._generate(inputs, mm_encoder_outputs={"image": feats})
        else:
            inputs["pixel_values"] = pixel_tensor(pixel_values)
            replies, out = self._generate(inputs)
        if self.reuse_cache:
            self._turns[start] = next_state(imgs[0], inputs, out, self.eos_ids)
        return replies

    def ask(self, histories: list[list[Message]], images: Sequence[Any]) -> list[str]:
        """One turn for a batch of conversations (the `converse` callback), in chunks of `batch_size`."""
        replies: list[str] = []
        for start in range(0, len(histories), self.batch_size):
            chunk, imgs = histories[start : start + self.batch_size], images[start : start + self.batch_size]
            if self.internvl:
                replies += self._turn(start, chunk, imgs)
            else:
                replies += self._generate(self._generic_inputs(chunk, imgs))[0]
        return replies

    def _images(self, queries: list[Query]) -> list[Any]:
        """What `ask` gets per conversation: the panorama (generic) or its pixel values (+ features)."""
        if not self.internvl:
            return [compose_panorama(q.views, self.tile, self.labels) for q in queries]
        images = [{"pixel_values": self.pixel_values(q)} for q in queries]
        if self.reuse_features:
            for start in range(0, len(images), self.batch_size):
                chunk = images[start : start + self.batch_size]
                for img, f in zip(
                    chunk, self.image_features([i["pixel_values"] for i in chunk]), strict=True
                ):
                    img["features"] = f
        return images

    def _query(self, queries: list[Query]) -> list[Dialogue]:
        images = self._images(queries)
        contexts = [q.context for q in queries]
        self._turns = {}  # chunk start -> the TurnState of its last turn, for this batch of queries only
        try:
            dialogues = converse(self.ask, self.prompts, contexts, images, self.name, self.plan_fallback)
            if self.constrained and self.internvl:
                for start in range(0, len(dialogues), self.batch_size):
                    chunk, imgs = (
                        dialogues[start : start + self.batch_size],
                        images[start : start + self.batch_size],
                    )
                    self.choose(chunk, imgs, self._turns.get(start))
        finally:
            self._turns = {}
        return dialogues

    # -- constrained choice (covlm_mj.vlm.backends.constrained) -----------------------------------------
    def label_scores(self, dialogues: Sequence[Dialogue], images: Sequence[Any]) -> np.ndarray:
        """(dialogues, 5) log-probabilities of the MetaAction labels ending each plan (`label_scores`)."""
        return label_scores(self, dialogues, images)

    def choose(
        self, dialogues: Sequence[Dialogue], images: Sequence[Any], state: TurnState | None = None
    ) -> None:
        """Take each dialogue's meta-action by constrained choice (`choose_labels`), scored on top of the
        planning turn's cache `state` where it holds these dialogues' prompts."""
        scores = None
        if state is not None and state.images is images[0]:
            scores = label_scores_continued(self, dialogues, images, state)
            self.cache_choices += scores is not None
        scores = scores if scores is not None else self.label_scores(dialogues, images)
        choose_labels(self, dialogues, scores, self.label_offsets)

    def close(self) -> None:
        """Drop the model (and the GPU memory it holds)."""
        self.model = None
        if self.device.startswith("cuda") and torch.cuda.is_available():
            torch.cuda.empty_cache()


# ---- the paper's checkpoint: remote code, transformers < 4.46, GPU only (UNTESTED here) -------------------
