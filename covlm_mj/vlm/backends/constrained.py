"""Constrained choice of the meta-action: score the five labels as the continuation of the plan's tag.

After an in-process model (the `hf` backend) has written its plan, each MetaAction label is scored as the
text that follows the plan's last `Meta-action:` (or a `Meta-action:` line added to a plan without one),
with the end-of-turn token: its summed log-probability given the whole conversation and the image. One
left-padded pass over the shared prefix (prompt + plan up to the tag, up to where the five tokenisations
part) fills a KV cache on which the five right-padded label continuations are read, side by side in one
row per decision under a tree mask, so the prompt is encoded once per decision, not once per label; where
the planning turn's cache is at hand (`turn_cache`), only the plan's shared tail is read on top of it.
Tokenisation-agnostic: the candidates are compared from the first token in which they differ (a tokenizer
may merge "Meta-action: SLOW" into one).
`backend` is an `HFBackend` (model, tokenizer, device, dtype, prompts, reuse_features, prompt(), stats).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from covlm_mj.vlm.backends.checkpoint import pixel_tensor
from covlm_mj.vlm.backends.turn_cache import TurnState, real_tokens
from covlm_mj.vlm.dialogue import Dialogue, Message, plan_prefix


def common_prefix_length(rows: Sequence[Sequence[int]]) -> int:
    """Length of the longest common prefix of several token lists."""
    n = min(len(r) for r in rows)
    for i in range(n):
        if any(r[i] != rows[0][i] for r in rows[1:]):
            return i
    return n


def _split_tails(backend: Any, dialogues: Sequence[Dialogue]) -> tuple[list[list[int]], list[list[int]]]:
    """Per dialogue, the tokens all five label tails share (up to where their tokenisations part, at
    least one token left to each), and the 5 x dialogues continuations after them, MetaAction order."""
    from covlm_mj.vlm.meta_actions import MetaAction

    labels = [a.name for a in MetaAction]
    eos = backend.tokenizer.eos_token or ""
    tails = [plan_prefix(d.plan) + " " + label + eos for d in dialogues for label in labels]
    tail_ids = backend.tokenizer(tails, add_special_tokens=False)["input_ids"]
    shared, continuations = [], []
    for b in range(len(dialogues)):
        rows = tail_ids[b * len(labels) : (b + 1) * len(labels)]
        n = min(common_prefix_length(rows), min(len(r) for r in rows) - 1)
        shared.append(rows[0][:n])
        continuations += [r[n:] for r in rows]
    return shared, continuations


def _prompts(backend: Any, dialogues: Sequence[Dialogue], images: Sequence[Any]) -> list[list[int]]:
    """Each dialogue's planning prompt as tokens, ending with the assistant header (the answer tokenises
    on its own, as when it was generated)."""
    prompts = [
        backend.prompt(
            [Message("system", backend.prompts.system), *d.messages[:-1]], len(img["pixel_values"])
        )
        for d, img in zip(dialogues, images, strict=True)
    ]
    return backend.tokenizer(prompts, add_special_tokens=False)["input_ids"]


def tree_mask(cached: torch.Tensor, labels: int, span: int, dtype: torch.dtype) -> torch.Tensor:
    """The additive (batch, 1, labels * span, columns + labels * span) attention mask that reads the labels'
    continuations side by side in one row: each token sees the cached columns where `cached` is 1 and the
    earlier tokens of its own continuation, never another label's (0 where seen, dtype min elsewhere)."""
    label = torch.arange(labels * span, device=cached.device) // span
    offset = torch.arange(labels * span, device=cached.device) % span
    own = (label[:, None] == label[None, :]) & (offset[None, :] <= offset[:, None])
    n = labels * span
    seen = torch.cat(
        [cached.bool()[:, None, None, :].expand(-1, 1, n, -1), own.expand(len(cached), 1, n, n)], -1
    )
    return torch.zeros(seen.shape, dtype=dtype, device=cached.device).masked_fill(
        ~seen, torch.finfo(dtype).min
    )


def _score_continuations(
    backend: Any, out: Any, mask: torch.Tensor, positions: torch.Tensor, continuations: list[list[int]]
) -> np.ndarray:
    """(dialogues, 5) summed log-probabilities of the continuations, given the forward output `out`
    over each dialogue's shared prefix (its cache and last logits), `mask` over the cached columns and
    `positions`, each row's next position. The five continuations of a dialogue are read in one row
    under a `tree_mask`, so the cache is neither copied five times nor extended by five times the rows."""
    k, pad, device = 5, backend.tokenizer.pad_token_id, backend.device
    span = max(len(c) for c in continuations)
    rows = len(continuations) // k
    cont = torch.tensor([c + [pad] * (span - len(c)) for c in continuations], device=device)
    valid = torch.tensor([[1] * len(c) + [0] * (span - len(c)) for c in continuations], device=device)
    with torch.inference_mode():
        first = torch.log_softmax(out.logits[:, -1].float(), -1).repeat_interleave(k, 0)
        steps = positions[:, None] + (torch.arange(k * span, device=device) % span)
        attention = tree_mask(mask, k, span, backend.dtype)
        nxt = backend.model(
            input_ids=cont.reshape(rows, k * span), attention_mask=attention, position_ids=steps,
            cache=out.cache, use_cache=False,
        ).logits.reshape(rows * k, span, -1)  # fmt: skip
    logp = torch.cat([first[:, None], torch.log_softmax(nxt[:, :-1].float(), -1)], dim=1)
    picked = logp.gather(-1, cont[..., None])[..., 0] * valid
    return picked.sum(-1).reshape(-1, k).cpu().numpy()


