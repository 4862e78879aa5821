"""The state of the NPC vehicles as one struct of named arrays over the vehicle pool (highway-env style).

:class:`TrafficState` holds everything that changes while traffic runs: per-vehicle arrays (length `pool`,
one row per mocap slot, active or parked), the leader-entry buffers the vectorised step scans, and a few
scalars. :class:`LaneLookup` holds the lane attributes that the scalar per-vehicle bookkeeping reads, as
Python lists (indexing a list with an int is much cheaper than indexing an array). The functions here keep
a vehicle's cached lane attributes consistent with its path; they run only when a vehicle is spawned, is
given a new path, changes lane or enters the next lane. The per-step update is
:mod:`covlm_mj.sim.traffic_step`; the scenario-facing API is :class:`covlm_mj.sim.traffic.TrafficManager`.

Conventions: lanes are indices into the :class:`~covlm_mj.sim.lanetable.LaneTable`; index ``n_lanes`` is
the dummy lane (parked slots, "no lane"). `s` is arc length along a lane from its start, in metres.

Leader entries: the leader search scans one flat buffer of entries (lane, s, half length, speed, and the
junction lane the entry occupies). Its first `pool` entries ARE the vehicles: ``lane``, ``s_m``,
``half_length_m`` and ``speed_mps`` are numpy views of the first `pool` elements of ``entry_lane``,
``entry_s_m``, ``entry_half_length_m`` and ``entry_speed_mps``, so a vehicle never has to be copied into
the buffer (writing its speed writes its entry). The rest of the buffer is refilled every plan with
pseudo-entries: cars on a sibling lane, lane-changing cars on their old lane, the ego and pedestrians.
Keep those arrays views: rebinding one of them (``state.s_m = ...``) silently breaks the leader search.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from covlm_mj.sim.idm import IDMParams
from covlm_mj.sim.lanetable import MAX_SIBLINGS, LaneTable

INVALID = -1e9  # lane_offset_table entry of a lane that is not on the vehicle's path
MAX_OBSTACLE_ENTRIES = 256  # leader entries per plan for lane points near the ego and pedestrians
PATH_LEN = 8  # lanes per vehicle path buffer (>= 64 m: lanes are >= 8 m long)


@dataclass(eq=False, repr=False, slots=True)
class TrafficState:
    """Everything about the NPC vehicles that changes while traffic runs (see the module docstring)."""

    # --- leader entries: n_entries = pool + pool * (MAX_SIBLINGS + 1) + MAX_OBSTACLE_ENTRIES ----------------
    entry_lane: np.ndarray  # (n_entries,) int: lane the entry is on (the dummy lane: none)
    entry_s_m: np.ndarray  # (n_entries,) arc length of the entry's centre on entry_lane (m)
    entry_half_length_m: np.ndarray  # (n_entries,) half length (m; < 0 for ego / pedestrian lane points)
    entry_speed_mps: np.ndarray  # (n_entries,) speed along entry_lane (m/s)
    occupied_lane: np.ndarray  # (n_entries,) int: junction lane the entry occupies (dummy lane: none)
    occupied_rear_shift_m: np.ndarray  # (n_entries,) entry_s_m minus this = rear's s on occupied_lane (m)

    # --- per vehicle; the first four are views of the entry buffers (their first `pool` entries) ------------
    lane: np.ndarray  # (pool,) int: current lane (the dummy lane for a parked slot)
    s_m: np.ndarray  # (pool,) arc length of the vehicle's centre on `lane` (m)
    half_length_m: np.ndarray  # (pool,) half the body length (m)
    speed_mps: np.ndarray  # (pool,) speed along the lane (m/s)
    half_width_m: np.ndarray  # (pool,) half the body width (m)
    xy: np.ndarray  # (pool, 2) world position of the centre (m); lane-change offset included
    heading_rad: np.ndarray  # (pool,) world heading (rad, counter-clockwise from +x)
    active: np.ndarray  # (pool,) bool: the slot drives in the world (else parked below the ground)
    stopped: np.ndarray  # (pool,) bool: held at speed 0 by a scenario
    frozen: np.ndarray  # (pool,) bool: stopped or not active (never moves)
    committed: np.ndarray  # (pool,) bool: the junction rule let the car enter its next (junction) lane
    speed_factor: np.ndarray  # (pool,) desired speed / lane speed limit, drawn at spawn
    desired_speed_override_mps: np.ndarray  # (pool,) scenario-set desired speed (m/s; NaN: none)
    arrival_time_s: np.ndarray  # (pool,) when the car reached its junction stop line (s; inf: not there)
    still_since_s: np.ndarray  # (pool,) traffic time since which the car has stood still (s; its last move)

    # --- path: the lanes a vehicle will drive through, and their offsets along it ---------------------------
    path: np.ndarray  # (pool, PATH_LEN) int: lanes ahead, path[:, 0] = lane
    path_offset_m: np.ndarray  # (pool, PATH_LEN + 1) start of path[:, k] from the current lane's start (m)
    lane_offset_table: np.ndarray  # (pool, n_lanes + 1) path_offset_m of each path lane (m), else INVALID
    path_speed_sq: np.ndarray  # (pool, 3) desired speed squared on path lanes 0..2 (m^2/s^2)
    dead_end_s_m: np.ndarray  # (pool,) start-of-lane distance to a dead end two lanes ahead (m; inf: none)
    needs_junction_rule: np.ndarray  # (pool,) bool: on a road lane, uncommitted, next lane has conflicts
    merges_next: np.ndarray  # (pool,) bool: active and its next lane is a merge target

    # --- copies of the current lane's attributes (refresh_vehicle) ------------------------------------------
    lane_length_m: np.ndarray  # (pool,) length of `lane` (m)
    lane_inv_step_per_m: np.ndarray  # (pool,) 1 / the spacing of `lane`'s resampled points (1/m)
    lane_first_point: np.ndarray  # (pool,) int: index of `lane`'s first point in the LaneTable arrays
    lane_last_segment: np.ndarray  # (pool,) int: index of `lane`'s last segment within the lane
    sibling_lane: np.ndarray  # (pool, MAX_SIBLINGS) int: lanes sharing `lane`'s start (pad: dummy)
    sibling_overlap_m: np.ndarray  # (pool, MAX_SIBLINGS) s up to which each sibling overlaps `lane` (m)

    # --- lane changes (a smooth lateral S-curve from the old lane's centreline to the new one's) ------------
    lane_changing: np.ndarray  # (pool,) bool: a lane change is under way
    lane_change_from: np.ndarray  # (pool,) int: the old lane (the dummy lane once left behind)
    lane_change_s_shift_m: np.ndarray  # (pool,) s on the old lane minus s on the new one (m)
    lane_change_offset_m: np.ndarray  # (pool,) lateral offset from the new lane at the start (m, left +)
    lane_change_progress_m: np.ndarray  # (pool,) distance driven since the change began (m)
    lane_change_length_m: np.ndarray  # (pool,) distance over which the change completes (m)

    # --- preallocated scratch and constants -----------------------------------------------------------------
    gap_buffer_m: np.ndarray  # (pool, 3) IDM leader candidates: bumper gaps (m)
    leader_speed_buffer_mps: np.ndarray  # (pool, 3) IDM leader candidates: their speeds (m/s)
    slot_index: np.ndarray  # (pool,) int: arange(pool), for row-wise fancy indexing

    # --- scalars --------------------------------------------------------------------------------------------
    pool: int  # vehicle slots (mocap bodies)
    rng: np.random.Generator  # speed factors and random route choices
    time_s: float = 0.0  # traffic time since reset (s)
    n_used: int = 0  # slots 0 .. n_used - 1 are updated (one past the highest slot spawned since reset)
    n_lane_changes: int = 0  # lane changes under way (0: the lane-change code is skipped)
    n_dead_ends: int = 0  # active vehicles with a dead end within two lanes (0: that check is skipped)
    any_frozen: bool = False  # some slot below n_used is frozen
    any_override: bool = False  # some slot below n_used has a desired speed override
    plan_phase: int = 0  # control steps since the last plan (0: the plan ran in this step)
    planned_ds_m: np.ndarray | None = None  # (n_used,) displacement per step until the next plan (m)

    @classmethod
    def allocate(
        cls, pool: int, n_lanes: int, half_length_m: float, half_width_m: float, rng: np.random.Generator
    ) -> TrafficState:
        """An empty state: every slot parked on the dummy lane (call refresh_vehicle for each slot)."""
        n, dummy = pool, n_lanes
        size = n + n * (MAX_SIBLINGS + 1) + MAX_OBSTACLE_ENTRIES  # vehicles, then pseudo-entries
        entry_lane, (entry_s, entry_hl, entry_v) = np.full(size, dummy, np.intp), np.zeros((3, size))
        entry_hl[:n] = half_length_m
        return cls(
            entry_lane=entry_lane,
            entry_s_m=entry_s,
            entry_half_length_m=entry_hl,
            entry_speed_mps=entry_v,
            occupied_lane=np.full(size, dummy, np.intp),
            occupied_rear_shift_m=np.zeros(size),
            lane=entry_lane[:n],
            s_m=entry_s[:n],
            half_length_m=entry_hl[:n],
            speed_mps=entry_v[:n],
            half_width_m=np.full(n, half_width_m),
            xy=np.zeros((n, 2)),
            heading_rad=np.zeros(n),
            active=np.zeros(n, bool),
            stopped=np.zeros(n, bool),
            frozen=np.ones(n, bool),
            committed=np.zeros(n, bool),
            speed_factor=np.ones(n),
            desired_speed_override_mps=np.full(n, np.nan),
            arrival_time_s=np.full(n, np.inf),
            still_since_s=np.zeros(n),
            path=np.full((n, PATH_LEN), dummy, np.intp),
            path_offset_m=np.zeros((n, PATH_LEN + 1)),
            lane_offset_table=np.full((n, n_lanes + 1), INVALID),
            path_speed_sq=np.zeros((n, 3)),
            dead_end_s_m=np.full(n, np.inf),
            needs_junction_rule=np.zeros(n, bool),
            merges_next=np.zeros(n, bool),
            lane_length_m=np.zeros(n),
            lane_inv_step_per_m=np.ones(n),
            lane_first_point=np.zeros(n, np.intp),
            lane_last_segment=np.zeros(n, np.intp),
            sibling_lane=np.full((n, MAX_SIBLINGS), dummy, np.intp),
            sibling_overlap_m=np.zeros((n, MAX_SIBLINGS)),
            lane_changing=np.zeros(n, bool),
            lane_change_from=np.full(n, dummy, np.intp),
            lane_change_s_shift_m=np.zeros(n),
            lane_change_offset_m=np.zeros(n),
            lane_change_progress_m=np.zeros(n),
            lane_change_length_m=np.ones(n),
            gap_buffer_m=np.zeros((n, 3)),
            leader_speed_buffer_mps=np.zeros((n, 3)),
            slot_index=np.arange(n),
            pool=n,
            rng=rng,
        )


@dataclass(frozen=True, eq=False, repr=False)
class LaneLookup:
    """Per-lane attributes (index: lane, the dummy lane last) for the scalar per-vehicle code."""

    dummy: int  # the dummy lane's index (= number of real lanes)
    length_m: list[float]  # lane length (m; the dummy lane is 'infinitely' long)
    inv_step_per_m: list[float]  # 1 / the spacing of the lane's resampled points (1/m)
    first_point: list[int]  # index of the lane's first point in the LaneTable point arrays
    last_segment: list[int]  # index of the lane's last segment within the lane
    is_road: list[bool]  # a road lane (not a junction connector, a ring lane or the dummy)
    in_junction: list[bool]  # a junction connector or roundabout ring lane
    has_conflict: list[bool]  # entering the lane needs the junction rule
    merge_target: list[bool]  # more than one lane leads into this one
    speed_limit_mps: list[float]  # posted limit (m/s)
    curve_speed_mps: list[float]  # speed at which the lane's tightest bend reaches lateral_accel (m/s)
    successors: list[list[int]]  # lanes a car may take next (construction zones avoided where possible)
    siblings: np.ndarray  # (n_lanes + 1, MAX_SIBLINGS) int: lanes sharing the lane's start (pad: dummy)
    sibling_overlap_m: np.ndarray  # (n_lanes + 1, MAX_SIBLINGS) s up to which each sibling overlaps (m)

    @classmethod
    def build(cls, table: LaneTable, idm: IDMParams) -> LaneLookup:
        good = [[int(x) for x in succ if not table.avoid[x]] for succ in table.successors]
        return cls(
            dummy=table.n,
            length_m=table.length.tolist(),
            inv_step_per_m=table.inv_ds.tolist(),
            first_point=table.off.tolist(),
            last_segment=[k - 1 for k in table.nseg.tolist()],
            is_road=table.is_road.tolist(),
            in_junction=table.in_junction.tolist(),
            has_conflict=table.has_conflict.tolist(),
            merge_target=table.merge_target.tolist(),
            speed_limit_mps=table.speed_limit.tolist(),
            curve_speed_mps=np.sqrt(idm.lateral_accel * table.min_radius).tolist(),
            successors=[g or succ.tolist() for g, succ in zip(good, table.successors, strict=True)],
            siblings=table.siblings,
            sibling_overlap_m=table.sibling_overlap,
        )


def choose_successor(state: TrafficState, lanes: LaneLookup, lane: int) -> int:
    """A random successor of `lane` (avoiding construction zones if it can); the dummy at a dead end."""
    pool = lanes.successors[lane]
    if len(pool) < 2:
        return pool[0] if pool else lanes.dummy
    return pool[int(state.rng.random() * len(pool))]


def refresh_vehicle(state: TrafficState, lanes: LaneLookup, i: int) -> None:
    """Recomputes vehicle i's path offsets (path_offset_m, its lane_offset_table row), its junction and
    merge flags, its junction occupancy entry, its copies of its lane's attributes and its desired speeds
    on the path, from its `path`, `lane_changing` and `committed` (scalar code: it runs only when a vehicle
    gets a new path or lane)."""
    row, lens, dummy = state.lane_offset_table[i], lanes.length_m, lanes.dummy
    path = state.path[i].tolist()
    lane, nxt = path[0], path[1]
    offsets, c = [0.0], 0.0
    for ln in path:
        c += lens[ln]
        offsets.append(c)
    state.path_offset_m[i] = offsets
    row[:] = INVALID
    for k in range(PATH_LEN - 1, -1, -1):  # a lane twice on the path: its first occurrence wins
        row[path[k]] = offsets[k]
    if state.lane_changing[i] and state.lane_change_from[i] != dummy:
        row[state.lane_change_from[i]] = -state.lane_change_s_shift_m[i]
    row[dummy] = INVALID
    state.lane_length_m[i], state.lane_inv_step_per_m[i] = lens[lane], lanes.inv_step_per_m[lane]
    state.lane_first_point[i], state.lane_last_segment[i] = lanes.first_point[lane], lanes.last_segment[lane]
    active, committed, hl = bool(state.active[i]), bool(state.committed[i]), float(state.half_length_m[i])
    state.needs_junction_rule[i] = (
        active and lanes.is_road[lane] and lanes.has_conflict[nxt] and not committed
    )
    state.merges_next[i] = active and lanes.merge_target[nxt]
    if lanes.in_junction[lane]:
        state.occupied_lane[i], state.occupied_rear_shift_m[i] = lane, hl
    elif committed:
        state.occupied_lane[i], state.occupied_rear_shift_m[i] = nxt, lens[lane] + hl
    else:
        state.occupied_lane[i], state.occupied_rear_shift_m[i] = dummy, 0.0
    state.sibling_lane[i], state.sibling_overlap_m[i] = lanes.siblings[lane], lanes.sibling_overlap_m[lane]
    f, limit, curve = float(state.speed_factor[i]), lanes.speed_limit_mps, lanes.curve_speed_mps
    state.path_speed_sq[i] = [min(f * limit[x], curve[x]) ** 2 for x in path[:3]]
    was_dead = state.dead_end_s_m[i] < np.inf
    end = next((offsets[k] for k in (1, 2) if path[k] == dummy), np.inf) if active else np.inf
    state.dead_end_s_m[i] = end
    state.n_dead_ends += int(end < np.inf) - int(was_dead)
