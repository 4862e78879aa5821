"""Reusing the key/value cache across the three CO-CoT turns of the `hf` backend.

Turn k+1's prompt is turn k's prompt, its answer and the next question: re-reading it from the start
spends most of a dialogue's compute on prefill (`benchmarks/hf_profile.py`). So after each turn the
batch's generated sequences, attention mask and cache are kept, and the next turn feeds only what is
new: the tokens of its prompt beyond what the cache holds, left-padded inside the appended block. Padding
in the middle of a row is masked, and positions come from the mask's running count, so each row sees the
same tokens at the same positions as when its whole prompt is read afresh. A row whose new prompt does
not start with the cached tokens (the answer re-tokenises differently after `strip`) makes the batch
read its prompts afresh: reuse never changes an answer, it only skips work.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch


@dataclass
class TurnState:
    """What one turn of a batch leaves for the next: its conversations' image entry (identity ties the
    state to them), each row's real tokens so far, the padded sequences, mask and cache, and how many of
    their columns the turn's prompt took (its answer follows)."""

    images: Any
    tokens: list[list[int]]
    sequences: torch.Tensor
    mask: torch.Tensor
    cache: Any
    prompt_width: int


def end_token_ids(generation_eos: int | Sequence[int] | None, tokenizer_eos: int | None) -> list[int]:
    """The ids that end an answer: the generation config's (one or several) and the tokenizer's."""
    ids = [generation_eos] if isinstance(generation_eos, int) else list(generation_eos or [])
    return sorted({*ids, *([tokenizer_eos] if tokenizer_eos is not None else [])})


def real_tokens(ids: torch.Tensor, mask: torch.Tensor) -> list[list[int]]:
    """Each row's tokens where the mask is 1 (padding dropped)."""
    return [row[m.bool()].tolist() for row, m in zip(ids, mask, strict=True)]


def answer_mask(new: torch.Tensor, eos_ids: Sequence[int]) -> torch.Tensor:
    """1 on each generated token up to and including the row's first end token, 0 after it (what
    `generate` pads finished rows with)."""
    is_end = torch.isin(new, torch.as_tensor(list(eos_ids), device=new.device))
    ended_before = (is_end.cumsum(dim=1) - is_end.long()) > 0
    return (~ended_before).long()


def continued_inputs(state: TurnState, prompts: Sequence[Sequence[int]], pad_id: int) -> dict | None:
    """The next turn's `input_ids` and `attention_mask` over the cached sequences plus each row's new
    tokens, or None when some row's prompt does not extend what the cache holds."""
    suffixes = []
    for cached, prompt in zip(state.tokens, prompts, strict=True):
        if len(prompt) <= len(cached) or list(prompt[: len(cached)]) != cached:
            return None
        suffixes.append(list(prompt[len(cached) :]))
    width = max(len(s) for s in suffixes)
    device = state.sequences.device
    ids = torch.tensor([[pad_id] * (width - len(s)) + s for s in suffixes], device=device)
    mask = torch.tensor([[0] * (width - len(s)) + [1] * len(s) for s in suffixes], device=device)
    return {
        "input_ids": torch.cat([state.sequences, ids], dim=1),
        "attention_mask": torch.cat([state.mask, mask], dim=1),
    }


def next_state(images: Any, inputs: dict, output: Any, eos_ids: Sequence[int]) -> TurnState:
    """The state after a turn whose `generate` read `inputs` and returned `output` (a dict output with
    `sequences` and `cache`)."""
    width = inputs["input_ids"].shape[1]
    new = output.sequences[:, width:]
    mask = torch.cat([inputs["attention_mask"], answer_mask(new, eos_ids)], dim=1)
    tokens = real_tokens(output.sequences, mask)
    return TurnState(images, tokens, output.sequences, mask, output.cache, width)