def label_scores(backend: Any, dialogues: Sequence[Dialogue], images: Sequence[Any]) -> np.ndarray:
    """(dialogues, 5) log-probabilities of each MetaAction label (and the end of the turn) as the
    continuation of the plan's `Meta-action:`, given the whole conversation and the image, read afresh."""
    from transformers.modeling_outputs import BaseModelOutputWithPooling

    shared, continuations = _split_tails(backend, dialogues)
    prefixes = [ids + tail for ids, tail in zip(_prompts(backend, dialogues, images), shared, strict=True)]
    pad = backend.tokenizer.pad_token_id
    width = max(len(p) for p in prefixes)
    ids = torch.tensor([[pad] * (width - len(p)) + p for p in prefixes], device=backend.device)
    mask = torch.tensor([[0] * (width - len(p)) + [1] * len(p) for p in prefixes], device=backend.device)
    extra: dict[str, Any] = {}
    if backend.reuse_features:
        feats = torch.cat([img["features"] for img in images])
        extra["mm_encoder_outputs"] = {"image": BaseModelOutputWithPooling(pooler_output=feats)}
    else:
        pv = pixel_tensor([img["pixel_values"] for img in images])
        extra["pixel_values"] = pv.to(backend.device, backend.dtype)
    positions = (mask.cumsum(-1) - 1).clamp(min=0)  # left padding: pads share position 0
    with torch.inference_mode():
        out = backend.model(
            input_ids=ids, attention_mask=mask, position_ids=positions, use_cache=True, logits_to_keep=1,
            **extra,
        )  # fmt: skip
    return _score_continuations(backend, out, mask, positions[:, -1] + 1, continuations)


def label_scores_continued(
    backend: Any, dialogues: Sequence[Dialogue], images: Sequence[Any], state: TurnState
) -> np.ndarray | None:
    """`label_scores` continued from the planning turn's KV cache (`turn_cache.TurnState`): the plan's
    answer columns are masked out and only the shared tail is read. None when some row's cached prompt
    is not its planning prompt (a turn that failed, or a re-tokenisation), so the caller reads afresh."""
    prompts = _prompts(backend, dialogues, images)
    width = state.prompt_width
    prompt_mask = state.mask[:, :width]
    if real_tokens(state.sequences[:, :width], prompt_mask) != prompts:
        return None
    shared, continuations = _split_tails(backend, dialogues)
    if not all(shared):  # the first label token would follow the prompt, whose logits are not kept
        return None
    pad, device = backend.tokenizer.pad_token_id, backend.device
    block = max(len(t) for t in shared)
    ids = torch.tensor([[pad] * (block - len(t)) + t for t in shared], device=device)
    new = torch.tensor([[0] * (block - len(t)) + [1] * len(t) for t in shared], device=device)
    # the plan's tokens in the cache (all but the last one generated, which was never read back): masked
    answer = torch.zeros_like(prompt_mask[:, : state.cache.get_seq_length() - width])
    mask = torch.cat([prompt_mask, answer, new], dim=1)
    positions = (mask.cumsum(-1) - 1).clamp(min=0)
    with torch.inference_mode():
        out = backend.model(
            input_ids=ids, attention_mask=mask, position_ids=positions[:, -block:], cache=state.cache,
            use_cache=True, logits_to_keep=1,
        )  # fmt: skip
    return _score_continuations(backend, out, mask, positions[:, -1] + 1, continuations)


def choose_labels(
    backend: Any, dialogues: Sequence[Dialogue], scores: np.ndarray, offsets: np.ndarray | None = None
) -> None:
    """Replace each dialogue's meta-action by its best-scoring label (scores: (dialogues, 5), MetaAction
    order, plus the model's label `offsets` when given: `label_offsets`); `Dialogue.choice` keeps the
    free-text parse (None when unparsed), the choice and the raw scores; the backend's stats count choices
    and disagreements."""
    from covlm_mj.vlm.meta_actions import MetaAction

    adjusted = scores if offsets is None else np.asarray(scores) + offsets
    for d, row, decide in zip(dialogues, scores, adjusted, strict=True):
        best = MetaAction(int(np.argmax(decide)))
        # exact scores: `covlm vlm calibrate` reads them back
        named = {a.name: float(v) for a, v in zip(MetaAction, row, strict=True)}
        backend.stats.take_choice(d, best, named)
