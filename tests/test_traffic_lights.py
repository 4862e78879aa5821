"""Traffic lights: plans (town file and rule), phases and seeded offsets, NPCs, walkers, the expert, red-light
runs, the cameras' lamp classes, the reasoners and the red-light-runner scenario."""

from __future__ import annotations

import math

import numpy as np
import pytest

from covlm_mj.env.drivers.expert import ExpertDriver
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.semantics import BASE_CLASSES, NUM_CLASSES, SemanticClass
from covlm_mj.sensors.cameras import CameraRig, CameraRigConfig
from covlm_mj.sim.road_users import RoadUsers, road_users_extension
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.sim.traffic.lights import LAMP_HEIGHT_M, traffic_lights_extension
from covlm_mj.sim.world import World
from covlm_mj.towns.registry import load_town
from covlm_mj.towns.schema import parse_town_spec
from covlm_mj.towns.signals import GREEN, RED, YELLOW, signal_plan
from covlm_mj.vlm.backends.oracle import privileged_detections
from covlm_mj.vlm.backends.seg import detect_lights
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.prompts import DrivingContext
from covlm_mj.vlm.reasoning import REASONER_V2, Detection, assess, narrate

LIGHTS = TrafficConfig(lights="auto")


# --- plans ------------------------------------------------------------------------------------------
def test_rule_signalises_three_and_four_way_junctions_one_phase_per_road():
    net = load_town("carla_town02").network
    plan = signal_plan(net, "rule")
    assert plan.source == "rule" and len(plan.controller_ids) == 8 and plan.n_heads == 24  # CARLA's 24 lights
    assert set(plan.n_phases.tolist()) == {3}  # Town02's junctions are T-junctions
    guarded = np.flatnonzero(plan.lane_head >= 0)
    assert all(net.lanes[i].kind == "connector" for i in guarded)
    for h, lanes in enumerate(plan.head_lanes):  # a light's lanes start where its road enters the junction
        starts = np.array([net.lanes[i].centerline.points[0] for i in lanes])
        assert np.ptp(starts, axis=0).max() < 4.5, h
    assert signal_plan(net, "off").n_heads == 0
    town_plan = signal_plan(net, "town")  # CARLA's own lights, imported from Town02.xodr
    assert (
        town_plan.source == "town" and town_plan.n_heads == 24 and signal_plan(net, "auto").source == "town"
    )
    assert signal_plan(load_town("carla_town03").network, "auto").source == "rule"  # its xodr has none


def test_phases_cycle_green_yellow_then_all_red():
    plan = signal_plan(load_town("carla_town02").network, "rule")
    offsets = np.zeros(len(plan.controller_ids))
    t = np.arange(0.0, float(plan.cycle_s[0]), 0.05)
    states = np.array([plan.head_states(x, offsets) for x in t])  # (T, H)
    c0 = np.flatnonzero(plan.head_controller == 0)
    for h in c0:  # per cycle: 10 s green, 3 s yellow, red otherwise (CARLA's defaults)
        assert np.sum(states[:, h] == GREEN) * 0.05 == pytest.approx(10.0, abs=0.06)
        assert np.sum(states[:, h] == YELLOW) * 0.05 == pytest.approx(3.0, abs=0.06)
    not_red = (states[:, c0] != RED).sum(axis=1)
    assert not_red.max() == 1  # one phase at a time (each T-junction road is its own phase)
    assert np.sum(not_red == 0) * 0.05 == pytest.approx(3 * 2.0, abs=0.11)  # an all-red clearance per phase
    # the next change is exactly where the states change
    change = plan.next_change_s(0.0, offsets)
    assert not np.array_equal(
        plan.head_states(change + 1e-6, offsets), plan.head_states(change - 1e-6, offsets)
    )


def test_offsets_are_seeded_and_fixed_ones_stay():
    plan = signal_plan(load_town("carla_town02").network, "rule")
    a, b = (plan.draw_offsets(np.random.default_rng(s)) for s in (1, 1))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, plan.draw_offsets(np.random.default_rng(2)))
    assert ((a >= 0) & (a < plan.cycle_s)).all()


