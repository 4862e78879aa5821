"""Per-town lane arrays for the traffic model: 1 m resampled centrelines, junction conflicts, lane flags.

Built once per :class:`~covlm_mj.towns.network.RoadNetwork` (cached) so that the per-step traffic update is
pure array indexing. Lane index ``n_lanes`` is a dummy lane (never on a path, never a leader) that unused
vehicle slots sit on.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from covlm_mj.towns.geometry import Polyline
from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.routing import narrowed_lanes

RESAMPLE_STEP = 1.0  # m between stored centreline points
CONFLICT_DISTANCE = 3.0  # m: junction lanes whose centrelines come this close conflict
MAX_SIBLINGS = 4
NO_CONFLICT = -np.inf
GRID_REACH = 4.0  # m: the largest radius a grid query may ask for (the ego: 1.5 + 2.2 m)


@dataclass
class LaneTable:
    """Flat arrays over all lanes of a network (index ``n`` = the dummy lane)."""

    n: int
    pts: np.ndarray  # (T, 2) resampled centreline points of every lane, lane after lane
    hdg: np.ndarray  # (T,) vertex headings, unwrapped within a lane
    off: np.ndarray  # (n + 1,) index of each lane's first point
    nseg: np.ndarray  # (n + 1,) segments per lane
    inv_ds: np.ndarray  # (n + 1,) 1 / segment length (uniform within a lane)
    length: np.ndarray  # (n + 1,) lane length (m); the dummy lane is 'infinitely' long
    speed_limit: np.ndarray  # (n + 1,) m/s
    min_radius: np.ndarray  # (n + 1,) smallest turn radius along the lane (m; large when straight)
    width: np.ndarray  # (n + 1,)
    is_road: np.ndarray  # (n + 1,) bool: a road lane (not a connector / ring / dummy)
    in_junction: np.ndarray  # (n + 1,) bool: a connector or ring lane
    avoid: np.ndarray  # (n + 1,) bool: narrowed by a construction zone (or leads only there)
    merge_target: np.ndarray  # (n + 1,) bool: more than one lane leads into this one
    successors: list[np.ndarray]  # per lane (empty for the dummy)
    clear_s: np.ndarray  # (n + 1, n + 1): s on lane a past which a's rear no longer blocks lane b
    has_conflict: np.ndarray  # (n + 1,) bool: entering this lane needs the junction rule
    siblings: np.ndarray  # (n + 1, MAX_SIBLINGS) lanes sharing this lane's start (pad: n)
    sibling_overlap: np.ndarray  # (n + 1, MAX_SIBLINGS) s up to which the sibling overlaps this lane
    adjacent: np.ndarray  # (n + 1, 2) parallel lane to the left / right (same road and direction), or -1
    xyh: np.ndarray  # (T, 3) x, y, heading of each point (one gather for a pose)
    dxyh: np.ndarray  # (T, 3) difference to the next point of the lane (0 at a lane's last point)
    pt_lane: np.ndarray  # (T,) lane of each stored point
    pt_s: np.ndarray  # (T,) arc length of each stored point on its lane
    grid: PointGrid | None = None
    kernel_arrays: tuple | None = None  # packed copies for the traffic kernels (state.table_arrays)

    def locate(self, lane: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(xy (N, 2), heading (N,)) at arc length s of each lane (linear interpolation, clamped)."""
        u = np.clip(s, 0.0, None) * self.inv_ds[lane]
        k = np.minimum(u.astype(np.intp), self.nseg[lane] - 1)
        idx = self.off[lane] + k
        p = self.xyh[idx] + self.dxyh[idx] * (u - k)[:, None]
        return p[:, :2], p[:, 2]


