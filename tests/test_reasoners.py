"""The `seg` reasoner (six class images only) and the `oracle` (simulator state) on staged scenes."""

from __future__ import annotations

import numpy as np
import pytest

from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.oracle import OracleBackend
from covlm_mj.vlm.backends.seg import SegBackend, detect
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.prompts import NO_ROUTE_HINT, DrivingContext
from covlm_mj.vlm.reasoning import REASONER_V2 as V2
from covlm_mj.vlm.reasoning import (
    Detection,
    ReasonerConfig,
    assess,
    narrate,
    times_to_conflict,
    times_to_conflict_on_path,
    turn_path,
)

W, H = 256, 128


@pytest.fixture(scope="module")
def env() -> DrivingEnv:
    return DrivingEnv(town="town02", traffic=TrafficConfig(density="empty", n_vehicles=4, n_pedestrians=2))


def straight_start(env: DrivingEnv, seed: int = 0) -> None:
    """Reset onto a route whose first 40 m are lane-following, with all NPCs removed."""
    for s in range(seed, seed + 50):
        env.reset(seed=s)
        route = env.tracker.route
        if (route.options[:25] == 0).all():
            break
    users = env.road_users
    for i in range(len(users.vehicles.active)):
        if users.vehicles.active[i]:
            users.vehicles.remove(i)
    for i in range(len(users.pedestrians.active)):
        if users.pedestrians.active[i]:
            users.pedestrians.remove(i)
    users.write()
    import mujoco

    mujoco.mj_forward(env.world.model, env.world.data)


def query(env: DrivingEnv, speed_kmh: float = 25.0, time_s: float = 0.0) -> Query:
    x = env.vlm_inputs(W, H, privileged=True)
    ctx = DrivingContext(speed_kmh, x["context"]["next_option"], x["context"]["distance_m"])
    return Query(x["views"], ctx, 0, time_s, x["privileged"], x["rig"])


def place_vehicle_ahead(env: DrivingEnv, distance: float, speed: float = 0.0) -> int:
    lane = int(env.tracker.route.lanes[0])
    s0 = env.town.network.project(np.array(env.ego_pose[:2])).s
    slot = env.road_users.vehicles.spawn_at(lane, s0 + distance, speed)
    env.road_users.vehicles.set_stopped(slot, speed == 0.0)
    env.road_users.write()
    import mujoco

    mujoco.mj_forward(env.world.model, env.world.data)
    return slot


def test_detection_geometry_from_pixels(env):
    straight_start(env)
    place_vehicle_ahead(env, 15.0)
    dets = detect(env.views(W, H), SegBackend()._rig(env.camera_config(W, H), np.zeros((6, H, W))))
    vehicles = [d for d in dets if d.kind == SemanticClass.VEHICLE]
    assert len(vehicles) == 1
    # the NPC's centre is 15 m ahead; its rear face (what the camera sees touch the ground) ~12.75 m
    assert vehicles[0].x == pytest.approx(15.0 - 2.25, abs=1.5) and abs(vehicles[0].y) < 1.0
    assert vehicles[0].view == "front"


@pytest.mark.parametrize("backend_cls", [SegBackend, OracleBackend])
def test_stopped_car_ahead_means_slow(env, backend_cls):
    straight_start(env)
    place_vehicle_ahead(env, 14.0)
    backend = backend_cls()
    d = backend.query([query(env)])[0]
    assert d.meta_action == MetaAction.SLOW and d.parsed and not d.fallback
    assert d.critical_object == "vehicle"
    ident, pred, plan = d.answers()
    assert "vehicle" in ident and "front" in ident or backend_cls is OracleBackend
    assert "slow down" in plan


@pytest.mark.parametrize("backend_cls", [SegBackend, OracleBackend])
def test_clear_road_means_fast_or_idle(env, backend_cls):
    straight_start(env)
    slow = backend_cls().query([query(env, speed_kmh=10.0)])[0]
    cruising = backend_cls().query([query(env, speed_kmh=25.0)])[0]
    assert slow.meta_action == MetaAction.FAST and cruising.meta_action == MetaAction.IDLE
    assert "clear" in slow.answers()[0]


