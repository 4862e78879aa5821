"""The paper's Fig. 5: the evaluation metrics per method as bars with 95% CI error bars, towns beside."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from covlm_mj.env.metrics import METRIC_COLUMNS
from covlm_mj.towns.registry import ALIASES

METHOD_NAMES = {"rl": "RL", "mrl": "M-RL", "covlm": "COVLM-RL", "expert": "Expert"}
METRIC_TITLES = {
    "SR": "SR success rate",
    "TD": "TD total distance (m)",
    "AD": "AD average distance (m)",
    "RC": "RC route completion",
    "SM": "SM speed mean (km/h)",
    "SS": "SS speed std (km/h)",
    "CDM": "CDM centre dev. mean (m)",
    "CDS": "CDS centre dev. std (m)",
    "RM": "RM reward mean",
    "RS": "RS reward std",
}


def town_label(town: str) -> str:
    """`town03 (unseen)` for a town with an alias, else the name."""
    alias = next((a for a, t in ALIASES.items() if t == town), None)
    return f"{town} ({alias})" if alias else town


def plot_metrics(groups: Sequence[dict[str, Any]], out: Path) -> Path:
    """One figure (PNG or SVG by suffix), a panel per metric: a bar per method in each town, error bars = CIs.

    `groups` are `eval_results.method_groups` entries (method, town, metric means and `ci` [lo, hi])."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    towns = list(dict.fromkeys(g["town"] for g in groups))
    methods = list(dict.fromkeys(g["method"] for g in groups))
    by_key = {(g["method"], g["town"]): g for g in groups}
    width = 0.8 / max(len(methods), 1)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(2, 5, figsize=(4.0 * 5, 3.4 * 2))
    for ax, column in zip(axes.flat, METRIC_COLUMNS, strict=True):
        for j, method in enumerate(methods):
            xs, means, errs = [], [], []
            for i, town in enumerate(towns):
                g = by_key.get((method, town))
                if g is None:
                    continue
                lo, hi = g["ci"][column]
                xs.append(i + (j - (len(methods) - 1) / 2) * width)
                means.append(g[column])
                errs.append((max(g[column] - lo, 0.0), max(hi - g[column], 0.0)))
            if xs:
                yerr = np.array(errs).T
                label = METHOD_NAMES.get(method, method)
                ax.bar(xs, means, width, yerr=yerr, capsize=3, color=colors[j % len(colors)], label=label)
        ax.set_xticks(range(len(towns)), [town_label(t) for t in towns])
        ax.set_title(METRIC_TITLES[column], fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="upper center", ncol=len(labels), frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90, format=out.suffix.lstrip(".") or "png")
    plt.close(fig)
    return out
