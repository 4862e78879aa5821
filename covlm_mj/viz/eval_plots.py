"""The paper's Fig. 5: the evaluation metrics per method and town as small multiples, bars with 95% CIs."""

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


COLUMNS_PER_ROW = 5  # metrics side by side: 5 panels of ~280 px fit a 1400 px page


def plot_metrics(groups: Sequence[dict[str, Any]], out: Path) -> Path:
    """The paper's Fig. 5 as small multiples (PNG or SVG by suffix): a panel per metric and town, each a
    horizontal bar per method with its 95% CI, so that the method names stay legible with many variants.

    `groups` are `eval_results.method_groups` entries (method, town, metric means and `ci` [lo, hi])."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    towns = list(dict.fromkeys(g["town"] for g in groups))
    methods = list(dict.fromkeys(g["method"] for g in groups))
    by_key = {(g["method"], g["town"]): g for g in groups}
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    blocks = -(-len(METRIC_COLUMNS) // COLUMNS_PER_ROW)
    rows = blocks * len(towns)
    panel_h = 1.1 + 0.24 * len(methods)
    fig, axes = plt.subplots(
        rows, COLUMNS_PER_ROW, figsize=(15.5, panel_h * rows + 0.4), squeeze=False, sharey=True
    )
    ys = np.arange(len(methods))[::-1]  # the first method on top
    for t, town in enumerate(towns):
        for k, column in enumerate(METRIC_COLUMNS):
            ax = axes[t * blocks + k // COLUMNS_PER_ROW, k % COLUMNS_PER_ROW]
            for j, method in enumerate(methods):
                g = by_key.get((method, town))
                if g is None:
                    continue
                lo, hi = g["ci"][column]
                err = [[max(g[column] - lo, 0.0)], [max(hi - g[column], 0.0)]]
                ax.barh(ys[j], g[column], 0.7, xerr=err, capsize=2, color=colors[j % len(colors)])
            ax.set_yticks(ys, [METHOD_NAMES.get(m, m) for m in methods], fontsize=8)
            ax.set_title(f"{METRIC_TITLES[column]}\n{town_label(town)}", fontsize=9)
            ax.tick_params(axis="x", labelsize=8)
            ax.grid(axis="x", alpha=0.3)
        for k in range(len(METRIC_COLUMNS), blocks * COLUMNS_PER_ROW):
            axes[t * blocks + k // COLUMNS_PER_ROW, k % COLUMNS_PER_ROW].axis("off")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90, format=out.suffix.lstrip(".") or "png")
    plt.close(fig)
    return out
