"""The numba kernels of the NPC step on small hand-checkable cases: the path leader, the merge leader, the
junction rule (first come, first served), dead ends, the exact arithmetic the kernels copy from numpy and
Python (BLAS's dot of two, Python's x ** 2), the packed buffers, and the cache fallback."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from fractions import Fraction

import mujoco
import numpy as np
import pytest

from covlm_mj.sim.traffic import kernels as kn
from covlm_mj.sim.traffic.idm import idm_acceleration
from covlm_mj.sim.traffic.manager import TrafficConfig, TrafficManager, add_traffic_bodies
from covlm_mj.sim.traffic.state import TrafficState
from covlm_mj.towns.registry import load_town

DT = 0.1
IDM = TrafficConfig().idm
HL = TrafficConfig().vehicle_size[0] / 2


def manager(n: int, town: str = "town02", **cfg) -> TrafficManager:
    """Vehicles of `town` without traffic lights (the junction rule alone) unless `cfg` asks for them."""
    spec = mujoco.MjSpec()
    add_traffic_bodies(n, 0)(spec)
    tm = TrafficManager(spec.compile(), load_town(town).network, TrafficConfig(**{"lights": "off", **cfg}))
    tm.reset(np.random.default_rng(0), n_vehicles=0)
    return tm


def straight_lane(tm: TrafficManager, min_length: float = 80.0) -> int:
    for lane in tm.network.road_lanes():
        if lane.length >= min_length and np.ptp(np.unwrap(lane.centerline.seg_heading)) < 1e-3:
            return lane.index
    raise AssertionError("no straight lane")


def test_path_leader_gap_and_the_idm_on_it():
    tm = manager(3)
    lane = straight_lane(tm)
    lead = tm.spawn_at(lane, 60.0, 0.0)
    tm.set_stopped(lead)
    follow = tm.spawn_at(lane, 20.0, 10.0)
    st = tm.state
    front = st.s_m[follow] + HL
    v0 = math.sqrt(min((max(st.path_offset_m[follow, k] - front, 0.0) * (2.0 * IDM.comfort_decel)
                        + st.path_speed_sq[follow, k]) for k in range(3)))  # fmt: skip
    tm.step(DT)
    assert st.gap_buffer_m[follow, 0] == 60.0 - 20.0 - HL - HL  # bumper to bumper, exact
    assert st.leader_speed_buffer_mps[follow, 0] == 0.0
    acc = idm_acceleration(IDM, np.array([10.0]), np.array([v0]), np.array([[35.5]]), np.array([[0.0]]))[0]
    assert st.speed_mps[follow] == max(10.0 + acc * (2 * DT), 0.0)  # the plan covers update_interval steps
    assert st.speed_mps[lead] == 0.0 and st.s_m[lead] == 60.0


def merge_pair(tm: TrafficManager) -> tuple[int, int, int]:
    """Two lanes (different predecessors, not siblings) that lead into the same lane."""
    t = tm.lane_table
    for target in np.flatnonzero(t.merge_target[:-1]):
        into = [a for a in range(t.n) if target in t.successors[a]]
        for a in into:
            for b in into:
                if a < b and b not in t.siblings[a] and t.length[a] > 12 and t.length[b] > 12:
                    return a, b, int(target)
    raise AssertionError("no merge")


def test_merge_leader_is_the_car_nearer_the_merge_point():
    tm = manager(3)
    a, b, target = merge_pair(tm)
    la, lb = tm.lane_table.length[a], tm.lane_table.length[b]
    near = tm.spawn_at(a, la - 4.0, 3.0, path=[target])  # 4 m before the merge
    far = tm.spawn_at(b, lb - 9.0, 3.0, path=[target])  # 9 m before it
    tm.step(DT)
    st = tm.state
    assert (
        st.gap_buffer_m[far, 1] == (lb - (lb - 9.0)) - (la - (la - 4.0)) - HL - HL
    )  # a virtual car 4 m ahead
    assert st.leader_speed_buffer_mps[far, 1] == 3.0
    assert not np.isfinite(st.gap_buffer_m[near, 0])  # nothing ahead of the nearer one


def conflicting_approaches(tm: TrafficManager) -> tuple[int, int, int, int]:
    """(road lane a, junction lane ja after it, road lane b, junction lane jb after it); ja, jb conflict."""
    t = tm.lane_table
    for ja in range(t.n):
        for jb in np.flatnonzero(np.isfinite(t.clear_s[ja, :-1])):
            pa = [p for p in range(t.n) if t.is_road[p] and ja in t.successors[p] and t.length[p] > 15]
            pb = [p for p in range(t.n) if t.is_road[p] and jb in t.successors[p] and t.length[p] > 15]
            if pa and pb and pa[0] != pb[0] and np.isfinite(t.clear_s[jb, ja]):
                return pa[0], ja, pb[0], int(jb)
    raise AssertionError("no conflicting junction lanes")


def test_junction_rule_first_come_first_served_ties_by_slot():
    tm = manager(3)
    a, ja, b, jb = conflicting_approaches(tm)
    t = tm.lane_table
    first = tm.spawn_at(a, t.length[a] - HL - 1.0, 0.0, path=[ja])  # both at their stop line, standing
    second = tm.spawn_at(b, t.length[b] - HL - 1.0, 0.0, path=[jb])
    st = tm.state
    assert st.needs_junction_rule[first] and st.needs_junction_rule[second]
    d_front = (t.length[b] - st.s_m[second]) - HL
    tm.step(DT)
    assert st.committed[first] and not st.needs_junction_rule[first] and st.arrival_time_s[first] == np.inf
    assert not st.committed[second] and st.arrival_time_s[second] == DT  # it waits since the first plan
    assert st.occupied_lane[first] == ja  # the committed car occupies its junction lane from now on
    stop = st.gap_buffer_m[second, :3]
    assert d_front + (IDM.min_gap - 1.0) in stop.tolist()  # its stop line (the IDM keeps min_gap to it)
    for _ in range(300):  # the loser waits while the winner is inside the conflict
        tm.step(DT)
        if st.committed[second]:
            break
        assert st.s_m[second] + HL <= t.length[b]
    assert st.committed[second], "the second car never got its turn"


def test_dead_end_stops_the_car_before_the_end():
    tm = manager(2)
    lane = straight_lane(tm)
    nxt = int(tm.state.path[tm.spawn_at(lane, 10.0, 8.0), 1])
    st = tm.state
    tm.set_path(0, [nxt, tm.lane_table.n])  # the dummy lane after nxt: a dead end two lanes ahead
    assert (
        st.n_dead_ends == 1 and st.dead_end_s_m[0] == tm.lane_table.length[lane] + tm.lane_table.length[nxt]
    )
    for _ in range(600):
        tm.step(DT)
        assert st.lane[0] in (lane, nxt) and (st.lane[0] == lane or st.s_m[0] < tm.lane_table.length[nxt])
    assert st.speed_mps[0] < 0.05 and st.n_dead_ends == 1


def test_desired_speeds_squared_as_python_does():
    """refresh squares min(f * limit, curve) with libm's pow like Python's ** 2 (x * x differs in ~0.1 %)."""
    tm = manager(40, "town03")
    tm.reset(np.random.default_rng(5))
    st, lanes = tm.state, tm.lanes
    for i in np.flatnonzero(st.active).tolist():
        f, path = float(st.speed_factor[i]), st.path[i].tolist()
        want = [min(f * lanes.speed_limit_mps[x], lanes.curve_speed_mps[x]) ** 2 for x in path[:3]]
        assert st.path_speed_sq[i].tolist() == want


def _exact_fma(a: float, b: float, c: float) -> float:
    return float(Fraction(a) * Fraction(b) + Fraction(c))


@pytest.mark.parametrize("rows", [1, 2, 7, 40])
def test_dot2_mode_is_numpys(rows):
    formulas = (
        lambda r0, r1, a, b: r0 * a + r1 * b,
        lambda r0, r1, a, b: _exact_fma(r0, a, r1 * b),
        lambda r0, r1, a, b: _exact_fma(r1, b, r0 * a),
    )
    mode = kn.dot2_modes()[0 if rows == 1 else 1]
    rng = np.random.default_rng(rows)
    for _ in range(20):
        rel, t = rng.uniform(-6.0, 6.0, (rows, 2)), rng.uniform(-3.0, 3.0)
        c, s = math.cos(t), math.sin(t)
        got = (rel @ (c, s)).tolist()
        assert [formulas[mode](r0, r1, c, s) for r0, r1 in rel.tolist()] == got


def test_buffers_hold_every_state_array():
    st = TrafficState.allocate(5, 30, 2.25, 0.9, np.random.default_rng(0))
    ibuf, fbuf, bbuf = st.buffers
    for name in st.__slots__:
        a = getattr(st, name)
        if isinstance(a, np.ndarray) and a.size and name not in ("slot_index",):
            assert any(np.shares_memory(a, buf) for buf in st.buffers), name
    assert st.lane.base is not None and np.shares_memory(st.lane, st.entry_lane[:5])
    assert ibuf[0] == 5 and ibuf[2] == 31 and len(st.entry_lane) == ibuf[1]
    assert (st.lane_offset_table == kn.INVALID).all() and st.frozen.all() and not st.active.any()


@pytest.mark.slow
def test_kernels_run_without_a_disk_cache():
    """Where numba finds no writable cache location (read-only install, no user cache dir) the kernels
    compile in memory with a warning instead of failing at import."""
    code = textwrap.dedent(
        """
        import warnings
        import numba.core.caching as caching
        impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # numba >= 0.61 / older
        impl._locator_classes = []  # no location is writable
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            from covlm_mj.sim.traffic import kernels as kn
        assert any("without a disk cache" in str(w.message) for w in caught), [str(w.message) for w in caught]
        assert kn.step._cache.__class__.__name__ == "NullCache"
        import numpy as np, mujoco
        from covlm_mj.sim.traffic.manager import TrafficManager, add_traffic_bodies
        from covlm_mj.towns.registry import load_town
        spec = mujoco.MjSpec()
        add_traffic_bodies(4, 0)(spec)
        tm = TrafficManager(spec.compile(), load_town("town02").network)
        tm.reset(np.random.default_rng(0), n_vehicles=4)
        tm.step(0.1)
        print("ok", int(tm.active.sum()))
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split()[-2:] == ["ok", "4"]


