"""A picture of a town's lane graph (matplotlib): road lanes, junction connectors, junction centres and
the direction of travel, to check an imported or generated town against its source map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from covlm_mj.towns.registry import Town

ROAD_COLOR, CONNECTOR_COLOR, JUNCTION_COLOR = "tab:blue", "tab:orange", "red"


def save_lane_graph(town: Town, out: Path | str, size_in: float = 10.0) -> Path:
    """Write the lane graph of `town` as a PNG: every lane's centre line (road lanes blue, junction
    connectors and ring lanes orange) with an arrow at its middle, and each junction's centre in red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    net = town.network
    fig, ax = plt.subplots(figsize=(size_in, size_in))
    counts = {"road": 0, "other": 0}
    for lane in net.lanes:
        pts = lane.centerline.points
        road = lane.kind == "road"
        counts["road" if road else "other"] += 1
        ax.plot(pts[:, 0], pts[:, 1], color=ROAD_COLOR if road else CONNECTOR_COLOR, lw=1.0)
        if road and lane.length > 10.0:
            mid, ahead = lane.centerline.point_at([lane.length / 2, lane.length / 2 + 1.0])
            ax.annotate("", ahead, mid, arrowprops={"arrowstyle": "->", "lw": 0.8})
    centres = np.array([j.center for j in net.junctions.values() if j.kind not in ("bend", "dead_end")])
    if len(centres):
        ax.scatter(centres[:, 0], centres[:, 1], s=8, color=JUNCTION_COLOR, zorder=3)
    ax.set_aspect("equal")
    ax.set_title(
        f"{town.name}: lane graph ({counts['road']} road lanes blue, {counts['other']} junction connectors "
        f"orange, {len(centres)} junctions red)",
        fontsize=9,
    )
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return out
