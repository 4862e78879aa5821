"""Numba kernels of the NPC vehicle step (:mod:`covlm_mj.sim.traffic_step` is their only caller).

At ~20-40 vehicles the numpy version of the plan spent its time in numpy's fixed cost per call; these loops
do the same arithmetic one element at a time. They reproduce the numpy code bit for bit: every IEEE
operation in numpy's order, no fastmath (no reassociation, no contraction into FMAs), argmin = the first
minimum (a NaN counting as the minimum, as numpy's), maximum / minimum propagating NaN as numpy's do. Two
numpy calls are not plain IEEE arithmetic and need care:

* ``rel @ (c, s)`` (the ego's lane points, in :func:`plan_leaders`) is a BLAS gemv for two or more rows,
  whose kernel may fuse a multiply-add (OpenBLAS' Haswell / SkylakeX kernels compute
  ``fma(r0, c, r1 * s)``), and numpy's own loop for one row (``r0 * c + r1 * s``). :func:`dot2_modes`
  finds out once per process which formula this numpy/BLAS uses (by comparing with exact arithmetic) and
  the kernel follows it.
* ``np.arctan`` and ``np.power`` use SVML on AVX512 machines, which differs from libm in the last bit.
  They stay numpy calls in the Python caller: the lane-change part of the poses, and the IDM's free-road
  term when ``delta != 4`` (:func:`plan_leaders` + numpy + :func:`plan_finish` instead of :func:`plan`).
  ``np.cos`` / ``np.sin`` / ``np.sqrt`` of float64 are libm / IEEE on every numpy build, as ``math.*`` here.

Arrays come from the :class:`~covlm_mj.sim.traffic_state.TrafficState` and the
:class:`~covlm_mj.sim.lanetable.LaneTable` as they are (the vehicles' lane, s, half length and speed are the
first `pool` entries of the entry buffers, so the kernels take only the entry buffers). Compiled lazily on
first use and cached on disk (next to this file, else in numba's user-wide cache or NUMBA_CACHE_DIR); where
no cache location is writable they are compiled in memory every process.
"""

from __future__ import annotations

import math
import warnings
from fractions import Fraction
from functools import cache

import numba
import numpy as np
from numba.core import types
from numba.extending import intrinsic

from covlm_mj.sim.traffic_state import INVALID

INF = math.inf
LEAVING_SHARE = 0.6  # a lane-changing car blocks its old lane until this share of the change is driven
EGO_HALF_AXIS = 1.5  # the ego's footprint: a capsule of radius 1.1 m around its axis from -1.5 to 1.5 m
EGO_REACH = 2.2  # m from the ego's axis: a car's half width + the capsule radius + margin
PED_REACH = 1.8  # m from a pedestrian: a car's half width + 0.3 m radius + 0.6 m margin
EGO_ENTRY_HL = -1.1  # a hit point lies ~reach - ego radius (1.1 m) before the ego's body
PED_ENTRY_HL = -0.9  # ... and reach - radius - margin before a pedestrian (the margin is kept)
STOP_LINE_OFFSET = 1.0  # m before a junction lane's start where a waiting car's front stops
EGO_REACH_SQ, PED_REACH_SQ = EGO_REACH * EGO_REACH, PED_REACH * PED_REACH
HALF_INVALID = 0.5 * INVALID  # lane_offset_table entries below this are INVALID (lane not on the path)
AT_LINE_MIN_M = 4.0
AT_LINE_EXTRA_M = 2.0
GAP_FLOOR_M = 0.05  # the IDM's smallest gap
V0_FLOOR_MPS = 0.1  # the IDM's smallest desired speed
CAP_MARGIN_M = 0.2  # never drive closer than this to a leader in one plan


def _jit(fn):
    """njit(cache=True, nogil=True), or without the disk cache where numba finds no writable location
    (a read-only install without a user cache dir): numba raises at decoration time then."""
    try:
        return numba.njit(cache=True, nogil=True)(fn)
    except RuntimeError as e:  # "cannot cache function ...: no locator available"
        warnings.warn(f"traffic kernels compile without a disk cache: {e}", stacklevel=2)
        return numba.njit(nogil=True)(fn)


