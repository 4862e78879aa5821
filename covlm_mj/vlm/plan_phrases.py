"""The plan parser's vocabulary: tag words, keywords, instruction phrases per meta-action, DriveLM behaviour.

Kept apart from the reading logic in `parser.py` so that either stays short. Phrases are regexes built from
base verbs (every inflection is generated), so "slow down", "slowing down" and "slowed down" are one entry;
a phrase mapped to None names a maneuver without a meta-action ("change lanes"), which only matters negated.
"""

from __future__ import annotations

import re

from covlm_mj.vlm.meta_actions import MetaAction

S, F, L, R, I = MetaAction.SLOW, MetaAction.FAST, MetaAction.LEFT, MetaAction.RIGHT, MetaAction.IDLE  # noqa: E741

#: Tag words: ours, the paper's spelling IDEL, and highway-env's DiscreteMetaAction names.
TAG_WORDS: dict[str, MetaAction] = {
    "slow": S, "slower": S, "fast": F, "faster": F, "left": L, "lane_left": L, "lane left": L,
    "right": R, "lane_right": R, "lane right": R, "idle": I, "idel": I,
}  # fmt: skip

#: Which instruction wins when a plan gives several (lower wins): safety first.
PRIORITY: dict[MetaAction, int] = {S: 0, L: 1, R: 1, F: 2, I: 3}

#: Single words that name a decision in a fragment ("Right lane.") or in a tag's value ("LANE_CHANGE_RIGHT").
KEYWORDS: dict[str, MetaAction] = {
    **{w: S for w in "slow slower slowly brake braking stop halt yield wait decelerate deceleration".split()},
    **{w: F for w in "fast faster quick quicker quickly accelerate acceleration".split()},
    "left": L, "right": R,
    **{w: I for w in "idle idel straight steady cruise maintain keep continue".split()},
}  # fmt: skip

# --- verbs and their inflections -------------------------------------------------------------------------
_IRREGULAR = {
    "go": "goes going went gone", "keep": "keeps keeping kept", "make": "makes making made",
    "take": "takes taking took taken", "drive": "drives driving drove driven",
    "speed": "speeds speeding sped", "stop": "stops stopping stopped", "swing": "swings swinging swung",
    "cut": "cuts cutting", "hold": "holds holding held", "let": "lets letting", "bear": "bears bearing bore",
    "get": "gets getting got", "come": "comes coming came", "give": "gives giving gave given",
    "do": "does doing did done", "begin": "begins beginning began", "drop": "drops dropping dropped",
    "step": "steps stepping stepped", "hang": "hangs hanging hung", "put": "puts putting",
    "hug": "hugs hugging hugged", "run": "runs running ran", "shrink": "shrinks shrinking shrank",
}  # fmt: skip
BASES: set[str] = set()  # base forms: a bare one at a clause start is an imperative
TRIGGERS: set[str] = {"no"}  # every word a phrase can start with: phrases are only tried at these


def _verbs(*bases: str) -> str:
    """A regex group `v` matching every inflection of the given base verbs; registers the forms."""
    forms: list[str] = []
    for base in bases:
        BASES.add(base)
        if base in _IRREGULAR:
            forms += [base, *_IRREGULAR[base].split()]
        elif base.endswith("e"):
            forms += [base, base + "s", base[:-1] + "ing", base + "d"]
        elif base.endswith("y") and base[-2] not in "aeiou":
            forms += [base, base[:-1] + "ies", base + "ing", base[:-1] + "ied"]
        else:
            forms += [base, base + "s", base + "ing", base + "ed"]
    TRIGGERS.update(forms)
    return r"\b(?P<v>" + "|".join(sorted(set(forms), key=len, reverse=True)) + r")\b"


_SPEED = r"(?:speed|velocity|pace)"
_DET = r"(?:the\s+|its\s+|our\s+|your\s+|my\s+|a\s+)?"
_ORDINAL = r"(?:next|first|second|third|upcoming|following|nearest|coming)"
_A_BIT = r"(?:a\s+(?:bit|little)\s+|slightly\s+|much\s+|somewhat\s+|even\s+)?"
_SIDEWAYS = ("turn", "steer", "move", "merge", "shift", "veer", "swerve", "nudge", "go", "head", "bear",
             "pull", "swing", "switch", "change", "drift", "cut", "keep", "edge", "lean", "swap")  # fmt: skip
_SIDE_FILL = (r"(?:over\s+|lanes?\s+|one\s+lane\s+|a\s+lane\s+|slightly\s+|a\s+(?:bit|little)\s+|gently\s+|"
              r"the\s+(?:wheel|car|vehicle|ego)\s+)*")  # fmt: skip
