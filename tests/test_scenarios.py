"""Critical-object scenarios: each event happens where and when it should, presets, errors, determinism."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.road_users import RoadUsers, road_users_extension
from covlm_mj.sim.scenarios import (
    EXTRA_SLOTS,
    PARKED_PREFIX,
    SCENARIOS,
    CriticalObject,
    Scenario,
    available_scenarios,
    make_scenario,
    register_scenario,
    scenario_extension,
)
from covlm_mj.sim.traffic.manager import PARK_Z, TrafficConfig
from covlm_mj.sim.traffic.pedestrians import WALK
from covlm_mj.sim.world import World
from covlm_mj.towns.geometry import Polyline
from covlm_mj.towns.network import RoadOption
from covlm_mj.towns.registry import load_town

_WORLDS: dict = {}


def users_for(town: str, density: str = "empty", extra: bool = True) -> tuple:
    """(town, world, road users) with the scenario bodies, built once per test session."""
    key = (town, density, extra)
    if key not in _WORLDS:
        cfg = TrafficConfig(density=density)
        nv, npd = cfg.counts
        pool = (nv + EXTRA_SLOTS[0], npd + EXTRA_SLOTS[1]) if extra else None
        t = load_town(town)
        world = World(t, extensions=[road_users_extension(cfg, pool), scenario_extension()])
        _WORLDS[key] = (t, world, RoadUsers(world, cfg))
    return _WORLDS[key]


def drive(town: str, spec, seed: int, speed=6.0, max_t: float = 40.0, density="empty", extra=True, **kw):
    """Teleports the ego along the scenario's route at `speed` (m/s, or a callable (scenario, s, t) -> m/s),
    stepping the scenario then the traffic like the env; returns (scenario, route, [(t, s, objects)])."""
    t, world, users = users_for(town, density, extra)
    sc = make_scenario(spec, **kw)
    rng = np.random.default_rng(seed)
    route = sc.plan_route(t, rng) or t.planner.random_route(rng, 150, 400)
    x, y = route.waypoints[0]
    world.reset(float(x), float(y), float(route.headings[0]))
    users.reset(rng, route)
    sc.reset(rng, route, users, world)
    line, s, time_s, log = Polyline(route.waypoints), 0.0, 0.0, []
    while time_s < max_t and s < route.length - 1.0:
        v = speed(sc, s, time_s) if callable(speed) else speed
        p, h = line.point_at(s), float(line.heading_at(s))
        world.car.set_pose(world.data, float(p[0]), float(p[1]), h, v)
        mujoco.mj_forward(world.model, world.data)
        sc.step(s, time_s)
        users.step()
        log.append((time_s, s, sc.critical_objects()))
        s, time_s = s + v * world.dt, time_s + world.dt
    return sc, route, log


def start_up(sc, s: float, t: float) -> float:
    """Standing for 1 s, then accelerating at 2 m/s^2 to 6 m/s."""
    return 0.0 if t < 1.0 else min(6.0, 2.0 * (t - 1.0))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cut_in_ends_in_ego_lane_ahead(seed):
    seen = {}

    def hook(sc, s, t):
        if sc.slot is not None:
            cl = sc.net.lanes[sc.run.lane].centerline
            pr, e = cl.project(sc.tm.xy[sc.slot]), s - sc.run.off
            if sc.phase == 1:
                assert sc.tm.lane[sc.slot] == sc.adj and abs(abs(pr.d) - 3.5) < 0.1  # in the adjacent lane
            if sc.phase == 2 and "trigger" not in seen:
                seen["trigger"] = (pr.s - e, s)
            if sc.phase == 2 and abs(pr.d) < 0.2 and "done" not in seen:
                seen["done"] = (pr.s - e, int(sc.tm.lane[sc.slot]))
        return start_up(sc, s, t)

    sc, route, log = drive("town03", "cut_in", seed, hook, max_t=15)
    assert sc.active and sc.run.lane == route.lanes[0]  # plan_route: the route starts on the avenue
    gap, ego_s = seen["trigger"]
    assert sc.min_gap_m <= gap <= sc.lead_m[1] + 2.0 and sc.trigger_m[0] <= ego_s <= sc.trigger_m[1] + 8.0
    gap, lane = seen["done"]
    assert lane == sc.run.lane and 3.0 <= gap <= sc.lead_m[1]
    assert {o.role for _, _, o_list in log for o in o_list} == {"cut_in"}


def test_cut_in_impossible_on_one_lane_roads():
    sc, _, log = drive("town02", "cut_in", 0, max_t=5)
    assert not sc.possible(load_town("town02")) and not sc.active and not any(o for _, _, o in log)
    assert sc.plan_route(load_town("town02"), np.random.default_rng(0)) is None


@pytest.mark.parametrize("town,seed", [("town02", 0), ("town02", 1), ("town03", 2), ("town03", 3)])
def test_pedestrian_steps_out_from_behind_parked_car(town, seed):
    seen = {}

    def hook(sc, s, t):
        cl = sc.net.lanes[sc.lane].centerline
        pr = cl.project(sc.peds.xy[sc.ped])
        if "d0" not in seen:
            seen["d0"], seen["car"] = pr, cl.project(sc.car_xy)
        if sc.state == 1 and "trigger" not in seen:
            seen["trigger"] = sc.ped_s - s
        if pr.d > 0.0 and "cross" not in seen:
            seen["cross"] = (sc.ped_s - s, sc.state)
        return 6.0

    sc, route, log = drive(town, "pedestrian_stepping_out", seed, hook)
    length, width = 4.5, 1.8
    start, car = seen["d0"], seen["car"]
    assert sc.active and car.d < -(sc.net.lanes[sc.lane].width / 2 + width / 2)  # right of the lane, off it
    assert 0.0 < start.s - (car.s + length / 2) < 1.5 and abs(start.d - car.d) < width / 2  # hidden
    assert sc.trigger_m[0] - 0.7 <= seen["trigger"] <= sc.trigger_m[1]
    ahead, state = seen["cross"]
    assert state == 1 and 0.0 < ahead < seen["trigger"]  # crosses the ego lane in front of the ego
    assert sc.peds.mode[sc.ped] == WALK  # reached the far sidewalk and walks on
    roles = [o.role for _, _, objs in log for o in objs]
    assert "stepping_out" in roles and "parked" in roles
    parked = mujoco.mj_name2id(sc.world.model, mujoco.mjtObj.mjOBJ_BODY, f"{PARKED_PREFIX}0")
    assert np.allclose(sc.world.data.xpos[parked][:2], sc.car_xy)


def test_pedestrian_hidden_in_front_camera():
    sensors = pytest.importorskip("covlm_mj.sensors")
    cfg, rig = TrafficConfig(density="empty"), sensors.CameraRigConfig(width=256, height=128)
    t = load_town("town02")
    world = World(
        t, extensions=[sensors.add_camera_rig(rig), road_users_extension(cfg, (2, 1)), scenario_extension()]
    )
    _WORLDS[("town02", "camera", True)] = (t, world, RoadUsers(world, cfg))
    try:
        renderer = sensors.SegmentationRenderer(world.model, rig)
    except Exception as err:  # no GL here
        pytest.skip(f"no renderer: {err}")
    front, counts = sensors.CAMERA_NAMES.index("front"), []

    def hook(sc, s, t):
        if sc.state <= 1 and 6.0 < sc.ped_s - s < 30.0:
            view = renderer.render(world.data)[front]
            counts.append((sc.state, int((view == SemanticClass.PEDESTRIAN).sum())))
        return 6.0

    with renderer:
        drive("town02", "pedestrian_stepping_out", 0, hook, density="camera")
    hidden = [n for state, n in counts if state == 0]
    assert hidden and max(hidden) <= 10  # at most the head shows above the car
    assert max(n for state, n in counts if state == 1) > 100


def test_stopped_vehicle_waits_then_leaves():
    seen = {}

    def hook(sc, s, t):
        xy = sc.tm.xy[sc.slot].copy()
        seen.setdefault("xy0", xy)
        if sc.stop_s - s > 9.0:
            assert np.allclose(xy, seen["xy0"]) and not sc.released  # stays put while the ego approaches
            return 6.0
        seen.setdefault("t_stop", t)
        return 0.0

    sc, _, log = drive("town02", "stopped_vehicle", 0, hook, max_t=30)
    assert sc.active and sc.distance_m[0] <= sc.stop_s <= sc.distance_m[1] + 10.0
    assert sc.released and sc.wait_s <= sc.release_time - seen["t_stop"] <= sc.wait_s + 0.5
    assert np.hypot(*(sc.tm.xy[sc.slot] - seen["xy0"])) > 20.0  # drove off
    assert all(o.role == "stopped" for _, t, objs in log for o in objs)


def test_stopped_vehicle_leaves_after_max_wait():
    def creep(sc, s, t):
        return 6.0 if sc.stop_s - s > 20.0 else 0.5  # within near_m, but never standing still

    sc, _, _ = drive("town03", "stopped_vehicle", 1, creep, max_t=40, max_wait_s=4.0)
    assert sc.released and sc.release_time - sc.t_near == pytest.approx(4.0, abs=0.15)


@pytest.mark.parametrize("town,seed", [("town02", 0), ("town02", 3), ("town03", 1), ("town03", 2)])
def test_oncoming_vehicle_reaches_junction_with_ego(town, seed):
    seen = {}

    def hook(sc, s, t):
        if sc.slot is not None:
            tm, i = sc.tm, sc.slot
            if s >= sc.entry_s:
                seen.setdefault("ego", t)
            if tm.lane[i] != sc.approach or tm.s[i] >= sc.app_len - 3.0:
                seen.setdefault("npc", t)
        return 6.0

    sc, route, log = drive(town, "oncoming_turn", seed, hook, max_t=80)
    turn = int(np.searchsorted(route.s, sc.entry_s + 2.0))
    assert sc.active and route.options[turn] == RoadOption.LEFT
    straight = sc.net.lanes[sc.through]
    assert (
        straight.option == RoadOption.STRAIGHT
        and straight.junction == sc.net.lanes[route.lanes[turn]].junction
    )
    assert abs(seen["npc"] - seen["ego"]) < 3.0
    assert {o.role for _, _, objs in log for o in objs} == {"oncoming"}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_construction_route_passes_narrowed_lane(seed):
    sc, route, log = drive("town03", "construction", seed, max_t=60)
    lane, z0, z1 = sc._zones(sc.net)[0]
    assert sc.active and lane in route.lane_path
    on = route.lanes == lane
    lane_s = np.array([sc.net.lanes[lane].centerline.project(p).s for p in route.waypoints[on]])
    assert lane_s.min() <= z0 + 2.0 and lane_s.max() >= z1 - 2.0  # through the whole zone
    objs = [o for _, s, objs in log for o in objs]
    assert objs and all(o.kind == "obstacle" and o.role == "construction" for o in objs)
    d = [abs(sc.net.lanes[lane].centerline.project(np.array(o.xy)).d) for o in objs]
    assert max(d) < sc.net.lanes[lane].width
    assert max(len(o) for _, _, o in log) <= sc.max_objects
    t02 = load_town("town02")
    assert sc.plan_route(t02, np.random.default_rng(0)) is None and not sc.possible(t02)


def signature(log) -> list:
    return [(round(t, 2), [(o.kind, o.role, o.xy, o.slot) for o in objs]) for t, _, objs in log]


@pytest.mark.parametrize(
    "town,name", [("town03", "cut_in"), ("town02", "pedestrian_stepping_out"), ("town03", "stopped_vehicle"),
                  ("town02", "oncoming_turn"), ("town03", "construction")],
)  # fmt: skip
def test_same_seed_same_event(town, name):
    runs = [drive(town, name, seed, max_t=25, density="regular") for seed in (5, 5, 6)]
    a, b, c = (signature(log) for _, _, log in runs)
    assert a == b and a != c and any(objs for _, objs in a)


def test_random_picks_possible_scenarios():
    t02 = load_town("town02")
    picks = set()
    for seed in range(12):
        sc = make_scenario("random")
        sc.plan_route(t02, np.random.default_rng(seed))
        picks.add(sc._pending.name)
    assert picks and picks <= {"pedestrian_stepping_out", "stopped_vehicle", "oncoming_turn"}
    sc, _, log = drive("town03", "random_vehicles", 4, max_t=20)
    assert sc.current.name in ("cut_in", "stopped_vehicle", "oncoming_turn")
    assert sc.active == sc.current.active and sc.critical_objects() == sc.current.critical_objects()


def test_random_weights_set_each_choices_share_among_the_possible_ones():
    """random_stopped: a stopped car in half of Town02's episodes; an impossible choice's share is the
    others' (cut_in needs a second lane), so 2:1 of 3 weights becomes 2:1:1 over the three possible."""
    t02 = load_town("town02")
    sc = make_scenario("random_stopped")
    picks = [sc._pick(t02, np.random.default_rng(seed)).name for seed in range(400)]
    share = picks.count("stopped_vehicle") / len(picks)
    assert 0.43 < share < 0.57
    assert set(picks) == {"stopped_vehicle", "pedestrian_stepping_out", "oncoming_turn"}
    odd = make_scenario({"type": "random", "choices": ["cut_in", "stopped_vehicle"], "weights": [5, 1]})
    assert {odd._pick(t02, np.random.default_rng(s)).name for s in range(20)} == {"stopped_vehicle"}
    for bad in ([1], [1, -1], [0, 0], [1, float("nan")]):
        with pytest.raises(ValueError, match=r"weights .* must be 2 finite numbers >= 0"):
            make_scenario({"type": "random", "choices": ["cut_in", "stopped_vehicle"], "weights": bad})