def test_random_picks_in_the_kernel_match_python_advance_lane(monkeypatch):
    """take_picks (one Generator.random(k) for the k cars at a lane end) and the Python advance_lane
    (choose_successor per car) consume the same random numbers and give the same traffic."""

    def run() -> np.ndarray:
        tm = manager(20)
        tm.reset(np.random.default_rng(11))
        out = []
        for _ in range(300):
            tm.step(DT, np.array([0.0, 0.0]), 0.0, 0.0)
            out.append(np.concatenate([tm.xy, tm.state.path.astype(float)], axis=1))
        return np.array(out)

    kernel_path = run()
    step = kn.step

    def python_picks(*args):
        ds, completed, dead, waiting, _ = step(*args)
        return ds, completed, dead, waiting, False  # as if a car passed two lane ends: advance_lane does all

    monkeypatch.setattr(kn, "step", python_picks)
    assert np.array_equal(kernel_path, run())


def _walk_numpy(s, rate, c_inv, c_kmax, c_off, pts, dpts, xy, mode, active, m, dt, still):
    """The numpy walk that `walk_sidewalks` replaced (pedestrians.step before the kernel)."""
    s = s[:m]
    s += rate[:m] * dt
    u = s * c_inv[:m]
    k = u.astype(np.intp)
    np.minimum(k, c_kmax[:m], out=k)
    idx = c_off[:m] + k
    new = pts[idx]
    new += dpts[idx] * (u - k)[:, None]
    if still:
        keep = (mode[:m] != 0) | ~active[:m]
        new[keep] = xy[:m][keep]
    xy[:m] = new


