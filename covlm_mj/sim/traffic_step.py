"""One control step of the NPC vehicles, vectorised over a :class:`~covlm_mj.sim.traffic_state.TrafficState`.

Candidate leaders per vehicle (each a bumper gap and a speed; the IDM takes the most restrictive):
1. path leader: the nearest *entry* ahead on the lanes of the vehicle's path, from the dense vehicle x lane
   offset table `lane_offset_table`: distance = offset[i, entry lane] - s_i + s_entry. Entries are the
   vehicles themselves, then pseudo-entries: a car in the first, still overlapping metres of a sibling
   connector, a lane-changing car on its old lane, the ego and pedestrians on every lane whose centreline
   passes close to them;
2. merge leader: a car on another lane whose next lane is on this vehicle's path and which is nearer
   that merge point (a virtual car at the same distance before it);
3. stop line: a junction that must be yielded to (see the docstring of :mod:`covlm_mj.sim.traffic`) or a
   dead end.
At these array sizes the fixed cost of each numpy call dominates, so the code keeps their number low
(cached per-vehicle lane attributes, preallocated buffers, no per-vehicle Python loops except for cars
that change lane), and the plan (leaders, junction rule, IDM) runs every `TrafficConfig.update_interval`
control steps. The functions take the state, the static lane table and parameters, never the manager.
"""

from __future__ import annotations

import math

import numpy as np

from covlm_mj.sim.idm import IDMParams, idm_acceleration
from covlm_mj.sim.lanetable import LaneTable
from covlm_mj.sim.traffic_config import TrafficConfig
from covlm_mj.sim.traffic_state import INVALID, LaneLookup, TrafficState, choose_successor, refresh_vehicle

EGO_HALF_AXIS = 1.5  # the ego's footprint: a capsule of radius 1.1 m around its axis from -1.5 to 1.5 m
EGO_REACH = 2.2  # m from the ego's axis: a car's half width + the capsule radius + margin
PED_REACH = 1.8  # m from a pedestrian: a car's half width + 0.3 m radius + 0.6 m margin
EGO_ENTRY_HL = -1.1  # a hit point lies ~reach - ego radius (1.1 m) before the ego's body
PED_ENTRY_HL = -0.9  # ... and reach - radius - margin before a pedestrian (the margin is kept)
STOP_LINE_OFFSET = 1.0  # m before a junction lane's start where a waiting car's front stops
STILL_DS_M = 0.005  # m per control step (0.18 km/h at 10 Hz): below this a car stands still


def step_vehicles(
    state: TrafficState,
    table: LaneTable,
    lanes: LaneLookup,
    cfg: TrafficConfig,
    dt: float,
    ego_xy,
    ego_yaw: float,
    ego_speed: float,
    peds,
) -> None:
    """Advances the active vehicles by dt. Every `update_interval` steps the leaders, the junction rule and
    the IDM are evaluated for the whole interval; each step then moves a car by its share of the interval's
    (collision-capped) displacement, so poses still change every step."""
    m = state.n_used
    state.time_s += dt
    if m == 0:
        return
    interval = cfg.update_interval
    state.plan_phase = (state.plan_phase + 1) % interval
    ds = state.planned_ds_m
    if state.plan_phase == 0 or ds is None or len(ds) != m:
        state.plan_phase = 0
        ds = _plan(state, table, cfg.idm, m, dt * interval, ego_xy, ego_yaw, ego_speed, peds)
        ds /= interval
        state.planned_ds_m = ds
    s = state.s_m[:m]
    s += ds
    if state.n_lane_changes:
        progress = state.lane_change_progress_m
        progress[:m] += ds
        done = state.lane_changing[:m] & (progress[:m] >= state.lane_change_length_m[:m])
        for i in done.nonzero()[0].tolist():
            state.lane_changing[i] = False
            state.n_lane_changes -= 1
            refresh_vehicle(state, lanes, i)
    for i in (s >= state.lane_length_m[:m]).nonzero()[0].tolist():
        advance_lane(state, lanes, i)
    state.still_since_s[:m][ds > STILL_DS_M] = state.time_s
    update_poses(state, table)