_RIGHT_ADVERB = r"(?!\s+(?:away|now|ahead|here|there|behind|after|before|in\s+front|next|of\s+way))"
#: What may follow "the next right" for it to be a direction ("make the right choice" is not).
_SIDE_END = (
    r"(?=\s*(?:[.,;:!?)\]]|$)|\s+(?:turn|exit|lane|side|branch|fork|street|road|ramp|junction|"
    r"intersection|at|after|before|here|there|onto|into|in|when|then|and|to|past|by|once|ahead)\b)"
)


def _directional(d: str) -> list[str]:
    """LEFT/RIGHT phrases for direction word `d` ("right away" and "go right ahead" are not directions)."""
    adverb = _RIGHT_ADVERB if d == "right" else ""
    other = "left" if d == "right" else "right"
    exit_side = rf"(?:{d}(?:-hand)?\s+(?:exit|ramp|slip\s+road)|(?:exit|ramp)\s+(?:on|to)\s+the\s+{d})"
    if d == "right":  # right-hand traffic: an exit is on the right unless the text says otherwise
        exit_side = (
            rf"(?:right(?:-hand)?\s+)?(?:exit|off-ramp|ramp|slip\s+road)\b(?!\s+(?:on|to)\s+the\s+{other})"
        )
    return [
        _verbs(*_SIDEWAYS)
        + rf"\s+{_SIDE_FILL}(?:(?:to|into|towards?|onto)\s+)?(?:the\s+)?{d}(?:-hand)?\b{adverb}",
        _verbs("make", "take", "perform", "execute", "do", "initiate", "complete", "begin", "start", "hang")
        + rf"\s+(?:a\s+|the\s+)?(?:{d}(?:-hand)?\s+(?:turn|lane\s+change|exit)|"
        rf"(?:lane\s+change|turn)\s+(?:to\s+)?(?:the\s+)?{d}\b|{d}(?=\s*(?:[.,;!]|$)))",
        _verbs("take", "make", "hang", "turn", "go", "head", "swing")  # "take the next right", "turn off at"
        + rf"\s+(?:off\s+)?(?:(?:at|into|onto|down)\s+)?(?:the\s+|a\s+)?(?:{_ORDINAL}\s+)?{d}{_SIDE_END}",
        _verbs("take", "use", "exit", "leave")
        + rf"\s+(?:at\s+|via\s+)?(?:the\s+|a\s+)?(?:{_ORDINAL}\s+)?{exit_side}",
        _verbs("use", "enter", "join", "get") + rf"\s+(?:over\s+)?(?:into\s+)?the\s+{d}(?:-hand)?\s+lane",
        _verbs("pass", "overtake") + rf"\s+(?:\w+\s+){{0,3}}?on\s+(?:the|its|their)\s+{d}\b",
        _verbs("go", "drive", "get", "steer", "move")
        + rf"\s+(?:a)?round\s+(?:\w+\s+){{0,3}}?on\s+(?:the|its|their)\s+{d}\b",
        _verbs("hug", "keep", "stay", "hold") + rf"\s+(?:to\s+|on\s+)?the\s+{d}(?:-hand)?\s+(?:side|edge)\b",
    ]


