"""The paper's Convert step (text half): a VLM plan in free text -> one of the five meta-actions.

Readers in order of trust (the first that reads something decides):
  tag        an explicit tag ("Meta-action: SLOW", "**LEFT**", a line that starts with the word; last wins);
  tag_value  a tag whose value is not a tag word, read as a phrase or keyword ("Meta-action: TURN_LEFT");
  instruction / drivelm  phrases in the prose, graded: main-clause instructions to the ego, then subordinate
             ones (a conceded "although X", a hedged "could X, but", a purpose "to X"), then descriptions
             of the ego's state ("we're going slowly", DriveLM "The ego vehicle is driving slowly");
             negated phrases ("do not accelerate") and other objects' actions are set aside;
  negation   only negated actions were read: keep the current state (IDLE);
  keyword    a short fragment that leads with a decision word ("Right lane.").
Several actions in the top grade resolve by safety, SLOW > LEFT/RIGHT > FAST > IDLE (DriveLM behaviour puts
steering first). With a `SemanticFallback` (`plan_semantics.py`), a text that no rule reads goes to the
MiniLM nearest-prototype embedding; a conflict keeps the safety order and gets the embedding's scores as
advice (`decide_conflicts=True` lets the embedding choose; on the test cases it chose worse). Nothing read
-> IDLE, parsed=False. Every string gives a result; nothing here raises.
"""

from __future__ import annotations

import logging
import re
from dataclasses import asdict, dataclass, replace
from typing import TYPE_CHECKING, Any

from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.plan_context import (
    Candidate,
    instructions,
    keyword,
    negated,
    subject,
    subordinate_spans,
    value_action,
)
from covlm_mj.vlm.plan_phrases import (
    DRIVELM,
    DRIVELM_SPAN,
    PRIORITY,
    STATED_CLOSING,
    STATED_DISTANCE,
    STOP_PLAN,
    TAG_WORDS,
)

if TYPE_CHECKING:
    from covlm_mj.vlm.plan_semantics import SemanticFallback, SemanticVerdict

log = logging.getLogger(__name__)

#: Plans longer than this are read from their tail only (the decision comes last); keeps parsing bounded.
MAX_CHARS = 50_000

#: DriveLM behaviour is (steering, speed): the steering is the maneuver, then a speed change, then cruising.
DRIVELM_ORDER = {
    MetaAction.LEFT: 0, MetaAction.RIGHT: 0, MetaAction.SLOW: 1, MetaAction.FAST: 2, MetaAction.IDLE: 3,
}  # fmt: skip
TIERS = {2: "main clause", 1: "subordinate clause", 0: "description"}

#: The rules a result can name (ParseResult.rule).
RULES = ("tag", "tag_value", "instruction", "drivelm", "negation", "keyword", "semantic_fallback", "none")


@dataclass(frozen=True)
class ParseResult:
    """The meta-action read from a plan, whether anything was read, the phrase it came from, and the rule
    that decided (one of RULES); `detail` says how, `semantic` what the embedding fallback did, if asked."""

    meta_action: MetaAction
    parsed: bool
    evidence: str = ""
    rule: str = "none"
    detail: str = ""
    semantic: SemanticVerdict | None = None

    def to_dict(self, full: bool = False) -> dict[str, Any]:
        """JSON-friendly form: action, parsed, evidence, rule; with `full`, also detail and the fallback."""
        d = {k: v for k, v in asdict(self).items() if k not in ("detail", "semantic")}
        d["meta_action"] = self.meta_action.name
        if full:
            d["detail"] = self.detail
            d["fallback"] = self.semantic.to_dict() if self.semantic is not None else None
        return d


_UNPARSED = ParseResult(MetaAction.IDLE, False, "", "none")
_F = re.IGNORECASE
_WORD = r"(?:lane[_ ]left|lane[_ ]right|slower|faster|slow|fast|left|right|idle|idel)"
_UPPER = r"(?:LANE_LEFT|LANE_RIGHT|SLOWER|FASTER|SLOW|FAST|LEFT|RIGHT|IDLE|IDEL)"
_NOT_ALNUM = r"(?![^\W_])"
_NOT_CHOICE = rf"(?!\s*[|/]\s*{_WORD})"  # "<SLOW|FAST|...>" is the prompt's template echoed, not a choice
_KEY = r"(?:meta[\s_-]*action|action|decision|final\s+answer|answer|output)"
_OPEN = r"[\s*_`\"'\[(<{]*"  # quotes, brackets, bold and spaces between a key and its value
_OPTION = r"(?:\(?[A-Ea-e]\)\s*)?"  # "Answer: (B) SLOW"

