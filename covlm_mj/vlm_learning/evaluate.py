"""Score a VLM backend against a dataset's oracle labels: meta-action, critical object, parse, speed.

Per moment: meta-action agreement with the oracle; the critical object's class ("none" when the answer
says the road is clear), and, where both name an object, its camera view and the distance error, all
read from the Identification answer; whether the free-text plan parsed; whether the query fell back;
for the hf backend, whether constrained choice and the free-text parse disagree. Means come with 95 %
bootstrap intervals that resample whole episodes (moments of one episode are not independent).
Speed: dialogues per second over all batched queries, on `threads` CPU threads (1: one core).
"""

from __future__ import annotations

import re
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from covlm_mj.evaluation.stats import grouped_bootstrap_ci
from covlm_mj.sensors.cameras import CameraRigConfig
from covlm_mj.vlm.backends.base import Query, VLMBackend
from covlm_mj.vlm.dialogue import Dialogue
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm_learning.dataset import Sample, load_samples, manifest_reasoner, read_manifest

IDENT = re.compile(
    r"critical object is an? (?P<cls>vehicle|pedestrian|obstacle|(?:red|yellow|green) traffic light)"
    r"(?: in the (?P<view>[a-z-]+) view)?"
    r"(?:, about (?P<dist>\d+(?:\.\d+)?) m)?",
    re.I,
)
CLEAR = re.compile(r"\broad is clear\b|\bno (?:critical )?object\b", re.I)


@dataclass(frozen=True)
class EvalConfig:
    """Which split, how many moments, batch size and CPU threads of the timed queries."""

    split: str = "test"
    batch_size: int = 16
    threads: int | None = 1
    max_samples: int | None = None
    max_new_tokens: int = 64
    n_resamples: int = 2000


def read_identification(text: str) -> tuple[str | None, str | None, float | None]:
    """(class or "none", view rig name, distance m) named by an Identification answer; None where unread."""
    m = IDENT.search(text or "")
    if m is not None:
        view = m.group("view").replace("-", "_") if m.group("view") else None
        return m.group("cls").lower(), view, float(m.group("dist")) if m.group("dist") else None
    return ("none", None, None) if CLEAR.search(text or "") else (None, None, None)


def make_eval_backend(model: str, cfg: EvalConfig, reasoner: str = "v1") -> VLMBackend:
    """`seg` (the hand-written reasoner, with the rules of `reasoner`: those the oracle's labels used) or
    an hf model folder / Hub id."""
    if model == "seg":
        from covlm_mj.vlm.backends.seg import SegBackend
        from covlm_mj.vlm.reasoning import reasoner_rules

        return SegBackend(cfg=reasoner_rules(reasoner))
    from covlm_mj.vlm.backends.hf import HFBackend

    return HFBackend(model, batch_size=cfg.batch_size, max_new_tokens=cfg.max_new_tokens)


def run_backend(backend: VLMBackend, samples: list[Sample], batch_size: int) -> tuple[list[Dialogue], float]:
    """Every sample's dialogue, asked in batches in recording order (each episode its own stream, so the
    seg reasoner's tracker sees its moments in time order); and the seconds the queries took."""
    streams = {e: k for k, e in enumerate(dict.fromkeys(s.episode for s in samples))}
    dialogues: list[Dialogue] = []
    seconds = 0.0
    for start in range(0, len(samples), batch_size):
        chunk = samples[start : start + batch_size]
        queries = [
            Query(s.views, s.context, streams[s.episode], s.time_s,
                  rig=CameraRigConfig(width=s.views.shape[2], height=s.views.shape[1]))
            for s in chunk
        ]  # fmt: skip
        t = time.perf_counter()
        dialogues += backend.query(queries)
        seconds += time.perf_counter() - t
    return dialogues, seconds


def oracle_class(sample: Sample) -> str:
    """The oracle's critical-object class, "none" where it says the road is clear."""
    return sample.label["critical_class"] or "none"


def per_sample(samples: list[Sample], dialogues: list[Dialogue]) -> dict[str, np.ndarray]:
    """Per-moment outcomes (NaN where a measure does not apply)."""
    rows: dict[str, list[float]] = {k: [] for k in
                                    ("meta_action", "critical_class", "view", "distance_error_m", "parsed",
                                     "fallback", "disagree")}  # fmt: skip
    for s, d in zip(samples, dialogues, strict=True):
        answers = d.answers()
        cls, view, dist = read_identification(answers[0] if answers else "")
        truth = oracle_class(s)
        both = cls not in (None, "none") and truth != "none"
        rows["meta_action"].append(float(d.meta_action.name == s.label["meta_action"]))
        rows["critical_class"].append(float(cls == truth))
        rows["view"].append(float(view == s.label["critical_view"]) if both else np.nan)
        err = abs(dist - s.label["critical_distance_m"]) if both and dist is not None else np.nan
        rows["distance_error_m"].append(err)
        rows["parsed"].append(float(d.parsed and not d.fallback))
        rows["fallback"].append(float(d.fallback))
        rows["disagree"].append(float(d.choice["free"] != d.choice["constrained"]) if d.choice else np.nan)
    return {k: np.array(v, np.float64) for k, v in rows.items()}