def test_town_file_lights_and_a_bad_lane_key():
    town = load_town("town02")
    connector = next(ln for ln in town.network.lanes if ln.kind == "connector")
    data = town.spec.model_dump(by_alias=True, exclude_defaults=True)
    data["signal_controllers"] = [{"id": "c", "green_s": 20, "offset_s": 0}]
    data["signals"] = [{"id": "s", "controller": "c", "phase": 0, "lanes": [connector.key], "at": [1, 2]}]
    spec = parse_town_spec(data, "lit.yaml")
    from covlm_mj.towns.network import RoadNetwork

    net = RoadNetwork(spec)
    plan = signal_plan(net, "auto")
    assert plan.source == "town" and plan.n_heads == 1 and plan.lane_head[connector.index] == 0
    np.testing.assert_array_equal(plan.head_xy[0], [1, 2])
    assert plan.head_states(5.0, plan.draw_offsets(np.random.default_rng(0)))[0] == GREEN  # offset 0: green
    data["signals"][0]["lanes"] = ["nope:1"]
    with pytest.raises(ValueError, match="signal 's' guards lane 'nope:1'"):
        signal_plan(RoadNetwork(parse_town_spec(data, "bad.yaml")), "auto")


def test_light_mode_is_validated():
    with pytest.raises(
        ValueError, match="unknown traffic-light mode 'bogus'; allowed: auto, town, rule, off"
    ):
        TrafficConfig(lights="bogus")


# --- NPC vehicles and walkers ---------------------------------------------------------------------------
def _users(town_name: str, density: str = "regular", seed: int = 1):
    town = load_town(town_name)
    cfg = TrafficConfig(density=density, lights="rule")
    world = World(
        town,
        extensions=[road_users_extension(cfg), traffic_lights_extension(signal_plan(town.network, "rule"))],
    )
    users = RoadUsers(world, cfg)
    world.reset(5000.0, 0.0, 0.0)  # the ego far away
    users.reset(np.random.default_rng(seed), None)
    return town, world, users


@pytest.mark.parametrize("town_name", ["carla_town02", "carla_town03"])
def test_npcs_stop_on_red_and_traffic_keeps_flowing(town_name):
    """300 s: no NPC's front crosses a stop line on red, and none stands still longer than one full light
    cycle plus 30 s (the issue's gridlock bound)."""
    town, world, users = _users(town_name)
    veh, lights = users.vehicles, users.vehicles.lights
    st, net = veh.state, town.network
    red_runs, max_still = 0, 0.0

    def fronts() -> dict[int, float]:  # distance from each car's front to the next guarded lane's start
        out = {}
        for i in np.flatnonzero(veh.active):
            nxt = int(st.path[i, 1])
            if nxt < len(net.lanes) and lights.plan.lane_head[nxt] >= 0:
                out[int(i)] = (nxt, st.lane_length_m[i] - st.s_m[i] - st.half_length_m[i])
        return out

    before = fronts()
    for _ in range(3000):
        users.step()
        world.advance()
        now = fronts()
        for i, (lane, d) in before.items():
            crossed = (i in now and now[i][0] == lane and now[i][1] < 0.0 <= d) or (
                int(st.lane[i]) == lane and d >= 0.0 and st.s_m[i] + st.half_length_m[i] < 2.0
            )
            red_runs += crossed and lights.lane_state(lane) == RED
        before = now
        max_still = max(max_still, float(veh.still_for_s[veh.active].max()))
    assert red_runs == 0
    assert max_still <= float(lights.plan.cycle_s.max()) + 30.0


