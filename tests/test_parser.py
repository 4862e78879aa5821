"""Tests for the plan parser (the paper's Convert, text -> meta-action): tags, instructions, DriveLM,
negation and contrast, the labelled corpus and `covlm vlm parse` (the fallback: test_plan_semantics.py)."""

from __future__ import annotations

import json
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.vlm.meta_actions import DESCRIPTIONS, MetaAction
from covlm_mj.vlm.parser import RULES, ParseResult, parse_plan, stated_gap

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
    assert result.rule in {"tag", "instruction", "drivelm", "none"} | set(RULES)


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


# --- negation, contrast, paraphrase, wrong formats: (text, action, rule) ------------------------------
MORE_CASES: list[tuple[str, MetaAction, str]] = [
    ("Do not accelerate.", I, "negation"),
    ("Do not change lanes.", I, "negation"),
    ("Do not accelerate or turn right.", I, "negation"),  # "or" carries the negation
    ("No braking is needed here.", I, "negation"),
    ("Don't turn left, keep straight.", I, "instruction"),
    ("Although there is a car ahead, it is far, so accelerate.", F, "instruction"),
    ("Though the bus is slowing down, overtake it on the left.", L, "instruction"),
    ("We're going slowly, so speed up.", F, "instruction"),  # a state, then an instruction
    ("We are stopped at the light; accelerate when it turns green.", F, "instruction"),
    ("The ego vehicle is driving slowly while the lane is free, so it should speed up.", F, "instruction"),
    ("It is tempting to overtake on the left, but the safe choice is to slow down.", S, "instruction"),
    ("We could speed up, but keeping the current speed is safer.", I, "instruction"),
    ("Instead of changing lanes to the left, slow down behind the truck.", S, "instruction"),
    ("Keep right to let the faster car pass.", R, "instruction"),  # "to let ... pass" is its purpose
    ("The road is empty, so it should accelerate.", F, "instruction"),  # "it" is the ego, not the road
    ("The stopped truck blocks our lane; change to the left lane.", L, "instruction"),
    ("Take the next right.", R, "instruction"),
    ("Hang a left after the bridge.", L, "instruction"),
    ("At the roundabout, take the second exit.", R, "instruction"),
    ("Take the exit on the left.", L, "instruction"),
    ("Proceed quickly through the junction.", F, "instruction"),
    ("Get up to speed with the traffic.", F, "instruction"),
    ("Let off the gas.", S, "instruction"),
    ("The driver should slow down for the cyclist.", S, "instruction"),  # LLaVA: "the driver" is the ego
    ("The car should turn right at the intersection.", R, "instruction"),
    ("The car in front is braking.", I, "none"),
    ("Meta-action: TURN_LEFT", L, "tag_value"),
    ("Meta-action: LANE_CHANGE_RIGHT", R, "tag_value"),
    ('{"action": "accelerate", "reason": "clear road"}', F, "tag_value"),
    ("<answer>FAST</answer>", F, "tag"),
    ("The answer is (C) LEFT.", L, "tag"),
    ("Accelerate to pass the truck.\n\n**Meta-action:** **Right**", R, "tag"),
    ("Fast - clear road.", F, "tag"),
    ("Right lane.", R, "keyword"),
    ("The ego vehicle is slightly steering to the right. The ego vehicle is driving slowly.", R, "drivelm"),
]


@pytest.mark.parametrize(("text", "expected", "rule"), MORE_CASES)
def test_more_cases(text: str, expected: MetaAction, rule: str) -> None:
    test_cases(text, expected, rule)


def test_rule_detail_names_how() -> None:
    assert parse_plan("Meta-action: SLOW").detail == "meta_action_line"
    assert "safety order" in parse_plan("Slow down, then turn left.").detail
    assert parse_plan("Do not accelerate.").detail == "only negated: FAST"
    full = parse_plan("Turn left.").to_dict(full=True)
    assert set(full) == {"meta_action", "parsed", "evidence", "rule", "detail", "fallback"}
    assert full["fallback"] is None  # not asked for


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from(_VOCAB), max_size=30).map(" ".join), st.sampled_from(list(MetaAction)))
def test_meta_action_line_beats_prose(prose: str, action: MetaAction) -> None:
    result = parse_plan(f"{prose}\nMeta-action: {action.name.lower()}")
    assert result.meta_action == action and result.rule == "tag"


