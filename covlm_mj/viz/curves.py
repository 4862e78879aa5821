"""Training curves like the paper's Fig. 4: episode reward, speed and survived distance against steps."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

CURVES = (
    ("reward", "episode reward"),
    ("speed_mean", "speed (km/h)"),
    ("distance_m", "survived distance (m)"),
)


def read_episodes(path: Path) -> dict[str, np.ndarray]:
    """The episode CSV of a run as arrays per column (numeric columns only)."""
    with Path(path).open(newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    out = {}
    for key in rows[0]:
        try:
            out[key] = np.array([float(r[key]) for r in rows])
        except ValueError:
            continue
    return out


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average (the first points average what exists so far)."""
    if len(values) == 0:
        return values
    c = np.cumsum(np.insert(values.astype(float), 0, 0.0))
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def plot_training_curves(runs: Sequence[tuple[str, Path]], out: Path, window: int = 20) -> Path:
    """One PNG with the three panels; `runs` = (label, episodes.csv) pairs, overlaid."""
    fig, axes = _panels()
    for label, path in runs:
        data = read_episodes(path)
        if not data:
            continue
        order = np.argsort(data["timesteps"], kind="stable")
        steps = data["timesteps"][order]
        for ax, (key, _) in zip(axes, CURVES, strict=True):
            ax.plot(steps, smooth(data[key][order], window), label=label)
    return _save(fig, axes, out)


def seed_band(paths: Sequence[Path], key: str, window: int, points: int = 100) -> tuple[np.ndarray, ...]:
    """(steps, mean, low, high) of one column over several seeds' episode CSVs: each seed's smoothed
    curve is resampled on a common step grid up to the shortest run, then mean and min-max across seeds."""
    curves = []
    for path in paths:
        data = read_episodes(path)
        if data and len(data["timesteps"]):
            order = np.argsort(data["timesteps"], kind="stable")
            curves.append((data["timesteps"][order], smooth(data[key][order], window)))
    if not curves:
        return (np.empty(0),) * 4
    end = min(steps[-1] for steps, _ in curves)
    start = max(steps[0] for steps, _ in curves)
    grid = np.linspace(start, end, points) if end > start else np.array([end])
    stack = np.array([np.interp(grid, steps, values) for steps, values in curves])
    return grid, stack.mean(axis=0), stack.min(axis=0), stack.max(axis=0)


def plot_seed_bands(groups: dict[str, Sequence[Path]], out: Path, window: int = 20) -> Path:
    """The paper's Fig. 4 with seeds: one line per method (mean over its runs) and a min-max band, in
    the three panels of `plot_training_curves`; the file type follows `out`'s suffix (PNG or SVG)."""
    fig, axes = _panels()
    for label, paths in groups.items():
        for ax, (key, _) in zip(axes, CURVES, strict=True):
            steps, mean, lo, hi = seed_band(paths, key, window)
            if len(steps):
                (line,) = ax.plot(steps, mean, label=f"{label} ({len(paths)} seeds)")
                ax.fill_between(steps, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
    return _save(fig, axes, out, legend_size=8)


def _panels():
    """A figure with the three panels of CURVES, side by side (headless backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(1, 3, figsize=(15, 4))


def _save(fig, axes, out: Path, legend_size: float | None = None) -> Path:
    """Title and grid the panels, add the legend, write `out` (type by suffix) and close the figure."""
    import matplotlib.pyplot as plt

    for ax, (_, title) in zip(axes, CURVES, strict=True):
        ax.set_xlabel("environment steps")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=legend_size)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def plot_loss_curve(history: Sequence[dict], out: Path) -> Path:
    """A VLM training run's token loss (per batch, its running mean, the validation loss) on a log scale;
    `history`: metrics.csv's rows (step, loss, val_loss)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([h["step"] for h in history])
    loss = np.array([h["loss"] for h in history])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(steps, loss, alpha=0.35, label="train (batch)")
    k = max(1, len(loss) // 20)
    ax.plot(steps[k - 1 :], np.convolve(loss, np.ones(k) / k, mode="valid"), label=f"train (mean of {k})")
    val = [(h["step"], h["val_loss"]) for h in history if h["val_loss"] is not None]
    if val:
        ax.plot(*zip(*val, strict=True), "o-", label="val")
    ax.set(xlabel="step", ylabel="token loss", yscale="log", title="CO-CoT VLM training")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=100, format="png")
    plt.close(fig)
    return out