def test_walkers_cross_signalised_crosswalks_on_red():
    town, world, users = _users("town02", density="dense", seed=3)
    peds, lights = users.pedestrians, users.vehicles.lights
    assert sum(int((a >= 0).sum()) for a in peds._crosswalk_light) > 0
    waited = 0
    for _ in range(3000):
        was = peds.wait_light.copy()
        users.step()
        world.advance()
        for i in np.flatnonzero((was >= 0) & (peds.wait_light < 0)):  # stopped waiting: its light is red
            waited += 1
            assert lights.head_state[was[i]] == RED
    assert waited > 0


# --- the ego: expert, red-light runs, cameras ------------------------------------------------------------
def _drive(env: DrivingEnv, driver, seed: int) -> dict:
    obs, _ = env.reset(seed=seed)
    if isinstance(driver, ExpertDriver):
        driver.reset(env)
    while True:
        obs, _, term, trunc, info = env.step(driver.act(obs))
        if term or trunc:
            return info


def test_expert_obeys_and_traffic_blind_pursuit_runs_red_lights():
    env = DrivingEnv(EnvConfig(town="carla_town02", traffic=LIGHTS))
    expert = [_drive(env, ExpertDriver(env), 500 + k) for k in range(8)]
    assert sum(i["summary"]["red_lights"] for i in expert) == 0
    assert sum(i["termination_reason"] == "success" for i in expert) >= 7
    blind = [_drive(env, PurePursuitAgent(), 500 + k) for k in range(8)]
    assert sum(i["summary"]["red_lights"] for i in blind) > 0
    assert all(i["red_lights"] == i["summary"]["red_lights"] for i in blind)


def test_red_light_can_end_the_episode():
    env = DrivingEnv(EnvConfig(town="carla_town02", traffic=LIGHTS, terminate_on_red_light=True))
    reasons = [_drive(env, PurePursuitAgent(), 500 + k)["termination_reason"] for k in range(8)]
    assert "red_light" in reasons


def test_same_seed_same_lights():
    env = DrivingEnv(EnvConfig(town="carla_town02", traffic=LIGHTS))
    runs = []
    for _ in range(2):
        env.reset(seed=7)
        states = [env.lights.head_state.copy()]
        for _ in range(150):
            env.step([0.3, 0.0])
            states.append(env.lights.head_state.copy())
        runs.append(np.array(states))
    np.testing.assert_array_equal(*runs)
    assert len(np.unique(runs[0], axis=0)) > 1  # they changed


def test_lamps_show_their_state_to_the_reasoner_not_to_the_policy_by_default():
    cfg = EnvConfig(town="carla_town02", traffic=LIGHTS, seg_camera="all")
    env = DrivingEnv(cfg)
    env.reset(seed=1)
    seen, obs_max = set(), 0
    for _ in range(200):
        obs, *_ = env.step([0.4, 0.0])
        seen |= set(np.unique(env.views()).tolist())
        obs_max = max(obs_max, int(obs["seg_camera"].max()))
    assert seen & {
        int(c) for c in (SemanticClass.LIGHT_RED, SemanticClass.LIGHT_YELLOW, SemanticClass.LIGHT_GREEN)
    }
    assert obs_max < BASE_CLASSES and env.observation_space["seg_camera"].high.max() == BASE_CLASSES - 1
    shown = DrivingEnv(
        EnvConfig(town="carla_town02", traffic=LIGHTS, seg_camera="all", seg_light_states=True)
    )
    assert shown.observation_space["seg_camera"].high.max() == NUM_CLASSES - 1


# --- reasoners ----------------------------------------------------------------------------------------
def test_seg_detects_a_lamp_and_its_distance():
    rig_cfg = CameraRigConfig(width=256, height=128)
    rig = CameraRig(rig_cfg)
    views = np.zeros((6, 128, 256), np.uint8)
    u, v, ok = rig.ego_to_pixel(1, 20.0, -3.0, LAMP_HEIGHT_M)
    assert ok
    views[
        1,
        int(round(float(v))) - 1 : int(round(float(v))) + 2,
        int(round(float(u))) - 1 : int(round(float(u))) + 2,
    ] = SemanticClass.LIGHT_RED
    (det,) = detect_lights(views, rig)
    assert det.kind == SemanticClass.LIGHT_RED
    assert det.x == pytest.approx(20.0, abs=1.5) and det.y == pytest.approx(-3.0, abs=0.5)