@intrinsic
def fma(typingctx, a, b, c):
    """a * b + c with one rounding (llvm.fma: the FMA instruction, or libm's fma without one)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return sig, codegen


def _exact_fma(a: float, b: float, c: float) -> float:
    return float(Fraction(a) * Fraction(b) + Fraction(c))  # int / int division rounds correctly


@cache
def dot2_modes() -> tuple[int, int]:
    """How numpy computes `rel @ (a, b)` for rel of shape (1, 2) and of shape (n >= 2, 2) in this process:
    0 = r0 * a + r1 * b, 1 = fma(r0, a, r1 * b), 2 = fma(r1, b, r0 * a). A BLAS that matches none of them
    gets the closest (the only thing it decides is whether a lane point exactly at the reach counts)."""
    rng = np.random.default_rng(12345)
    formulas = (
        lambda r0, r1, a, b: r0 * a + r1 * b,
        lambda r0, r1, a, b: _exact_fma(r0, a, r1 * b),
        lambda r0, r1, a, b: _exact_fma(r1, b, r0 * a),
    )
    modes = []
    for n in (1, 16):
        wrong = [0, 0, 0]
        for _ in range(8):
            rel, t = rng.uniform(-5.0, 5.0, (n, 2)), rng.uniform(-4.0, 4.0)
            for a, b in ((math.cos(t), math.sin(t)), (-math.sin(t), math.cos(t))):
                got = (rel @ (a, b)).tolist()
                for (r0, r1), x in zip(rel.tolist(), got, strict=True):
                    for k, f in enumerate(formulas):
                        wrong[k] += f(r0, r1, a, b) != x
        modes.append(int(np.argmin(wrong)))
    return modes[0], modes[1]


@_jit
def _dot2(r0, r1, a, b, mode):
    if mode == 1:
        return fma(r0, a, r1 * b)
    if mode == 2:
        return fma(r1, b, r0 * a)
    return r0 * a + r1 * b


@_jit
def _max(a, b):
    """np.maximum: a NaN propagates; of two equal values the first."""
    return a if (a >= b or a != a) else b


@_jit
def _min(a, b):
    """np.minimum."""
    return a if (a <= b or a != a) else b


@_jit
def _argmin_update(j, best, e, g):
    """One step of np.argmin's scan: the first minimum, the first NaN if any (it then stays)."""
    if best != best:
        return j, best
    if g < best or g != g:
        return e, g
    return j, best


@_jit
def _cell(x, y, ox, oy, cell, nx, ny):
    """PointGrid.near's cell of (x, y), or -1 outside the grid."""
    fx, fy = (x - ox) // cell, (y - oy) // cell
    if not (0.0 <= fx < nx and 0.0 <= fy < ny):
        return -1
    return int(fx) * ny + int(fy)


