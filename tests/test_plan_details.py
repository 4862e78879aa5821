"""Reasoner v3: plans that carry the critical object's distance, closing speed and urgency in words, which
the meta-action's one-hot cannot; v1 and v2 plans stay as they were."""

from __future__ import annotations

import math

import pytest

from covlm_mj.semantics import SemanticClass
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.parser import parse_plan
from covlm_mj.vlm.plan_details import answers, details, rounded_distance
from covlm_mj.vlm.prompts import DrivingContext
from covlm_mj.vlm.reasoning import REASONER_V2, REASONER_V3, Assessment, Detection, narrate, reasoner_rules

VEHICLE = SemanticClass.VEHICLE


def slow(d: Detection, ttc: float, stop: bool = False) -> Assessment:
    return Assessment(d, ttc, MetaAction.SLOW, stop=stop)


@pytest.mark.parametrize(
    ("m", "said"), [(0.2, 1), (3.6, 4), (9.4, 9), (12.4, 10), (13, 15), (29, 30), (44, 40)]
)
def test_distances_are_rounded_to_a_few_steps(m, said):
    assert rounded_distance(m) == said


def test_the_issues_example_a_stopped_car_close_ahead():
    """ "stop: the car ahead is 4 m away and not moving" - the ego stands, the car stands 4 m ahead."""
    a = slow(Detection(VEHICLE, 4.2, 0.0, 0.0, 0.0, tracked=True), ttc=0.0, stop=True)
    _, _, plan = answers(a, DrivingContext(speed_kmh=0.0), REASONER_V3)
    sentence, tag = plan.split("\n")
    assert sentence == (
        "The ego vehicle should stop and keep a safe distance from the vehicle. "
        "The vehicle is about 4 m away and not moving: act now."
    )
    assert tag == "Meta-action: SLOW" and parse_plan(plan).meta_action == MetaAction.SLOW


def test_closing_speed_from_the_ego_or_from_the_object():
    ego = DrivingContext(speed_kmh=36.0)  # 10 m/s
    parked = slow(Detection(VEHICLE, 25.0, 0.0, -10.0, 0.0, tracked=True), ttc=2.5)  # still in the world
    assert details(parked, ego, REASONER_V3) == (
        "The vehicle is about 25 m away and not moving, the gap closing at about 10 m/s: act soon."
    )
    oncoming = slow(Detection(VEHICLE, 40.0, 0.0, -15.0, 0.0, tracked=True), ttc=5.0)
    assert "about 40 m away and closing in at about 15 m/s: no hurry" in details(oncoming, ego, REASONER_V3)
    leaving = Assessment(Detection(VEHICLE, 12.0, 0.0, 3.0, 0.0, tracked=True), math.inf, MetaAction.IDLE)
    assert "moving away: no hurry" in details(leaving, ego, REASONER_V3)


def test_v1_and_v2_plans_are_unchanged_and_no_object_adds_nothing():
    a = slow(Detection(VEHICLE, 4.2, 0.0, 0.0, 0.0, tracked=True), ttc=0.0, stop=True)
    ctx = DrivingContext(speed_kmh=0.0)
    for cfg in (reasoner_rules("v1"), REASONER_V2):
        assert answers(a, ctx, cfg) == narrate(a, ctx)
    clear = Assessment(None, math.inf, MetaAction.FAST)
    assert answers(clear, ctx, REASONER_V3) == narrate(clear, ctx)
    assert REASONER_V3 == REASONER_V2.__class__(**{**REASONER_V2.__dict__, "plan_details": True})


def test_the_oracle_v3_says_distances_on_simulator_moments():
    from covlm_mj.evaluation.episodes import ask_once
    from covlm_mj.vlm.config import GuidanceConfig

    said = []
    for seed, step in ((5, 60), (2, 120), (0, 200)):
        dialogue = ask_once("seen", seed, GuidanceConfig(backend="oracle", reasoner="v3"), step)[0]
        assert dialogue.parsed and not dialogue.fallback
        said.append(dialogue.plan)
    assert any(" m away and " in p for p in said), said


