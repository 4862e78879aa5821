"""Numba kernels of the NPC vehicle step (:mod:`covlm_mj.sim.traffic.step` is their only caller).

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

Arrays come from the :class:`~covlm_mj.sim.traffic.state.TrafficState` and the
:class:`~covlm_mj.sim.traffic.lanetable.LaneTable` as they are (the vehicles' lane, s, half length and speed
are the first `pool` entries of the entry buffers, so the kernels take only the entry buffers). Compiled
lazily on first use and cached on disk (next to this file, else numba's user-wide cache or NUMBA_CACHE_DIR);
where no cache location is writable they are compiled in memory every process.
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

INVALID = -1e9  # lane_offset_table entry of a lane that is not on the vehicle's path
PATH_LEN = 8  # lanes per vehicle path buffer (>= 64 m: lanes are >= 8 m long)
STILL_DS_M = 0.005  # m per control step (0.18 km/h at 10 Hz): below this a car stands still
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


def traffic_jit(fn):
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


@traffic_jit
def _dot2(r0, r1, a, b, mode):
    if mode == 1:
        return fma(r0, a, r1 * b)
    if mode == 2:
        return fma(r1, b, r0 * a)
    return r0 * a + r1 * b


@traffic_jit
def _max(a, b):
    """np.maximum: a NaN propagates; of two equal values the first."""
    return a if (a >= b or a != a) else b


@traffic_jit
def _min(a, b):
    """np.minimum."""
    return a if (a <= b or a != a) else b


@traffic_jit
def _argmin_update(j, best, e, g):
    """One step of np.argmin's scan: the first minimum, the first NaN if any (it then stays)."""
    if best != best:
        return j, best
    if g < best or g != g:
        return e, g
    return j, best


@traffic_jit
def _cell(x, y, ox, oy, cell, nx, ny):
    """PointGrid.near's cell of (x, y), or -1 outside the grid."""
    fx, fy = (x - ox) // cell, (y - oy) // cell
    if not (0.0 <= fx < nx and 0.0 <= fy < ny):
        return -1
    return int(fx) * ny + int(fy)


# --- packed arrays --------------------------------------------------------------------------------------
# Each kernel call costs ~0.1-0.3 us per array argument (more when the call follows MuJoCo's step, which
# evicts the caches), and a numba view (a reshape, a tuple of views) ~50 ns per array and call, so the state
# and the lane table reach the kernels as three flat buffers each (int, float, bool), which the kernels
# index directly at the offsets of `state_offsets` / `table_offsets` (a 2-D array's [i, k] at
# offset + i * row length + k). `state_views` / `table_views` give numpy the same arrays as named views.
# TrafficState buffers: int [header | entry_lane | occupied_lane | veh_i | path | sibling_lane], float
#   [entry_f | veh_f | path_offset | lane_offset_table | path_speed_sq | sibling_overlap | gaps | speeds |
#   xy], bool [veh_b]; the int header is (pool, n_entries, n_lanes + 1, siblings per lane).
STATE_HEADER = 4
E_S, E_HALF_LENGTH, E_SPEED, E_REAR_SHIFT = 0, 1, 2, 3  # entry_f rows (columns: the entries, vehicles first)
N_ENTRY_F = 4
V_FIRST_POINT, V_LAST_SEGMENT, V_LANE_CHANGE_FROM = 0, 1, 2  # veh_i rows (columns: the vehicle slots)
N_VEH_I = 3
V_HALF_WIDTH, V_HEADING, V_SPEED_FACTOR, V_OVERRIDE, V_ARRIVAL, V_STILL_SINCE, V_DEAD_END = range(7)
V_LANE_LENGTH, V_INV_STEP, V_LC_SHIFT, V_LC_OFFSET, V_LC_PROGRESS, V_LC_LENGTH = range(7, 13)
N_VEH_F = 13  # veh_f rows
V_ACTIVE, V_STOPPED, V_FROZEN, V_COMMITTED, V_NEEDS_RULE, V_MERGES_NEXT, V_LANE_CHANGING = range(7)
N_VEH_B = 7  # veh_b rows
# LaneTable buffers: int [header | lane_i | siblings | succ_start | succ_index | grid_start | grid_index |
#   pt_lane], float [header | lane_f | sibling_overlap | pt | clear_s], bool [lane_b]; int header:
#   (n_lanes + 1, points, successor entries, grid cells, grid entries, grid rows (ny), dot2 mode of 1 row,
#   of n rows, siblings per lane), float header: (grid origin x, y, cell, 2.0 = the exponent of refresh's
#   pow, read at run time). The sizes travel in the headers, not as constants: numba's disk cache is keyed
#   on this file alone, so a constant imported from another module would go stale in it.
TABLE_HEADER_I, TABLE_HEADER_F = 9, 4
L_FIRST_POINT, L_LAST_SEGMENT = 0, 1  # lane_i rows (columns: the lanes, the dummy lane last)
N_LANE_I = 2
L_LENGTH, L_INV_STEP, L_SPEED_LIMIT = 0, 1, 2  # lane_f rows
N_LANE_F = 3
L_IS_ROAD, L_IN_JUNCTION, L_HAS_CONFLICT, L_MERGE_TARGET = 0, 1, 2, 3  # lane_b rows
N_LANE_B = 4
PT_COLUMNS = 7  # pt: x, y, heading of each lane point, its difference to the next point (3), its s
PO_COLUMNS = PATH_LEN + 1  # path_offset columns


