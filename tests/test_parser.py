"""Tests for the plan parser (the paper's Convert, text -> meta-action): tags, instructions, DriveLM."""

from __future__ import annotations

import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from covlm_mj.vlm.meta_actions import DESCRIPTIONS, MetaAction
from covlm_mj.vlm.parser import ParseResult, parse_plan

S, F, L, R, I = MetaAction.SLOW, MetaAction.FAST, MetaAction.LEFT, MetaAction.RIGHT, MetaAction.IDLE  # noqa: E741

# (plan text, expected meta-action, expected rule)
CASES: list[tuple[str, MetaAction, str]] = [
    # --- explicit tags ---
    ("The pedestrian is crossing ahead, so the ego vehicle should yield.\nMeta-action: SLOW", S, "tag"),
    ("Meta action: fast", F, "tag"),
    ("Action: LEFT", L, "tag"),
    ("Decision: right", R, "tag"),
    ("The road is clear.\n\n**IDLE**", I, "tag"),
    ("I will keep my lane.\n**Meta-action:** **FAST**", F, "tag"),
    ("SLOW. The pedestrian in the front camera may step onto the road.", S, "tag"),
    ("LEFT: the right lane is blocked by a parked truck.", L, "tag"),
    ("Right.", R, "tag"),
    ("Meta-action: IDEL", I, "tag"),
    ("Meta-action: SLOWER", S, "tag"),
    ("Meta-action: FASTER", F, "tag"),
    ("Meta-action: LANE_LEFT", L, "tag"),
    ("Meta-action: lane_right", R, "tag"),
    ('{"reasoning": "car ahead braking", "meta_action": "SLOW"}', S, "tag"),
    ("Meta-action: `RIGHT`", R, "tag"),
    ("Meta-action: [FAST]", F, "tag"),
    ("First I thought Meta-action: FAST, but the light turned red.\nMeta-action: SLOW", S, "tag"),
    ("Action: SLOW\nOn second thought the gap is large.\nFinal answer: LEFT", L, "tag"),
    ("Accelerate to pass the bus.\nMeta-action: SLOW", S, "tag"),  # the tag beats the free text
    ("1. SLOW.\nThe cyclist is close.", S, "tag"),
    ("The best choice is **LEFT** because the right lane ends.", L, "tag"),
    # --- instructions in free text (VLM-style answers) ---
    (
        "Since the pedestrian on the front-right camera is about to cross, the ego vehicle should slow down.",
        S,
        "instruction",
    ),
    ("The car in the front view is braking hard. Brake and keep a safe distance.", S, "instruction"),
    ("Yield to the cyclist before entering the junction.", S, "instruction"),
    ("Wait until the pedestrian has crossed the road.", S, "instruction"),
    ("The light is red, so stop at the line.", S, "instruction"),
    (
        "The road ahead is clear and the ego is below the target speed, so it should accelerate.",
        F,
        "instruction",
    ),
    ("There are no vehicles in any view. Speed up to the target speed.", F, "instruction"),
    ("The ego vehicle can increase its speed since the lane is empty.", F, "instruction"),
    ("The route turns left at the next junction; turn left there.", L, "instruction"),
    ("A parked van blocks the right lane. The ego vehicle should change to the left lane.", L, "instruction"),
    ("Steer left to avoid the cones in the front-right view.", L, "instruction"),
    ("The ego vehicle should move to the right to make room for the ambulance.", R, "instruction"),
    ("Make a right turn at the intersection.", R, "instruction"),
    ("Merge into the right lane after the truck passes.", R, "instruction"),
    ("Keep going at the current speed.", I, "instruction"),
    ("The ego vehicle should maintain its current speed and stay in the lane.", I, "instruction"),
    ("Nothing is in the way. Continue straight through the junction.", I, "instruction"),
    ("No action is needed; the road is clear.", I, "instruction"),
    ("THE EGO VEHICLE SHOULD SLOW DOWN.", S, "instruction"),
    ("- Plan: **slow down** and let the pedestrian cross.", S, "instruction"),
    ("It is best to decelerate because the car ahead is stopping.", S, "instruction"),
    ("Slowing down is the safest option here.", S, "instruction"),
    ("We should proceed with caution, the cyclist is unpredictable.", S, "instruction"),
    ("I recommend turning right at the next junction.", R, "instruction"),
    # --- safety priority between several instructions ---
    ("Slow down, then turn left at the junction.", S, "instruction"),
    ("Turn right and then accelerate to the target speed.", R, "instruction"),
    ("Accelerate and keep going straight.", F, "instruction"),
    ("Keep a safe distance from the car ahead and change lanes to the left.", S, "instruction"),
    # --- negations ---
    ("There is no need to slow down; keep going.", I, "instruction"),
    ("Don't change lanes to the left; the left lane is occupied. Keep the current lane.", I, "instruction"),
    ("Do not accelerate or turn right. Slow down instead.", S, "instruction"),
    ("The ego vehicle should not brake here, it should keep driving.", I, "instruction"),
    ("Avoid turning left; go straight.", I, "instruction"),
    ("Continue straight without changing lanes to the right.", I, "instruction"),
    (
        "It is not necessary to slow down, the pedestrian is on the sidewalk. Maintain speed.",
        I,
        "instruction",
    ),
    ("Never speed up near a crosswalk. Reduce speed.", S, "instruction"),
    ("Braking is not needed. Accelerate gently.", F, "instruction"),
    ("Avoid the cones by steering to the right.", R, "instruction"),
    # --- other objects' directions and camera names are not instructions ---
    ("The car on the left is slowing down. The ego vehicle should keep going.", I, "instruction"),
    ("The front-right camera shows a pedestrian to the right. Slow down.", S, "instruction"),
    ("The vehicle turning left ahead will clear the junction soon. Maintain speed.", I, "instruction"),
    (
        "The truck in the rear-left view is accelerating and will change lanes to the right. Keep the lane.",
        I,
        "instruction",
    ),
    (
        "A cyclist is moving right in the front-left camera; the ego vehicle can continue straight.",
        I,
        "instruction",
    ),
    (
        "The car ahead will slow down and turn left, so we should accelerate after it leaves.",
        F,
        "instruction",
    ),
    # --- DriveLM behaviour sentences ---
    ("The ego vehicle is driving slowly.", S, "drivelm"),
    ("The ego vehicle is steering to the left. The ego vehicle is driving with normal speed.", L, "drivelm"),
    ("The ego vehicle is slightly steering to the right.", R, "drivelm"),
    ("The ego vehicle is going straight. The ego vehicle is driving fast.", F, "drivelm"),
    (
        "The ego vehicle is going straight. The ego vehicle is driving with normal speed and accelerating.",
        F,
        "drivelm",
    ),
    ("The ego vehicle is going straight. The ego vehicle is driving with normal speed.", I, "drivelm"),
    ("The ego vehicle is not moving.", S, "drivelm"),
    ("The ego vehicle is approaching a car that is turning left.", I, "none"),
]


