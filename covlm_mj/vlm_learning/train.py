"""Teacher-forced training of a CO-CoT VLM on a recorded dataset, into a folder the `hf` backend loads.

`base="tiny"` trains a tokenizer on the dataset's dialogues and builds a small InternVL from scratch
(`model.TinyConfig`); any other value is an InternVL-hf checkpoint (Hub id or folder) fine-tuned in full
or, with `lora=True`, through LoRA adapters (peft) that are merged into the saved weights. The loss is the
cross-entropy of all three assistant answers (and their end-of-turn tokens) given the image and the
conversation so far. Checkpoints (model, tokenizer, `trainer_state.pt` with the optimiser and step) are
written file by file through temporary siblings, so a crash never leaves a half-written file;
`resume=True` continues from them. Logs: `metrics.csv` always, TensorBoard in `tb/` when it imports,
`loss.png` at the end.
"""

from __future__ import annotations

import csv
import json
import math
import os
import random
import shutil
import tempfile
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from covlm_mj.atomic import atomic_write
from covlm_mj.viz.curves import plot_loss_curve
from covlm_mj.vlm_learning.aux_target import DEFAULT_HEADS, AuxTarget, check_heads
from covlm_mj.vlm_learning.dataset import read_manifest, read_records
from covlm_mj.vlm_learning.encoded import Encoded
from covlm_mj.vlm_learning.model import (
    TinyConfig,
    add_lora,
    build_tiny,
    load_base,
    set_generation_tokens,
    weighted_loss,
)
from covlm_mj.vlm_learning.tokenizer import corpus, train_tokenizer

STATE_FILE = "trainer_state.pt"


@dataclass(frozen=True)
class VLMTrainConfig:
    """What to train on, from what, and how long."""

    base: str = "tiny"
    epochs: float = 3.0
    batch_size: int = 16
    lr: float | None = None  # None: 2e-3 (tiny), 2e-4 (LoRA), 5e-5 (full fine-tuning)
    weight_decay: float = 0.01
    warmup_steps: int = 20
    vision_lr_scale: float = 1.0  # the vision tower's and projector's learning rate, x the peak rate
    ident_steps: int = 0  # the first steps learn the Identification answer only (the image's own turn)
    aux_weight: float = 0.0  # > 0: training-only heads read critical class and view off the image tokens
    aux_heads: tuple[str, ...] = DEFAULT_HEADS  # which (aux_target.HEADS): + meta_action, distance
    lora: bool = False
    lora_rank: int = 8
    plan_weight: float = 3.0  # loss weight of the Planning answer's tokens
    digit_weight: float = 0.25  # ... and of digits (distances, speeds, times)
    balance: float = 0.0  # sample moments with probability ~ count(their meta-action) ** -balance
    vocab_size: int = 1024
    max_tiles: int = 12
    max_samples: int | None = None
    max_minutes: float | None = None  # stop (with a checkpoint) after this long
    checkpoint_every: int = 200  # steps
    val_samples: int = 64
    seed: int = 0
    threads: int | None = None
    device: str = "auto"  # auto (a CUDA GPU when torch sees one, else the CPU), cpu, cuda or cuda:N
    tiny: TinyConfig = field(default_factory=TinyConfig)

    def __post_init__(self) -> None:
        object.__setattr__(self, "aux_heads", check_heads(tuple(self.aux_heads)))  # one clear error

    def learning_rate(self) -> float:
        """The peak learning rate."""
        if self.lr is not None:
            return self.lr
        return 2e-3 if self.base == "tiny" else 2e-4 if self.lora else 5e-5