def test_route_turn_means_left_or_right_once_the_car_must_steer():
    # 20 km/h = 5.6 m/s: LEFT within max(5 m, 1 s x 5.6 m/s) of the turn and inside it, not 18 m before
    assert assess([], DrivingContext(20.0, "LEFT", 5.0)).meta_action == MetaAction.LEFT
    assert assess([], DrivingContext(20.0, "LEFT", 0.0)).meta_action == MetaAction.LEFT
    assert assess([], DrivingContext(20.0, "LEFT", 18.0)).meta_action == MetaAction.IDLE
    assert assess([], DrivingContext(36.0, "RIGHT", 9.5)).meta_action == MetaAction.RIGHT  # 10 m/s: 10 m
    assert assess([], DrivingContext(20.0, "RIGHT", 60.0)).meta_action == MetaAction.IDLE


def test_without_the_route_hint_the_reasoner_never_turns():
    ctx = DrivingContext(20.0, NO_ROUTE_HINT, 0.0)
    assert assess([], ctx).meta_action == MetaAction.IDLE
    assert "Route: not given." in ctx.describe()


def test_tracking_measures_relative_speed(env):
    """Two queries 0.5 s apart on a car driving away at the ego's speed: relative speed ~ 0, no SLOW."""
    straight_start(env)
    backend = SegBackend()
    slot = place_vehicle_ahead(env, 14.0)
    backend.query([query(env, 25.0, time_s=0.0)])
    # the NPC moves 3.5 m ahead in 0.5 s while the ego (not simulated here) also "moves" 3.5 m: same view
    d = backend.query([query(env, 25.0, time_s=0.5)])[0]
    assert d.meta_action != MetaAction.SLOW, d.answers()
    assert "not expected" in d.answers()[1] or "stationary" in d.answers()[1]
    del slot


def test_reset_forgets_one_streams_tracks_and_plan_or_all(env):
    """A new episode on one stream drops its tracks and last plan, and leaves the other streams'."""
    import dataclasses

    straight_start(env)
    backend = SegBackend()
    place_vehicle_ahead(env, 14.0)
    q = query(env)
    backend.query([q, dataclasses.replace(q, stream=1)])
    assert set(backend._tracks) == set(backend._last) == {0, 1}
    backend.reset(0)
    assert set(backend._tracks) == set(backend._last) == {1}
    backend.reset()
    assert not backend._tracks and not backend._last


def test_pedestrian_crossing_in_front(env):
    """A pedestrian walking across the lane 10 m ahead is the critical object for both reasoners."""
    straight_start(env)
    x, y, yaw = env.ego_pose
    fwd, left = np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)])
    ped = env.road_users.pedestrians
    i = int(np.flatnonzero(~ped.active)[0]) if (~ped.active).any() else 0
    start = np.array([x, y]) + 10.0 * fwd + 3.0 * left
    ped.place(i, start, standing=False)
    ped.cross_at(i, start, start - 8.0 * left, delay=0.0, speed=1.4)
    env.road_users.step()  # one control step: the pedestrian is walking
    import mujoco

    mujoco.mj_forward(env.world.model, env.world.data)
    oracle = OracleBackend().query([query(env)])[0]
    assert oracle.critical_object == "pedestrian" and oracle.meta_action == MetaAction.SLOW
    seg = SegBackend().query([query(env)])[0]
    assert seg.critical_object == "pedestrian"


def test_detection_time_to_conflict_rules():
    ctx = DrivingContext(25.0)
    crossing = Detection(SemanticClass.PEDESTRIAN, 12.0, 4.0, vx=-6.9, vy=-1.5, tracked=True)
    beside = Detection(SemanticClass.VEHICLE, 0.0, 3.5, vx=0.0, vy=0.0, tracked=True)
    a = assess([beside, crossing], ctx)
    assert a.critical is crossing and a.meta_action == MetaAction.SLOW and a.ttc < 3.0
    assert assess([beside], ctx).meta_action == MetaAction.IDLE


def test_turn_path_is_straight_then_a_circular_arc_then_straight():
    # a right turn of 12 m and -90 degrees starting 6 m ahead: radius 12 / (pi / 2) = 7.64 m
    points, tangents = turn_path(DrivingContext(20.0, "RIGHT", 6.0, 12.0, -90.0), 40.0, 0.5)
    r = 12.0 / (np.pi / 2)
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    np.testing.assert_allclose(steps, 0.5, atol=0.02)  # parametrised by arc length
    end = int(round((6.0 + 12.0) / 0.5)) + 1  # index of s = 18 m (s starts at -0.5 m)
    np.testing.assert_allclose(points[end], [6.0 + r, -r], atol=0.05)
    np.testing.assert_allclose(tangents[end], [0.0, -1.0], atol=1e-6)
    np.testing.assert_allclose(points[-1], [6.0 + r, -r - (40.0 - 18.0)], atol=0.05)