# --- explicit tags ---------------------------------------------------------------------------------------
_TAGS = [
    re.compile(  # Meta-action: X / Action = X / "meta_action": "X" / **Decision:** `X` / <answer>X
        rf"(?:\b{_KEY}[\"'`*_]*\s*(?:[:=]|->)|<\s*{_KEY}\s*>){_OPEN}{_OPTION}{_OPEN}"
        rf"(?P<w>{_WORD}){_NOT_ALNUM}{_NOT_CHOICE}",
        _F,
    ),
    re.compile(rf"(?i:\b{_KEY})\s+is\s+{_OPEN}{_OPTION}{_OPEN}(?P<w>{_UPPER}){_NOT_ALNUM}"),  # "is (C) LEFT"
    re.compile(
        rf"(?:^|(?<=[:\n]))[ \t]*(?:\*\*|__)\s*(?P<w>{_WORD})\s*[.!]?\s*(?:\*\*|__)", _F
    ),  # : **Slow**
    re.compile(rf"(?:\*\*|__)\s*(?P<w>{_UPPER})\s*[.!]?\s*(?:\*\*|__)"),  # "the car on the **left**": no tag
    re.compile(  # a line starting with the word: "SLOW. The pedestrian...", "Left, obstacle", "Fast - clear"
        rf"^[ \t>*#\-+\d.)]*(?P<w>{_WORD}){_NOT_ALNUM}{_NOT_CHOICE}(?=[ \t]*(?:[.!,]|$)|[ \t]+[\-–—])",
        _F | re.M,
    ),
    re.compile(rf"^[ \t>*#\-+\d.)]*(?P<w>{_UPPER})(?=[ \t]*[:;,\-–—])", re.M),  # "LEFT: the right lane..."
]
_VALUE = re.compile(  # a tag's value that is not a tag word: "Meta-action: TURN_LEFT", "ACTION=SPEED_UP"
    rf"(?:\b{_KEY}[\"'`*_]*\s*(?:[:=]|->|\s-\s)|<\s*{_KEY}\s*>){_OPEN}{_OPTION}(?P<val>[^\n.;<>\"`*(]{{1,80}})",
    _F,
)


_TAG_KINDS = ("meta_action_line", "meta_action_line", "bold_word", "bold_word", "line_start", "line_start")


def _tag(text: str) -> ParseResult | None:
    """The last explicit tag in the text, if any."""
    best: re.Match[str] | None = None
    for i, pattern in enumerate(_TAGS):
        for m in pattern.finditer(text):
            if best is None or m.start("w") > best.start("w"):
                best, kind = m, i
    if best is None:
        return None
    word = re.sub(r"\s+", " ", best.group("w").lower())
    detail = _TAG_KINDS[kind]
    return ParseResult(TAG_WORDS[word], True, best.group(0).strip(), "tag", detail)


def _tag_value(text: str) -> ParseResult | None:
    """The last tag value that reads as a phrase or a keyword once underscores are spaces."""
    for m in reversed(list(_VALUE.finditer(text))):
        value = m.group("val").replace("_", " ")
        read = value_action(value)
        if read is not None:
            action, how = read
            evidence = " ".join(m.group(0).split())
            return ParseResult(action, True, evidence, "tag_value", f"value read by {how}")
    return None


# --- prose ---------------------------------------------------------------------------------------------
_MARKDOWN = re.compile(r"[*_`#>~|\"]")


def _drivelm(text: str) -> list[Candidate]:
    """Behaviour sentences about the ego ("the ego vehicle is steering to the left"): descriptions."""
    found = []
    for span in DRIVELM_SPAN.finditer(text):
        body = span.group(0)
        for action, pattern in DRIVELM.items():
            for m in pattern.finditer(body):
                prefix = body[: m.start()]
                if subject(prefix) in ("other", "place"):
                    continue
                start, end = span.start() + m.start(), span.start() + m.end()
                no = negated(prefix, body[m.end() :], m.group(0))
                found.append(Candidate(action, "drivelm", start, end, 0, no))
    return found


def _decide(candidates: list[Candidate], text: str) -> tuple[ParseResult, tuple[MetaAction, ...]]:
    """The winner of the top grade and, when that grade names several actions, the conflicting ones."""
    positive = [c for c in candidates if not c.negated and c.action is not None]
    if not positive:
        negated = [c for c in candidates if c.negated]
        if not negated:
            return _UNPARSED, ()
        last = max(negated, key=lambda c: c.start)
        names = sorted({c.action.name if c.action is not None else "maneuver" for c in negated})
        evidence = " ".join(text[last.start : last.end].split())
        detail = "only negated: " + ", ".join(names)
        return ParseResult(MetaAction.IDLE, True, evidence, "negation", detail), ()
    top = max(c.tier for c in positive)
    best = [c for c in positive if c.tier == top]
    order = DRIVELM_ORDER if all(c.rule == "drivelm" for c in best) else PRIORITY
    win = min(best, key=lambda c: (order[c.action], c.start))  # type: ignore[index]
    actions = tuple(sorted({c.action for c in best}, key=lambda a: (order[a], a)))  # type: ignore[index]
    detail = f"{TIERS[top]}: phrase {win.phrase}"
    if len(actions) > 1:
        detail += f"; {'/'.join(a.name for a in actions)} resolved by " + (
            "DriveLM order" if order is DRIVELM_ORDER else "safety order"
        )
    evidence = " ".join(text[win.start : win.end].split())
    result = ParseResult(win.action, True, evidence, win.rule, detail)  # type: ignore[arg-type]
    # A conflict is two changes at once ("slow down, then turn left"); IDLE beside a change is no conflict,
    # and DriveLM's (steering, speed) pair is ordered by design.
    changes = tuple(a for a in actions if a is not MetaAction.IDLE)
    return result, changes if len(changes) > 1 and order is PRIORITY else ()