@pytest.mark.parametrize(("text", "expected", "rule"), CASES)
def test_cases(text: str, expected: MetaAction, rule: str) -> None:
    result = parse_plan(text)
    assert result.meta_action == expected, (text, result)
    assert result.rule == rule, (text, result)
    assert result.parsed == (rule != "none")
    if result.parsed:
        assert result.evidence and result.evidence.lower() in " ".join(text.split()).lower()


def test_enough_cases() -> None:
    assert len(CASES) >= 50


@pytest.mark.parametrize(
    "text",
    [
        "",
        "   ",
        "The road is clear.",
        "asdf qwer zxcv",
        "The front-left camera shows a pedestrian on the right sidewalk.",
        "The car on the left is slowing down and the truck to the right is turning right.",
        "Right now, nothing is happening.",
        "Meta-action: <SLOW|FAST|LEFT|RIGHT|IDLE>",
        "The route turns left in 40 m.",
        "Cars are going straight through the junction.",
        "車が右に曲がります。🚗💨",
    ],
)
def test_unrecognised_is_idle_unparsed(text: str) -> None:
    result = parse_plan(text)
    assert result == ParseResult(MetaAction.IDLE, False, "", "none")


def test_table_i_descriptions_parse_to_their_action() -> None:
    for action, text in DESCRIPTIONS.items():
        assert parse_plan(text).meta_action == action, text


def test_to_dict() -> None:
    d = parse_plan("Meta-action: LEFT").to_dict()
    assert d == {"meta_action": "LEFT", "parsed": True, "evidence": "Meta-action: LEFT", "rule": "tag"}


def test_non_string_and_huge_inputs() -> None:
    assert parse_plan(None).meta_action == MetaAction.IDLE  # type: ignore[arg-type]
    assert parse_plan(123).parsed is False  # type: ignore[arg-type]
    huge = "The road is clear and the car ahead is far away. " * 20_000 + "Meta-action: RIGHT"
    start = time.perf_counter()
    assert parse_plan(huge).meta_action == MetaAction.RIGHT
    assert parse_plan("slow " * 50_000).meta_action in MetaAction
    assert time.perf_counter() - start < 5.0


def test_speed() -> None:
    texts = [c[0] for c in CASES]
    start = time.perf_counter()
    n = 0
    while n < 2000:
        for t in texts:
            parse_plan(t)
        n += len(texts)
    rate = n / (time.perf_counter() - start)
    assert rate > 1000, f"{rate:.0f} parses/s"


@settings(max_examples=300, deadline=None)
@given(st.text())
def test_any_text_gives_a_meta_action(text: str) -> None:
    result = parse_plan(text)
    assert isinstance(result.meta_action, MetaAction)
    assert isinstance(result.parsed, bool) and isinstance(result.evidence, str)
    assert result.rule in {"tag", "instruction", "drivelm", "none"}


_VOCAB = [
    "slow", "down", "left", "right", "turn", "car", "the", "ego", "vehicle", "should", "not", "no", "need",
    "to", "Meta-action:", "**", "\n", ".", ",", "and", "is", "driving", "fast", "IDLE", "keep", "going",
]  # fmt: skip


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(), st.lists(st.sampled_from(_VOCAB), max_size=30).map(" ".join)))
def test_appended_tag_wins(text: str) -> None:
    result = parse_plan(text + "\nMeta-action: LEFT")
    assert result.meta_action == MetaAction.LEFT
    assert result.rule == "tag"
