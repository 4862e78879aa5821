"""NPC vehicles and pedestrians: car following, lanes, junctions, determinism, pedestrians, collisions."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.road_users import RoadUsers, road_users_extension
from covlm_mj.sim.traffic.config import DENSITIES
from covlm_mj.sim.traffic.manager import PARK_Z, TrafficConfig, TrafficManager, add_traffic_bodies
from covlm_mj.sim.traffic.pedestrians import WALK, PedestrianManager
from covlm_mj.sim.world import World
from covlm_mj.towns.registry import load_town

TOWNS = ["town02", "town03"]
DT = 0.1
MIN_GAP = TrafficConfig().idm.min_gap


def pool_model(n_vehicles: int, n_pedestrians: int = 0) -> mujoco.MjModel:
    """A model with only the traffic pools: enough for the managers, fast to build."""
    spec = mujoco.MjSpec()
    add_traffic_bodies(n_vehicles, n_pedestrians)(spec)
    return spec.compile()


def straight_lane(town, min_length: float = 80.0) -> int:
    """A straight road lane at least `min_length` long."""
    for lane in town.network.road_lanes():
        h = np.unwrap(lane.centerline.seg_heading)
        if lane.length >= min_length and np.ptp(h) < 1e-3:
            return lane.index
    raise AssertionError("no straight lane")


def footprints_overlap(xy: np.ndarray, h: np.ndarray, length: float, width: float) -> np.ndarray:
    """(N, N) mask of pairs of oriented rectangles that intersect (separating axis test)."""
    axes = np.stack([np.stack([np.cos(h), np.sin(h)], 1), np.stack([-np.sin(h), np.cos(h)], 1)], 1)  # (N,2,2)
    half = np.array([length / 2, width / 2])
    d = xy[None, :, :] - xy[:, None, :]  # (N, N, 2): j relative to i
    sep = np.zeros(d.shape[:2], bool)
    for owner in (0, 1):  # axes of i, then of j
        ax = axes[:, None] if owner == 0 else axes[None, :]
        for k in range(2):
            a = np.broadcast_to(ax[..., k, :], d.shape)
            dist = np.abs((d * a).sum(-1))
            ri = (np.abs((axes[:, None] * a[..., None, :]).sum(-1)) * half).sum(-1)
            rj = (np.abs((axes[None, :] * a[..., None, :]).sum(-1)) * half).sum(-1)
            sep |= dist > ri + rj
    out = ~sep
    np.fill_diagonal(out, False)
    return out


def test_follower_stops_behind_stopped_car():
    town = load_town("town02")
    tm = TrafficManager(pool_model(4), town.network)
    tm.reset(np.random.default_rng(0), n_vehicles=0)
    lane = straight_lane(town)
    lead = tm.spawn_at(lane, 70.0, 0.0)
    tm.set_stopped(lead)
    follow = tm.spawn_at(lane, 5.0, 8.0)
    min_gap = np.inf
    for _ in range(400):
        tm.step(DT)
        min_gap = min(min_gap, tm.s[lead] - tm.s[follow] - 2 * tm.state.half_length_m[0])
    assert tm.s[lead] == 70.0 and tm.state.speed_mps[follow] < 0.05
    assert MIN_GAP - 0.5 < min_gap < MIN_GAP + 1.5


@pytest.mark.parametrize("town_name", TOWNS)
def test_regular_traffic_keeps_lanes_and_never_overlaps(town_name):
    town = load_town(town_name)
    # the junction rule alone: with lights a car waits up to a cycle (tests/test_traffic_lights.py)
    tm = TrafficManager(pool_model(20), town.network, TrafficConfig(density="regular", lights="off"))
    tm.reset(np.random.default_rng(3))
    assert tm.active.sum() == 20
    length, width, _ = tm.cfg.vehicle_size
    stopped_for = np.zeros(20)
    longest_stop, distance = np.zeros(20), np.zeros(20)
    prev = tm.xy[:20].copy()
    for step in range(1000):
        tm.step(DT)
        st = tm.vehicle_states()
        distance += np.hypot(*(st.xy - prev).T)
        prev = st.xy.copy()
        assert not footprints_overlap(st.xy, st.heading, length, width).any(), f"overlap at step {step}"
        stopped_for = np.where(st.speed < 0.1, stopped_for + DT, 0.0)
        longest_stop = np.maximum(longest_stop, stopped_for)
        if step % 10 == 0:
            for xy, lane in zip(st.xy, st.lane, strict=True):
                assert abs(town.network.lanes[lane].centerline.project(xy).d) < 0.3
    assert longest_stop.max() < 30.0, "a vehicle waited 30 s: deadlock?"
    assert distance.min() > 100.0 and distance.mean() > 400.0


def test_same_seed_same_trajectories_and_different_seed_differs():
    town = load_town("town03")
    model = pool_model(20, 20)
    cfg = TrafficConfig(jaywalk_rate=0.02)

    def run(seed: int) -> np.ndarray:
        tm, peds = TrafficManager(model, town.network, cfg), PedestrianManager(model, town, cfg)
        rng = np.random.default_rng(seed)
        tm.reset(rng)
        peds.reset(rng)
        out = []
        for _ in range(150):
            peds.step(DT, tm.xy[tm.active])
            tm.step(DT, np.array([150.0, 100.0]), 0.3, 5.0, peds.road_positions())
            out.append(np.concatenate([tm.xy, tm.heading[:, None], peds.xy], axis=1))
        return np.array(out)

    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_car_stops_for_crossing_pedestrian_then_drives_on():
    town = load_town("town02")
    model = pool_model(2, 2)
    tm = TrafficManager(model, town.network)
    peds = PedestrianManager(model, town, TrafficConfig(n_pedestrians=0, jaywalk_rate=0.0))
    tm.reset(np.random.default_rng(0), n_vehicles=0)
    peds.reset(np.random.default_rng(0))
    lane = straight_lane(town)
    road = town.network.lanes[lane].road
    car = tm.spawn_at(lane, 5.0, 8.0)
    # cross slowly 25 m ahead of the car, from the car's side of the road
    target = town.network.lanes[lane].centerline.point_at(30.0)
    s_road = town.network.roads[road].centerline.project(target).s
    from_left = town.network.roads[road].centerline.project(target).d > 0  # start on the car's side
    start, end = peds.crossing_points(road, s_road, from_left=from_left)
    peds.cross_at(0, start, end, delay=0.0, speed=0.6)
    min_clear, min_speed = np.inf, np.inf
    for _ in range(300):
        peds.step(DT)
        tm.step(DT, pedestrian_positions=peds.road_positions())
        rel = peds.xy[0] - tm.xy[car]
        c, s = math.cos(tm.heading[car]), math.sin(tm.heading[car])
        along, lat = rel @ (c, s), rel @ (-s, c)
        half_length, half_width = tm.state.half_length_m[car], tm.state.half_width_m[car]
        clear = max(abs(along) - half_length, abs(lat) - half_width) - 0.3  # footprint to body surface
        min_clear, min_speed = min(min_clear, clear), min(min_speed, tm.state.speed_mps[car])
    assert min_clear > 0.3 and min_speed < 0.1
    assert tm.s[car] > 50.0 or tm.lane[car] != lane  # drove on once the pedestrian had crossed


def make_world(town_name: str, cfg: TrafficConfig) -> tuple[World, RoadUsers]:
    town = load_town(town_name)
    world = World(town, extensions=[road_users_extension(cfg)])
    return world, RoadUsers(world, cfg)


def place_ego(world: World, lane: int, s: float, speed: float = 0.0) -> None:
    cl = world.town.network.lanes[lane].centerline
    x, y = cl.point_at(s)
    world.reset(float(x), float(y), float(cl.heading_at(s)), speed)


def test_npc_behind_slow_ego_keeps_a_gap():
    world, users = make_world("town02", TrafficConfig(n_vehicles=1, n_pedestrians=0))
    lane = straight_lane(world.town)
    place_ego(world, lane, 40.0, 2.0)
    users.reset(np.random.default_rng(0))
    veh = users.vehicles
    veh.remove(0)
    npc = veh.spawn_at(lane, 8.0, 8.0)
    users.write()
    gaps = []
    for _ in range(150):
        users.step()
        v = world.car.speed(world.data)
        world.step(float(np.clip(0.5 * (2.0 - v), -1, 1)), 0.0)
        assert world.ego_collision() is None
        x, y, _ = world.car.pose(world.data)
        gaps.append(np.hypot(x - veh.xy[npc, 0], y - veh.xy[npc, 1]) - 4.5)
    assert min(gaps) > MIN_GAP - 0.5
    assert gaps[-1] < MIN_GAP + 2.0 * 1.5 + 3.0  # it did close up to follow (time headway at ~2 m/s)


def test_ego_driving_into_a_stationary_npc_is_a_vehicle_collision():
    world, users = make_world("town02", TrafficConfig(n_vehicles=1, n_pedestrians=0))
    lane = straight_lane(world.town)
    place_ego(world, lane, 10.0)
    users.reset(np.random.default_rng(0))
    veh = users.vehicles
    veh.remove(0)
    npc = veh.spawn_at(lane, 25.0)
    veh.set_stopped(npc)
    hit = None
    for _ in range(80):
        users.step()
        world.step(1.0, 0.0)
        if (hit := world.ego_collision()) is not None:
            break
    assert hit == SemanticClass.VEHICLE


def test_ego_driving_into_a_standing_pedestrian_is_a_pedestrian_collision():
    world, users = make_world("town02", TrafficConfig(n_vehicles=0, n_pedestrians=1))
    lane = straight_lane(world.town)
    place_ego(world, lane, 10.0)
    users.reset(np.random.default_rng(0))
    users.pedestrians.place(0, world.town.network.lanes[lane].centerline.point_at(25.0))
    hit = None
    for _ in range(80):
        users.step()
        world.step(1.0, 0.0)
        if (hit := world.ego_collision()) is not None:
            break
    assert hit == SemanticClass.PEDESTRIAN


def test_world_pools_are_parked_and_classed():
    world, users = make_world("town03", TrafficConfig(density="regular"))
    model = world.model
    users.reset(np.random.default_rng(1))
    traffic = model.geom_user[:, 0] >= SemanticClass.VEHICLE
    traffic &= model.geom_user[:, 0] <= SemanticClass.PEDESTRIAN
    assert set(model.geom_user[traffic, 0]) == {SemanticClass.VEHICLE, SemanticClass.PEDESTRIAN}
    assert (model.geom_contype[traffic] == 0).all() and set(model.geom_group[traffic]) <= {0, 2}
    users.vehicles.remove(3)
    users.write()
    pos = world.data.mocap_pos
    assert pos[users.vehicles.mocap_ids[3], 2] == PARK_Z
    active = users.vehicles.mocap_ids[users.vehicles.active]
    assert np.allclose(pos[active, 2], 0.0)
    assert np.allclose(pos[active, :2], users.vehicles.xy[users.vehicles.active])


def test_pedestrians_stay_on_sidewalks_except_when_crossing():
    town = load_town("town02")
    cfg = TrafficConfig(n_pedestrians=20, jaywalk_rate=0.01)
    peds = PedestrianManager(pool_model(0, 20), town, cfg)
    peds.reset(np.random.default_rng(5))
    roads = town.network.roads
    crossed, moved = 0, np.zeros(20)
    prev = peds.xy[:20].copy()
    for _ in range(1000):
        peds.step(DT)
        moved += np.hypot(*(peds.xy[:20] - prev).T)
        prev = peds.xy[:20].copy()
        walking = peds.mode[:20] == WALK
        crossed += int((~walking).sum())
        for i in np.flatnonzero(walking):
            road = roads[peds.w.road[peds.sw[i]]]
            d = road.centerline.project(peds.xy[i]).d
            assert (d > road.left_width) or (d < -road.right_width)
    assert crossed > 0
    speed = moved / (1000 * DT)
    assert 1.0 < speed.mean() < 1.5


def test_lane_change_moves_smoothly_to_the_adjacent_lane():
    town = load_town("town03")
    tm = TrafficManager(pool_model(2), town.network)
    tm.reset(np.random.default_rng(0), n_vehicles=0)
    lane = next(ln.index for ln in town.network.road_lanes() if ln.key == "av_w_out:f0")
    car = tm.spawn_at(lane, 5.0, 6.0)
    target = tm.adjacent_lane(lane, "right")
    tm.change_lane(car, "right", distance=20.0)
    prev = tm.xy[car].copy()
    for _ in range(40):
        tm.step(DT)
        assert np.hypot(*(tm.xy[car] - prev)) < 1.0
        prev = tm.xy[car].copy()
    assert tm.lane[car] == target and not tm.state.lane_changing[car]
    assert abs(town.network.lanes[target].centerline.project(tm.xy[car]).d) < 0.05


@pytest.mark.parametrize("density", list(DENSITIES))
def test_density_presets_spawn_the_advertised_counts(density):
    nv, npd = DENSITIES[density]
    assert (nv, npd) == {"empty": (0, 0), "regular": (20, 20), "dense": (40, 40)}[density]
    for town_name in TOWNS:
        town = load_town(town_name)
        model = pool_model(nv, npd)
        cfg = TrafficConfig(density=density)
        tm, peds = TrafficManager(model, town.network, cfg), PedestrianManager(model, town, cfg)
        route = town.planner.random_route(np.random.default_rng(0))
        tm.reset(np.random.default_rng(0), route)
        peds.reset(np.random.default_rng(0))
        assert tm.active.sum() == nv and peds.active.sum() == npd
        if nv:
            assert np.hypot(*(tm.vehicle_states().xy - route.waypoints[0]).T).min() > cfg.spawn_clearance


def test_empty_density_adds_no_bodies_and_steps():
    world, users = make_world("town02", TrafficConfig(density="empty"))
    assert world.model.nmocap == 0
    place_ego(world, straight_lane(world.town), 10.0)
    users.reset(np.random.default_rng(0))
    for _ in range(5):
        users.step()
        world.step(0.5, 0.0)
    assert users.vehicles.vehicle_states().xy.shape == (0, 2)


def test_bad_density_and_pool_errors():
    with pytest.raises(ValueError, match="empty, regular, dense"):
        TrafficConfig(density="rush-hour")
    town = load_town("town02")
    tm = TrafficManager(pool_model(2), town.network)
    with pytest.raises(ValueError, match="pool"):
        tm.reset(np.random.default_rng(0), n_vehicles=3)


def test_vehicle_arrays_are_views_of_the_first_leader_entries():
    tm = TrafficManager(pool_model(3), load_town("town02").network)
    tm.reset(np.random.default_rng(0), n_vehicles=2)
    st = tm.state
    pairs = [
        (st.lane, st.entry_lane),
        (st.s_m, st.entry_s_m),
        (st.half_length_m, st.entry_half_length_m),
        (st.speed_mps, st.entry_speed_mps),
    ]
    for vehicle, entries in pairs:
        assert len(vehicle) == st.pool < len(entries) and np.shares_memory(vehicle, entries[: st.pool])
    assert tm.lane is st.lane and tm.s is st.s_m and tm.xy is st.xy and tm.active is st.active