@pytest.mark.parametrize(("kind", "x", "action", "stop"), [
    (SemanticClass.LIGHT_RED, 12.0, MetaAction.SLOW, True),
    (SemanticClass.LIGHT_RED, 40.0, MetaAction.SLOW, False),
    (SemanticClass.LIGHT_YELLOW, 30.0, MetaAction.SLOW, False),
    (SemanticClass.LIGHT_GREEN, 12.0, MetaAction.IDLE, False),
])  # fmt: skip
def test_a_red_light_ahead_is_the_critical_object(kind, x, action, stop):
    context = DrivingContext(speed_kmh=25.0, next_option="STRAIGHT", distance_m=x)
    a = assess([Detection(kind, x, -3.0)], context, REASONER_V2)
    assert a.meta_action == action and a.stop == stop and a.critical.kind == kind
    plan = narrate(a, context)[2]
    assert ("traffic light" in plan) == (action == MetaAction.SLOW)


def test_yellow_too_close_to_stop_is_passed():
    context = DrivingContext(speed_kmh=30.0, next_option="STRAIGHT", distance_m=6.0)
    a = assess([Detection(SemanticClass.LIGHT_YELLOW, 6.0, -3.0)], context, REASONER_V2)
    assert a.meta_action != MetaAction.SLOW


def test_oracle_sees_the_routes_light():
    state = {"ego": [0.0, 0.0, 0.0, 5.0], "light": {"state": RED, "distance_m": 10.0, "xy": (12.0, -3.0)}}
    (det,) = privileged_detections(state)
    assert det.kind == SemanticClass.LIGHT_RED and det.x == pytest.approx(10.0 + REASONER_V2.front_m)
    assert math.isclose(det.y, 0.0)


# --- the red-light runner -----------------------------------------------------------------------------
def test_red_light_runner_crosses_on_red_and_needs_lights():
    env = DrivingEnv(EnvConfig(town="carla_town02", traffic=LIGHTS, scenario="red_light_runner"))
    runs = 0
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        expert = ExpertDriver(env)
        assert env.scenario.active
        tm, slot, entered_on_red = env.road_users.vehicles, None, False
        while True:
            obs, _, term, trunc, info = env.step(expert.act(obs))
            if info["critical_objects"]:
                slot = info["critical_objects"][0].slot
            if slot is not None and int(tm.lane[slot]) == env.scenario.through:
                entered_on_red |= env.lights.lane_state(env.scenario.through) == RED
            if term or trunc:
                break
        runs += entered_on_red
        assert info["termination_reason"] != "collision"  # the expert gives way to the runner
    assert runs >= 3
    with pytest.raises(ValueError, match="needs traffic lights"):
        DrivingEnv(
            EnvConfig(town="carla_town02", scenario="red_light_runner", traffic=TrafficConfig(lights="off"))
        )


# --- maps and datasets ----------------------------------------------------------------------------------
def test_the_map_draws_lights_and_their_stop_lines(tmp_path):
    import cv2

    from covlm_mj.towns.mapview import COLORS, save_map

    town = load_town("carla_town02")
    lit, dark = (cv2.imread(str(save_map(town, tmp_path / f"{m}.png", lights=m))) for m in ("auto", "off"))
    dots = np.all(lit == COLORS["light"], axis=-1).sum() - np.all(dark == COLORS["light"], axis=-1).sum()
    assert dots > 48 * 5  # a dot per light and repeater (the legend's swatch is on both maps)
    with pytest.raises(ValueError, match="unknown traffic-light mode"):
        save_map(town, tmp_path / "x.png", lights="bogus")