@_jit
def plan_leaders(
    m,
    pool,
    dummy,
    entry_lane,
    entry_s,
    entry_hl,
    entry_v,
    occupied_lane,
    rear_shift,
    sibling_lane,
    sibling_overlap,
    n_lane_changes,
    lane_changing,
    lane_change_from,
    lane_change_progress,
    lane_change_length,
    lane_change_s_shift,
    lane_offset_table,
    merges_next,
    path,
    needs_junction_rule,
    arrival_time,
    committed,
    lane_length,
    n_dead_ends,
    dead_end_s,
    path_offset,
    path_speed_sq,
    any_override,
    override,
    time_s,
    grid_ox,
    grid_oy,
    grid_cell,
    grid_nx,
    grid_ny,
    grid_start,
    grid_index,
    pts,
    hdg,
    pt_lane,
    pt_s,
    clear_s,
    has_ego,
    ego_x,
    ego_y,
    ego_yaw,
    ego_speed,
    peds,
    dot_mode_1,
    dot_mode_n,
    comfort_decel,
    min_gap,
    gaps,
    speeds,
):
    """Leaders, junction rule and desired speeds of vehicles 0..m-1 (traffic_step._plan up to the IDM).

    Appends this plan's pseudo-entries to the entry buffers, commits the cars the junction rule lets go,
    writes the IDM's candidate leaders (bumper gaps, speeds) into columns 0..k-1 of `gaps` / `speeds`.
    Returns (k, v0, cap): the column count, desired speeds and displacement caps (leaders, stop lines)."""
    cap_entries = len(entry_lane)
    ne = pool
    # --- pseudo-entries: sibling connectors, old lanes of lane-changing cars, ego, pedestrians ----------
    for i in range(m):
        rear = entry_s[i] - entry_hl[i]
        for c in range(sibling_lane.shape[1]):
            if rear < sibling_overlap[i, c] and ne < cap_entries:
                entry_lane[ne], entry_s[ne], entry_hl[ne] = sibling_lane[i, c], entry_s[i], entry_hl[i]
                entry_v[ne], occupied_lane[ne], rear_shift[ne] = entry_v[i], sibling_lane[i, c], entry_hl[i]
                ne += 1
    if n_lane_changes:
        for i in range(m):
            old = lane_change_from[i]
            leaving = lane_change_progress[i] < LEAVING_SHARE * lane_change_length[i]
            if lane_changing[i] and leaving and old != dummy and ne < cap_entries:
                entry_lane[ne], entry_s[ne] = old, entry_s[i] + lane_change_s_shift[i]
                entry_hl[ne], entry_v[ne], occupied_lane[ne] = entry_hl[i], entry_v[i], old
                rear_shift[ne] = entry_hl[i]
                ne += 1
    if has_ego:
        k = _cell(ego_x, ego_y, grid_ox, grid_oy, grid_cell, grid_nx, grid_ny)
        if k >= 0:
            lo, hi = grid_start[k], grid_start[k + 1]
            mode = dot_mode_1 if hi - lo == 1 else dot_mode_n
            c, sn = math.cos(ego_yaw), math.sin(ego_yaw)
            for q in range(lo, hi):
                p = grid_index[q]
                r0, r1 = pts[p, 0] - ego_x, pts[p, 1] - ego_y
                along = _dot2(r0, r1, c, sn, mode)
                lat = _dot2(r0, r1, -sn, c, mode)
                along -= _min(_max(along, -EGO_HALF_AXIS), EGO_HALF_AXIS)
                along *= along
                lat *= lat
                along += lat
                if along < EGO_REACH_SQ and ne < cap_entries:
                    v = math.cos(hdg[p] - ego_yaw)
                    v *= ego_speed
                    entry_lane[ne], entry_s[ne], entry_hl[ne] = pt_lane[p], pt_s[p], EGO_ENTRY_HL
                    entry_v[ne], occupied_lane[ne], rear_shift[ne] = _max(v, 0.0), pt_lane[p], EGO_ENTRY_HL
                    ne += 1
    for b in range(peds.shape[0]):
        x, y = peds[b, 0], peds[b, 1]
        k = _cell(x, y, grid_ox, grid_oy, grid_cell, grid_nx, grid_ny)
        if k < 0:
            continue
        for q in range(grid_start[k], grid_start[k + 1]):
            p = grid_index[q]
            r0, r1 = pts[p, 0] - x, pts[p, 1] - y
            if r0 * r0 + r1 * r1 < PED_REACH_SQ and ne < cap_entries:
                entry_lane[ne], entry_s[ne], entry_hl[ne] = pt_lane[p], pt_s[p], PED_ENTRY_HL
                entry_v[ne], occupied_lane[ne], rear_shift[ne] = 0.0, pt_lane[p], PED_ENTRY_HL
                ne += 1

    # --- path leader: the nearest entry ahead on the lanes of the path ----------------------------------
    lead_gap, lead_v = np.empty(m), np.empty(m)
    for i in range(m):
        s, hl = entry_s[i], entry_hl[i]
        j, best = 0, INF
        for e in range(ne):
            dist = lane_offset_table[i, entry_lane[e]] + entry_s[e]
            dist -= s
            g = dist - entry_hl[e]
            g -= hl
            if dist <= 1e-3:
                g = INF
            if e == 0:
                best = g
            else:
                j, best = _argmin_update(j, best, e, g)
        lead_gap[i], lead_v[i] = best, entry_v[j]

    # --- merge leader: a car about to enter a lane of the path, nearer that merge point ------------------
    mergers, n_mergers = np.empty(m, np.intp), 0
    for i in range(m):
        if merges_next[i]:
            mergers[n_mergers] = i
            n_mergers += 1
    has_merge = False
    merge_gap, merge_v = np.empty(m), np.empty(m)
    if n_mergers:
        for i in range(m):
            s, hl = entry_s[i], entry_hl[i]
            j, best = 0, INF
            for jj in range(n_mergers):
                mj = mergers[jj]
                dist = lane_offset_table[i, path[mj, 1]] - s
                rem_j = lane_length[mj] - entry_s[mj]
                ok = dist > rem_j and lane_offset_table[i, entry_lane[mj]] < HALF_INVALID
                if ok:
                    has_merge = True
                    dist -= rem_j
                    dist -= entry_hl[mj]
                    dist -= hl
                else:
                    dist = INF
                if jj == 0:
                    best = dist
                else:
                    j, best = _argmin_update(j, best, jj, dist)
            merge_gap[i], merge_v[i] = best, entry_v[mergers[j]]

    # --- junction rule: stop lines of the cars that must wait --------------------------------------------
    d_front = np.empty(m)
    for i in range(m):
        d_front[i] = (lane_length[i] - entry_s[i]) - entry_hl[i]
    has_stop = False
    stop = np.empty(m)
    approaching, na = np.empty(m, np.intp), 0
    for i in range(m):
        if needs_junction_rule[i]:
            approaching[na] = i
            na += 1
    if na:
        occupant_rear = np.empty(ne)
        for e in range(ne):
            occupant_rear[e] = entry_s[e] - rear_shift[e]
        blocked, wait = np.empty(na, np.bool_), np.empty(na, np.bool_)
        at_line, n_at = np.empty(na, np.intp), 0  # indices into approaching of the cars at their stop line
        brake = 0.5 / comfort_decel
        for a in range(na):
            i = approaching[a]
            nxt = path[i, 1]
            blocked[a] = False
            for e in range(ne):
                if clear_s[occupied_lane[e], nxt] > occupant_rear[e]:
                    blocked[a] = True
                    break
            wait[a] = blocked[a]
            v, df = entry_v[i], d_front[i]
            if df <= _max(v * v * brake + AT_LINE_EXTRA_M, AT_LINE_MIN_M) and lead_gap[i] > df:
                at_line[n_at] = a
                n_at += 1
        if n_at:
            key, lose = np.empty(n_at), np.empty(n_at, np.bool_)
            for b in range(n_at):
                i = approaching[at_line[b]]
                if math.isinf(arrival_time[i]):
                    arrival_time[i] = time_s
            for b in range(n_at):
                i = approaching[at_line[b]]
                key[b] = arrival_time[i] + i * 1e-6  # first come, first served; ties by slot
            for a in range(n_at):
                cn = path[approaching[at_line[a]], 1]
                lose[a] = False
                for b in range(n_at):
                    if math.isfinite(clear_s[cn, path[approaching[at_line[b]], 1]]) and key[b] < key[a]:
                        lose[a] = True
                        break
            for a in range(n_at):
                if not lose[a] and not blocked[at_line[a]]:
                    g = approaching[at_line[a]]
                    committed[g], arrival_time[g], needs_junction_rule[g] = True, INF, False
                    occupied_lane[g] = path[g, 1]
                    rear_shift[g] = lane_length[g] + entry_hl[g]
            for a in range(n_at):
                wait[at_line[a]] |= lose[a]
        for i in range(m):
            stop[i] = INF
        for a in range(na):
            if wait[a]:
                i = approaching[a]
                stop[i] = d_front[i] + (min_gap - STOP_LINE_OFFSET)
                has_stop = True
    if n_dead_ends:  # dead end within two lanes: stop before it
        for i in range(m):
            end = dead_end_s[i] - (entry_s[i] + entry_hl[i]) + (min_gap - STOP_LINE_OFFSET)
            stop[i] = _min(stop[i], end) if has_stop else end
        has_stop = True

    # --- desired speed: lane limit x factor, capped in bends, anticipated over the next two lanes ---------
    v0 = np.empty(m)
    brake2 = 2.0 * comfort_decel
    for i in range(m):
        front = entry_s[i] + entry_hl[i]
        lo = INF
        for q in range(3):
            dk = _max(path_offset[i, q] - front, 0.0)
            dk *= brake2
            dk += path_speed_sq[i, q]
            lo = dk if q == 0 else _min(lo, dk)
        v0[i] = math.sqrt(lo)
        if any_override and not math.isnan(override[i]):
            v0[i] = override[i]

    # --- the IDM's candidate leaders and the displacement cap ---------------------------------------------
    k = 1 + has_merge + has_stop
    cap = np.empty(m)
    for i in range(m):
        gaps[i, 0], speeds[i, 0] = lead_gap[i], lead_v[i]
        c = lead_gap[i]
        if has_merge:
            gaps[i, 1], speeds[i, 1] = merge_gap[i], merge_v[i]
            c = _min(c, merge_gap[i])
        c = c - CAP_MARGIN_M
        if has_stop:
            gaps[i, k - 1], speeds[i, k - 1] = stop[i], 0.0
            c = _min(c, d_front[i] if stop[i] < INF else INF)
        cap[i] = c
    return k, v0, cap