@traffic_jit
def state_offsets(n, e, nl, ns):
    """Where a TrafficState's arrays start in its buffers (pool n, e entries, nl lanes with the dummy, ns
    siblings per lane):
    int (entry_lane, occupied_lane, veh_i, path, sibling_lane, length), float (entry_f, veh_f, path_offset,
    lane_offset_table, path_speed_sq, sibling_overlap, gaps, speeds, xy, length)."""
    el = STATE_HEADER
    eo = el + e
    vi = eo + e
    pa = vi + N_VEH_I * n
    sl = pa + n * PATH_LEN
    ni = sl + n * ns
    ef = 0
    vf = ef + N_ENTRY_F * e
    po = vf + N_VEH_F * n
    lot = po + n * PO_COLUMNS
    pss = lot + n * nl
    so = pss + 3 * n
    gp = so + n * ns
    sp = gp + 3 * n
    xy = sp + 3 * n
    nf = xy + 2 * n
    return el, eo, vi, pa, sl, ni, ef, vf, po, lot, pss, so, gp, sp, xy, nf


def state_buffers(n: int, e: int, nl: int, ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zeroed int, float and bool buffers of a TrafficState, the int header set."""
    o = state_offsets.py_func(n, e, nl, ns)
    ibuf = np.zeros(o[5], np.intp)
    ibuf[:STATE_HEADER] = (n, e, nl, ns)
    return ibuf, np.zeros(o[15]), np.zeros(N_VEH_B * n, bool)


def state_views(ibuf: np.ndarray, fbuf: np.ndarray, bbuf: np.ndarray) -> dict[str, np.ndarray]:
    """The named arrays of a TrafficState as numpy views of its buffers."""
    n, e, nl, ns = (int(x) for x in ibuf[:4])
    el, _, vi, pa, sl, _, ef, vf, po, lot, pss, so, gp, sp, xy, _ = state_offsets.py_func(n, e, nl, ns)
    return {
        "entry_i": ibuf[el : el + 2 * e].reshape(2, e),
        "veh_i": ibuf[vi : vi + N_VEH_I * n].reshape(N_VEH_I, n),
        "path": ibuf[pa : pa + n * PATH_LEN].reshape(n, PATH_LEN),
        "sibling_lane": ibuf[sl : sl + n * ns].reshape(n, ns),
        "entry_f": fbuf[ef : ef + N_ENTRY_F * e].reshape(N_ENTRY_F, e),
        "veh_f": fbuf[vf : vf + N_VEH_F * n].reshape(N_VEH_F, n),
        "path_offset": fbuf[po : po + n * PO_COLUMNS].reshape(n, PO_COLUMNS),
        "lane_offset_table": fbuf[lot : lot + n * nl].reshape(n, nl),
        "path_speed_sq": fbuf[pss : pss + 3 * n].reshape(n, 3),
        "sibling_overlap": fbuf[so : so + n * ns].reshape(n, ns),
        "gaps": fbuf[gp : gp + 3 * n].reshape(n, 3),
        "speeds": fbuf[sp : sp + 3 * n].reshape(n, 3),
        "xy": fbuf[xy : xy + 2 * n].reshape(n, 2),
        "veh_b": bbuf.reshape(N_VEH_B, n),
    }


@traffic_jit
def table_offsets(nl, t, n_succ, cells, n_grid, ns):
    """Where a LaneTable's arrays start in its buffers (nl lanes with the dummy, t points): int (lane_i,
    siblings, succ_start, succ_index, grid_start, grid_index, pt_lane, length), float (lane_f,
    sibling_overlap, pt, clear_s, length)."""
    li = TABLE_HEADER_I
    sib = li + N_LANE_I * nl
    ss = sib + nl * ns
    si = ss + nl + 1
    gs = si + n_succ
    gi = gs + cells + 1
    pl = gi + n_grid
    ni = pl + t
    lf = TABLE_HEADER_F
    lso = lf + N_LANE_F * nl
    pt = lso + nl * ns
    cs = pt + t * PT_COLUMNS
    nf = cs + nl * nl
    return li, sib, ss, si, gs, gi, pl, ni, lf, lso, pt, cs, nf


def table_buffers(nl: int, t: int, n_succ: int, cells: int, n_grid: int, ns: int):
    """Zeroed int, float and bool buffers of a LaneTable, the int header's sizes set."""
    o = table_offsets.py_func(nl, t, n_succ, cells, n_grid, ns)
    ibuf = np.zeros(o[7], np.intp)
    ibuf[:5], ibuf[8] = (nl, t, n_succ, cells, n_grid), ns
    return ibuf, np.zeros(o[12]), np.zeros(N_LANE_B * nl, bool)


