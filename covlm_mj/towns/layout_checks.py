"""Geometric checks of a town's road layout that the schema's types cannot express: distinct nodes,
roads with length, and roads that overlap or cross without meeting at a node. Each problem is one line
naming the roads or nodes and where."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from shapely import LineString, STRtree

MIN_NODE_GAP_M = 1.0  # two nodes closer than this are one place: roads must share the node instead
MIN_SEGMENT_M = 0.01  # consecutive points of a road closer than this make a zero-length piece
JUNCTION_CLEARANCE_M = 12.0  # near a shared node, roads come close by design (the junction area)


def coincident_nodes(nodes: Mapping[str, Sequence[float]]) -> str | None:
    """The first pair of nodes closer than MIN_NODE_GAP_M, as an error message, or None."""
    names = list(nodes)
    if len(names) < 2:
        return None
    xy = np.asarray([nodes[n] for n in names], float)
    order = np.argsort(xy[:, 0])
    for k, i in enumerate(order):
        for j in order[k + 1 :]:
            if xy[j, 0] - xy[i, 0] >= MIN_NODE_GAP_M:
                break
            if np.hypot(*(xy[j] - xy[i])) < MIN_NODE_GAP_M:
                a, b = sorted((names[i], names[j]))
                return (
                    f"nodes {a!r} and {b!r} are at the same place ({list(xy[i])}): roads meet only at a "
                    "shared node, so use one node"
                )
    return None


def degenerate_piece(points: Sequence[Sequence[float]]) -> int | None:
    """Index of the first point that coincides with the one before it (a zero-length piece), or None."""
    xy = np.asarray(points, float)
    gaps = np.hypot(*np.diff(xy, axis=0).T)
    bad = np.flatnonzero(gaps < MIN_SEGMENT_M)
    return int(bad[0]) + 1 if len(bad) else None


def _trimmed(line: LineString, trim_start: float, trim_end: float) -> LineString | None:
    """The line without its first `trim_start` and last `trim_end` metres (None if nothing is left)."""
    from shapely.ops import substring

    if line.length <= trim_start + trim_end + 1e-6:
        return None
    return substring(line, trim_start, line.length - trim_end)


def overlapping_roads(
    roads: Sequence[tuple[str, str, str, Sequence[Sequence[float]], float]],
) -> str | None:
    """The first pair of roads whose carriageways overlap away from the nodes they share, or None.

    `roads` holds (id, from node, to node, centre-line points, half width). Near a node both roads touch,
    closeness is the junction's business; elsewhere two roads closer than the sum of their half widths
    overlap (or cross without a junction), which the lane network cannot represent.
    """
    lines = [LineString(points) for _, _, _, points, _ in roads]
    tree = STRtree(lines)
    for i, (id_a, a0, a1, _, half_a) in enumerate(roads):
        reach = lines[i].buffer(half_a + max(r[4] for r in roads))
        for j in sorted(int(k) for k in tree.query(reach)):
            if j <= i:
                continue
            id_b, b0, b1, _, half_b = roads[j]
            shared = {a0, a1} & {b0, b1}
            clear = max(JUNCTION_CLEARANCE_M, 2.5 * (half_a + half_b))
            trim_a = (clear if a0 in shared else 0.0, clear if a1 in shared else 0.0)
            trim_b = (clear if b0 in shared else 0.0, clear if b1 in shared else 0.0)
            la, lb = _trimmed(lines[i], *trim_a), _trimmed(lines[j], *trim_b)
            if la is None or lb is None:
                continue
            gap = la.distance(lb)
            if gap < half_a + half_b:
                at = _closest_point(la, lb)
                return (
                    f"roads {id_a!r} and {id_b!r} overlap or cross away from a shared node (centre lines "
                    f"{gap:.1f} m apart near [{at[0]:.1f}, {at[1]:.1f}], carriageways need "
                    f"{half_a + half_b:.1f} m): join them at a node or move one"
                )
    return None


def _closest_point(a: LineString, b: LineString) -> tuple[float, float]:
    from shapely.ops import nearest_points

    p, _ = nearest_points(a, b)
    return (p.x, p.y)