def advance_lane(state: TrafficState, lanes: LaneLookup, i: int) -> None:
    """Moves vehicle i past the end of its lane onto the next lane(s) of its path (which gets a new random
    last lane), or holds it at a dead end."""
    s, path, dummy = state.s_m, state.path, lanes.dummy
    while s[i] >= state.lane_length_m[i]:
        if path[i, 1] == dummy:  # dead end
            s[i], state.speed_mps[i] = state.lane_length_m[i] - 1e-3, 0.0
            break
        s[i] -= state.lane_length_m[i]
        path[i, :-1] = path[i, 1:]
        path[i, -1] = choose_successor(state, lanes, int(path[i, -2]))
        state.lane[i], state.committed[i], state.arrival_time_s[i] = path[i, 0], False, np.inf
        state.lane_change_from[i] = dummy
        refresh_vehicle(state, lanes, i)


def update_poses(state: TrafficState, table: LaneTable) -> None:
    """Sets xy and heading_rad of slots below n_used from lane and s (plus the lane-change S-curve)."""
    m = state.n_used
    u = state.s_m[:m] * state.lane_inv_step_per_m[:m]
    k = u.astype(np.intp)
    np.minimum(k, state.lane_last_segment[:m], out=k)
    idx = state.lane_first_point[:m] + k
    p = table.xyh[idx]
    p += table.dxyh[idx] * (u - k)[:, None]
    xy, h = p[:, :2], p[:, 2]
    if state.n_lane_changes:
        on, d0, total = (
            state.lane_changing[:m],
            state.lane_change_offset_m[:m],
            state.lane_change_length_m[:m],
        )
        q = np.clip(state.lane_change_progress_m[:m] / total, 0.0, 1.0)
        d = d0 * (1.0 - q * q * (3.0 - 2.0 * q)) * on
        dd = -d0 * 6.0 * q * (1.0 - q) / total
        xy = xy + d[:, None] * np.stack([-np.sin(h), np.cos(h)], axis=1)
        h = h + np.arctan(dd) * on
    state.xy[:m], state.heading_rad[:m] = xy, h


def _obstacles(table: LaneTable, ego_xy, ego_yaw: float, ego_speed: float, peds) -> list:
    """Lane entries (lane, s, half length, speed) for every lane point within a car's half width + a radius
    + margin of the ego's axis or of a pedestrian. The half length is negative: the nearest such point lies
    that much before the body, so gaps come out bumper to bumper."""
    t, out = table, []
    if ego_xy is not None:
        x, y = float(ego_xy[0]), float(ego_xy[1])
        idx = t.grid.near(x, y)
        if len(idx):
            c, sn = math.cos(ego_yaw), math.sin(ego_yaw)
            rel = t.pts[idx]
            rel -= (x, y)
            along = rel @ (c, sn)
            lat = rel @ (-sn, c)
            along -= np.minimum(np.maximum(along, -EGO_HALF_AXIS), EGO_HALF_AXIS)
            along *= along
            lat *= lat
            along += lat
            hit = idx[(along < EGO_REACH * EGO_REACH).nonzero()[0]]
            if len(hit):
                v = np.cos(t.hdg[hit] - ego_yaw)
                v *= ego_speed
                out.append((t.pt_lane[hit], t.pt_s[hit], EGO_ENTRY_HL, np.maximum(v, 0.0)))
    if peds is not None:
        for x, y in np.asarray(peds, float).reshape(-1, 2).tolist():
            idx = t.grid.near(x, y)
            rel = t.pts[idx] - (x, y)
            hit = idx[((rel * rel).sum(axis=1) < PED_REACH * PED_REACH).nonzero()[0]]
            if len(hit):
                out.append((t.pt_lane[hit], t.pt_s[hit], PED_ENTRY_HL, 0.0))
    return out


