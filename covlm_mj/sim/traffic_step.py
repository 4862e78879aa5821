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
At these array sizes numpy's fixed cost per call dominated, so the plan (leaders, junction rule, IDM) and
the per-step move are numba kernels (:mod:`covlm_mj.sim.traffic_kernels`, bit for bit the numpy code they
replaced) over the state's arrays; the scalar bookkeeping that runs when a car enters its next lane or
finishes a lane change stays Python. The plan runs every `TrafficConfig.update_interval` control steps. The
functions take the state, the static lane table and parameters, never the manager.
"""

from __future__ import annotations

import numpy as np

from covlm_mj.sim import traffic_kernels as kernels
from covlm_mj.sim.idm import IDMParams, idm_acceleration
from covlm_mj.sim.lanetable import LaneTable
from covlm_mj.sim.traffic_config import TrafficConfig
from covlm_mj.sim.traffic_state import LaneLookup, TrafficState, choose_successor, refresh_vehicle

STILL_DS_M = 0.005  # m per control step (0.18 km/h at 10 Hz): below this a car stands still
_NO_PEDS = np.zeros((0, 2))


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
        ds = _plan(state, table, cfg.idm, m, dt * interval, interval, ego_xy, ego_yaw, ego_speed, peds)
        state.planned_ds_m = ds
    need = kernels.move(
        m,
        ds,
        state.s_m,
        state.lane_length_m,
        state.n_lane_changes,
        state.lane_changing,
        state.lane_change_progress_m,
        state.lane_change_length_m,
        state.still_since_s,
        state.time_s,
        STILL_DS_M,
        state.lane_inv_step_per_m,
        state.lane_first_point,
        state.lane_last_segment,
        table.xyh,
        table.dxyh,
        state.xy,
        state.heading_rad,
    )  # s += ds (and the lane-change progress), still_since_s; the poses too when need == 0
    if need:
        if state.n_lane_changes:
            progress = state.lane_change_progress_m
            done = state.lane_changing[:m] & (progress[:m] >= state.lane_change_length_m[:m])
            for i in done.nonzero()[0].tolist():
                state.lane_changing[i] = False
                state.n_lane_changes -= 1
                refresh_vehicle(state, lanes, i)
        for i in (state.s_m[:m] >= state.lane_length_m[:m]).nonzero()[0].tolist():
            advance_lane(state, lanes, i)
        update_poses(state, table)
    elif state.n_lane_changes:
        _lane_change_poses(state)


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
    kernels.poses(
        m,
        state.s_m,
        state.lane_inv_step_per_m,
        state.lane_first_point,
        state.lane_last_segment,
        table.xyh,
        table.dxyh,
        state.xy,
        state.heading_rad,
    )
    if state.n_lane_changes:
        _lane_change_poses(state)


def _lane_change_poses(state: TrafficState) -> None:
    """Adds the lane-change S-curve to the centreline poses of slots below n_used (numpy: np.arctan is
    SVML on AVX512 builds, not libm, so it stays a numpy call)."""
    m = state.n_used
    xy, h = state.xy[:m], state.heading_rad[:m]
    on, d0, total = state.lane_changing[:m], state.lane_change_offset_m[:m], state.lane_change_length_m[:m]
    q = np.clip(state.lane_change_progress_m[:m] / total, 0.0, 1.0)
    d = d0 * (1.0 - q * q * (3.0 - 2.0 * q)) * on
    dd = -d0 * 6.0 * q * (1.0 - q) / total
    xy = xy + d[:, None] * np.stack([-np.sin(h), np.cos(h)], axis=1)
    h = h + np.arctan(dd) * on
    state.xy[:m], state.heading_rad[:m] = xy, h


def _plan(
    state: TrafficState,
    table: LaneTable,
    params: IDMParams,
    m: int,
    dt: float,
    interval: int,
    ego_xy,
    ego_yaw: float,
    ego_speed: float,
    peds,
) -> np.ndarray:
    """Leaders, junction rule and IDM over the next dt: sets the speeds, returns the displacement per
    control step (the interval's displacement / `interval`)."""
    p, st, grid = params, state, table.grid
    has_ego = ego_xy is not None
    ex, ey = (float(ego_xy[0]), float(ego_xy[1])) if has_ego else (0.0, 0.0)
    peds = _NO_PEDS if peds is None else np.ascontiguousarray(np.asarray(peds, np.float64).reshape(-1, 2))
    dot_1, dot_n = kernels.dot2_modes()
    args = (
        m,
        st.pool,
        table.n,
        st.entry_lane,
        st.entry_s_m,
        st.entry_half_length_m,
        st.entry_speed_mps,
        st.occupied_lane,
        st.occupied_rear_shift_m,
        st.sibling_lane,
        st.sibling_overlap_m,
        st.n_lane_changes,
        st.lane_changing,
        st.lane_change_from,
        st.lane_change_progress_m,
        st.lane_change_length_m,
        st.lane_change_s_shift_m,
        st.lane_offset_table,
        st.merges_next,
        st.path,
        st.needs_junction_rule,
        st.arrival_time_s,
        st.committed,
        st.lane_length_m,
        st.n_dead_ends,
        st.dead_end_s_m,
        st.path_offset_m,
        st.path_speed_sq,
        st.any_override,
        st.desired_speed_override_mps,
        float(st.time_s),
        grid.origin[0],
        grid.origin[1],
        float(grid.cell),
        grid.shape[0],
        grid.shape[1],
        grid.start,
        grid.index,
        table.pts,
        table.hdg,
        table.pt_lane,
        table.pt_s,
        table.clear_s,
        has_ego,
        ex,
        ey,
        float(ego_yaw),
        float(ego_speed),
        peds,
        dot_1,
        dot_n,
        float(p.comfort_decel),
        float(p.min_gap),
        st.gap_buffer_m,
        st.leader_speed_buffer_mps,
    )
    k, v0, cap = kernels.plan_leaders(*args)
    v, gaps, speeds = st.speed_mps[:m], st.gap_buffer_m, st.leader_speed_buffer_mps
    if p.delta == 4.0:
        idm = (float(p.max_accel), float(p.comfort_decel), float(p.time_headway), float(p.min_gap))
        return kernels.plan_idm4(
            m, v, v0, gaps, speeds, k, cap, *idm, float(p.max_decel), dt, interval, st.any_frozen, st.frozen
        )
    acc = idm_acceleration(p, v, v0, gaps[:m, :k], speeds[:m, :k])  # its power: SVML on AVX512 builds
    return kernels.plan_finish(m, v, acc, cap, dt, interval, st.any_frozen, st.frozen)