def test_a_straight_path_gives_the_straight_corridor_times():
    rng = np.random.default_rng(0)
    dets = [
        Detection(
            SemanticClass.VEHICLE, *rng.uniform([-3, -6], [40, 6]), *rng.uniform(-8, 3, 2), tracked=True
        )
        for _ in range(40)
    ]
    cfg = ReasonerConfig()
    path = turn_path(DrivingContext(25.0, "RIGHT", 0.0, 10.0, 0.0), 60.0, cfg.path_step_m)
    on_path, along = times_to_conflict_on_path(dets, 25.0 / 3.6, path, cfg)
    np.testing.assert_array_equal(on_path, times_to_conflict(dets, cfg))
    np.testing.assert_allclose(along, [d.x for d in dets], atol=1e-9)


def test_the_corridor_follows_the_turn():
    """The car the ego is about to turn into is on its path; the one straight on beyond the junction is
    not (a straight corridor had them the other way round: it drove into the first)."""
    ctx = DrivingContext(21.0, "RIGHT", 4.0, 12.0, -90.0)
    in_turn = Detection(SemanticClass.VEHICLE, 11.0, -6.5, vx=-21.0 / 3.6, vy=0.0, tracked=True)  # stopped
    straight_on = Detection(SemanticClass.VEHICLE, 15.0, 0.0, vx=-21.0 / 3.6, vy=0.0, tracked=True)
    straight, turns = ReasonerConfig(), ReasonerConfig(follow_turns=True)
    assert assess([in_turn], ctx, straight).meta_action == MetaAction.RIGHT
    a = assess([in_turn], ctx, turns)
    assert a.meta_action == MetaAction.SLOW and a.critical is in_turn and np.isfinite(a.ttc)
    assert assess([straight_on], ctx, straight).meta_action == MetaAction.SLOW
    assert assess([straight_on], ctx, turns).meta_action == MetaAction.RIGHT
    # a slower car 4 m into a turn of radius 8.9 m, 4 m/s along its heading: it is followed, not left behind
    r, u, v_ego = 14.0 / (np.pi / 2), 4.0, 21.8 / 3.6
    heading = -u / r
    lead = Detection(
        SemanticClass.VEHICLE,
        6.0 + r * np.sin(-heading),
        -r * (1 - np.cos(heading)),
        vx=4.0 * np.cos(heading) - v_ego,
        vy=4.0 * np.sin(heading),
        tracked=True,
    )
    turn = DrivingContext(21.8, "RIGHT", 6.0, 14.0, -90.0)
    assert assess([lead], turn, turns).meta_action == MetaAction.SLOW
    assert assess([lead], turn, straight).meta_action == MetaAction.RIGHT
    # without the turn's shape (no route hint, or an old record) the corridor stays straight
    no_shape = DrivingContext(21.0, "RIGHT", 4.0)
    assert assess([in_turn], no_shape, turns).meta_action == MetaAction.RIGHT


def test_yield_at_the_junction_to_a_crossing_car():
    """Waiting 8 m before a junction: a car crossing towards its middle is given way to (SLOW, named in
    the plan); one driving away from it, a standing one, or any once the ego is inside, is not."""
    ctx = DrivingContext(0.0, "STRAIGHT", 8.0, 20.0, 0.0)  # the junction's middle: 18 m ahead
    crossing = Detection(SemanticClass.VEHICLE, 18.0, -20.0, vx=0.0, vy=7.0, tracked=True)
    leaving = Detection(SemanticClass.VEHICLE, 18.0, -12.0, vx=0.0, vy=-7.0, tracked=True)
    standing = Detection(SemanticClass.VEHICLE, 18.0, -5.0, tracked=True)
    a = assess([leaving, crossing, standing], ctx, V2)
    assert a.meta_action == MetaAction.SLOW and a.yielding and a.critical is crossing
    assert a.ttc == pytest.approx((20.0 - 8.0) / 7.0, abs=0.25)  # until it is within 8 m of the middle
    ident, pred, plan = narrate(a, ctx)
    assert "in the junction ahead" in pred and "stop and give way to the vehicle" in plan  # at the line
    # at 30 km/h: yielding within 19.9 m of the junction, "stop" within 16.9 m (braking + 2.3 + 3 m)
    approaching = DrivingContext(30.0, "STRAIGHT", 18.0, 20.0, 0.0)
    coming = Detection(SemanticClass.VEHICLE, 28.0, -30.0, vx=-30.0 / 3.6, vy=7.0, tracked=True)  # after us
    early = assess([coming], approaching, V2)
    assert early.yielding and "slow down and give way" in narrate(early, approaching)[2]
    closer = DrivingContext(30.0, "STRAIGHT", 15.0, 20.0, 0.0)
    assert "stop and give way" in narrate(assess([coming], closer, V2), closer)[2]
    assert assess([leaving, standing], ctx, V2).meta_action == MetaAction.FAST
    inside = DrivingContext(0.0, "STRAIGHT", 0.0, 12.0, 0.0)
    assert assess([crossing], inside, V2).meta_action == MetaAction.FAST
    far = DrivingContext(20.0, "STRAIGHT", 40.0, 20.0, 0.0)
    assert assess([crossing], far, V2).meta_action != MetaAction.SLOW
    assert assess([crossing], ctx, ReasonerConfig(follow_turns=True)).meta_action == MetaAction.FAST


