"""rliable's figures of a `rliable_stats` summary, drawn by rliable's own plot_utils: the aggregates with
their CIs, the performance profiles and the probabilities of improvement, a panel per town (and pooled)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def _figure_module():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_aggregates(task: dict[str, Any], metric: str, out: Path) -> Path:
    """One town's IQM, mean, median and optimality gap per method, with their CIs."""
    from rliable import plot_utils

    plt = _figure_module()
    methods = task["methods"]
    names = [k for k in next(iter(methods.values())) if k != "runs"]  # IQM, mean, median, optimality gap
    points = {k: np.array([m[a][0] for a in names]) for k, m in methods.items()}
    cis = {k: np.array([[m[a][1] for a in names], [m[a][2] for a in names]]) for k, m in methods.items()}
    fig, _ = plot_utils.plot_interval_estimates(
        points,
        cis,
        metric_names=names,
        algorithms=list(methods),
        xlabel=metric,
        subfigure_width=3.0,
        xlabel_y_coordinate=-0.45,
    )
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def _panels(
    tasks: dict[str, Any], out: Path, draw: Callable[[Any, dict[str, Any]], None], width: float, height: float
) -> Path:
    plt = _figure_module()
    fig, axes = plt.subplots(1, len(tasks), figsize=(width * len(tasks), height), squeeze=False)
    for ax, (name, task) in zip(axes[0], tasks.items(), strict=True):
        draw(ax, task)
        ax.set_title(name, pad=16)
    fig.tight_layout()
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_profiles(summary: dict[str, Any], out: Path) -> Path:
    """The performance profiles (fraction of runs scoring above tau, with CI bands), a panel per town."""
    from rliable import plot_utils

    def draw(ax: Any, task: dict[str, Any]) -> None:
        profiles = task["profiles"]
        taus = np.array(next(iter(profiles.values()))["tau"])
        plot_utils.plot_performance_profiles(
            {k: np.array(p["fraction"]) for k, p in profiles.items()},
            taus,
            {k: (np.array(p["lo"]), np.array(p["hi"])) for k, p in profiles.items()},
            ax=ax,
            xlabel=rf"{summary['metric']} ($\tau$)",
            ylabel=r"fraction of runs $> \tau$",
            labelsize="medium",
            ticklabelsize="small",
        )
        ax.legend(ax.get_lines()[: len(profiles)], list(profiles), fontsize="small")  # lines, not bands

    return _panels(summary["tasks"], out, draw, 4.2, 3.4)


def plot_improvement(summary: dict[str, Any], out: Path) -> Path:
    """P(X > Y) with its CI for each compared pair, a panel per town."""
    from rliable import plot_utils

    tasks = {k: t for k, t in summary["tasks"].items() if t["improvement"]}

    def draw(ax: Any, task: dict[str, Any]) -> None:
        pairs = task["improvement"]
        plot_utils.plot_probability_of_improvement(
            {k: v[0] for k, v in pairs.items()},
            {k: np.array([v[1], v[2]]) for k, v in pairs.items()},
            pair_separator=" > ",
            ax=ax,
            labelsize="medium",
            ticklabelsize="small",
        )

    return _panels(tasks, out, draw, 4.6, 0.9 + 0.5 * max(len(t["improvement"]) for t in tasks.values()))