def _read(text: str) -> tuple[ParseResult, tuple[MetaAction, ...], frozenset[MetaAction]]:
    """The rule-based result, the conflicting actions (if any) and the actions the text rules out."""
    for reader in (_tag, _tag_value):
        result = reader(text)
        if result is not None:
            return result, (), frozenset()
    plain = _MARKDOWN.sub(" ", text)  # same length: offsets stay valid
    candidates = _drivelm(plain)
    masked = list(plain)
    for c in candidates:
        masked[c.start : c.end] = " " * (c.end - c.start)
    candidates += instructions("".join(masked), subordinate_spans(plain))
    ruled_out = frozenset(c.action for c in candidates if c.negated and c.action is not None)
    result, conflict = _decide(candidates, text)
    if result.rule == "none":
        read = keyword(plain)
        if read is not None:
            action, start, end = read
            result = ParseResult(
                action, True, text[start:end], "keyword", "a fragment led by a decision word"
            )
    return result, conflict, ruled_out


def _with_fallback(
    text: str, result: ParseResult, conflict: tuple[MetaAction, ...], ruled_out: frozenset[MetaAction],
    fallback: SemanticFallback,
) -> ParseResult:  # fmt: skip
    """Ask the embedding when the rules read nothing, or (`decide_conflicts`) among conflicting actions;
    a conflict it does not decide keeps the safety order, with the scores reported."""
    if not conflict and result.rule != "none":
        return result
    verdict = fallback.choose(text, choices=conflict or None, exclude=ruled_out)
    if conflict and not fallback.decide_conflicts and verdict.action is not None:
        verdict = replace(verdict, status="advisory", action=None, reason="conflicts keep the safety order")
    if verdict.action is None:  # unavailable, below threshold or advisory: the rules' answer stands
        return replace(result, semantic=verdict)
    why = "conflict " + "/".join(a.name for a in conflict) if conflict else "no rule read the text"
    detail = f"{why}; nearest prototype: {verdict.prototype!r}"
    return ParseResult(verdict.action, True, verdict.evidence, "semantic_fallback", detail, verdict)


def says_stop(plan: str, meta_action: MetaAction) -> bool:
    """Whether a plan asks for a full stop: SLOW with a stop instruction (`plan_phrases.STOP_PLAN`)."""
    return meta_action == MetaAction.SLOW and STOP_PLAN.search(str(plan)) is not None


def stated_gap(plan: str) -> tuple[float, float | None] | None:
    """The distance (m) a plan states, the nearest where it states several (a stop plan brakes for the
    nearest), and how fast the gap closes (m/s; None where it does not say, e.g. "not moving"); None
    without a distance. What a stop plan's brake needs (guidance.brake_reference)."""
    text = str(plan)
    distances = [float(m.group(1)) for m in STATED_DISTANCE.finditer(text)]
    if not distances:
        return None
    closing = STATED_CLOSING.search(text)
    return min(distances), float(closing.group(1)) if closing else None


def parse_plan(text: str, fallback: SemanticFallback | None = None) -> ParseResult:
    """Convert a plan text to a meta-action (see the module docstring); never raises."""
    if not isinstance(text, str):
        text = "" if text is None else str(text)
    if len(text) > MAX_CHARS:
        text = text[-MAX_CHARS:]
    try:
        result, conflict, ruled_out = _read(text)
    except Exception as err:  # noqa: BLE001 - a parser bug must not stop a training run
        log.exception("plan parser failed (%s); using IDLE", type(err).__name__)
        return _UNPARSED
    if fallback is None:
        return result
    try:
        return _with_fallback(text, result, conflict, ruled_out, fallback)
    except Exception as err:  # noqa: BLE001 - nor may the fallback
        from covlm_mj.vlm.plan_semantics import SemanticVerdict

        log.exception("semantic fallback failed (%s); using the rules' result", type(err).__name__)
        return replace(result, semantic=SemanticVerdict("unavailable", reason=f"{type(err).__name__}: {err}"))