def table_views(ibuf: np.ndarray, fbuf: np.ndarray, bbuf: np.ndarray) -> dict[str, np.ndarray]:
    """The arrays of a LaneTable's buffers as numpy views."""
    nl, t, n_succ, cells, n_grid, ns = (int(x) for x in (*ibuf[:5], ibuf[8]))
    li, sib, ss, si, gs, gi, pl, _, lf, lso, pt, cs, _ = table_offsets.py_func(
        nl, t, n_succ, cells, n_grid, ns
    )
    return {
        "lane_i": ibuf[li : li + N_LANE_I * nl].reshape(N_LANE_I, nl),
        "siblings": ibuf[sib : sib + nl * ns].reshape(nl, ns),
        "succ_start": ibuf[ss : ss + nl + 1],
        "succ_index": ibuf[si : si + n_succ],
        "grid_start": ibuf[gs : gs + cells + 1],
        "grid_index": ibuf[gi : gi + n_grid],
        "pt_lane": ibuf[pl : pl + t],
        "lane_f": fbuf[lf : lf + N_LANE_F * nl].reshape(N_LANE_F, nl),
        "sibling_overlap": fbuf[lso : lso + nl * ns].reshape(nl, ns),
        "pt": fbuf[pt : pt + t * PT_COLUMNS].reshape(t, PT_COLUMNS),
        "clear_s": fbuf[cs : cs + nl * nl].reshape(nl, nl),
        "lane_b": bbuf.reshape(N_LANE_B, nl),
    }


@traffic_jit
def _table(tib):
    """table_offsets of a table's int buffer."""
    return table_offsets(tib[0], tib[1], tib[2], tib[3], tib[4], tib[8])


@traffic_jit
def _light_stop(i, ib, fb, pa, lot, nl, dummy, entry_s, entry_hl, entry_v, lane_light, comfort_decel):
    """Distance from car i's front to the stop line of a light that holds it (inf: none): the start of
    the first lane among its next two whose light is red, or yellow with room to stop comfortably."""
    front, v = entry_s[i] + entry_hl[i], entry_v[i]
    for q in range(1, 3):
        lane = ib[pa + i * PATH_LEN + q]
        if lane == dummy:
            break
        state = lane_light[lane]
        if state == 0:
            continue
        d = fb[lot + i * nl + lane] - front
        if d < 0.0:
            continue  # its front is past the line: it drives on
        if state == 1 and d < v * v * (0.5 / comfort_decel):
            continue  # yellow too close to stop: go
        return d
    return INF


