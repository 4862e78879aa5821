"""Reasoner v5's traffic lights: `seg` acts only on lamps that face the ego and that its route reaches."""

from __future__ import annotations

import math

import numpy as np
import pytest

from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.semantics import SemanticClass
from covlm_mj.sensors.cameras import CameraRig, CameraRigConfig
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.sim.traffic.lights import LAMP_HEIGHT_M
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.seg import SegBackend, detect_lights, faces_the_camera
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.prompts import NO_ROUTE_HINT, DrivingContext
from covlm_mj.vlm.reasoning import REASONER_V4, REASONER_V5, Detection, reasoner_rules, route_light

W, H = 256, 128


@pytest.fixture(scope="module")
def empty_town() -> DrivingEnv:
    """Town02 with its lights and no road users (nothing hides a lamp)."""
    env = DrivingEnv(
        EnvConfig(town="carla_town02", traffic=TrafficConfig(lights="auto", n_vehicles=0, n_pedestrians=0))
    )
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(("off_axis_deg", "facing"), [(0, True), (20, True), (-20, True), (40, False),
                                                      (-40, False), (55, False), (70, False)])  # fmt: skip
@pytest.mark.parametrize("head", [0, 3])
def test_a_lamp_seen_from_off_its_axis_faces_another_road(empty_town, head, off_axis_deg, facing):
    """The ego 7 m from a light's lamp, looking at it from `off_axis_deg` off the direction it faces: every
    view shows the lit lamp, and only the views within 20 deg keep it as a light facing the ego."""
    env = empty_town
    lamp = env.world.data.geom_xpos[env._lamps[head], :2].copy()
    toward = env.lights.plan.head_heading[head] + math.radians(off_axis_deg)
    x, y = lamp + 7.0 * np.array([math.cos(toward), math.sin(toward)])
    env.world.reset(float(x), float(y), float(toward + math.pi))
    views = env.views(W, H)
    rig = SegBackend()._rig(env.camera_config(W, H), views)

    def the_lamp(facing_only: bool) -> list[Detection]:
        found = detect_lights(views, rig, facing_only)
        return [d for d in found if abs(d.x - 7.0) < 1.5 and abs(d.y) < 1.5]

    assert len(the_lamp(False)) == 1
    assert len(the_lamp(True)) == int(facing)


def test_a_lamp_is_judged_by_its_height_against_a_facing_lamps():
    focal = 128.0  # a 256-px view of 90 deg: a 0.5 m lamp 10 m away is 6.4 px tall
    assert faces_the_camera(6.0, 10.0, focal) and faces_the_camera(4.0, 10.0, focal)
    assert not faces_the_camera(3.0, 10.0, focal) and not faces_the_camera(1.0, 10.0, focal)
    assert faces_the_camera(1.0, 25.0, focal)  # 2.6 px expected: too small to judge, kept


@pytest.mark.parametrize(("option", "distance_m", "turn_m", "lamp_x", "route"), [
    ("LANEFOLLOW", 20.0, 0.0, 24.0, True),  # before the destination (+ the front and 3 m of slack)
    ("LANEFOLLOW", 20.0, 0.0, 26.0, False),  # beyond it
    ("STRAIGHT", 15.0, 20.0, 12.0, True),  # before the junction: its own light
    ("STRAIGHT", 0.0, 10.0, 12.0, False),  # in the junction: its lights are behind the stop line
    ("LEFT", 1.0, 12.0, 20.0, False),
    ("STRAIGHT", 0.0, 10.0, 35.0, True),  # the next junction's light
    (NO_ROUTE_HINT, 0.0, 0.0, 12.0, True),  # no route told: every lamp may be the ego's
])  # fmt: skip
def test_a_lamp_is_the_routes_only_before_the_destination_and_outside_the_junction(
    option, distance_m, turn_m, lamp_x, route
):
    context = DrivingContext(speed_kmh=20.0, next_option=option, distance_m=distance_m, turn_m=turn_m)
    lamp = Detection(SemanticClass.LIGHT_RED, lamp_x, -3.0)
    assert route_light(lamp, context, REASONER_V5) is route


def red_lamp_ahead(x: float) -> tuple[np.ndarray, CameraRigConfig]:
    """Six empty class images with a 3 x 3 red lamp `x` m ahead, 3 m right, at the lamps' height."""
    rig_cfg = CameraRigConfig(width=W, height=H)
    u, v, ok = CameraRig(rig_cfg).ego_to_pixel(1, x, -3.0, LAMP_HEIGHT_M)
    assert ok
    views = np.zeros((6, H, W), np.uint8)
    row, col = int(round(float(v))), int(round(float(u)))
    views[1, row - 1 : row + 2, col - 1 : col + 2] = SemanticClass.LIGHT_RED
    return views, rig_cfg


@pytest.mark.parametrize(("goal_m", "v4_slows", "v5_slows"), [(10.0, True, False), (100.0, True, True)])
def test_v5_slows_for_a_red_lamp_only_before_the_destination(goal_m, v4_slows, v5_slows):
    views, rig_cfg = red_lamp_ahead(30.0)
    context = DrivingContext(speed_kmh=30.0, next_option="LANEFOLLOW", distance_m=goal_m)
    for cfg, slows in ((REASONER_V4, v4_slows), (REASONER_V5, v5_slows)):
        d = SegBackend(cfg=cfg).query([Query(views, context, 0, 0.0, rig=rig_cfg)])[0]
        assert (d.meta_action == MetaAction.SLOW and "red traffic light" in d.plan) is slows, cfg


def test_v5_is_v4_with_the_routes_lights():
    assert reasoner_rules("v5").route_lights and not reasoner_rules("v4").route_lights
    assert reasoner_rules("v5") == REASONER_V5
    with pytest.raises(ValueError, match="v5"):
        reasoner_rules("v6")
