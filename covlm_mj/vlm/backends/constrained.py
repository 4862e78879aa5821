"""Constrained choice of the meta-action: score the five labels as the continuation of the plan's tag.

After an in-process model (the `hf` backend) has written its plan, each MetaAction label is scored as the
text that follows the plan's last `Meta-action:` (or a `Meta-action:` line added to a plan without one),
with the end-of-turn token: its summed log-probability given the whole conversation and the image. One
left-padded pass over the shared prefix (prompt + plan up to the tag, up to where the five tokenisations
part) fills a KV cache that is repeated five times for the right-padded label continuations, so the
prompt is encoded once per decision, not once per label. Tokenisation-agnostic: the candidates are
compared from the first token in which they differ (a tokenizer may merge "Meta-action: SLOW" into one).
`backend` is an `HFBackend` (model, tokenizer, device, dtype, prompts, reuse_features, prompt(), stats).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from covlm_mj.vlm.dialogue import Dialogue, Message

#: The plan's tag that constrained choice continues.
META_KEY = "Meta-action:"


def plan_prefix(plan: str) -> str:
    """The plan up to and including its last `Meta-action:`, or the plan with such a line added."""
    at = plan.rfind(META_KEY)
    if at >= 0:
        return plan[: at + len(META_KEY)]
    return (plan.rstrip() + "\n" if plan.strip() else "") + META_KEY


def common_prefix_length(rows: Sequence[Sequence[int]]) -> int:
    """Length of the longest common prefix of several token lists."""
    n = min(len(r) for r in rows)
    for i in range(n):
        if any(r[i] != rows[0][i] for r in rows[1:]):
            return i
    return n


def label_scores(backend: Any, dialogues: Sequence[Dialogue], images: Sequence[Any]) -> np.ndarray:
    """(dialogues, 5) log-probabilities of each MetaAction label (and the end of the turn) as the
    continuation of the plan's `Meta-action:`, given the whole conversation and the image."""
    from transformers.modeling_outputs import BaseModelOutputWithPooling

    from covlm_mj.vlm.meta_actions import MetaAction

    labels = [a.name for a in MetaAction]
    eos = backend.tokenizer.eos_token or ""
    prompts = [
        backend.prompt(
            [Message("system", backend.prompts.system), *d.messages[:-1]], len(img["pixel_values"])
        )
        for d, img in zip(dialogues, images, strict=True)
    ]  # the prompt ends with the assistant header; the answer tokenises on its own, as when generated
    tails = [plan_prefix(d.plan) + " " + label + eos for d in dialogues for label in labels]
    tok = backend.tokenizer
    prompt_ids = tok(prompts, add_special_tokens=False)["input_ids"]
    tail_ids = tok(tails, add_special_tokens=False)["input_ids"]
    prefixes, continuations = [], []
    for b, ids in enumerate(prompt_ids):
        rows = tail_ids[b * len(labels) : (b + 1) * len(labels)]
        n = min(common_prefix_length(rows), min(len(r) for r in rows) - 1)
        prefixes.append(ids + rows[0][:n])
        continuations += [r[n:] for r in rows]
    pad = backend.tokenizer.pad_token_id
    width = max(len(p) for p in prefixes)
    ids = torch.tensor([[pad] * (width - len(p)) + p for p in prefixes], device=backend.device)
    mask = torch.tensor([[0] * (width - len(p)) + [1] * len(p) for p in prefixes], device=backend.device)
    extra: dict[str, Any] = {}
    if backend.reuse_features:
        feats = torch.cat([img["features"] for img in images])
        extra["mm_encoder_outputs"] = {"image": BaseModelOutputWithPooling(pooler_output=feats)}
    else:
        pv = np.concatenate([img["pixel_values"] for img in images])
        extra["pixel_values"] = torch.from_numpy(pv).to(backend.device, backend.dtype)
    k = len(labels)
    span = max(len(c) for c in continuations)
    cont = torch.tensor([c + [pad] * (span - len(c)) for c in continuations], device=backend.device)
    valid = torch.tensor([[1] * len(c) + [0] * (span - len(c)) for c in continuations], device=backend.device)
    with torch.inference_mode():
        out = backend.model(input_ids=ids, attention_mask=mask, use_cache=True, logits_to_keep=1, **extra)
        cache = out.cache
        cache.batch_repeat_interleave(k)
        first = torch.log_softmax(out.logits[:, -1].float(), -1).repeat_interleave(k, 0)
        attention = torch.cat([mask.repeat_interleave(k, 0), valid], dim=1)
        nxt = backend.model(input_ids=cont, attention_mask=attention, cache=cache, use_cache=False).logits
    logp = torch.cat([first[:, None], torch.log_softmax(nxt[:, :-1].float(), -1)], dim=1)
    picked = logp.gather(-1, cont[..., None])[..., 0] * valid
    return picked.sum(-1).reshape(len(dialogues), k).cpu().numpy()


def choose_labels(backend: Any, dialogues: Sequence[Dialogue], scores: np.ndarray) -> None:
    """Replace each dialogue's meta-action by its best-scoring label (scores: (dialogues, 5), MetaAction
    order); `Dialogue.choice` keeps the free-text parse (None when unparsed), the choice and the scores;
    the backend's stats count choices and disagreements."""
    from covlm_mj.vlm.meta_actions import MetaAction

    for d, row in zip(dialogues, scores, strict=True):
        best = MetaAction(int(np.argmax(row)))
        d.choice = {
            "free": d.meta_action.name if d.parsed else None, "constrained": best.name,
            "scores": {a.name: round(float(v), 4) for a, v in zip(MetaAction, row, strict=True)},
        }  # fmt: skip
        backend.stats.constrained += 1
        backend.stats.disagreements += d.choice["free"] != best.name
        d.meta_action = best