@traffic_jit
def plan_leaders(
    ib, fb, bb, tib, tfb, tbb, m, n_lane_changes, n_dead_ends, any_override, time_s,
    has_ego, ego_x, ego_y, ego_yaw, ego_speed, peds, lane_light, comfort_decel, min_gap,
):  # fmt: skip
    """Leaders, traffic lights, junction rule and desired speeds of vehicles 0..m-1 (the plan up to the IDM).

    `lane_light` (one per lane, or empty without lights) is the state of the light guarding each lane's
    entry (0 green or none, 1 yellow, 2 red): a car stops at the start of the first guarded lane of its
    next two that is red, or yellow with room to stop at `comfort_decel`; a car held by a light takes no
    part in the junction rule (a commitment it had is withdrawn, so it blocks no conflicting lane). A car
    whose desired speed a scenario sets ignores the lights, as CARLA's scenario actors do.

    Appends this plan's pseudo-entries to the entry buffers, commits the cars the junction rule lets go,
    writes the IDM's candidate leaders (bumper gaps, speeds) into columns 0..k-1 of `gaps` / `speeds`.
    Returns (k, v0, cap): the column count, desired speeds and displacement caps (leaders, stop lines)."""
    n, e, nl, ns = ib[0], ib[1], ib[2], ib[3]
    el, eo, vi, pa, sl, _, _, vf, po, lot, pss, so, gp, sp, _, _ = state_offsets(n, e, nl, ns)
    _, _, _, _, gs, gi, pl, _, _, _, pt, cs, _ = _table(tib)
    dummy = nl - 1
    grid_ny, dot_mode_1, dot_mode_n = tib[5], tib[6], tib[7]
    grid_nx = tib[3] // grid_ny
    grid_ox, grid_oy, grid_cell = tfb[0], tfb[1], tfb[2]
    entry_lane, occupied_lane = ib[el : el + e], ib[eo : eo + e]
    entry_s, entry_hl = fb[E_S * e : (E_S + 1) * e], fb[E_HALF_LENGTH * e : (E_HALF_LENGTH + 1) * e]
    entry_v, rear_shift = fb[E_SPEED * e : (E_SPEED + 1) * e], fb[E_REAR_SHIFT * e : (E_REAR_SHIFT + 1) * e]
    ne = n
    # --- pseudo-entries: sibling connectors, old lanes of lane-changing cars, ego, pedestrians ----------
    for i in range(m):
        rear = entry_s[i] - entry_hl[i]
        for c in range(ns):
            if rear < fb[so + i * ns + c] and ne < e:
                sib = ib[sl + i * ns + c]
                entry_lane[ne], entry_s[ne], entry_hl[ne] = sib, entry_s[i], entry_hl[i]
                entry_v[ne], occupied_lane[ne], rear_shift[ne] = entry_v[i], sib, entry_hl[i]
                ne += 1
    if n_lane_changes:
        for i in range(m):
            old = ib[vi + V_LANE_CHANGE_FROM * n + i]
            leaving = fb[vf + V_LC_PROGRESS * n + i] < LEAVING_SHARE * fb[vf + V_LC_LENGTH * n + i]
            if bb[V_LANE_CHANGING * n + i] and leaving and old != dummy and ne < e:
                entry_lane[ne], entry_s[ne] = old, entry_s[i] + fb[vf + V_LC_SHIFT * n + i]
                entry_hl[ne], entry_v[ne], occupied_lane[ne] = entry_hl[i], entry_v[i], old
                rear_shift[ne] = entry_hl[i]
                ne += 1
    if has_ego:
        k = _cell(ego_x, ego_y, grid_ox, grid_oy, grid_cell, grid_nx, grid_ny)
        if k >= 0:
            lo, hi = tib[gs + k], tib[gs + k + 1]
            mode = dot_mode_1 if hi - lo == 1 else dot_mode_n
            c, sn = math.cos(ego_yaw), math.sin(ego_yaw)
            for q in range(lo, hi):
                p = tib[gi + q]
                r0, r1 = tfb[pt + p * PT_COLUMNS] - ego_x, tfb[pt + p * PT_COLUMNS + 1] - ego_y
                along = _dot2(r0, r1, c, sn, mode)
                lat = _dot2(r0, r1, -sn, c, mode)
                along -= _min(_max(along, -EGO_HALF_AXIS), EGO_HALF_AXIS)
                along *= along
                lat *= lat
                along += lat
                if along < EGO_REACH_SQ and ne < e:
                    v = math.cos(tfb[pt + p * PT_COLUMNS + 2] - ego_yaw)
                    v *= ego_speed
                    lane = tib[pl + p]
                    entry_lane[ne], entry_s[ne], entry_hl[ne] = (
                        lane,
                        tfb[pt + p * PT_COLUMNS + 6],
                        EGO_ENTRY_HL,
                    )
                    entry_v[ne], occupied_lane[ne], rear_shift[ne] = _max(v, 0.0), lane, EGO_ENTRY_HL
                    ne += 1
    for b in range(peds.shape[0]):
        x, y = peds[b, 0], peds[b, 1]
        k = _cell(x, y, grid_ox, grid_oy, grid_cell, grid_nx, grid_ny)
        if k < 0:
            continue
        for q in range(tib[gs + k], tib[gs + k + 1]):
            p = tib[gi + q]
            r0, r1 = tfb[pt + p * PT_COLUMNS] - x, tfb[pt + p * PT_COLUMNS + 1] - y
            if r0 * r0 + r1 * r1 < PED_REACH_SQ and ne < e:
                lane = tib[pl + p]
                entry_lane[ne], entry_s[ne], entry_hl[ne] = lane, tfb[pt + p * PT_COLUMNS + 6], PED_ENTRY_HL
                entry_v[ne], occupied_lane[ne], rear_shift[ne] = 0.0, lane, PED_ENTRY_HL
                ne += 1

    # --- path leader: the nearest entry ahead on the lanes of the path (np.argmin: the first minimum) -----
    lead_gap, lead_v = np.empty(m), np.empty(m)
    for i in range(m):
        s, hl, row = entry_s[i], entry_hl[i], lot + i * nl
        j, best = 0, INF
        for q in range(ne):
            dist = fb[row + entry_lane[q]] + entry_s[q]
            dist -= s
            if dist <= 1e-3:  # behind (or not on the path: INVALID): gap inf, never a new minimum
                continue
            g = dist - entry_hl[q]
            g -= hl
            if g < best or g != g:
                j, best = q, g
                if g != g:  # numpy's argmin stops at the first NaN
                    break
        lead_gap[i], lead_v[i] = best, entry_v[j]

    # --- merge leader: a car about to enter a lane of the path, nearer that merge point ------------------
    lane_length = fb[vf + V_LANE_LENGTH * n : vf + (V_LANE_LENGTH + 1) * n]
    mergers, n_mergers = np.empty(m, np.intp), 0
    for i in range(m):
        if bb[V_MERGES_NEXT * n + i]:
            mergers[n_mergers] = i
            n_mergers += 1
    has_merge = False
    merge_gap, merge_v = np.empty(m), np.empty(m)
    if n_mergers:
        for i in range(m):
            s, hl, row = entry_s[i], entry_hl[i], lot + i * nl
            j, best = 0, INF
            for jj in range(n_mergers):
                mj = mergers[jj]
                dist = fb[row + ib[pa + mj * PATH_LEN + 1]] - s
                rem_j = lane_length[mj] - entry_s[mj]
                if not (dist > rem_j and fb[row + entry_lane[mj]] < HALF_INVALID):
                    continue  # not ahead of i's merge point, or the merger's own lane is on i's path: inf
                has_merge = True
                dist -= rem_j
                dist -= entry_hl[mj]
                dist -= hl
                if dist < best or dist != dist:
                    j, best = jj, dist
                    if dist != dist:
                        break
            merge_gap[i], merge_v[i] = best, entry_v[mergers[j]]

    # --- junction rule: stop lines of the cars that must wait --------------------------------------------
    arrival_time = fb[vf + V_ARRIVAL * n : vf + (V_ARRIVAL + 1) * n]
    needs_rule, committed = (
        bb[V_NEEDS_RULE * n : (V_NEEDS_RULE + 1) * n],
        bb[V_COMMITTED * n : (V_COMMITTED + 1) * n],
    )
    d_front = np.empty(m)
    for i in range(m):
        d_front[i] = (lane_length[i] - entry_s[i]) - entry_hl[i]
    has_stop = False
    stop = np.empty(m)
    has_light = lane_light.shape[0] > 0
    light_stop = np.empty(m if has_light else 0)
    if has_light:
        has_light = False
        for i in range(m):
            light_stop[i] = INF
            if any_override and not math.isnan(fb[vf + V_OVERRIDE * n + i]):
                continue  # a scenario drives this car (its speed is set): it does not see the lights
            light_stop[i] = _light_stop(
                i, ib, fb, pa, lot, nl, dummy, entry_s, entry_hl, entry_v, lane_light, comfort_decel
            )
            if light_stop[i] < INF:
                has_light = True
                if committed[i] and not tbb[L_IN_JUNCTION * nl + entry_lane[i]]:  # withdraw the commitment
                    committed[i], needs_rule[i] = False, True
                    occupied_lane[i], rear_shift[i] = dummy, 0.0
    approaching, na = np.empty(m, np.intp), 0
    for i in range(m):
        if needs_rule[i]:
            approaching[na] = i
            na += 1
    if na:
        occupant_rear = np.empty(ne)
        for q in range(ne):
            occupant_rear[q] = entry_s[q] - rear_shift[q]
        blocked, wait = np.empty(na, np.bool_), np.empty(na, np.bool_)
        at_line, n_at = np.empty(na, np.intp), 0  # indices into approaching of the cars at their stop line
        brake = 0.5 / comfort_decel
        for a in range(na):
            i = approaching[a]
            nxt = ib[pa + i * PATH_LEN + 1]
            blocked[a] = False
            for q in range(ne):
                if tfb[cs + occupied_lane[q] * nl + nxt] > occupant_rear[q]:
                    blocked[a] = True
                    break
            wait[a] = blocked[a]
            v, df = entry_v[i], d_front[i]
            held = has_light and light_stop[i] < INF  # waits for its light, not for the junction rule
            if df <= _max(v * v * brake + AT_LINE_EXTRA_M, AT_LINE_MIN_M) and lead_gap[i] > df and not held:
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
                cn = ib[pa + approaching[at_line[a]] * PATH_LEN + 1]
                lose[a] = False
                for b in range(n_at):
                    other = ib[pa + approaching[at_line[b]] * PATH_LEN + 1]
                    if math.isfinite(tfb[cs + cn * nl + other]) and key[b] < key[a]:
                        lose[a] = True
                        break
            for a in range(n_at):
                if not lose[a] and not blocked[at_line[a]]:
                    g = approaching[at_line[a]]
                    committed[g], arrival_time[g], needs_rule[g] = True, INF, False
                    occupied_lane[g] = ib[pa + g * PATH_LEN + 1]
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
            end = fb[vf + V_DEAD_END * n + i] - (entry_s[i] + entry_hl[i]) + (min_gap - STOP_LINE_OFFSET)
            stop[i] = _min(stop[i], end) if has_stop else end
        has_stop = True
    line_cap = np.empty(m if has_light else 0)  # the cap of a car's stop: its lane's end, or its light's line
    if has_light:
        for i in range(m):
            line_cap[i] = d_front[i] if has_stop and stop[i] < INF else INF
            if not has_stop:
                stop[i] = INF
            if light_stop[i] < INF:
                stop[i] = _min(stop[i], light_stop[i] + (min_gap - STOP_LINE_OFFSET))
                line_cap[i] = _min(line_cap[i], _max(light_stop[i], 0.0))
        has_stop = True

    # --- desired speed: lane limit x factor, capped in bends, anticipated over the next two lanes ---------
    v0 = np.empty(m)
    brake2 = 2.0 * comfort_decel
    for i in range(m):
        front = entry_s[i] + entry_hl[i]
        lo = INF
        for q in range(3):
            dk = _max(fb[po + i * PO_COLUMNS + q] - front, 0.0)
            dk *= brake2
            dk += fb[pss + i * 3 + q]
            lo = dk if q == 0 else _min(lo, dk)
        v0[i] = math.sqrt(lo)
        override = fb[vf + V_OVERRIDE * n + i]
        if any_override and not math.isnan(override):
            v0[i] = override

    # --- the IDM's candidate leaders and the displacement cap ---------------------------------------------
    k = 1 + has_merge + has_stop
    cap = np.empty(m)
    for i in range(m):
        fb[gp + i * 3], fb[sp + i * 3] = lead_gap[i], lead_v[i]
        c = lead_gap[i]
        if has_merge:
            fb[gp + i * 3 + 1], fb[sp + i * 3 + 1] = merge_gap[i], merge_v[i]
            c = _min(c, merge_gap[i])
        c = c - CAP_MARGIN_M
        if has_stop:
            fb[gp + i * 3 + k - 1], fb[sp + i * 3 + k - 1] = stop[i], 0.0
            c = _min(c, line_cap[i] if has_light else (d_front[i] if stop[i] < INF else INF))
        cap[i] = c
    return k, v0, cap


