"""One control step of the NPC vehicles, vectorised over a :class:`~covlm_mj.sim.traffic.state.TrafficState`.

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
At these array sizes numpy's fixed cost per call dominated, so a step is one call of a numba kernel
(:mod:`covlm_mj.sim.traffic.kernels`, bit for bit the numpy code it replaced) over the state's packed
buffers: the plan (leaders, junction rule, IDM; every `TrafficConfig.update_interval` control steps), the
move, lane-change completions, lanes ends passed and the poses. Python keeps the random picks of a car's
next lanes (the state's numpy Generator: one `random(k)` call for the k cars that need one), the
lane-change S-curve of the poses and, for an IDM delta other than 4, the IDM itself (numpy's power). The
functions take the state, the static lane table and parameters, never the manager.
"""

from __future__ import annotations

import numpy as np

from covlm_mj.sim.traffic import kernels
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.sim.traffic.idm import IDMParams, idm_acceleration
from covlm_mj.sim.traffic.lanetable import LaneTable
from covlm_mj.sim.traffic.state import (
    LaneLookup,
    TrafficState,
    choose_successor,
    refresh_vehicle,
    table_arrays,
)

_NO_PEDS, _NO_DS, _NO_LIGHTS = np.zeros((0, 2)), np.zeros(0), np.zeros(0, np.uint8)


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
    lane_light: np.ndarray = _NO_LIGHTS,
) -> None:
    """Advances the active vehicles by dt. Every `update_interval` steps the leaders, the lights, the
    junction rule and the IDM are evaluated for the whole interval; each step then moves a car by its share
    of the interval's (collision-capped) displacement, so poses still change every step. `lane_light`: the
    state of the light guarding each lane's entry (`TrafficLights.lane_light`; empty without lights)."""
    m = state.n_used
    state.time_s += dt
    if m == 0:
        return
    interval, p = cfg.update_interval, cfg.idm
    state.plan_phase = (state.plan_phase + 1) % interval
    ds = state.planned_ds_m
    plan = state.plan_phase == 0 or ds is None or len(ds) != m
    has_ego = ego_xy is not None
    ex, ey = (float(ego_xy[0]), float(ego_xy[1])) if has_ego else (0.0, 0.0)
    peds = _NO_PEDS if peds is None else np.ascontiguousarray(np.asarray(peds, np.float64).reshape(-1, 2))
    around = (has_ego, ex, ey, float(ego_yaw), float(ego_speed), peds, lane_light)  # what the plan reads
    if plan:
        state.plan_phase = 0
        if p.delta != 4.0:  # the IDM's power stays numpy's: plan apart, then only move in the kernel
            ds = _plan(state, lanes, p, m, float(dt * interval), interval, around)
            plan = False
    ds, completed, dead, waiting, single = kernels.step(
        *state.buffers,
        *lanes.kernel_arrays,
        m,
        state.n_lane_changes,
        state.n_dead_ends,
        state.any_override,
        state.any_frozen,
        float(state.time_s),
        plan,
        _NO_DS if ds is None else ds,
        *around,
        float(p.max_accel),
        float(p.comfort_decel),
        float(p.time_headway),
        float(p.min_gap),
        float(p.max_decel),
        float(dt * interval),
        interval,
    )
    state.planned_ds_m = ds
    state.n_lane_changes -= completed
    state.n_dead_ends += dead
    if waiting and single:  # cars at a lane end whose path gets a random lane: one pick each, in slot order
        state.n_dead_ends += kernels.take_picks(
            m, state.rng.random(waiting), *state.buffers, *lanes.kernel_arrays
        )
    elif waiting:  # (a car that would pass two lane ends in one step) the Python bookkeeping
        for i in (state.s_m[:m] >= state.lane_length_m[:m]).nonzero()[0].tolist():
            advance_lane(state, lanes, i)
        update_poses(state, table)
        return
    if state.n_lane_changes:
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
    kernels.poses(state.n_used, *state.buffers, *table_arrays(table))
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
    lanes: LaneLookup,
    p: IDMParams,
    m: int,
    dt: float,
    interval: int,
    around: tuple,
) -> np.ndarray:
    """The plan for an IDM delta other than 4 (kernels, with numpy's idm_acceleration between): leaders,
    junction rule and IDM over the next dt; sets the speeds, returns the displacement per control step.
    `around`: (has_ego, ego x, ego y, ego yaw, ego speed, pedestrians, lane_light), as `step` passes them."""
    st = state
    k, v0, cap = kernels.plan_leaders(
        *st.buffers,
        *lanes.kernel_arrays[:3],
        m,
        st.n_lane_changes,
        st.n_dead_ends,
        st.any_override,
        float(st.time_s),
        *around,
        float(p.comfort_decel),
        float(p.min_gap),
    )
    v = st.speed_mps[:m]
    acc = idm_acceleration(p, v, v0, st.gap_buffer_m[:m, :k], st.leader_speed_buffer_mps[:m, :k])
    return kernels.plan_finish(m, v, acc, cap, dt, interval, st.any_frozen, st.frozen)
