"""The paper's own checkpoint, `OpenGVLab/Mini-InternVL2-1B-DA-DriveLM` (InternViT-300M + Qwen2-0.5B),
served through its remote code's `model.chat(...)`: it needs `transformers<4.46`, `trust_remote_code=True`
and a GPU (it calls `.cuda()`). Untested here (no GPU, no weights); see `covlm_mj.vlm.backends.hf`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch

from covlm_mj.vlm.backends.base import Query, VLMBackend
from covlm_mj.vlm.backends.checkpoint import offline_default, resolve_dtype
from covlm_mj.vlm.dialogue import Dialogue, Message, converse
from covlm_mj.vlm.panorama import panorama_pixel_values
from covlm_mj.vlm.prompts import Prompts


class InternVLChatBackend(VLMBackend):
    """`OpenGVLab/Mini-InternVL2-1B-DA-DriveLM` (or any InternVL2 remote-code checkpoint) via `model.chat`.

    UNTESTED in this repository (no GPU, no weights, needs transformers<4.46). Conversations run one by one:
    the remote `chat` API keeps history as (question, answer) pairs and takes the tiles every turn.
    """

    name = "internvl-chat"

    def __init__(
        self,
        model: str = "OpenGVLab/Mini-InternVL2-1B-DA-DriveLM",
        prompts: Prompts | None = None,
        *,
        max_new_tokens: int = 128,
        max_tiles: int = 12,
        dtype: str | torch.dtype = "bfloat16",
        local_files_only: bool | None = None,
    ):
        super().__init__(prompts)
        from transformers import AutoModel, AutoTokenizer

        offline = offline_default(model) if local_files_only is None else local_files_only
        self.dtype = resolve_dtype(dtype, "cuda")
        self.model = AutoModel.from_pretrained(
            model, torch_dtype=self.dtype, low_cpu_mem_usage=True, trust_remote_code=True,
            local_files_only=offline,
        ).eval().cuda()  # fmt: skip
        self.tokenizer = AutoTokenizer.from_pretrained(
            model, trust_remote_code=True, use_fast=False, local_files_only=offline
        )
        self.model.system_message = self.prompts.system  # the remote template's system prompt
        self.generation_config = {"max_new_tokens": max_new_tokens, "do_sample": False}
        self.max_tiles = max_tiles
        self.tile = int(self.model.config.vision_config.image_size)

    def ask(self, histories: list[list[Message]], images: Sequence[Any]) -> list[str]:
        """One turn per conversation through the remote `chat` (system prompt set on the model)."""
        replies = []
        for history, pv in zip(histories, images, strict=True):
            turns = [m.content for m in history if m.role != "system"]
            pairs = [("<image>\n" + turns[0] if k == 0 else turns[2 * k], turns[2 * k + 1])
                     for k in range(len(turns) // 2)]  # fmt: skip
            question = turns[-1] if pairs else "<image>\n" + turns[-1]
            reply = self.model.chat(
                self.tokenizer, pv, question, self.generation_config, history=pairs or None
            )
            replies.append(str(reply).strip())
        return replies

    def _query(self, queries: list[Query]) -> list[Dialogue]:
        images = [
            torch.from_numpy(panorama_pixel_values(q.views, self.tile, self.max_tiles)).to(self.dtype).cuda()
            for q in queries
        ]
        contexts = [q.context for q in queries]
        return converse(self.ask, self.prompts, contexts, images, self.name, self.plan_fallback)