@dataclass
class PointGrid:
    """Uniform grid over the lane points: cell k lists the points within `reach` of the cell (CSR)."""

    origin: tuple[float, float]
    cell: float
    shape: tuple[int, int]
    start: np.ndarray
    index: np.ndarray
    reach: float

    @staticmethod
    def build(pts: np.ndarray, cell: float = 4.0, reach: float = GRID_REACH) -> PointGrid:
        """Bins every point into each cell its `reach` box overlaps."""
        origin = pts.min(axis=0) - reach - cell
        nx, ny = (np.ceil((pts.max(axis=0) - origin + reach + cell) / cell)).astype(int)
        ids, owners = [], []
        steps = np.linspace(-reach, reach, int(np.ceil(2 * reach / cell)) + 1)
        for dx in steps:
            for dy in steps:
                c = np.floor((pts + (dx, dy) - origin) / cell).astype(int)
                ids.append(c[:, 0] * ny + c[:, 1])
                owners.append(np.arange(len(pts)))
        pairs = np.unique(np.stack([np.concatenate(ids), np.concatenate(owners)], axis=1), axis=0)
        start = np.searchsorted(pairs[:, 0], np.arange(nx * ny + 1))
        o = (float(origin[0]), float(origin[1]))
        return PointGrid(o, cell, (int(nx), int(ny)), start, pairs[:, 1].astype(np.intp), reach)

    def near(self, x: float, y: float) -> np.ndarray:
        """Indices (ascending) of the points in the cell of (x, y): all points within `reach` of it."""
        ix, iy = int((x - self.origin[0]) // self.cell), int((y - self.origin[1]) // self.cell)
        nx, ny = self.shape
        if not (0 <= ix < nx and 0 <= iy < ny):
            return self.index[:0]
        k = ix * ny + iy
        return self.index[self.start[k] : self.start[k + 1]]


def _min_radius(points: np.ndarray) -> float:
    seg = np.diff(points, axis=0)
    if len(seg) < 2:
        return 1e6
    h = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
    ds = np.linalg.norm(seg, axis=1)
    win = min(3, len(h) - 1)  # curvature over ~3 m, so one kinked vertex does not dominate
    dh = np.abs(h[win:] - h[:-win])
    dist = np.convolve(ds, np.ones(win), "valid")[: len(dh)]
    kappa = float(np.max(dh / np.maximum(dist, 1e-6))) if len(dh) else 0.0
    return 1.0 / max(kappa, 1e-6)


@lru_cache(maxsize=8)
def lane_table(network: RoadNetwork) -> LaneTable:
    """The (cached) :class:`LaneTable` of `network`."""
    lanes = network.lanes
    n = len(lanes)
    pts_list, hdg_list, off, nseg, inv_ds, length = [], [], [], [], [], []
    resampled: list[np.ndarray] = []
    start = 0
    for lane in lanes:
        cl = lane.centerline
        k = max(int(np.ceil(cl.length / RESAMPLE_STEP)), 1)
        p = cl.point_at(np.linspace(0.0, cl.length, k + 1))
        seg = np.diff(p, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        sh = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
        vh = np.r_[sh[0], 0.5 * (sh[:-1] + sh[1:]), sh[-1]]
        resampled.append(p)
        pts_list.append(p)
        hdg_list.append(vh)
        off.append(start)
        nseg.append(k)
        total = float(seg_len.sum())
        length.append(total)
        inv_ds.append(k / total)
        start += k + 1
    pts_list.append(np.zeros((2, 2)))  # the dummy lane
    hdg_list.append(np.zeros(2))
    off.append(start)
    nseg.append(1)
    inv_ds.append(1.0)
    length.append(1e12)
    pts = np.vstack(pts_list)
    hdg = np.concatenate(hdg_list)
    dpts, dhdg = np.zeros_like(pts), np.zeros_like(hdg)
    dpts[:-1], dhdg[:-1] = np.diff(pts, axis=0), np.diff(hdg)
    ends = np.asarray(off[1:]) - 1  # each lane's last point: no difference across lanes
    dpts[ends], dhdg[ends] = 0.0, 0.0

    def per_lane(values: list, dummy) -> np.ndarray:
        return np.asarray([*values, dummy])

    table = LaneTable(
        n=n,
        pts=pts,
        hdg=hdg,
        off=np.asarray(off, np.intp),
        nseg=np.asarray(nseg, np.intp),
        inv_ds=np.asarray(inv_ds),
        length=np.asarray(length),
        speed_limit=per_lane([lane.speed_limit_kmh / 3.6 for lane in lanes], 0.0),
        min_radius=per_lane([_min_radius(p) for p in resampled], 1e6),
        width=per_lane([lane.width for lane in lanes], 3.5),
        is_road=per_lane([lane.kind == "road" for lane in lanes], False),
        in_junction=per_lane([lane.kind != "road" for lane in lanes], False),
        avoid=np.zeros(n + 1, bool),
        merge_target=per_lane([len(lane.predecessors) > 1 for lane in lanes], False),
        successors=[np.asarray(lane.successors, np.intp) for lane in lanes] + [np.zeros(0, np.intp)],
        clear_s=np.full((n + 1, n + 1), NO_CONFLICT),
        has_conflict=np.zeros(n + 1, bool),
        siblings=np.full((n + 1, MAX_SIBLINGS), n, np.intp),
        sibling_overlap=np.full((n + 1, MAX_SIBLINGS), -np.inf),
        adjacent=np.full((n + 1, 2), -1, np.intp),
        xyh=np.column_stack([pts, hdg]),
        dxyh=np.column_stack([dpts, dhdg]),
        pt_lane=np.concatenate([np.full(k + 1, i) for i, k in enumerate(nseg)]).astype(np.intp),
        pt_s=np.concatenate([np.arange(k + 1) / inv for k, inv in zip(nseg, inv_ds, strict=True)]),
    )
    table.grid = PointGrid.build(pts[:-2])  # not the dummy lane's points
    _junction_conflicts(network, table, resampled)
    _siblings(network, table, resampled)
    _adjacent_and_avoided(network, table)
    return table


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point of polyline `a` to polyline `b`."""
    line = Polyline(b)
    rel = a[:, None, :] - line.points[None, :-1]
    t = np.clip(np.einsum("pqk,qk->pq", rel, line.seg_dir), 0.0, line.seg_len)
    return np.linalg.norm(rel - line.seg_dir[None] * t[..., None], axis=2).min(axis=1)


def _arc_length(points: np.ndarray) -> np.ndarray:
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]


def _junction_conflicts(network: RoadNetwork, t: LaneTable, pts: list[np.ndarray]) -> None:
    """clear_s[a, b] for junction lanes a, b of one junction whose centrelines come close.

    Lanes in sequence (b follows a) or fanning out of the same lane are not conflicts: car following
    (and the sibling overlap) handles them. Merging lanes (same successor) and crossing lanes are.
    """
    by_junction: dict[str, list[int]] = {}
    for lane in network.lanes:
        if lane.kind != "road" and lane.junction is not None:
            by_junction.setdefault(lane.junction, []).append(lane.index)
    lanes = network.lanes
    for members in by_junction.values():
        for a in members:
            for b in members:
                la, lb = lanes[a], lanes[b]
                if a == b or b in la.successors or a in lb.successors:
                    continue
                if set(la.predecessors) & set(lb.predecessors):
                    continue
                close = _distances(pts[a], pts[b]) < CONFLICT_DISTANCE
                if close.any():
                    t.clear_s[a, b] = float(_arc_length(pts[a])[close].max())
    t.has_conflict[:] = np.isfinite(t.clear_s).any(axis=0)


def _siblings(network: RoadNetwork, t: LaneTable, pts: list[np.ndarray]) -> None:
    """Lanes that leave the same lane (a junction's left / straight / right connectors) and how long their
    first metres overlap, so a car that has just turned off still counts as a leader for one going on."""
    for lane in network.lanes:
        sibs = set()
        for p in lane.predecessors:
            sibs.update(network.lanes[p].successors)
        sibs.discard(lane.index)
        for k, b in enumerate(sorted(sibs)[:MAX_SIBLINGS]):
            far = _distances(pts[lane.index], pts[b]) >= CONFLICT_DISTANCE
            run = int(np.argmax(far)) if far.any() else len(far)  # leading run of close points
            t.siblings[lane.index, k] = b
            t.sibling_overlap[lane.index, k] = float(_arc_length(pts[lane.index])[max(run - 1, 0)])


def _adjacent_and_avoided(network: RoadNetwork, t: LaneTable) -> None:
    for road in network.roads.values():
        for group in (road.forward, road.backward):
            for k, lane in enumerate(group):
                t.adjacent[lane, 0] = group[k - 1] if k > 0 else -1  # lane 0 is innermost (leftmost)
                t.adjacent[lane, 1] = group[k + 1] if k + 1 < len(group) else -1
    t.avoid[list(narrowed_lanes(network))] = True
    for _ in range(3):  # connectors that lead only to avoided lanes are avoided too
        for lane in network.lanes:
            succ = lane.successors
            if lane.kind != "road" and succ and all(t.avoid[s] for s in succ):
                t.avoid[lane.index] = True