def test_oncoming_traffic_is_given_way_to_only_on_a_left_turn():
    oncoming = Detection(SemanticClass.VEHICLE, 35.0, 3.5, vx=-8.0, vy=0.0, tracked=True)
    left = DrivingContext(0.0, "LEFT", 6.0, 18.0, 90.0)
    assert assess([oncoming], left, V2).yielding
    for option, degrees in (("STRAIGHT", 0.0), ("RIGHT", -90.0)):
        assert not assess([oncoming], DrivingContext(0.0, option, 6.0, 12.0, degrees), V2).yielding


def test_a_slow_plan_says_stop_when_the_ego_must_stop():
    """Same meta-action, two plans: "stop" for a car within stopping distance + 3 m, "slow down" beyond;
    v1 says "slow down" for both (its plans, and the runs trained on them, stay as they were)."""
    ctx = DrivingContext(2.0)
    near = Detection(SemanticClass.VEHICLE, 6.0, 0.0, vx=-2.0 / 3.6, tracked=True)  # a stopped car
    far = Detection(SemanticClass.VEHICLE, 14.0, 0.0, vx=-2.0 / 3.6 - 3.0, tracked=True)  # coming closer
    for det, word in ((near, "stop and keep"), (far, "slow down and keep")):
        a = assess([det], ctx, V2)
        assert a.meta_action == MetaAction.SLOW and word in narrate(a, ctx)[2]
        assert "slow down and keep" in narrate(assess([det], ctx), ctx)[2]


def _whole_view_components(views, which, classes):
    """`components` as it was: OpenCV on each whole view (the reference the cropped one must equal)."""
    import cv2

    out = []
    for k in which:
        for cls in classes:
            mask = (views[k] == cls).view(np.uint8)
            if mask.any():
                _, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
                out.append((k, int(cls), stats[1:], centroids[1:]))
    return out


def _same_components(a, b) -> bool:
    if len(a) != len(b):
        return False
    return all(
        x[:2] == y[:2] and np.array_equal(x[2], y[2]) and np.array_equal(x[3], y[3])
        for x, y in zip(a, b, strict=True)
    )


def test_components_found_in_the_pixels_box_are_opencvs_on_the_whole_view(env):
    from covlm_mj.vlm.backends.seg import OBJECT_CLASSES, components

    rng = np.random.default_rng(3)
    views = np.zeros((200, H, W), np.uint8)  # blobs of three classes at odd and even offsets, edges too
    for v in views:
        for _ in range(rng.integers(1, 9)):
            r, c = int(rng.integers(0, H)), int(rng.integers(0, W))
            h, w = int(rng.integers(1, 30)), int(rng.integers(1, 50))
            patch = v[r : r + h, c : c + w]
            patch[rng.random(patch.shape) < 0.6] = rng.choice([int(x) for x in OBJECT_CLASSES])
    classes = [int(x) for x in OBJECT_CLASSES]
    for six in views.reshape(-1, 4, H, W):
        assert _same_components(
            components(six, range(4), classes), _whole_view_components(six, range(4), classes)
        )
    found = 0  # and rendered views of the town with its cars and walkers
    for seed in range(3):
        env.reset(seed=seed)
        for _ in range(30):
            env.step(np.array([0.6, 0.0]))
        six = env.vlm_inputs(W, H)["views"]
        want = _whole_view_components(six, range(6), classes)
        assert _same_components(components(six, range(6), classes), want)
        found += sum(len(c[2]) for c in want)
    assert found > 0