@traffic_jit
def idm4(m, v, v0, gaps, speeds, k, max_accel, comfort_decel, time_headway, min_gap, max_decel):
    """idm.idm_acceleration for delta = 4 (the same operations in the same order); gaps / speeds: the
    candidates of vehicle i at [3 i + q] (flat)."""
    acc = np.empty(m)
    c1 = 0.5 / math.sqrt(max_accel * comfort_decel)
    for i in range(m):
        vi = v[i]
        inter = 0.0
        for q in range(k):
            s_star = vi - speeds[3 * i + q]
            s_star *= c1
            s_star += time_headway
            s_star *= vi
            s_star = _max(s_star, 0.0)
            s_star += min_gap
            s_star /= _max(gaps[3 * i + q], GAP_FLOOR_M)
            inter = s_star if q == 0 else _max(inter, s_star)
        free = vi / _max(v0[i], V0_FLOOR_MPS)
        free *= free
        a = 1.0 - free * free
        a -= inter * inter
        a *= max_accel
        acc[i] = _min(_max(a, -max_decel), max_accel)
    return acc


@traffic_jit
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


@traffic_jit
def refresh(i, ib, fb, bb, tib, tfb, tbb, curve_speed):
    """state.refresh_vehicle: vehicle i's cached path and lane attributes from its path, lane change
    and commitment; returns the change of n_dead_ends. The squares of the desired speeds use pow(x, y) with
    y = 2.0 read from the table's float header at run time: Python's x ** 2 is libm's pow(x, 2.0), which is
    not always x * x, and a literal exponent would let LLVM fold pow into x * x."""
    n, e, nl, ns = ib[0], ib[1], ib[2], ib[3]
    el, eo, vi, pa, sl, _, _, vf, po, lot, pss, so, _, _, _, _ = state_offsets(n, e, nl, ns)
    li, sib, _, _, _, _, _, _, lf, lso, _, _, _ = _table(tib)
    dummy, square = nl - 1, tfb[3]
    path, offsets, row = pa + i * PATH_LEN, po + i * PO_COLUMNS, lot + i * nl
    lane, nxt = ib[path], ib[path + 1]
    c = 0.0
    fb[offsets] = c
    for k in range(PATH_LEN):
        c += tfb[lf + L_LENGTH * nl + ib[path + k]]
        fb[offsets + k + 1] = c
    for q in range(nl):
        fb[row + q] = INVALID
    for k in range(PATH_LEN - 1, -1, -1):  # a lane twice on the path: its first occurrence wins
        fb[row + ib[path + k]] = fb[offsets + k]
    old = ib[vi + V_LANE_CHANGE_FROM * n + i]
    if bb[V_LANE_CHANGING * n + i] and old != dummy:
        fb[row + old] = -fb[vf + V_LC_SHIFT * n + i]
    fb[row + dummy] = INVALID
    length = tfb[lf + L_LENGTH * nl + lane]
    fb[vf + V_LANE_LENGTH * n + i], fb[vf + V_INV_STEP * n + i] = length, tfb[lf + L_INV_STEP * nl + lane]
    ib[vi + V_FIRST_POINT * n + i] = tib[li + L_FIRST_POINT * nl + lane]
    ib[vi + V_LAST_SEGMENT * n + i] = tib[li + L_LAST_SEGMENT * nl + lane]
    active, committed, hl = bb[V_ACTIVE * n + i], bb[V_COMMITTED * n + i], fb[E_HALF_LENGTH * e + i]
    road, conflict = tbb[L_IS_ROAD * nl + lane], tbb[L_HAS_CONFLICT * nl + nxt]
    bb[V_NEEDS_RULE * n + i] = active and road and conflict and not committed
    bb[V_MERGES_NEXT * n + i] = active and tbb[L_MERGE_TARGET * nl + nxt]
    if tbb[L_IN_JUNCTION * nl + lane]:
        ib[eo + i], fb[E_REAR_SHIFT * e + i] = lane, hl
    elif committed:
        ib[eo + i], fb[E_REAR_SHIFT * e + i] = nxt, length + hl
    else:
        ib[eo + i], fb[E_REAR_SHIFT * e + i] = dummy, 0.0
    for q in range(ns):
        ib[sl + i * ns + q] = tib[sib + lane * ns + q]
        fb[so + i * ns + q] = tfb[lso + lane * ns + q]
    f = fb[vf + V_SPEED_FACTOR * n + i]
    for k in range(3):
        x = ib[path + k]
        a, b = f * tfb[lf + L_SPEED_LIMIT * nl + x], curve_speed[x]
        fb[pss + i * 3 + k] = math.pow(b if b < a else a, square)  # Python's min(a, b) ** 2
    was_dead = fb[vf + V_DEAD_END * n + i] < INF
    end = INF
    if active:
        if ib[path + 1] == dummy:
            end = fb[offsets + 1]
        elif ib[path + 2] == dummy:
            end = fb[offsets + 2]
    fb[vf + V_DEAD_END * n + i] = end
    return int(end < INF) - int(was_dead)