def test_vlm_datasets_record_the_routes_light(tmp_path):
    from covlm_mj.vlm_learning.dataset import DatasetConfig, read_records, record_dataset

    cfg = DatasetConfig(town="carla_town02", episodes=2, unseen_town=None, scenario=None, max_steps=300,
                        lights="auto", density="empty")  # fmt: skip
    record_dataset(cfg, tmp_path, progress=False)
    records = read_records(tmp_path)
    lights = [r["light"] for r in records if r["light"] is not None]
    assert lights and {x["state"] for x in lights} <= {"green", "yellow", "red"}
    red = [
        r for r in records if r["light"] and r["light"]["state"] == "red" and r["light"]["distance_m"] < 20
    ]
    assert any(r["label"]["critical_class"] == "red traffic light" for r in red)


def test_vlm_datasets_mix_episodes_with_and_without_lights(tmp_path):
    """`--lights mix`: a town's even episodes with lights, its odd ones without (no lamp in any view);
    a bad mode is refused."""
    from covlm_mj.vlm_learning.dataset import DatasetConfig, read_records, read_views, record_dataset

    cfg = DatasetConfig(town="carla_town02", episodes=2, seed=1, unseen_town=None, scenario=None,
                        max_steps=200, lights="mix", density="empty")  # fmt: skip
    assert [(e["seed"], e["lights"]) for e in cfg.episode_plan()] == [(1, "auto"), (2, "off")]
    record_dataset(cfg, tmp_path, progress=False)
    lamps: dict[str, int] = {}
    for r in read_records(tmp_path):
        n = int((read_views(tmp_path / r["views"]) >= BASE_CLASSES).sum())  # lamp pixels (state classes)
        lamps[r["episode"]] = lamps.get(r["episode"], 0) + n
    assert lamps["carla_town02-traffic-s1"] > 0 and lamps["carla_town02-traffic-s2"] == 0
    with pytest.raises(
        ValueError, match="unknown traffic-light mode 'blink'; allowed: auto, town, rule, off, mix"
    ):
        record_dataset(DatasetConfig(lights="blink"), tmp_path / "x", progress=False)


def test_evaluation_never_ends_an_episode_on_a_red_light():
    from covlm_mj.evaluation.protocol import PROTOCOL

    trained = EnvConfig(town="carla_town02", traffic=LIGHTS, terminate_on_red_light=True)
    env = DrivingEnv(trained, **PROTOCOL.env_overrides())
    assert env.cfg.terminate_on_red_light is False
    reasons = [_drive(env, PurePursuitAgent(), 500 + k)["termination_reason"] for k in range(4)]
    assert "red_light" not in reasons


def test_runs_saved_before_the_lights_keep_driving_without_them(tmp_path):
    import yaml

    from covlm_mj.training.config import load_run_config, resolve_config

    data = resolve_config("covlm", "fast").to_dict()
    assert data["env"]["traffic"]["lights"] == "auto"  # today's default, written into new runs' configs
    (tmp_path / "new.yaml").write_text(yaml.safe_dump(data))
    del data["env"]["traffic"]["lights"]
    (tmp_path / "old.yaml").write_text(yaml.safe_dump(data))
    assert load_run_config(tmp_path / "new.yaml").env.traffic.lights == "auto"
    assert load_run_config(tmp_path / "old.yaml").env.traffic.lights == "off"
    shipped = load_run_config("results/headline/models/covlm-seed0/config.yaml")  # trained without lights
    assert shipped.env.traffic.lights == "off"


def test_lights_off_from_the_command_line():
    """YAML reads `off` as a boolean: `--set env.traffic.lights=off` still means the mode `off`."""
    from covlm_mj.training.config import ConfigError, resolve_config

    assert resolve_config("covlm", "fast", sets=["env.traffic.lights=off"]).env.traffic.lights == "off"
    with pytest.raises(ConfigError, match="unknown traffic-light mode 'on'; allowed: auto, town, rule, off"):
        resolve_config("covlm", "fast", sets=["env.traffic.lights=on"])