def _path_leaders(state: TrafficState, dummy: int, m: int, rear: np.ndarray, obstacles: list):
    """(gap, leader speed, entry_offset = lane_offset_table[:m, entry lanes], entry count) of each vehicle's
    nearest entry ahead, after appending this plan's pseudo-entries to the entry buffers."""
    s, hl, speed = state.s_m[:m], state.half_length_m[:m], state.speed_mps
    entry_lane, entry_s, entry_hl, entry_v = (
        state.entry_lane,
        state.entry_s_m,
        state.entry_half_length_m,
        state.entry_speed_mps,
    )
    occupied, rear_shift = state.occupied_lane, state.occupied_rear_shift_m
    ne, cap = state.pool, len(entry_lane)
    r, c = (rear[:, None] < state.sibling_overlap_m[:m]).nonzero()
    extra = [(state.sibling_lane[r, c], s[r], hl[r], speed[r])] if len(r) else []
    if state.n_lane_changes:
        old = state.lane_change_from
        leaving = state.lane_change_progress_m[:m] < 0.6 * state.lane_change_length_m[:m]
        r = (state.lane_changing[:m] & leaving & (old[:m] != dummy)).nonzero()[0]
        extra.append((old[r], s[r] + state.lane_change_s_shift_m[r], hl[r], speed[r]))
    for lane, ls, lh, lv in extra + obstacles:
        k = min(len(lane), cap - ne)
        entry_lane[ne : ne + k], entry_s[ne : ne + k], entry_hl[ne : ne + k] = lane[:k], ls[:k], lh
        entry_v[ne : ne + k] = lv
        occupied[ne : ne + k], rear_shift[ne : ne + k] = lane[:k], lh
        ne += k
    entry_offset = state.lane_offset_table[:m][:, entry_lane[:ne]]
    dist = entry_offset + entry_s[:ne]
    dist -= s[:, None]
    gap = dist - entry_hl[:ne]
    gap -= hl[:, None]
    gap[dist <= 1e-3] = np.inf
    j = gap.argmin(axis=1)
    return gap[state.slot_index[:m], j], entry_v[j], entry_offset, ne


def _merge_leaders(state: TrafficState, m: int, entry_offset: np.ndarray, rem: np.ndarray):
    """(gap, speed) of the nearest car about to merge into a lane of this vehicle's path ahead of it."""
    mergers = state.merges_next[:m].nonzero()[0]
    if not len(mergers):
        return None, None
    hl = state.half_length_m
    dist = state.lane_offset_table[:m][:, state.path[mergers, 1]]
    dist -= state.s_m[:m, None]  # distance from i to the start of the merger's next lane
    rem_j = rem[mergers]
    ok = dist > rem_j
    ok &= entry_offset[:, mergers] < 0.5 * INVALID  # the merger's own lane is not on i's path
    if not np.count_nonzero(ok):
        return None, None
    dist -= rem_j
    dist -= hl[mergers]
    dist -= hl[:m, None]
    dist[~ok] = np.inf
    j = dist.argmin(axis=1)
    return dist[state.slot_index[:m], j], state.speed_mps[mergers[j]]


def _junction_rule(
    state: TrafficState, table: LaneTable, params: IDMParams, m: int, d_front, lead_gap, ne: int
):
    """Commits cars that may enter their next junction lane; returns the stop-line gap of those that wait,
    or None. Occupants: cars on a junction lane or committed to one, and pseudo-entries (ego, pedestrians)."""
    approaching = state.needs_junction_rule[:m].nonzero()[0]
    if not len(approaching):
        return None
    next_lane = state.path[approaching, 1]
    occupant_rear = state.entry_s_m[:ne] - state.occupied_rear_shift_m[:ne]
    clear_s = table.clear_s
    blocked = (clear_s[state.occupied_lane[:ne]][:, next_lane].T > occupant_rear).any(axis=1)
    v, df = state.speed_mps[approaching], d_front[approaching]
    at_line = (df <= np.maximum(v * v * (0.5 / params.comfort_decel) + 2.0, 4.0)) & (
        lead_gap[approaching] > df
    )
    wait = blocked
    if np.count_nonzero(at_line):
        ci, cn = approaching[at_line], next_lane[at_line]
        arrive = state.arrival_time_s
        arrive[ci[np.isinf(arrive[ci])]] = state.time_s
        key = arrive[ci] + ci * 1e-6  # first come, first served; ties by slot
        lose = (np.isfinite(clear_s[cn[:, None], cn[None, :]]) & (key < key[:, None])).any(axis=1)
        go = ci[~lose & ~blocked[at_line]]
        if len(go):
            state.committed[go], arrive[go], state.needs_junction_rule[go] = True, np.inf, False
            state.occupied_lane[go] = state.path[go, 1]
            state.occupied_rear_shift_m[go] = state.lane_length_m[go] + state.half_length_m[go]
        wait = blocked.copy()
        wait[at_line] |= lose | blocked[at_line]
    w = approaching[wait]
    if not len(w):
        return None
    stop = np.full(m, np.inf)
    stop[w] = d_front[w] + (params.min_gap - STOP_LINE_OFFSET)
    return stop


