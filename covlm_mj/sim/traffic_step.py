"""One control step of the NPC vehicles of a :class:`~covlm_mj.sim.traffic.TrafficManager`, vectorised.

Candidate leaders per vehicle (each a bumper gap and a speed; the IDM takes the most restrictive):
1. path leader: the nearest *entry* ahead on the lanes of the vehicle's path, from the dense vehicle x lane
   offset table ``D``: distance = D[i, lane_e] - s_i + s_e. Entries are the vehicles themselves, then
   pseudo-entries: a car in the first, still overlapping metres of a sibling connector, a lane-changing car
   on its old lane, the ego and pedestrians on every lane whose centreline passes close to them;
2. merge leader: a car on another lane whose next lane is on this vehicle's path and which is nearer
   that merge point (a virtual car at the same distance before it);
3. stop line: a junction that must be yielded to (see the docstring of ``traffic``) or a dead end.
Numpy calls cost ~1-2 us each here, so the code keeps their number low (cached per-vehicle lane
attributes, preallocated buffers, no per-vehicle Python loops except for cars that change lane), and the
plan (leaders, junction rule, IDM) runs every `TrafficConfig.update_interval` control steps.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from covlm_mj.sim.idm import idm_acceleration

if TYPE_CHECKING:
    from covlm_mj.sim.traffic import TrafficManager

INVALID = -1e9
MAX_OBSTACLE_ENTRIES = 256
EGO_HALF_AXIS = 1.5  # the ego's footprint: a capsule of radius 1.1 m around its axis from -1.5 to 1.5 m
EGO_REACH = 2.2  # m from the ego's axis: a car's half width + the capsule radius + margin
PED_REACH = 1.8  # m from a pedestrian: a car's half width + 0.3 m radius + 0.6 m margin
EGO_ENTRY_HL = -1.1  # a hit point lies ~reach - ego radius (1.1 m) before the ego's body
PED_ENTRY_HL = -0.9  # ... and reach - radius - margin before a pedestrian (the margin is kept)
STOP_LINE_OFFSET = 1.0  # m before a junction lane's start where a waiting car's front stops


def _obstacles(tm: TrafficManager, ego_xy, ego_yaw: float, ego_speed: float, peds) -> list:
    """Lane entries (lane, s, half length, speed) for every lane point within a car's half width + a radius
    + margin of the ego's axis or of a pedestrian. The half length is negative: the nearest such point lies
    that much before the body, so gaps come out bumper to bumper."""
    t, out = tm.t, []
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


def _path_leaders(tm: TrafficManager, m: int, rear: np.ndarray, obstacles: list):
    """(gap, leader speed, G = D[:m, entry lanes], entry count) of each vehicle's nearest entry ahead."""
    n, s, hl = tm.pool, tm.s[:m], tm.hl[:m]
    el, es, eh, ev = tm.e_lane, tm.e_s, tm.e_hl, tm.e_v
    ol, osub = tm.occ_lane, tm.occ_sub
    ne, cap = n, len(el)
    r, c = (rear[:, None] < tm.sib_ov[:m]).nonzero()
    extra = [(tm.sib_lane[r, c], s[r], hl[r], tm.v[r])] if len(r) else []
    if tm.n_lane_changes:
        r = (tm.lc_on[:m] & (tm.lc_prog[:m] < 0.6 * tm.lc_total[:m]) & (tm.lc_old[:m] != tm.t.n)).nonzero()[0]
        extra.append((tm.lc_old[r], s[r] + tm.lc_ds[r], hl[r], tm.v[r]))
    for lane, ls, lh, lv in extra + obstacles:
        k = min(len(lane), cap - ne)
        el[ne : ne + k], es[ne : ne + k], eh[ne : ne + k], ev[ne : ne + k] = lane[:k], ls[:k], lh, lv
        ol[ne : ne + k], osub[ne : ne + k] = lane[:k], lh
        ne += k
    G = tm.D[:m][:, el[:ne]]
    dist = G + es[:ne]
    dist -= s[:, None]
    gap = dist - eh[:ne]
    gap -= hl[:, None]
    gap[dist <= 1e-3] = np.inf
    j = gap.argmin(axis=1)
    return gap[tm.ar[:m], j], ev[j], G, ne


def _merge_leaders(tm: TrafficManager, m: int, G: np.ndarray, rem: np.ndarray):
    """(gap, speed) of the nearest car about to merge into a lane of this vehicle's path ahead of it."""
    J = tm.merge_ok[:m].nonzero()[0]
    if not len(J):
        return None, None
    Gm = tm.D[:m][:, tm.path[J, 1]]
    Gm -= tm.s[:m, None]  # distance from i to the start of j's next lane
    rj = rem[J]
    ok = Gm > rj
    ok &= G[:, J] < 0.5 * INVALID  # j's own lane is not on i's path
    if not np.count_nonzero(ok):
        return None, None
    Gm -= rj
    Gm -= tm.hl[J]
    Gm -= tm.hl[:m, None]
    Gm[~ok] = np.inf
    j = Gm.argmin(axis=1)
    return Gm[tm.ar[:m], j], tm.v[J[j]]