@pytest.mark.parametrize("still", [False, True])
def test_the_pedestrian_walk_kernel_is_numpy_bit_for_bit(still):
    from covlm_mj.sim.traffic.pedestrian_kernels import walk_sidewalks

    rng = np.random.default_rng(7)
    n, m, segs = 30, 24, (40, 17, 60)
    pts = rng.uniform(-200.0, 200.0, (sum(segs) + len(segs), 2))
    dpts = rng.uniform(-1.0, 1.0, pts.shape)
    off = np.cumsum([0, *(s + 1 for s in segs[:-1])])
    sw = rng.integers(0, len(segs), n)
    length = rng.uniform(10.0, 60.0, len(segs))
    c_off, c_kmax = off[sw].astype(np.intp), (np.asarray(segs)[sw] - 1).astype(np.intp)
    c_inv = (np.asarray(segs) / length)[sw]
    s = rng.uniform(0.0, 1.05, n) * length[sw]  # a few past their sidewalk's end: the segment cap
    rate = rng.uniform(-1.6, 1.6, n)
    mode = rng.choice([0, 0, 0, 1, 2, 3], n)
    active = rng.random(n) < 0.9
    pos = rng.uniform(-5.0, 5.0, (n, 3))  # xy is a strided view, as PedestrianManager.xy is
    args = (rate, c_inv, c_kmax, c_off, pts, dpts)
    want_s, want_pos = s.copy(), pos.copy()
    for _ in range(50):
        _walk_numpy(want_s, *args, want_pos[:, :2], mode, active, m, DT, still)
        walk_sidewalks(s, *args, pos[:, :2], mode, active, m, DT, still)
    assert np.array_equal(s, want_s) and np.array_equal(pos, want_pos)
    assert np.array_equal(pos[m:], want_pos[m:])  # slots past m untouched
