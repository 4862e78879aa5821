"""The field's statistics across training seeds, by rliable (Agarwal et al., 2021): IQM, mean, median and
optimality gap with stratified-bootstrap CIs, the probability of improvement, and performance profiles.

rliable's unit is a run's score on a task. Here a run is one trained model (a training seed), a task is a
town (the evaluation condition) and the score is the run's metric there (SR by default: its success over
the town's eval routes), as rliable's own Atari scores are a run's mean return per game. Routes are not
tasks: a route's success is 0 or 1, and the IQM of 0/1 values is itself 0 or 1. Per town the statistics
are over that town's runs (one task); `pooled` takes every town that all compared runs were evaluated on,
and `held-out pool` those of them in the held-out pool (`evaluation.heldout`: the unseen town left out).
rliable's median is the median over tasks of the runs' mean, so per town it equals the mean; the IQM (the
mean of the middle half of all run x task scores) is the one robust to a bimodal method's failed seeds.
"""

from __future__ import annotations

import contextlib
import json
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from covlm_mj.atomic import atomic_write
from covlm_mj.evaluation.heldout import POOLED_TOWN, pooled_towns
from covlm_mj.evaluation.results import Result
from covlm_mj.evaluation.runner import scripted_driver
from covlm_mj.evaluation.stats import format_interval
from covlm_mj.viz.eval_plots import town_label

AGGREGATES = ("IQM", "mean", "median", "optimality gap")
POOLED = "pooled"
HELDOUT_POOL = "held-out pool"
IMPROVES = " > "  # "COVLM-RL > RL": the key of P(COVLM-RL > RL)


@dataclass(frozen=True)
class RliableConfig:
    """What the statistics read and how rliable resamples."""

    metric: str = "SR"  # a metrics.json key in [0, 1] (SR, RC, ...; the optimality gap is to 1)
    reps: int = 2000  # bootstrap replicates
    seed: int = 0  # rliable's random state: the same results give the same intervals
    level: float = 0.95
    taus: int = 21  # performance-profile thresholds in [0, 1]


def _aggregate(scores: np.ndarray) -> np.ndarray:
    from rliable import metrics

    return np.array(
        [
            metrics.aggregate_iqm(scores),
            metrics.aggregate_mean(scores),
            metrics.aggregate_median(scores),
            metrics.aggregate_optimality_gap(scores),
        ]
    )


@contextlib.contextmanager
def _global_seed(seed: int) -> Iterator[None]:
    """numpy's global RNG seeded for the block, then restored: rliable's StratifiedBootstrap draws its run
    indices from it whatever random_state it is given (rliable 1.2)."""
    saved = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(saved)