def _junction_rule(tm: TrafficManager, m: int, d_front, lead_gap, ne: int):
    """Commits cars that may enter their next junction lane; returns the stop-line gap of those that wait,
    or None. Occupants: cars on a junction lane or committed to one, and pseudo-entries (ego, pedestrians)."""
    t, p = tm.t, tm.p
    ai = tm.approach_ok[:m].nonzero()[0]
    if not len(ai):
        return None
    na = tm.path[ai, 1]
    orear = tm.e_s[:ne] - tm.occ_sub[:ne]
    blocked = (t.clear_s[tm.occ_lane[:ne]][:, na].T > orear).any(axis=1)
    v, df = tm.v[ai], d_front[ai]
    front = (df <= np.maximum(v * v * (0.5 / p.comfort_decel) + 2.0, 4.0)) & (lead_gap[ai] > df)
    wait = blocked
    if np.count_nonzero(front):
        ci, cn = ai[front], na[front]
        arrive = tm.t_arrive
        arrive[ci[np.isinf(arrive[ci])]] = tm.time
        key = arrive[ci] + ci * 1e-6  # first come, first served; ties by slot
        lose = (np.isfinite(t.clear_s[cn[:, None], cn[None, :]]) & (key < key[:, None])).any(axis=1)
        go = ci[~lose & ~blocked[front]]
        if len(go):
            tm.committed[go], arrive[go], tm.approach_ok[go] = True, np.inf, False
            tm.occ_lane[go], tm.occ_sub[go] = tm.path[go, 1], tm.cur_len[go] + tm.hl[go]
        wait = blocked.copy()
        wait[front] |= lose | blocked[front]
    w = ai[wait]
    if not len(w):
        return None
    stop = np.full(m, np.inf)
    stop[w] = d_front[w] + (p.min_gap - STOP_LINE_OFFSET)
    return stop


def step_vehicles(tm: TrafficManager, dt: float, ego_xy, ego_yaw: float, ego_speed: float, peds) -> None:
    """Advances the active vehicles of `tm` by dt. Every `update_interval` steps the leaders, the junction
    rule and the IDM are evaluated for the whole interval; each step then moves a car by its share of the
    interval's (collision-capped) displacement, so poses still change every step."""
    m = tm._m
    tm.time += dt
    if m == 0:
        return
    tm._phase = (tm._phase + 1) % tm.cfg.update_interval
    if tm._phase == 0 or tm._ds is None or len(tm._ds) != m:
        tm._phase = 0
        tm._ds = _plan(tm, m, dt * tm.cfg.update_interval, ego_xy, ego_yaw, ego_speed, peds)
        tm._ds /= tm.cfg.update_interval
    ds = tm._ds
    s = tm.s[:m]
    s += ds
    if tm.n_lane_changes:
        tm.lc_prog[:m] += ds
        for i in (tm.lc_on[:m] & (tm.lc_prog[:m] >= tm.lc_total[:m])).nonzero()[0].tolist():
            tm.lc_on[i] = False
            tm.n_lane_changes -= 1
            tm._row(i)
    for i in (s >= tm.cur_len[:m]).nonzero()[0].tolist():
        tm._advance_lane(i)
    tm._poses()


def _plan(
    tm: TrafficManager, m: int, dt: float, ego_xy, ego_yaw: float, ego_speed: float, peds
) -> np.ndarray:
    """Leaders, junction rule and IDM over the next dt: sets the speeds, returns the displacements."""
    p = tm.p
    s, v, hl = tm.s[:m], tm.v[:m], tm.hl[:m]
    rem = tm.cur_len[:m] - s
    front = s + hl
    d_front = rem - hl
    obstacles = _obstacles(tm, ego_xy, ego_yaw, ego_speed, peds)
    lead_gap, lead_v, G, ne = _path_leaders(tm, m, s - hl, obstacles)
    merge_gap, merge_v = _merge_leaders(tm, m, G, rem)
    stop_gap = _junction_rule(tm, m, d_front, lead_gap, ne)
    if tm.n_dead:  # dead end within two lanes: stop before it
        end_gap = tm.end_s[:m] - front + (p.min_gap - STOP_LINE_OFFSET)
        stop_gap = end_gap if stop_gap is None else np.minimum(stop_gap, end_gap)

    # desired speed: lane limit x factor, capped in bends, anticipated over the next two lanes
    dk = tm.cum[:m, :3] - front[:, None]
    np.maximum(dk, 0.0, out=dk)
    dk *= 2.0 * p.comfort_decel
    dk += tm.vk2[:m]
    v0 = np.sqrt(dk.min(axis=1))
    any_frozen, any_override = tm._flags
    if any_override:
        override = tm.v_override[:m]
        v0 = np.where(np.isnan(override), v0, override)

    k = 1
    gaps, speeds = tm.gapbuf[:m], tm.vbuf[:m]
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
    if any_frozen:
        frozen = tm.frozen[:m]
        ds[frozen], vn[frozen] = 0.0, 0.0
    v[:] = vn
    return ds