def test_full_pool_takes_over_an_npc():
    sc, _, log = drive("town03", "cut_in", 0, start_up, max_t=10, density="regular", extra=False)
    assert sc.active and sc.slot is not None and sc.tm.active.sum() == TrafficConfig().counts[0]
    assert any(o.role == "cut_in" for _, _, objs in log for o in objs)


def test_names_presets_files_and_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown scenario 'nope'.*cut_in.*construction.*random"):
        make_scenario("nope")
    with pytest.raises(ValueError, match="unknown parameter.*'speed'.*trigger_m"):
        make_scenario("cut_in", speed=3)
    with pytest.raises(ValueError, match="type 'teleport' is not registered"):
        make_scenario({"type": "teleport"})
    with pytest.raises(ValueError, match=r"\[lo, hi\]"):
        make_scenario("cut_in", lead_m=[5, 2])
    assert make_scenario("cut_in", trigger_m=30).trigger_m == (30.0, 30.0)
    assert make_scenario("cut_in_close").lead_m == (6.0, 8.0)
    assert set(SCENARIOS) <= set(available_scenarios())
    (tmp_path / "one.yaml").write_text("mine: {type: stopped_vehicle, wait_s: 7}\n")
    (tmp_path / "two.yaml").write_text("a: {type: construction}\nb: {type: stopped_vehicle, wait_s: 2}\n")
    assert make_scenario(tmp_path / "one.yaml").wait_s == 7
    assert make_scenario(f"{tmp_path / 'two.yaml'}:b", wait_s=4).wait_s == 4
    with pytest.raises(ValueError, match="presets: a, b"):
        make_scenario(tmp_path / "two.yaml")