PHRASES: dict[MetaAction | None, list[str]] = {
    S: [
        _verbs("slow")
        + r"(?:\s+(?:it\s+|the\s+(?:ego\s+)?(?:vehicle|car)\s+)?down\b|\s+(?:to|for)\b|(?=\s*$))",
        _verbs("brake", "decelerate", "yield", "wait", "halt", "creep", "inch", "crawl"),
        _verbs("stop") + r"(?!\s+\w+ing\b)",  # "stop accelerating" is not a stop
        _verbs("apply", "hit", "tap", "use") + r"\s+the\s+brakes?",
        _verbs("reduce", "lower", "decrease", "cut", "drop", "limit") + rf"\s+{_DET}(?:current\s+)?{_SPEED}",
        _verbs("keep", "maintain", "leave", "increase", "hold")
        + r"\s+(?:a\s+|the\s+)?(?:safe|safer|large|larger|big|bigger|greater|sufficient|enough|proper)\s+"
        r"(?:following\s+)?(?:distance|gap|headway)",
        _verbs("keep", "maintain", "hold") + rf"\s+{_DET}(?:low|lower|slow|reduced|minimal)\s+{_SPEED}",
        _verbs("go", "drive", "move", "proceed", "travel", "creep", "advance", "approach", "continue", "pass")
        + r"\s+(?:more\s+|very\s+)?(?:slow(?:ly|er)?\b|cautiously|carefully|with\s+caution|at\s+(?:a\s+)?"
        rf"(?:crawl|walking\s+{_SPEED}|(?:low|lower|reduced|slow|slower|minimal)\s+{_SPEED}))",
        _verbs("give") + r"\s+way",
        _verbs("ease", "back") + r"\s+(?:off|up)\b",
        _verbs("let", "lift", "ease", "come", "take")
        + r"\s+(?:(?:your|the|its)\s+foot\s+)?off\s+(?:the\s+)?(?:gas|throttle|accelerator|pedal)",
        _verbs("take") + r"\s+it\s+(?:slow|slowly|easy)\b",
        _verbs("hold") + r"\s+back",
        _verbs("let", "allow")
        + r"\s+(?:the\s+)?\w+(?:\s+\w+)?\s+(?:to\s+)?(?:pass|cross|go\s+first|merge|clear)\b",
        _verbs("come", "bring") + r"\s+(?:the\s+\w+\s+)?to\s+a\s+(?:complete\s+|full\s+)?(?:stop|halt)",
        _verbs("stay", "remain") + r"\s+(?:stopped|stationary|behind|still)\b",
        _verbs("be") + r"\s+(?:extra\s+|very\s+|more\s+)?(?:cautious|careful)\b",
    ],
    F: [
        _verbs("accelerate", "hurry", "rush"),
        _verbs("speed") + r"\s+up\b",
        _verbs("increase", "raise", "gain", "build", "pick") + rf"\s+(?:up\s+)?{_DET}(?:driving\s+)?{_SPEED}",
        _verbs(
            "go", "drive", "move", "travel", "proceed", "continue", "head", "pass", "cross", "carry", "get"
        )
        + rf"\s+(?:on\s+|along\s+|through\s+)?{_A_BIT}(?:faster|quicker|(?:more\s+)?(?:quickly|rapidly|"
        rf"swiftly|briskly)|(?:at\s+)?(?:a\s+)?(?:higher|greater|faster|quicker|increased|full)\s+{_SPEED})",
        _verbs("resume", "restore", "regain")
        + rf"\s+{_DET}(?:normal\s+|cruising\s+|target\s+|full\s+)?{_SPEED}",
        _verbs("keep", "maintain", "hold") + rf"\s+{_DET}(?:high|higher|fast)\s+{_SPEED}",
        _verbs("step", "press", "push", "put") + r"\s+on\s+(?:it\b|the\s+(?:gas|accelerator|throttle))",
        _verbs("get", "come", "bring") + rf"\s+(?:back\s+)?up\s+to\s+(?:the\s+)?(?:\w+\s+)?{_SPEED}",
        _verbs("return", "go", "get", "come")
        + rf"\s+(?:back\s+)?to\s+(?:the\s+)?(?:normal\s+|target\s+|cruising\s+|original\s+)?{_SPEED}",
        _verbs("close", "shrink", "narrow") + r"\s+the\s+(?:gap|distance)\b",
    ],
    L: _directional("left"),
    R: _directional("right"),
    I: [
        _verbs("keep") + r"\s+(?:going|driving|moving|cruising|straight|forward|on\b|"
        r"(?:the\s+|its\s+|our\s+|a\s+)?(?:current\s+|steady\s+|constant\s+|same\s+|present\s+)*"
        r"(?:speed|lane|course|state|pace|heading|direction))",
        _verbs("maintain", "hold")
        + r"\s+(?:the\s+|its\s+|our\s+|your\s+|a\s+)?(?:current\s+|present\s+|steady\s+|constant\s+|same\s+|"
        r"normal\s+|cruising\s+|moderate\s+)*"
        r"(?:speed|velocity|pace|lane|course|state|heading|direction|position)",
        _verbs("continue")
        + r"(?:\s+(?:straight|forward|ahead|on\b|driving|going|moving|along|cruising|following|"
        r"in\s+the\s+(?:current\s+)?lane|at\s+the\s+(?:current|same)\s+speed|as\s+(?:planned|before|is))|"
        r"(?=\s*$))",
        _verbs("go", "drive", "move", "head", "proceed", "travel", "carry")
        + r"\s+(?:on\s+)?(?:straight|ahead|forward)",
        _verbs("proceed") + r"(?!\s+(?:with\s+caution|cautiously|carefully|slowly|to\b))",
        _verbs("stay", "remain")
        + r"\s+(?:in\s+(?:the|its|our|my|your|this|current)\s+(?:current\s+|same\s+)?lane|"
        r"on\s+(?:course|track))",
        _verbs("follow") + r"\s+the\s+(?:current\s+)?(?:lane|road|route)",
        _verbs("cruise"),
        r"\bno\s+(?:further\s+|special\s+)?(?:action|change|adjustment|intervention|maneuver|manoeuvre)s?\s+"
        r"(?:is\s+|are\s+)?(?:needed|necessary|required)",
    ],
    None: [  # maneuvers without a direction: "do not change lanes" still says "keep the current state"
        _verbs("change", "switch") + r"\s+lanes?\b",
        _verbs("overtake", "turn", "steer", "swerve", "speed"),
    ],
}
#: One alternation of every phrase; group "<KEY><i>" names the phrase, "v_<KEY><i>" its verb.
_KEYS = {a: a.name if a is not None else "MANEUVER" for a in PHRASES}
ALL = re.compile(
    "|".join(
        f"(?P<{_KEYS[a]}{i}>{p.replace('(?P<v>', f'(?P<v_{_KEYS[a]}{i}>')})"
        for a, ps in PHRASES.items()
        for i, p in enumerate(ps)
    ),
    re.IGNORECASE,
)
GROUPS: dict[str, tuple[MetaAction | None, str | None]] = {
    f"{_KEYS[a]}{i}": (a, f"v_{_KEYS[a]}{i}" if "(?P<v>" in p else None)
    for a, ps in PHRASES.items()
    for i, p in enumerate(ps)
}
IMPERATIVE_VERBS = BASES | {
    "follow", "be", "watch", "check", "allow", "remain", "ensure", "prepare", "try", "look", "monitor",
    "stay", "keep", "let", "give", "pay", "remember", "consider", "plan", "avoid", "pass", "overtake",
    "clear", "leave", "create", "make", "signal",
}  # fmt: skip

