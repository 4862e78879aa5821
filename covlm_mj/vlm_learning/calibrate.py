"""Post-hoc logit adjustment of a learned VLM on a validation set: the smallest offset on one label (SLOW)
at which the model answers it on as many of the oracle's moments of that label as `seg` does there.

The model and `seg` answer the same moments once; each of the model's constrained choices keeps its five
raw label scores, so the recall and agreement at any offset are read from them without asking again.
Choose the offset on a validation town, never on the data the model is judged on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from covlm_mj.vlm.backends.label_offsets import offset_for_recall, save_label_offsets
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm_learning.dataset import load_samples, manifest_reasoner, read_manifest
from covlm_mj.vlm_learning.evaluate import EvalConfig, make_eval_backend, run_backend


@dataclass(frozen=True)
class CalibrationConfig:
    """Which split and label, and the batch of the queries."""

    split: str = "unseen"
    label: str = "SLOW"
    batch_size: int = 16
    max_new_tokens: int = 64

    def __post_init__(self) -> None:
        if self.label not in MetaAction.__members__:
            allowed = ", ".join(MetaAction.__members__)
            raise ValueError(f"unknown label {self.label!r}; choose one of {allowed}")


def label_scores_of(dialogues: list) -> np.ndarray:
    """(moments, 5) raw label scores of constrained choices (-inf rows where a query fell back)."""
    rows = []
    for d in dialogues:
        named = (d.choice or {}).get("scores")
        rows.append([named[a.name] for a in MetaAction] if named else [-math.inf] * len(MetaAction))
    return np.array(rows, np.float64)


def calibrate(model: str, data: Path | str, cfg: CalibrationConfig = CalibrationConfig()) -> dict[str, Any]:
    """The offset that matches `seg`'s recall of `cfg.label`, and the model's recall and meta-action
    agreement on the split without and with it."""
    reasoner = manifest_reasoner(read_manifest(data))
    samples = load_samples(data, cfg.split)
    if not samples:
        raise ValueError(f"{data}: no samples in split {cfg.split!r}")
    asked = EvalConfig(cfg.split, cfg.batch_size, threads=None, max_new_tokens=cfg.max_new_tokens)
    backend = make_eval_backend(model, asked, reasoner)
    dialogues, _ = run_backend(backend, samples, cfg.batch_size)
    backend.close()
    scores = label_scores_of(dialogues)
    if not np.isfinite(scores).any():
        raise ValueError(f"{model}: no constrained choices to calibrate (a model without label scores)")
    seg = make_eval_backend("seg", asked, reasoner)
    seg_actions = [d.meta_action.name for d in run_backend(seg, samples, cfg.batch_size)[0]]
    oracle = np.array([s.label["meta_action"] for s in samples])
    label = MetaAction[cfg.label]
    is_label = oracle == cfg.label
    target = int(sum(a == cfg.label for a, o in zip(seg_actions, oracle, strict=True) if o == cfg.label))
    offset = offset_for_recall(scores, is_label, label, target)

    def outcome(b: float) -> dict[str, float | int]:
        shift = b * np.eye(len(MetaAction))[int(label)]
        chosen = np.array([MetaAction(int(i)).name for i in np.argmax(scores + shift, 1)])
        return {
            "right": int((chosen[is_label] == cfg.label).sum()),
            "answered": int((chosen == cfg.label).sum()),
            "meta_action": float((chosen == oracle).mean()),
        }

    return {
        "model": model, "data": str(data), "split": cfg.split, "labels_reasoner": reasoner,
        "moments": len(samples), "label": cfg.label, "label_moments": int(is_label.sum()),
        "seg": {"right": target, "answered": int(sum(a == cfg.label for a in seg_actions)),
                "meta_action": float(np.mean(np.array(seg_actions) == oracle))},
        "offset": offset, "without": outcome(0.0), "with": outcome(offset) if math.isfinite(offset) else None,
    }  # fmt: skip


def write_offset(model: str | Path, report: dict[str, Any]) -> Path:
    """Store the calibrated offset in the model folder (`covlm_choice.json`), with where it came from."""
    if not math.isfinite(report["offset"]):
        raise ValueError(f"no finite offset reaches seg's {report['label']} recall on {report['data']}")
    r = report
    note = (
        f"{r['label']} offset chosen on {r['data']} ({r['split']}, {r['moments']} moments, labels "
        f"{r['labels_reasoner']}): seg's recall {r['seg']['right']} of {r['label_moments']}"
    )
    return save_label_offsets(model, {r["label"]: r["offset"]}, note)