def test_register_custom_scenario_and_extension():
    @register_scenario("test_nothing")
    class Nothing(Scenario):
        def _setup(self, rng):
            return True

        def step(self, ego_s, time_s):
            pass

        def critical_objects(self):
            return [CriticalObject("obstacle", "none", (0.0, 0.0))]

    try:
        assert make_scenario({"type": "test_nothing", "plan_tries": 3}).plan_tries == 3
        with pytest.raises(ValueError, match="already registered"):
            register_scenario("test_nothing")(Nothing)
    finally:
        del SCENARIOS["test_nothing"]
    _, world, _ = users_for("town02")
    model = world.model
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{PARKED_PREFIX}{i}") for i in range(2)]
    geoms = np.isin(model.geom_bodyid, ids)
    assert min(ids) > 0 and model.body_mocapid[ids].min() >= 0 and geoms.sum() == 4
    assert (model.geom_user[geoms, 0] == SemanticClass.VEHICLE).all() and (model.geom_group[geoms] == 2).all()
    assert (model.geom_contype[geoms] == 0).all() and (model.geom_conaffinity[geoms] == 2).all()
    mujoco.mj_resetData(model, world.data)
    assert np.allclose(world.data.mocap_pos[model.body_mocapid[ids], 2], PARK_Z)