@traffic_jit
def poses(m, ib, fb, bb, tib, tfb, tbb):
    """xy and heading of vehicles 0..m-1 on their lane centrelines (linear interpolation)."""
    n, e, nl, ns = ib[0], ib[1], ib[2], ib[3]
    _, _, vi, _, _, _, _, vf, _, _, _, _, _, _, xy, _ = state_offsets(n, e, nl, ns)
    pt = _table(tib)[10]
    for i in range(m):
        u = fb[E_S * e + i] * fb[vf + V_INV_STEP * n + i]
        k = min(int(u), ib[vi + V_LAST_SEGMENT * n + i])
        idx = pt + (ib[vi + V_FIRST_POINT * n + i] + k) * PT_COLUMNS
        f = u - k
        fb[xy + 2 * i] = tfb[idx] + tfb[idx + 3] * f
        fb[xy + 2 * i + 1] = tfb[idx + 1] + tfb[idx + 4] * f
        fb[vf + V_HEADING * n + i] = tfb[idx + 2] + tfb[idx + 5] * f


@traffic_jit
def _next_lane(i, pick, ib, fb, bb, tib, tfb, tbb, curve_speed):
    """One turn of advance_lane's loop: vehicle i leaves its lane for path[i, 1], `pick` becomes the path's
    last lane. Returns the change of n_dead_ends."""
    n, e, nl, ns = ib[0], ib[1], ib[2], ib[3]
    el, _, vi, pa, _, _, _, vf, _, _, _, _, _, _, _, _ = state_offsets(n, e, nl, ns)
    fb[E_S * e + i] -= fb[vf + V_LANE_LENGTH * n + i]
    path = pa + i * PATH_LEN
    for q in range(PATH_LEN - 1):
        ib[path + q] = ib[path + q + 1]
    ib[path + PATH_LEN - 1] = pick
    ib[el + i], bb[V_COMMITTED * n + i], fb[vf + V_ARRIVAL * n + i] = ib[path], False, INF
    ib[vi + V_LANE_CHANGE_FROM * n + i] = nl - 1
    return refresh(i, ib, fb, bb, tib, tfb, tbb, curve_speed)