@_jit
def idm4(m, v, v0, gaps, speeds, k, max_accel, comfort_decel, time_headway, min_gap, max_decel):
    """idm.idm_acceleration for delta = 4 (the same operations in the same order)."""
    acc = np.empty(m)
    c1 = 0.5 / math.sqrt(max_accel * comfort_decel)
    for i in range(m):
        vi = v[i]
        inter = 0.0
        for q in range(k):
            s_star = vi - speeds[i, q]
            s_star *= c1
            s_star += time_headway
            s_star *= vi
            s_star = _max(s_star, 0.0)
            s_star += min_gap
            s_star /= _max(gaps[i, q], GAP_FLOOR_M)
            inter = s_star if q == 0 else _max(inter, s_star)
        free = vi / _max(v0[i], V0_FLOOR_MPS)
        free *= free
        a = 1.0 - free * free
        a -= inter * inter
        a *= max_accel
        acc[i] = _min(_max(a, -max_decel), max_accel)
    return acc


@_jit
def plan_finish(m, v, acc, cap, dt, interval, any_frozen, frozen):
    """Speeds after dt (written to v) and displacements per control step (returned: the displacement over
    dt, capped by leaders and stop lines, / `interval`)."""
    ds = np.empty(m)
    half_dt = 0.5 * dt
    for i in range(m):
        vi = v[i]
        vn = vi + acc[i] * dt
        vn = _max(vn, 0.0)
        d = (vi + vn) * half_dt
        if d > cap[i]:  # never drive into a leader or over a stop line, whatever the dynamics say
            d = _max(cap[i], 0.0)
            vn = _min(vn, d / dt)
        if any_frozen and frozen[i]:
            d, vn = 0.0, 0.0
        ds[i] = d / interval
        v[i] = vn
    return ds