def resolve_device(device: str) -> torch.device:
    """The torch device of `device` (auto: CUDA when available); a CUDA device torch cannot see is an
    error naming it, not a silent CPU run."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device != "cpu" and not device.startswith("cuda"):
        raise ValueError(f"unknown device {device!r}; use auto, cpu, cuda or cuda:N")
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device {device!r} asked, but torch sees no CUDA GPU; use --device cpu or auto")
    return torch.device(device)


def _on(batch: dict[str, torch.Tensor], device: torch.device | str) -> dict[str, torch.Tensor]:
    """A collated batch on `device`."""
    return {k: v.to(device) for k, v in batch.items()}


def _replace_files(src: Path, dst: Path) -> None:
    """Move every file of `src` into `dst`, each with os.replace (atomic per file)."""
    dst.mkdir(parents=True, exist_ok=True)
    for path in src.iterdir():
        if path.is_file():
            os.replace(path, dst / path.name)


def save_checkpoint(out: Path, model: Any, tokenizer: Any, state: dict[str, Any], lora: bool) -> None:
    """Model (LoRA merged into a copy), tokenizer and trainer state, each file replaced atomically."""
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}."))
    try:
        to_save = model
        if lora:
            import copy

            to_save = copy.deepcopy(model).merge_and_unload()
            model.save_pretrained(tmp / "adapter")
            _replace_files(tmp / "adapter", out / "adapter")
        to_save.save_pretrained(tmp)
        tokenizer.save_pretrained(tmp)
        _replace_files(tmp, out)
        atomic_write(out / STATE_FILE, lambda p: torch.save(state, p))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def build(cfg: VLMTrainConfig, root: Path, out: Path, resume: bool) -> tuple[Any, Any]:
    """(model, tokenizer): from `out` when resuming, else a new tiny model or the base checkpoint."""
    if resume and cfg.lora:
        from peft import PeftModel

        model, tokenizer = load_base(cfg.base)
        return PeftModel.from_pretrained(model, out / "adapter", is_trainable=True), tokenizer
    if resume:
        return load_base(str(out))
    if cfg.base == "tiny":
        manifest = read_manifest(root)
        tokenizer = train_tokenizer(
            corpus(read_records(root, ("train",)), manifest["system"]), cfg.vocab_size
        )
        return build_tiny(tokenizer, cfg.tiny, cfg.seed), tokenizer
    model, tokenizer = load_base(cfg.base)
    set_generation_tokens(model, tokenizer)
    return (add_lora(model, cfg.lora_rank, 2 * cfg.lora_rank) if cfg.lora else model), tokenizer


def param_groups(model: Any, cfg: VLMTrainConfig, aux: torch.nn.Module | None = None) -> list[dict[str, Any]]:
    """Trainable parameters in groups: the vision tower and projector (learning rate x
    `vision_lr_scale`: a from-scratch decoder learns the text prior fast, the image path needs a push),
    the rest, and the training-only aux heads at the base rate (at run E's 10x, tower and heads
    collapsed to the majority class: results/vlm/README.md, "Why the image path does not learn")."""
    vision, rest = [], []
    for name, p in model.named_parameters():
        if p.requires_grad:
            (vision if "vision_tower" in name or "multi_modal_projector" in name else rest).append(p)
    lr = cfg.learning_rate()
    groups = [{"params": rest, "lr": lr}, {"params": vision, "lr": lr * cfg.vision_lr_scale}]
    if aux is not None:
        groups.append({"params": list(aux.parameters()), "lr": lr})
    return [g for g in groups if g["params"]]


def _logger(out: Path) -> Any:
    try:
        from torch.utils.tensorboard import SummaryWriter

        return SummaryWriter(str(out / "tb"))
    except ImportError:  # TensorBoard not installed: metrics.csv only
        return None


def evaluate_loss(
    model: Any, data: Encoded, pad_id: int, batch_size: int, device: torch.device | str = "cpu"
) -> float:
    """Mean token loss over a split (no gradients)."""
    model.eval()
    total, count = 0.0, 0
    with torch.inference_mode():
        for start in range(0, len(data.rows), batch_size):
            idx = list(range(start, min(start + batch_size, len(data.rows))))
            batch = _on(data.batch(idx, pad_id), device)
            n = int((batch["labels"][:, 1:] != -100).sum())
            total += float(model(**batch).loss) * n
            count += n
    model.train()
    return total / max(count, 1)


def train(cfg: VLMTrainConfig, data: Path | str, out: Path | str, resume: bool = False,
          progress: bool = True) -> dict[str, Any]:  # fmt: skip
    """Train on `data`'s train split into `out`; returns the final losses and where things are."""
    from tqdm import tqdm

    root, out = Path(data), Path(out)
    manifest = read_manifest(root)  # not a dataset folder: say so before `out` is made
    out.mkdir(parents=True, exist_ok=True)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    device = resolve_device(cfg.device)
    resume = resume and (out / STATE_FILE).is_file()
    random.seed(cfg.seed)
    torch.manual_seed(cfg.seed)
    records = read_records(root, ("train",))
    if cfg.max_samples:
        records = random.Random(cfg.seed).sample(records, min(cfg.max_samples, len(records)))
    if not records:
        raise ValueError(f"{root}: no training samples (split 'train')")
    model, tokenizer = build(cfg, root, out, resume)
    model.to(device).train()
    pad = tokenizer.pad_token_id
    weights = (cfg.max_tiles, cfg.plan_weight, cfg.digit_weight)
    train_set = Encoded(root, records, tokenizer, manifest["system"], model, *weights)
    val_records = read_records(root, ("val",))[: cfg.val_samples]
    val_set = (
        Encoded(root, val_records, tokenizer, manifest["system"], model, *weights) if val_records else None
    )
    aux = None
    if cfg.aux_weight > 0:
        hidden = model.config.text_config.hidden_size
        aux = AuxTarget(model, train_set.n_image, hidden, cfg.aux_heads).to(device)
    groups = param_groups(model, cfg, aux)
    params = [p for g in groups for p in g["params"]]
    optimizer = torch.optim.AdamW(groups, lr=cfg.learning_rate(), weight_decay=cfg.weight_decay)
    steps_per_epoch = math.ceil(len(records) / cfg.batch_size)
    total = max(1, round(cfg.epochs * steps_per_epoch))

    def factor(s: int) -> float:  # linear warm-up, then cosine decay to zero
        return min(1.0, (s + 1) / cfg.warmup_steps) * 0.5 * (1 + math.cos(math.pi * min(s / total, 1.0)))

    schedule = torch.optim.lr_scheduler.LambdaLR(optimizer, factor)
    step, history = 0, []
    if resume:
        state = torch.load(out / STATE_FILE, weights_only=False, map_location=device)
        optimizer.load_state_dict(state["optimizer"])
        schedule.load_state_dict(state["scheduler"])
        step, history = state["step"], state["history"]
        if aux is not None and "aux" in state:
            aux.load_state_dict(state["aux"])
    (out / "train_config.json").write_text(
        json.dumps({**asdict(cfg), "data": str(root), "device_used": str(device)}, indent=1)
    )
    writer = _logger(out)
    started = time.monotonic()
    rng = np.random.default_rng(cfg.seed + step)
    order: list[int] = []
    bar = tqdm(total=total, initial=step, desc="train", disable=not progress, unit="step")
    val_loss = None

    def checkpoint() -> None:
        state = {"optimizer": optimizer.state_dict(), "scheduler": schedule.state_dict(), "step": step,
                 "history": history}  # fmt: skip
        if aux is not None:
            state["aux"] = aux.state_dict()
        save_checkpoint(out, model, tokenizer, state, cfg.lora)

    counts = Counter(r["label"]["meta_action"] for r in records)
    p = np.array([counts[r["label"]["meta_action"]] ** -cfg.balance for r in records])
    p /= p.sum()
    while step < total:
        if not order:  # an epoch: a permutation, or a draw favouring rare meta-actions when balancing
            order = (
                rng.choice(len(records), len(records), p=p) if cfg.balance else rng.permutation(len(records))
            ).tolist()
        idx, order = order[: cfg.batch_size], order[cfg.batch_size :]
        loss, plain = weighted_loss(model, _on(train_set.batch(idx, pad, step < cfg.ident_steps), device))
        aux_loss = None
        if aux is not None:
            aux_loss = aux.loss(train_set.aux[idx].to(device))
            loss = loss + cfg.aux_weight * aux_loss
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        optimizer.step()
        schedule.step()
        step += 1
        row: dict[str, Any] = {"step": step, "loss": plain.item(), "lr": schedule.get_last_lr()[0],
               "seconds": round(time.monotonic() - started, 2), "val_loss": None,
               "aux_loss": None if aux_loss is None else aux_loss.item()}  # fmt: skip
        end_of_epoch = step % steps_per_epoch == 0 or step == total
        if end_of_epoch and val_set is not None:
            val_loss = row["val_loss"] = evaluate_loss(model, val_set, pad, cfg.batch_size, device)
        history.append(row)
        if writer is not None:
            writer.add_scalar("train/loss", row["loss"], step)
            if row["val_loss"] is not None:
                writer.add_scalar("val/loss", row["val_loss"], step)
        bar.update(1)
        bar.set_postfix(loss=f"{row['loss']:.3f}")
        timed_out = cfg.max_minutes is not None and time.monotonic() - started > 60 * cfg.max_minutes
        if step % cfg.checkpoint_every == 0 or timed_out:
            checkpoint()
        if timed_out:
            break
    bar.close()
    checkpoint()
    if aux is not None:
        aux.detach()
    if writer is not None:
        writer.close()
    write_metrics(out, history)
    return {"steps": step, "total_steps": total, "first_loss": history[0]["loss"] if history else None,
            "last_loss": float(np.mean([h["loss"] for h in history[-10:]])) if history else None,
            "val_loss": val_loss, "samples": len(records), "out": str(out),
            "parameters": sum(p.numel() for p in model.parameters())}  # fmt: skip


def write_metrics(out: Path, history: list[dict[str, Any]]) -> None:
    """metrics.csv and loss.png (training loss, its running mean, validation loss) of a run."""

    def write_csv(tmp: str) -> None:
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, ["step", "loss", "lr", "seconds", "val_loss", "aux_loss"])
            w.writeheader()
            w.writerows(history)

    atomic_write(out / "metrics.csv", write_csv)
    if history:
        atomic_write(out / "loss.png", lambda tmp: plot_loss_curve(history, Path(tmp)), suffix=".png")
