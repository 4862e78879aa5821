"""The state of the NPC vehicles as one struct of named arrays over the vehicle pool (highway-env style).

:class:`TrafficState` holds everything that changes while traffic runs: per-vehicle arrays (length `pool`,
one row per mocap slot, active or parked), the leader-entry buffers the vectorised step scans, and a few
scalars. :class:`LaneLookup` holds the lane attributes that the scalar per-vehicle bookkeeping reads, as
Python lists (indexing a list with an int is much cheaper than indexing an array), and the kernels' packed
copy. The functions here keep a vehicle's cached lane attributes consistent with its path; they run only
when a vehicle is spawned, is given a new path, changes lane or enters the next lane (the step's kernel
does the same in compiled code). The per-step update is :mod:`covlm_mj.sim.traffic.step`; the
scenario-facing API is :class:`covlm_mj.sim.traffic.TrafficManager`.

Conventions: lanes are indices into the :class:`~covlm_mj.sim.traffic.lanetable.LaneTable`; index
``n_lanes`` is the dummy lane (parked slots, "no lane"). `s` is arc length along a lane from its start, in
metres.

Leader entries: the leader search scans one flat buffer of entries (lane, s, half length, speed, and the
junction lane the entry occupies). Its first `pool` entries ARE the vehicles: ``lane``, ``s_m``,
``half_length_m`` and ``speed_mps`` are numpy views of the first `pool` elements of ``entry_lane``,
``entry_s_m``, ``entry_half_length_m`` and ``entry_speed_mps``, so a vehicle never has to be copied into
the buffer (writing its speed writes its entry). The rest of the buffer is refilled every plan with
pseudo-entries: cars on a sibling lane, lane-changing cars on their old lane, the ego and pedestrians.
Keep those arrays views: rebinding one of them (``state.s_m = ...``) silently breaks the leader search.

Packed buffers: the numba kernels of :mod:`covlm_mj.sim.traffic.kernels` take three flat buffers (int,
float, bool) rather than dozens of arrays (each argument costs a call ~0.1-0.3 us). Every named array of a
TrafficState, the entry buffers included, is a view of a slice of one of `buffers`
(``kernels.state_offsets`` lays them out): the same rule holds, never rebind one. Likewise the
:class:`~covlm_mj.sim.traffic.lanetable.LaneTable` gets packed copies of its arrays (:func:`table_arrays`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from covlm_mj.sim.traffic import kernels as kn
from covlm_mj.sim.traffic.idm import IDMParams
from covlm_mj.sim.traffic.kernels import INVALID, PATH_LEN  # noqa: F401  (INVALID: lane not on the path)
from covlm_mj.sim.traffic.lanetable import MAX_SIBLINGS, LaneTable

MAX_OBSTACLE_ENTRIES = 256  # leader entries per plan for lane points near the ego and pedestrians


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

    # --- the flat buffers every array above is a view of (see the module docstring) ------------------------
    buffers: tuple[np.ndarray, np.ndarray, np.ndarray]  # int, float, bool (kernels.state_offsets)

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
        buffers = kn.state_buffers(n, size, n_lanes + 1, MAX_SIBLINGS)
        v = kn.state_views(*buffers)
        entry_i, veh_i, path, sibling_lane, entry_f, veh_f = (
            v[k] for k in ("entry_i", "veh_i", "path", "sibling_lane", "entry_f", "veh_f")
        )
        path_offset, lot, path_speed_sq = v["path_offset"], v["lane_offset_table"], v["path_speed_sq"]
        sibling_overlap, gaps, speeds, xy, veh_b = (
            v[k] for k in ("sibling_overlap", "gaps", "speeds", "xy", "veh_b")
        )
        entry_i[:], path[:], sibling_lane[:], lot[:] = dummy, dummy, dummy, INVALID
        entry_f[kn.E_HALF_LENGTH, :n] = half_length_m
        veh_i[kn.V_LANE_CHANGE_FROM] = dummy
        veh_f[kn.V_HALF_WIDTH], veh_f[kn.V_SPEED_FACTOR], veh_f[kn.V_OVERRIDE] = half_width_m, 1.0, np.nan
        veh_f[kn.V_ARRIVAL], veh_f[kn.V_DEAD_END] = np.inf, np.inf
        veh_f[kn.V_INV_STEP], veh_f[kn.V_LC_LENGTH] = 1.0, 1.0
        veh_b[kn.V_FROZEN] = True
        return cls(
            entry_lane=entry_i[0],
            entry_s_m=entry_f[kn.E_S],
            entry_half_length_m=entry_f[kn.E_HALF_LENGTH],
            entry_speed_mps=entry_f[kn.E_SPEED],
            occupied_lane=entry_i[1],
            occupied_rear_shift_m=entry_f[kn.E_REAR_SHIFT],
            lane=entry_i[0, :n],
            s_m=entry_f[kn.E_S, :n],
            half_length_m=entry_f[kn.E_HALF_LENGTH, :n],
            speed_mps=entry_f[kn.E_SPEED, :n],
            half_width_m=veh_f[kn.V_HALF_WIDTH],
            xy=xy,
            heading_rad=veh_f[kn.V_HEADING],
            active=veh_b[kn.V_ACTIVE],
            stopped=veh_b[kn.V_STOPPED],
            frozen=veh_b[kn.V_FROZEN],
            committed=veh_b[kn.V_COMMITTED],
            speed_factor=veh_f[kn.V_SPEED_FACTOR],
            desired_speed_override_mps=veh_f[kn.V_OVERRIDE],
            arrival_time_s=veh_f[kn.V_ARRIVAL],
            still_since_s=veh_f[kn.V_STILL_SINCE],
            path=path,
            path_offset_m=path_offset,
            lane_offset_table=lot,
            path_speed_sq=path_speed_sq,
            dead_end_s_m=veh_f[kn.V_DEAD_END],
            needs_junction_rule=veh_b[kn.V_NEEDS_RULE],
            merges_next=veh_b[kn.V_MERGES_NEXT],
            lane_length_m=veh_f[kn.V_LANE_LENGTH],
            lane_inv_step_per_m=veh_f[kn.V_INV_STEP],
            lane_first_point=veh_i[kn.V_FIRST_POINT],
            lane_last_segment=veh_i[kn.V_LAST_SEGMENT],
            sibling_lane=sibling_lane,
            sibling_overlap_m=sibling_overlap,
            lane_changing=veh_b[kn.V_LANE_CHANGING],
            lane_change_from=veh_i[kn.V_LANE_CHANGE_FROM],
            lane_change_s_shift_m=veh_f[kn.V_LC_SHIFT],
            lane_change_offset_m=veh_f[kn.V_LC_OFFSET],
            lane_change_progress_m=veh_f[kn.V_LC_PROGRESS],
            lane_change_length_m=veh_f[kn.V_LC_LENGTH],
            gap_buffer_m=gaps,
            leader_speed_buffer_mps=speeds,
            slot_index=np.arange(n),
            buffers=buffers,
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
    kernel_arrays: tuple  # the LaneTable's buffers (table_arrays) and the curve speeds, for the kernels

    @classmethod
    def build(cls, table: LaneTable, idm: IDMParams) -> LaneLookup:
        curve = np.sqrt(idm.lateral_accel * table.min_radius)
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
            curve_speed_mps=curve.tolist(),
            successors=successors(table),
            siblings=table.siblings,
            sibling_overlap_m=table.sibling_overlap,
            kernel_arrays=(*table_arrays(table), np.ascontiguousarray(curve, np.float64)),
        )


def successors(table: LaneTable) -> list[list[int]]:
    """The lanes a car may take after each lane: construction zones avoided where possible."""
    good = [[int(x) for x in succ if not table.avoid[x]] for succ in table.successors]
    return [g or succ.tolist() for g, succ in zip(good, table.successors, strict=True)]


def table_arrays(table: LaneTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The LaneTable's packed buffers for the kernels (laid out by kernels.table_offsets), built
    once per table and kept on it."""
    if table.kernel_arrays is not None:
        return table.kernel_arrays
    succ, grid = successors(table), table.grid
    nl, points = table.n + 1, len(table.xyh)
    cells, n_grid = grid.shape[0] * grid.shape[1], len(grid.index)
    n_succ = sum(len(s) for s in succ)
    buffers = ibuf, fbuf, _ = kn.table_buffers(nl, points, n_succ, cells, n_grid, MAX_SIBLINGS)
    ibuf[5:8] = (grid.shape[1], *kn.dot2_modes())
    fbuf[: kn.TABLE_HEADER_F] = (grid.origin[0], grid.origin[1], grid.cell, 2.0)
    v = kn.table_views(*buffers)
    lane_i, siblings, succ_start, succ_index = v["lane_i"], v["siblings"], v["succ_start"], v["succ_index"]
    grid_start, grid_index, pt_lane, lane_f = v["grid_start"], v["grid_index"], v["pt_lane"], v["lane_f"]
    sibling_overlap, pt, clear_s, lane_b = v["sibling_overlap"], v["pt"], v["clear_s"], v["lane_b"]
    lane_i[kn.L_FIRST_POINT], lane_i[kn.L_LAST_SEGMENT] = table.off, table.nseg - 1
    siblings[:], sibling_overlap[:] = table.siblings, table.sibling_overlap
    succ_start[:] = np.cumsum([0] + [len(s) for s in succ])
    succ_index[:] = [x for s in succ for x in s]
    grid_start[:], grid_index[:], pt_lane[:] = grid.start, grid.index, table.pt_lane
    lane_f[kn.L_LENGTH], lane_f[kn.L_INV_STEP], lane_f[kn.L_SPEED_LIMIT] = (
        table.length,
        table.inv_ds,
        table.speed_limit,
    )
    pt[:, :3], pt[:, 3:6], pt[:, 6] = table.xyh, table.dxyh, table.pt_s
    clear_s[:] = table.clear_s
    lane_b[kn.L_IS_ROAD], lane_b[kn.L_IN_JUNCTION] = table.is_road, table.in_junction
    lane_b[kn.L_HAS_CONFLICT], lane_b[kn.L_MERGE_TARGET] = table.has_conflict, table.merge_target
    table.kernel_arrays = buffers
    return buffers


def choose_successor(state: TrafficState, lanes: LaneLookup, lane: int) -> int:
    """A random successor of `lane` (avoiding construction zones if it can); the dummy at a dead end."""
    pool = lanes.successors[lane]
    if len(pool) < 2:
        return pool[0] if pool else lanes.dummy
    return pool[int(state.rng.random() * len(pool))]


def refresh_vehicle(state: TrafficState, lanes: LaneLookup, i: int) -> None:
    """Recomputes vehicle i's path offsets (path_offset_m, its lane_offset_table row), its junction and
    merge flags, its junction occupancy entry, its copies of its lane's attributes and its desired speeds
    on the path, from its `path`, `lane_changing` and `committed` (a kernel: kernels.refresh; it
    runs when a vehicle gets a new path or lane)."""
    state.n_dead_ends += kn.refresh(int(i), *state.buffers, *lanes.kernel_arrays)