def run_scores(
    results: Sequence[Result], cfg: RliableConfig, label: Callable[[dict[str, Any]], str]
) -> dict[str, dict[str, dict[str, float]]]:
    """Town -> method label -> run -> the run's score; pooled held-out rows are not a task, and a scripted
    driver (the expert) is a reference, not a method with seeds."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for _, m in results:
        if m["town"] != POOLED_TOWN and cfg.metric in m and not scripted_driver(m["run"]):
            run = m.get("run_dir") or m["run"]
            out.setdefault(m["town"], {}).setdefault(label(m), {})[run] = float(m[cfg.metric])
    return out


def score_matrices(per_town: dict[str, dict[str, dict[str, float]]]) -> dict[str, dict[str, np.ndarray]]:
    """Task set (a town, `pooled` or `held-out pool`) -> label -> (runs, towns) scores; pooled: the towns
    every run of every label was evaluated on; the held-out pool: those of them in the pool (no pooled
    entry unless there are two such towns)."""
    out = {
        town: {k: np.array(list(v.values()))[:, None] for k, v in by.items()} for town, by in per_town.items()
    }
    labels = list(dict.fromkeys(k for by in per_town.values() for k in by))
    runs = {k: set().union(*(set(by.get(k, {})) for by in per_town.values())) for k in labels}
    towns = [t for t, by in per_town.items() if all(set(by.get(k, {})) == runs[k] for k in labels)]
    pool = set(pooled_towns())
    for name, chosen in ((POOLED, towns), (HELDOUT_POOL, [t for t in towns if t in pool])):
        if len(chosen) > 1 and (name == POOLED or len(chosen) < len(towns)):
            out[name] = {
                k: np.array([[per_town[t][k][r] for t in chosen] for r in sorted(runs[k])]) for k in labels
            }
    return out


def _intervals(points: dict[str, Any], cis: dict[str, Any], k: int) -> dict[str, list[float]]:
    return {
        key: [float(np.ravel(points[key])[k]), *(float(b) for b in np.ravel(cis[key][:, k]))]
        for key in points
    }


def task_statistics(
    scores: dict[str, np.ndarray], cfg: RliableConfig, pairs: Sequence[tuple[str, str]]
) -> dict[str, Any]:
    """rliable's aggregates (point, lo, hi) per label, P(x > y) for each pair, and each label's
    performance profile (fraction of run scores above tau, with its CI)."""
    from rliable import library as rly

    state = np.random.RandomState(cfg.seed)
    common = {"reps": cfg.reps, "confidence_interval_size": cfg.level}
    points, cis = rly.get_interval_estimates(scores, _aggregate, random_state=state, **common)
    methods = {
        k: {
            "runs": int(scores[k].shape[0]),
            **{a: _intervals(points, cis, i)[k] for i, a in enumerate(AGGREGATES)},
        }
        for k in scores
    }
    improvement = {}
    if pairs:
        from rliable import metrics

        paired = {f"{x}{IMPROVES}{y}": (scores[x], scores[y]) for x, y in pairs}
        p, ci = rly.get_interval_estimates(
            paired, metrics.probability_of_improvement, random_state=state, **common
        )
        improvement = {key: [float(p[key]), *(float(b) for b in np.ravel(ci[key]))] for key in paired}
    taus = np.linspace(0.0, 1.0, cfg.taus)
    # create_performance_profile's own bootstrap takes no random state: its profile function, seeded here
    profile, profile_ci = rly.get_interval_estimates(
        scores, lambda x: rly.score_distributions(x, taus), random_state=state, **common
    )
    profiles = {
        k: {
            "tau": taus.tolist(),
            "fraction": profile[k].tolist(),
            "lo": profile_ci[k][0].tolist(),
            "hi": profile_ci[k][1].tolist(),
        }
        for k in scores
    }
    return {"methods": methods, "improvement": improvement, "profiles": profiles}


def improvement_pairs(labels: Sequence[str], first: str | None = None) -> list[tuple[str, str]]:
    """P(x > y) pairs: `first` (or the first label that ends with it, as `lights COVLM-RL` does; else the
    first label) against each other label."""
    if len(labels) < 2:
        return []
    x = next((lab for lab in labels if first and (lab == first or lab.endswith(f" {first}"))), labels[0])
    return [(x, y) for y in labels if y != x]


def rliable_summary(
    results: Sequence[Result],
    cfg: RliableConfig | None = None,
    label: Callable[[dict[str, Any]], str] = lambda m: m["method"],
    first: str | None = None,
) -> dict[str, Any] | None:
    """The statistics per town and pooled, as metrics.json keeps them; None when no method has two runs on
    a town (an interval over one run says nothing)."""
    cfg = cfg or RliableConfig()
    per_town = run_scores(results, cfg, label)
    if not any(len(runs) > 1 for by in per_town.values() for runs in by.values()):
        return None
    tasks = {}
    with warnings.catch_warnings(), _global_seed(cfg.seed):
        warnings.filterwarnings("ignore", "random_state is deprecated", FutureWarning)  # arch's, to rliable
        for task, scores in score_matrices(per_town).items():
            tasks[task] = task_statistics(scores, cfg, improvement_pairs(list(scores), first))
    return {
        "library": "rliable",
        "metric": cfg.metric,
        "task": "town (a run's score: its metric over the town's routes)",
        "reps": cfg.reps,
        "seed": cfg.seed,
        "level": cfg.level,
        "tasks": tasks,
    }


def aggregate_rows(summary: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the aggregates table: per task set and method, the runs and each aggregate."""
    header = ["town", "method", "runs", *AGGREGATES]
    rows = [
        [_town(task), label, str(s["runs"]), *(interval_text(s[a]) for a in AGGREGATES)]
        for task, t in summary["tasks"].items()
        for label, s in t["methods"].items()
    ]
    return header, rows


def improvement_rows(summary: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of P(x > y) per task set."""
    rows = [
        [_town(task), pair, interval_text(v)]
        for task, t in summary["tasks"].items()
        for pair, v in t["improvement"].items()
    ]
    return ["town", "comparison", "P(x > y)"], rows


def write_rliable(out_dir: Path, summary: dict[str, Any] | None) -> list[Path]:
    """rliable.json (the summary) and rliable.md (its tables), atomically; nothing without a summary."""
    if summary is None:
        return []
    paths = [out_dir / "rliable.json", out_dir / "rliable.md"]
    lines = [
        f"rliable ({summary['metric']}; runs are training seeds, a task is a town; "
        f"{summary['reps']} stratified-bootstrap replicates, {summary['level']:.0%} CIs):",
        "",
    ]
    for header, rows in (aggregate_rows(summary), improvement_rows(summary)):
        if rows:
            lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            lines += ["| " + " | ".join(r) + " |" for r in rows] + [""]
    atomic_write(paths[0], lambda p: Path(p).write_text(json.dumps(summary, indent=2)))
    atomic_write(paths[1], lambda p: Path(p).write_text("\n".join(lines)))
    return paths


def _town(task: str) -> str:
    return task if task in (POOLED, HELDOUT_POOL) else town_label(task)


def interval_text(interval: Sequence[float]) -> str:
    """A summary's [point, lo, hi] as table text, `point [lo, hi]`."""
    return format_interval((interval[0], interval[1], interval[2]))