# --- DriveLM behaviour: "The ego vehicle is going straight. The ego vehicle is driving with normal speed." --
DRIVELM_SPAN = re.compile(
    r"\bego(?:[\s-]+(?:vehicle|car))?\s+(?:is|was|will\s+be|should\s+be|keeps|remains)\b[^.!?;\n]*", re.I
)
_STEERING = r"\b(?:slightly\s+)?(?:steering|turning|veering)\s+(?:to\s+(?:the\s+)?)?"
DRIVELM: dict[MetaAction, re.Pattern[str]] = {
    S: re.compile(r"\b(?:driving|moving|going)\s+(?:very\s+)?slow(?:ly)?\b|\bnot\s+moving\b|"
                  r"\b(?:stopped|stationary|decelerating|slowing\s+down|braking)\b", re.I),
    L: re.compile(rf"{_STEERING}left\b", re.I),
    R: re.compile(rf"{_STEERING}right\b", re.I),
    F: re.compile(r"\bdriving\s+(?:very\s+)?fast\b|\bdriving\s+at\s+(?:a\s+)?high\s+speed\b|"
                  r"\baccelerating\b|\bspeeding\s+up\b", re.I),
    I: re.compile(r"\b(?:going|driving|moving)\s+straight\b|\bdriving\s+(?:with|at)\s+(?:a\s+)?"
                  r"(?:normal|constant|moderate|steady)\s+speed\b|\bdriving\s+normally\b", re.I),
}  # fmt: skip

#: A SLOW plan that asks for a full stop, not just a lower speed (reasoners v2-v4 and free text): "should
#: stop", "must come to a full stop", "Stop now", "brake to a stop", "bring the car to a halt". Not a
#: negated one ("should not stop") nor a stop of something else ("stop accelerating", "the stop line").
STOP_PLAN = re.compile(
    r"\b(?:should|must|needs?\s+to|has\s+to|have\s+to)\s+(?:come\s+to\s+a\s+(?:full\s+|complete\s+)?)?"
    r"(?:stop|halt)\b(?!\s+\w+ing\b)|^\s*stop\s+now\b|(?<=[.:!]\s)stop\s+now\b|"
    r"\b(?:brake|come|bring\s+(?:the\s+\w+\s+)?)\s*to\s+a\s+(?:full\s+|complete\s+)?(?:stop|halt)\b",
    re.I | re.M,
)

#: A distance a plan states: "about 7 m away", "12 metres ahead", "in 4.5 m" (a speed in m/s is no
#: distance). Read by guidance.brake_reference.
STATED_DISTANCE = re.compile(r"\b(\d+(?:\.\d+)?)\s*(?:m|metres|meters)\b(?!\s*/\s*s)", re.I)
#: How fast the gap to it closes: "closing in at about 3 m/s" (reasoner v3 / v4, free text alike).
STATED_CLOSING = re.compile(r"\bclos(?:ing|es)\b[^.;\n]*?\b(\d+(?:\.\d+)?)\s*m\s*/\s*s\b", re.I)