@traffic_jit
def step(
    ib, fb, bb, tib, tfb, tbb, curve_speed,
    m, n_lane_changes, n_dead_ends, any_override, any_frozen, time_s, plan_now, ds,
    has_ego, ego_x, ego_y, ego_yaw, ego_speed, peds, lane_light,
    max_accel, comfort_decel, time_headway, min_gap, max_decel, dt, interval,
):  # fmt: skip
    """One control step of vehicles 0..m-1 (step.step_vehicles): the plan when `plan_now` (delta = 4
    IDM; else `ds` is the plan's displacement per step), the move, lane-change completions, lane ends
    passed (advance_lane), the centreline poses. advance_lane's random picks come from the state's numpy
    Generator: a car that needs one stays at its lane's end and is counted.

    Returns (ds, completed lane changes, change of n_dead_ends, cars waiting for a pick, whether each of them
    needs exactly one pick: then `take_picks` finishes them, else the Python advance_lane)."""
    n, e, nl, ns = ib[0], ib[1], ib[2], ib[3]
    _, _, _, pa, _, _, _, vf, _, _, _, _, gp, sp, _, _ = state_offsets(n, e, nl, ns)
    if plan_now:
        k, v0, cap = plan_leaders(
            ib, fb, bb, tib, tfb, tbb, m, n_lane_changes, n_dead_ends, any_override, time_s,
            has_ego, ego_x, ego_y, ego_yaw, ego_speed, peds, lane_light, comfort_decel, min_gap,
        )  # fmt: skip
        v = fb[E_SPEED * e : E_SPEED * e + m]
        gaps, speeds = fb[gp : gp + 3 * m], fb[sp : sp + 3 * m]
        acc = idm4(m, v, v0, gaps, speeds, k, max_accel, comfort_decel, time_headway, min_gap, max_decel)
        ds = plan_finish(m, v, acc, cap, dt, interval, any_frozen, bb[V_FROZEN * n : V_FROZEN * n + m])
    _, _, ss, si, _, _, _, _, lf, _, _, _, _ = _table(tib)
    dummy = nl - 1
    s, lane_length = fb[E_S * e : E_S * e + m], fb[vf + V_LANE_LENGTH * n : vf + V_LANE_LENGTH * n + m]
    progress = fb[vf + V_LC_PROGRESS * n : vf + V_LC_PROGRESS * n + m]
    still_since = fb[vf + V_STILL_SINCE * n : vf + V_STILL_SINCE * n + m]
    completed, dead, waiting, single = 0, 0, 0, True
    for i in range(m):
        s[i] += ds[i]
        if n_lane_changes:
            progress[i] += ds[i]
        if ds[i] > STILL_DS_M:
            still_since[i] = time_s
    if n_lane_changes:
        for i in range(m):
            if bb[V_LANE_CHANGING * n + i] and progress[i] >= fb[vf + V_LC_LENGTH * n + i]:
                bb[V_LANE_CHANGING * n + i] = False
                completed += 1
                dead += refresh(i, ib, fb, bb, tib, tfb, tbb, curve_speed)
    for i in range(m):  # advance_lane; choose_successor picks at random among two or more
        while s[i] >= lane_length[i]:
            path = pa + i * PATH_LEN
            if ib[path + 1] == dummy:  # dead end
                s[i], fb[E_SPEED * e + i] = lane_length[i] - 1e-3, 0.0
                break
            last = ib[path + PATH_LEN - 1]
            n_succ = tib[ss + last + 1] - tib[ss + last]
            if n_succ >= 2:
                waiting += 1
                single &= s[i] - lane_length[i] < tfb[lf + L_LENGTH * nl + ib[path + 1]]  # no second lane end
                break
            pick = tib[si + tib[ss + last]] if n_succ == 1 else dummy
            dead += _next_lane(i, pick, ib, fb, bb, tib, tfb, tbb, curve_speed)
    poses(m, ib, fb, bb, tib, tfb, tbb)
    return ds, completed, dead, waiting, single


@traffic_jit
def take_picks(m, draws, ib, fb, bb, tib, tfb, tbb, curve_speed):
    """Finishes the cars `step` left at a lane end with one random pick each: draws[k] (Generator.random(),
    in slot order) picks the k-th one's new last lane as choose_successor does. Returns the change of
    n_dead_ends; sets the poses."""
    n, e, nl, ns = ib[0], ib[1], ib[2], ib[3]
    pa, vf = state_offsets(n, e, nl, ns)[3], state_offsets(n, e, nl, ns)[7]
    _, _, ss, si, _, _, _, _, _, _, _, _, _ = _table(tib)
    dead, k = 0, 0
    for i in range(m):
        if fb[E_S * e + i] >= fb[vf + V_LANE_LENGTH * n + i]:
            last = ib[pa + i * PATH_LEN + PATH_LEN - 1]
            lo, n_succ = tib[ss + last], tib[ss + last + 1] - tib[ss + last]
            pick = tib[si + lo + int(draws[k] * n_succ)]
            k += 1
            dead += _next_lane(i, pick, ib, fb, bb, tib, tfb, tbb, curve_speed)
    poses(m, ib, fb, bb, tib, tfb, tbb)
    return dead
