"""Bootstrap confidence intervals of the paper's metrics, over episodes and over training seeds.

Every metric of the table is a mean over episodes of one per-episode value (SR of success, RC of route
completion, SM of the episode's mean speed, ...), except TD, their sum of distances. One run: resample its
episodes with replacement (`N_RESAMPLES` times, seeded) and take the percentile interval of the metric.
Several runs of one method (training seeds): each replicate resamples the runs, then the episodes inside
each drawn run, and averages the runs' metrics; the point estimate is the mean of the runs' metrics.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from covlm_mj.env.metrics import METRIC_COLUMNS

N_RESAMPLES = 2000
LEVEL = 0.95
SEED = 0

#: metric -> the per-episode value it is the mean of (TD: the sum).
EPISODE_FIELDS: dict[str, str] = {
    "SR": "success",
    "TD": "distance_m",
    "AD": "distance_m",
    "RC": "route_completion",
    "SM": "speed_mean",
    "SS": "speed_std",
    "CDM": "cd_mean",
    "CDS": "cd_std",
    "RM": "reward_mean",
    "RS": "reward_std",
}
SUMMED = ("TD",)

Interval = tuple[float, float, float]  # mean, lo, hi


def _number(value: Any) -> float:
    """A per-episode value as a float (booleans as 0/1, also as read back from a CSV)."""
    if isinstance(value, str) and value.strip().lower() in ("true", "false"):
        return 1.0 if value.strip().lower() == "true" else 0.0
    return float(value)


def episode_matrix(episodes: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """(episodes, METRIC_COLUMNS) array of the per-episode value behind each metric."""
    if not episodes:
        raise ValueError("confidence intervals need at least one episode")
    return np.array([[_number(e[EPISODE_FIELDS[c]]) for c in METRIC_COLUMNS] for e in episodes], np.float64)


def _statistic(samples: np.ndarray, column: int) -> np.ndarray:
    """The metric of each row of resampled per-episode values (rows: replicates)."""
    if METRIC_COLUMNS[column] in SUMMED:
        return samples.sum(axis=-1)
    return samples.mean(axis=-1)


def _percentiles(replicates: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Percentile-method bounds along axis 0."""
    tail = 100.0 * (1.0 - level) / 2.0
    lo, hi = np.percentile(replicates, [tail, 100.0 - tail], axis=0)
    return lo, hi


def bootstrap_ci(
    values: Sequence[float] | np.ndarray,
    n_resamples: int = N_RESAMPLES,
    level: float = LEVEL,
    seed: int = SEED,
) -> Interval:
    """Mean of `values` and its percentile bootstrap interval."""
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 1 or len(x) == 0:
        raise ValueError(f"bootstrap_ci needs a non-empty 1-D sample, got shape {x.shape}")
    rng = np.random.default_rng(seed)
    reps = x[rng.integers(0, len(x), size=(n_resamples, len(x)))].mean(axis=1)
    lo, hi = _percentiles(reps, level)
    return float(x[None].mean(axis=1)[0]), float(lo), float(hi)


def bootstrap_metrics(
    runs: Sequence[np.ndarray],
    n_resamples: int = N_RESAMPLES,
    level: float = LEVEL,
    seed: int = SEED,
) -> dict[str, Interval]:
    """Metric -> (mean, lo, hi) over the runs' episode matrices (one run: over its episodes)."""
    if not runs or any(len(r) == 0 for r in runs):
        raise ValueError("confidence intervals need at least one run with at least one episode")
    rng = np.random.default_rng(seed)
    n_runs, n_cols = len(runs), len(METRIC_COLUMNS)
    picks = rng.integers(0, n_runs, size=(n_resamples, n_runs))
    total = np.zeros((n_resamples, n_cols))
    for j in range(n_runs):  # draw j of each replicate: a run, then its episodes, resampled afresh
        for r, x in enumerate(runs):
            rows = np.flatnonzero(picks[:, j] == r)
            if rows.size == 0:
                continue
            idx = rng.integers(0, len(x), size=(rows.size, len(x)))
            for c in range(n_cols):
                total[rows, c] += _statistic(x[idx, c], c)
    replicates = total / n_runs
    lo, hi = _percentiles(replicates, level)
    # the point estimate is computed exactly as a replicate is (a constant gives lo == mean == hi)
    point = np.zeros(n_cols)
    for x in runs:
        for c in range(n_cols):
            point[c] += _statistic(np.ascontiguousarray(x[:, c])[None], c)[0]
    point /= n_runs
    return {name: (float(point[c]), float(lo[c]), float(hi[c])) for c, name in enumerate(METRIC_COLUMNS)}


def episode_intervals(episodes: Sequence[Mapping[str, Any]], **kwargs: Any) -> dict[str, Interval]:
    """Metric -> (mean, lo, hi) over one run's episode dicts."""
    return bootstrap_metrics([episode_matrix(episodes)], **kwargs)


def seed_intervals(runs: Sequence[Sequence[Mapping[str, Any]]], **kwargs: Any) -> dict[str, Interval]:
    """Metric -> (mean, lo, hi) over several runs (training seeds) of one method: seeds, then episodes."""
    return bootstrap_metrics([episode_matrix(r) for r in runs], **kwargs)


def grouped_bootstrap_ci(
    values: np.ndarray, groups: Sequence[str], n: int = N_RESAMPLES, seed: int = SEED
) -> list[float]:
    """[mean, lo, hi]: the mean of the finite values and its 95 % percentile interval, resampling whole
    groups (the moments of one episode are not independent: a VLM's agreement resamples episodes)."""
    ok = np.isfinite(values)
    if not ok.any():
        return [float("nan")] * 3
    names = sorted(set(groups))
    index = {g: k for k, g in enumerate(names)}
    g = np.array([index[x] for x in groups])[ok]
    v = values[ok]
    sums, counts = np.bincount(g, v, len(names)), np.bincount(g, minlength=len(names)).astype(float)
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(names), (n, len(names)))
    reps = sums[draws].sum(1) / np.maximum(counts[draws].sum(1), 1)
    lo, hi = np.percentile(reps, [2.5, 97.5])
    return [float(v.mean()), float(lo), float(hi)]


def format_interval(interval: Interval, digits: int = 2) -> str:
    """`mean [lo, hi]`."""
    mean, lo, hi = interval
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def bootstrap_settings(n_resamples: int = N_RESAMPLES, level: float = LEVEL, seed: int = SEED) -> dict:
    """How the intervals were computed, for the results files."""
    return {"method": "percentile bootstrap", "resamples": n_resamples, "level": level, "seed": seed}