@pytest.mark.parametrize(
    ("plan", "action"),
    [
        ("The ego vehicle should stop and keep a safe distance from the vehicle. "
         "The vehicle is about 4 m away and not moving: act now.", MetaAction.SLOW),
        ("The path is clear, so the ego vehicle should keep its current speed and lane. "
         "The vehicle is about 12 m away and moving away: no hurry.", MetaAction.IDLE),
        ("The path is clear, so the ego vehicle should accelerate towards the target speed. "
         "The vehicle is about 30 m away and closing in at about 5 m/s: no hurry.", MetaAction.FAST),
    ],
)  # fmt: skip
def test_the_parser_reads_v3_plans_without_their_tag(plan, action):
    """A VLM that drops the final tag: the details' words (closing, moving away) do not mislead."""
    assert parse_plan(plan).meta_action == action


def test_v4_leads_with_what_to_do_and_says_the_distance_as_a_band():
    """The issue's example in v4's words: stop, the car 4 m ahead stands."""
    v4 = reasoner_rules("v4")
    a = slow(Detection(VEHICLE, 4.2, 0.0, 0.0, 0.0, tracked=True), ttc=0.0, stop=True)
    _, _, plan = answers(a, DrivingContext(speed_kmh=0.0), v4)
    said = "Stop now: the vehicle is very close, about 4 m away, and not moving."
    assert plan.split("\n")[0].endswith(said)
    ego = DrivingContext(speed_kmh=36.0)
    far_stop = slow(Detection(VEHICLE, 12.0, 0.0, -10.0, 0.0, tracked=True), ttc=1.2, stop=True)
    assert details(far_stop, ego, v4).startswith("Brake to a stop: the vehicle is close, about 10 m away")
    urgent = slow(Detection(VEHICLE, 20.0, 0.0, -15.0, 0.0, tracked=True), ttc=1.3)
    assert details(urgent, ego, v4).startswith("Brake now: the vehicle is some way off, about 20 m away")
    soon = slow(Detection(VEHICLE, 25.0, 0.0, -10.0, 0.0, tracked=True), ttc=2.5)
    assert details(soon, ego, v4).startswith("Brake soon: ")
    leaving = Assessment(Detection(VEHICLE, 45.0, 0.0, 3.0, 0.0, tracked=True), math.inf, MetaAction.IDLE)
    assert details(leaving, ego, v4) == "No hurry: the vehicle is far away, about 40 m away, and moving away."
    assert details(far_stop, ego, REASONER_V3).startswith("The vehicle is about 10 m away")  # v3 unchanged


def test_v4_plans_parse_to_their_meta_action_with_and_without_the_tag():
    v4 = reasoner_rules("v4")
    ego = DrivingContext(speed_kmh=36.0)

    def car(x: float, vx: float) -> Detection:
        return Detection(VEHICLE, x, 0.0, vx, 0.0, tracked=True)

    cases = [
        (slow(car(3.0, -10.0), ttc=0.3, stop=True), MetaAction.SLOW),
        (slow(car(25.0, -10.0), ttc=2.5), MetaAction.SLOW),
        (Assessment(car(45.0, 3.0), math.inf, MetaAction.IDLE), MetaAction.IDLE),
        (Assessment(car(35.0, 5.0), math.inf, MetaAction.FAST), MetaAction.FAST),
    ]
    for a, action in cases:
        _, _, plan = answers(a, ego, v4)
        assert parse_plan(plan).meta_action == action, plan
        assert parse_plan(plan.rpartition("\n")[0]).meta_action == action, plan


def test_the_plan_embedding_tells_v4s_bands_apart_better_than_v3s_numbers():
    """Why v4: MiniLM maps "2 m" and "9 m" to nearly one vector; v4's leading words it separates."""
    from covlm_mj.vlm.embedding import PlanEmbedder

    try:
        embedder = PlanEmbedder()
        embedder.embed_one("probe")
    except Exception as exc:  # noqa: BLE001 - the MiniLM package is a declared dependency
        pytest.fail(f"MiniLM did not load: {exc}")
    ego = DrivingContext(speed_kmh=18.0)
    near = slow(Detection(VEHICLE, 2.0, 0.0, -5.0, 0.0, tracked=True), ttc=0.4, stop=True)
    far = slow(Detection(VEHICLE, 24.0, 0.0, -5.0, 0.0, tracked=True), ttc=3.0)
    cos = {}
    for name in ("v3", "v4"):
        rules = reasoner_rules(name)
        x = embedder.embed([answers(near, ego, rules)[2], answers(far, ego, rules)[2]])
        cos[name] = float(x[0] @ x[1])
    assert cos["v4"] < cos["v3"] - 0.03, cos