# --- the labelled corpus --------------------------------------------------------------------------------
DATA = Path(__file__).parent / "data"
CORPUS: list[dict[str, str]] = yaml.safe_load((DATA / "plan_corpus.yaml").read_text(encoding="utf-8"))
HELDOUT: list[dict[str, str]] = yaml.safe_load((DATA / "plan_heldout.yaml").read_text(encoding="utf-8"))
STYLES = {"internvl", "qwen", "llava", "gpt", "drivelm", "terse", "verbose", "wrong_format"}


def _accuracy(entries: list[dict[str, str]]) -> tuple[float, list[str]]:
    misses = [f"{e['style']}: {e['label']} {e['text'][:80]!r}" for e in entries
              if parse_plan(e["text"]).meta_action.name != e["label"]]  # fmt: skip
    return 1 - len(misses) / len(entries), misses


def test_corpus_is_large_and_varied() -> None:
    assert len(CORPUS) >= 300
    assert all(set(e) == {"text", "label", "style"} for e in CORPUS + HELDOUT)
    assert {e["label"] for e in CORPUS} == {a.name for a in MetaAction}
    styles = Counter(e["style"] for e in CORPUS)
    assert STYLES <= set(styles) and min(styles.values()) >= 20, styles
    assert len({e["text"] for e in CORPUS + HELDOUT}) == len(CORPUS) + len(HELDOUT)  # no duplicates
    tagged = sum("meta-action" in e["text"].lower() for e in CORPUS)
    assert 60 < tagged < len(CORPUS) - 60  # with and without a Meta-action line


def test_corpus_accuracy_rules() -> None:
    accuracy, misses = _accuracy(CORPUS)
    assert accuracy >= 0.97, misses


# --- covlm vlm parse ------------------------------------------------------------------------------------
def _cli(*args: str, input: str | None = None) -> tuple[int, str]:
    result = CliRunner().invoke(app, ["vlm", "parse", *args], input=input)
    return result.exit_code, result.output


def test_cli_json_names_the_rule() -> None:
    cases = [("Meta-action: SLOW", "tag"), ("Take the next right.", "instruction"),
             ("Do not accelerate.", "negation"), ("Meta-action: TURN_LEFT", "tag_value")]  # fmt: skip
    for text, rule in cases:
        code, out = _cli(text, "--no-fallback")
        data = json.loads(out)
        assert code == 0 and data["rule"] == rule and data["detail"] and data["fallback"] == {"status": "off"}
    code, out = _cli("Turn left at the junction.")
    assert json.loads(out)["fallback"] == {"status": "not_needed"}


def test_cli_reads_stdin_and_files(tmp_path: Path) -> None:
    code, out = _cli("-", input="The pedestrian may cross.\nMeta-action: SLOW\n")
    assert code == 0 and json.loads(out)["meta_action"] == "SLOW"
    plan = tmp_path / "plan.txt"
    plan.write_text("Take the next right.", encoding="utf-8")
    code, out = _cli("--file", str(plan))
    assert code == 0 and json.loads(out)["meta_action"] == "RIGHT"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--file", "/no/such/plan.txt"], "cannot read plan file"),
        ([], "exactly one"),
        (["x", "-f", "y"], "exactly one"),
    ],
)
def test_cli_bad_input_is_one_line(args: list[str], message: str) -> None:
    code, out = _cli(*args)
    assert code == 2 and message in out and len(out.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("plan", "gap"),
    [
        ("Stop now: the vehicle is close, about 7 m away, and not moving.\nMeta-action: SLOW", (7.0, None)),
        ("Stop now: the car is very close, about 4 m away, and closing in at about 3 m/s.", (4.0, 3.0)),
        ("Brake to a stop: the red light, 9 m ahead, is not moving, the gap closing at 4 m/s.", (9.0, 4.0)),
        ("Turn right in 42 m, but first stop for the car 6.5 metres ahead.", (6.5, None)),  # the nearest
        ("At 3 m/s the ego should stop.", None),  # a speed is no distance
        ("The ego vehicle should stop. Meta-action: SLOW", None),
    ],
)
def test_stated_gap_reads_the_distance_and_closing_speed_a_plan_states(plan, gap):
    assert stated_gap(plan) == gap