def confusions(samples: list[Sample], dialogues: list[Dialogue]) -> tuple[dict[str, int], dict[str, int]]:
    """Counts of "truth->answer" for the meta-action and for the critical class ("None": unread)."""
    meta, cls = Counter(), Counter()
    for s, d in zip(samples, dialogues, strict=True):
        meta[f"{s.label['meta_action']}->{d.meta_action.name}"] += 1
        answered = read_identification((d.answers() or [""])[0])[0]
        cls[f"{oracle_class(s)}->{answered}"] += 1
    return dict(sorted(meta.items())), dict(sorted(cls.items()))


def per_meta_action(confusion: dict[str, int]) -> dict[str, dict[str, int]]:
    """Per meta-action, from a "truth->answer" confusion: oracle moments, answers given, and right ones
    (recall = right / moments; precision = right / answered). SLOW recall is what a policy brakes on."""
    out = {a: {"moments": 0, "answered": 0, "right": 0} for a in MetaAction.__members__}
    for key, n in confusion.items():
        truth, answer = key.split("->")
        out[truth]["moments"] += n
        out[answer]["answered"] += n
        out[truth]["right"] += n if truth == answer else 0
    return out


def model_size(backend: VLMBackend, model: str) -> dict[str, Any]:
    """Parameters and bytes on disk of an hf model (zeros for the seg reasoner)."""
    net = getattr(backend, "model", None)
    params = sum(p.numel() for p in net.parameters()) if net is not None else 0
    folder = Path(model)
    disk = sum(f.stat().st_size for f in folder.glob("*.safetensors")) if folder.is_dir() else 0
    return {"parameters": int(params), "disk_mb": round(disk / 2**20, 2)}


def evaluate(model: str, data: Path | str, cfg: EvalConfig = EvalConfig()) -> dict[str, Any]:
    """The report of `model` (seg or an hf model) on one split of a dataset."""
    import torch

    manifest = read_manifest(data)  # not a dataset folder: say what is missing
    reasoner = manifest_reasoner(manifest)
    samples = load_samples(data, cfg.split)
    if cfg.max_samples:
        samples = samples[: cfg.max_samples]
    if not samples:
        raise ValueError(f"{data}: no samples in split {cfg.split!r}")
    threads = torch.get_num_threads()
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    try:
        backend = make_eval_backend(model, cfg, reasoner)
        dialogues, seconds = run_backend(backend, samples, cfg.batch_size)
    finally:
        torch.set_num_threads(threads)
    outcomes = per_sample(samples, dialogues)
    groups = [s.episode for s in samples]
    metrics = {k: grouped_bootstrap_ci(v, groups, cfg.n_resamples) for k, v in outcomes.items()}
    meta_confusion, class_confusion = confusions(samples, dialogues)
    stats = backend.stats
    report = {
        "model": model, "data": str(data), "split": cfg.split, "moments": len(samples),
        "labels_reasoner": reasoner,
        "episodes": len(set(groups)), "metrics": metrics,
        "chance_meta_action": max(Counter(s.label["meta_action"] for s in samples).values()) / len(samples),
        "dialogues_per_s": len(samples) / seconds if seconds > 0 else float("inf"),
        "batch_size": cfg.batch_size, "threads": cfg.threads, "size": model_size(backend, model),
        "confusion": meta_confusion,
        "per_meta_action": per_meta_action(meta_confusion),
        "class_confusion": class_confusion,
        "backend_stats": {"queries": stats.queries, "fallbacks": stats.fallbacks, "unparsed": stats.unparsed,
                          "constrained": stats.constrained, "disagreements": stats.disagreements},
    }  # fmt: skip
    backend.close()
    return report


def report_markdown(report: dict[str, Any]) -> str:
    """The report as a small Markdown table (mean [95 % CI over episodes])."""
    lines = [f"# {report['model']} on {report['split']} ({report['moments']} moments, "
             f"{report['episodes']} episodes)", "", "| measure | mean [95% CI] |", "|---|---|"]  # fmt: skip
    for k, (m, lo, hi) in report["metrics"].items():
        lines.append(f"| {k} | {m:.3f} [{lo:.3f}, {hi:.3f}] |" if np.isfinite(m) else f"| {k} | n/a |")
    lines += [
        f"| majority-class meta-action rate | {report['chance_meta_action']:.3f} |",
        f"| dialogues/s (batch {report['batch_size']}, {report['threads']} thread) | "
        f"{report['dialogues_per_s']:.1f} |",
        f"| parameters | {report['size']['parameters']:,} ({report['size']['disk_mb']} MB) |",
    ]
    lines += ["", "| meta-action | moments | right (recall) | answered (precision) |", "|---|---|---|---|"]
    for action, c in report.get("per_meta_action", {}).items():
        recall = f"{c['right'] / c['moments']:.2f}" if c["moments"] else "n/a"
        precision = f"{c['right'] / c['answered']:.2f}" if c["answered"] else "n/a"
        row = f"| {action} | {c['moments']} | {c['right']} ({recall}) | {c['answered']} ({precision}) |"
        lines.append(row)
    return "\n".join(lines) + "\n"