def _plan(
    state: TrafficState,
    table: LaneTable,
    params: IDMParams,
    m: int,
    dt: float,
    ego_xy,
    ego_yaw: float,
    ego_speed: float,
    peds,
) -> np.ndarray:
    """Leaders, junction rule and IDM over the next dt: sets the speeds, returns the displacements."""
    p = params
    s, v, hl = state.s_m[:m], state.speed_mps[:m], state.half_length_m[:m]
    rem = state.lane_length_m[:m] - s
    front = s + hl
    d_front = rem - hl
    obstacles = _obstacles(table, ego_xy, ego_yaw, ego_speed, peds)
    lead_gap, lead_v, entry_offset, ne = _path_leaders(state, table.n, m, s - hl, obstacles)
    merge_gap, merge_v = _merge_leaders(state, m, entry_offset, rem)
    stop_gap = _junction_rule(state, table, p, m, d_front, lead_gap, ne)
    if state.n_dead_ends:  # dead end within two lanes: stop before it
        end_gap = state.dead_end_s_m[:m] - front + (p.min_gap - STOP_LINE_OFFSET)
        stop_gap = end_gap if stop_gap is None else np.minimum(stop_gap, end_gap)

    # desired speed: lane limit x factor, capped in bends, anticipated over the next two lanes
    dk = state.path_offset_m[:m, :3] - front[:, None]
    np.maximum(dk, 0.0, out=dk)
    dk *= 2.0 * p.comfort_decel
    dk += state.path_speed_sq[:m]
    v0 = np.sqrt(dk.min(axis=1))
    if state.any_override:
        override = state.desired_speed_override_mps[:m]
        v0 = np.where(np.isnan(override), v0, override)

    k = 1
    gaps, speeds = state.gap_buffer_m[:m], state.leader_speed_buffer_mps[:m]
    gaps[:, 0], speeds[:, 0] = lead_gap, lead_v
    cap = lead_gap
    if merge_gap is not None:
        gaps[:, k], speeds[:, k] = merge_gap, merge_v
        cap = np.minimum(cap, merge_gap)
        k += 1
    if stop_gap is not None:
        gaps[:, k], speeds[:, k] = stop_gap, 0.0
        k += 1
    acc = idm_acceleration(p, v, v0, gaps[:, :k], speeds[:, :k])
    vn = v + acc * dt
    np.maximum(vn, 0.0, out=vn)
    ds = (v + vn) * (0.5 * dt)
    # never drive into a leader or over a stop line, whatever the dynamics say
    cap = cap - 0.2
    if stop_gap is not None:
        cap = np.minimum(cap, np.where(stop_gap < np.inf, d_front, np.inf))
    over = (ds > cap).nonzero()[0]
    if len(over):
        ds[over] = np.maximum(cap[over], 0.0)
        vn[over] = np.minimum(vn[over], ds[over] / dt)
    if state.any_frozen:
        frozen = state.frozen[:m]
        ds[frozen], vn[frozen] = 0.0, 0.0
    v[:] = vn
    return ds