@_jit
def plan_idm4(
    m, v, v0, gaps, speeds, k, cap, max_accel, comfort_decel, time_headway, min_gap, max_decel, dt, interval,
    any_frozen, frozen,
):  # fmt: skip
    """idm4 then plan_finish: the rest of the plan after plan_leaders with the default delta = 4 IDM."""
    acc = idm4(m, v, v0, gaps, speeds, k, max_accel, comfort_decel, time_headway, min_gap, max_decel)
    return plan_finish(m, v, acc, cap, dt, interval, any_frozen, frozen)


@_jit
def poses(m, s, inv_step, first_point, last_segment, xyh, dxyh, xy, heading):
    """xy and heading of vehicles 0..m-1 on their lane centrelines (linear interpolation)."""
    for i in range(m):
        u = s[i] * inv_step[i]
        k = min(int(u), last_segment[i])
        idx = first_point[i] + k
        f = u - k
        xy[i, 0] = xyh[idx, 0] + dxyh[idx, 0] * f
        xy[i, 1] = xyh[idx, 1] + dxyh[idx, 1] * f
        heading[i] = xyh[idx, 2] + dxyh[idx, 2] * f


@_jit
def move(
    m,
    ds,
    s,
    lane_length,
    n_lane_changes,
    lane_changing,
    lane_change_progress,
    lane_change_length,
    still_since,
    time_s,
    still_ds,
    inv_step,
    first_point,
    last_segment,
    xyh,
    dxyh,
    xy,
    heading,
):
    """Moves vehicles 0..m-1 by ds along their lanes. Returns how many need the scalar bookkeeping (a lane
    change completed, the lane's end passed); when none, it also sets the centreline poses."""
    need = 0
    for i in range(m):
        s[i] += ds[i]
        if n_lane_changes:
            lane_change_progress[i] += ds[i]
            if lane_changing[i] and lane_change_progress[i] >= lane_change_length[i]:
                need += 1
        if s[i] >= lane_length[i]:
            need += 1
        if ds[i] > still_ds:
            still_since[i] = time_s
    if need == 0:
        poses(m, s, inv_step, first_point, last_segment, xyh, dxyh, xy, heading)
    return need
