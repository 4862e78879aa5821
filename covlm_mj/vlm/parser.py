"""The paper's Convert step (text half): a VLM plan in free text -> one of the five meta-actions.

Three readers, in order of trust: an explicit tag ("Meta-action: SLOW", "**LEFT**", a line that starts with
the word; the last tag wins); DriveLM behaviour sentences ("The ego vehicle is driving slowly"); and the
ego's instructed action read from free text ("the ego vehicle should slow down"), where negated phrases
("no need to slow down") and descriptions of other objects ("the car on the left is slowing down") are
discarded. Several instructions resolve by safety: SLOW > LEFT/RIGHT > FAST > IDLE. Nothing read -> IDLE,
parsed=False. Every string gives a result; nothing here raises.
"""

from __future__ import annotations

import logging
import re
from dataclasses import asdict, dataclass
from typing import Any

from covlm_mj.vlm.meta_actions import MetaAction

log = logging.getLogger(__name__)

#: Plans longer than this are read from their tail only (the decision comes last); keeps parsing bounded.
MAX_CHARS = 50_000

#: Tag words: ours, the paper's spelling IDEL, and highway-env's DiscreteMetaAction names.
TAG_WORDS: dict[str, MetaAction] = {
    "slow": MetaAction.SLOW, "slower": MetaAction.SLOW, "fast": MetaAction.FAST, "faster": MetaAction.FAST,
    "left": MetaAction.LEFT, "lane_left": MetaAction.LEFT, "lane left": MetaAction.LEFT,
    "right": MetaAction.RIGHT, "lane_right": MetaAction.RIGHT, "lane right": MetaAction.RIGHT,
    "idle": MetaAction.IDLE, "idel": MetaAction.IDLE,
}  # fmt: skip

#: Which instruction wins when a plan gives several (lower wins): safety first.
PRIORITY = {
    MetaAction.SLOW: 0, MetaAction.LEFT: 1, MetaAction.RIGHT: 1, MetaAction.FAST: 2, MetaAction.IDLE: 3,
}  # fmt: skip


@dataclass(frozen=True)
class ParseResult:
    """The meta-action read from a plan, whether anything was read, the phrase it came from, and the rule."""

    meta_action: MetaAction
    parsed: bool
    evidence: str = ""
    rule: str = "none"  # "tag" | "drivelm" | "instruction" | "none"

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        d = asdict(self)
        d["meta_action"] = self.meta_action.name
        return d


_UNPARSED = ParseResult(MetaAction.IDLE, False, "", "none")
_F = re.IGNORECASE
_WORD = r"(?:lane[_ ]left|lane[_ ]right|slower|faster|slow|fast|left|right|idle|idel)"
_UPPER = r"(?:LANE_LEFT|LANE_RIGHT|SLOWER|FASTER|SLOW|FAST|LEFT|RIGHT|IDLE|IDEL)"
_NOT_ALNUM = r"(?![^\W_])"
_NOT_CHOICE = rf"(?!\s*[|/]\s*{_WORD})"  # "<SLOW|FAST|...>" is the prompt's template echoed, not a choice

# --- explicit tags ---------------------------------------------------------------------------------------
_TAGS = [
    re.compile(  # Meta-action: X / Action = X / "meta_action": "X" / **Decision:** `X`
        rf"\b(?:meta[\s_-]*action|action|decision|final\s+answer|answer)[\"'`*_]*\s*(?:[:=]|->)\s*"
        rf"[*_`\"'\[(<{{]*\s*(?P<w>{_WORD}){_NOT_ALNUM}{_NOT_CHOICE}",
        _F,
    ),
    re.compile(
        rf"(?:^|(?<=[:\n]))[ \t]*(?:\*\*|__)\s*(?P<w>{_WORD})\s*[.!]?\s*(?:\*\*|__)", _F
    ),  # : **Slow**
    re.compile(rf"(?:\*\*|__)\s*(?P<w>{_UPPER})\s*[.!]?\s*(?:\*\*|__)"),  # "the car on the **left**": no tag
    re.compile(  # a line starting with the word: "SLOW. The pedestrian...", "Left."
        rf"^[ \t>*#\-+\d.)]*(?P<w>{_WORD}){_NOT_ALNUM}{_NOT_CHOICE}(?=[ \t]*(?:[.!]|$))", _F | re.M
    ),
    re.compile(rf"^[ \t>*#\-+\d.)]*(?P<w>{_UPPER})(?=[ \t]*[:;,\-–—])", re.M),  # "LEFT: the right lane..."
]


def _tag(text: str) -> ParseResult | None:
    """The last explicit tag in the text, if any."""
    best: re.Match[str] | None = None
    for pattern in _TAGS:
        for m in pattern.finditer(text):
            if best is None or m.start("w") > best.start("w"):
                best = m
    if best is None:
        return None
    word = re.sub(r"\s+", " ", best.group("w").lower())
    return ParseResult(TAG_WORDS[word], True, best.group(0).strip(), "tag")


# --- verbs and their inflections -----------------------------------------------------------------------
_IRREGULAR = {
    "go": "goes going went gone", "keep": "keeps keeping kept", "make": "makes making made",
    "take": "takes taking took taken", "drive": "drives driving drove driven",
    "speed": "speeds speeding sped", "stop": "stops stopping stopped", "swing": "swings swinging swung",
    "cut": "cuts cutting", "hold": "holds holding held", "let": "lets letting", "bear": "bears bearing bore",
    "get": "gets getting got", "come": "comes coming came", "give": "gives giving gave given",
    "do": "does doing did done", "begin": "begins beginning began", "drop": "drops dropping dropped",
    "step": "steps stepping stepped",
}  # fmt: skip
_BASES: set[str] = set()  # base forms: a bare one at a clause start is an imperative
_TRIGGERS: set[str] = {"no"}  # every word a phrase can start with: phrases are only tried at these


def _verbs(*bases: str) -> str:
    """A regex group `v` matching every inflection of the given base verbs; registers the forms."""
    forms: list[str] = []
    for base in bases:
        _BASES.add(base)
        if base in _IRREGULAR:
            forms += [base, *_IRREGULAR[base].split()]
        elif base.endswith("e"):
            forms += [base, base + "s", base[:-1] + "ing", base + "d"]
        else:
            forms += [base, base + "s", base + "ing", base + "ed"]
    _TRIGGERS.update(forms)
    return r"\b(?P<v>" + "|".join(sorted(set(forms), key=len, reverse=True)) + r")\b"


_SPEED = r"(?:speed|velocity|pace)"
_DET = r"(?:the\s+|its\s+|our\s+|your\s+|my\s+|a\s+)?"
_SIDEWAYS = ("turn", "steer", "move", "merge", "shift", "veer", "swerve", "nudge", "go", "head", "bear",
             "pull", "swing", "switch", "change", "drift", "cut", "keep", "edge", "lean", "swap")  # fmt: skip
_SIDE_FILL = (r"(?:over\s+|lanes?\s+|one\s+lane\s+|a\s+lane\s+|slightly\s+|a\s+(?:bit|little)\s+|gently\s+|"
              r"the\s+(?:wheel|car|vehicle|ego)\s+)*")  # fmt: skip
_RIGHT_ADVERB = r"(?!\s+(?:away|now|ahead|here|there|behind|after|before|in\s+front|next|of\s+way))"


def _directional(d: str) -> list[str]:
    """LEFT/RIGHT phrases for direction word `d` ("right away" and "go right ahead" are not directions)."""
    adverb = _RIGHT_ADVERB if d == "right" else ""
    return [
        _verbs(*_SIDEWAYS)
        + rf"\s+{_SIDE_FILL}(?:(?:to|into|towards?|onto)\s+)?(?:the\s+)?{d}(?:-hand)?\b{adverb}",
        _verbs("make", "take", "perform", "execute", "do", "initiate", "complete", "begin", "start")
        + rf"\s+(?:a\s+|the\s+)?(?:{d}(?:-hand)?\s+(?:turn|lane\s+change|exit)|"
        rf"(?:lane\s+change|turn)\s+(?:to\s+)?(?:the\s+)?{d}\b|{d}(?=\s*(?:[.,;!]|$)))",
        _verbs("use", "enter", "join", "get") + rf"\s+(?:into\s+)?the\s+{d}(?:-hand)?\s+lane",
    ]


_PHRASES: dict[MetaAction, list[str]] = {
    MetaAction.SLOW: [
        _verbs("slow")
        + r"(?:\s+(?:it\s+|the\s+(?:ego\s+)?(?:vehicle|car)\s+)?down\b|\s+(?:to|for)\b|(?=\s*$))",
        _verbs("brake", "decelerate", "yield", "wait", "halt"),
        _verbs("stop") + r"(?!\s+\w+ing\b)",  # "stop accelerating" is not a stop
        _verbs("apply", "hit", "tap", "use") + r"\s+the\s+brakes?",
        _verbs("reduce", "lower", "decrease", "cut", "drop", "limit") + rf"\s+{_DET}(?:current\s+)?{_SPEED}",
        _verbs("keep", "maintain", "leave", "increase", "hold")
        + r"\s+(?:a\s+|the\s+)?(?:safe|safer|large|larger|big|bigger|greater|sufficient|enough|proper)\s+"
        r"(?:following\s+)?(?:distance|gap|headway)",
        _verbs("keep", "maintain", "hold") + rf"\s+{_DET}(?:low|lower|slow|reduced|minimal)\s+{_SPEED}",
        _verbs("go", "drive", "move", "proceed", "travel", "creep", "advance", "approach")
        + r"\s+(?:more\s+|very\s+)?(?:slow(?:ly|er)?\b|cautiously|carefully|with\s+caution)",
        _verbs("give") + r"\s+way",
        _verbs("ease", "back") + r"\s+off",
        _verbs("hold") + r"\s+back",
        _verbs("let", "allow")
        + r"\s+(?:the\s+)?\w+(?:\s+\w+)?\s+(?:to\s+)?(?:pass|cross|go\s+first|merge|clear)\b",
        _verbs("come", "bring") + r"\s+(?:the\s+\w+\s+)?to\s+a\s+(?:complete\s+|full\s+)?(?:stop|halt)",
        _verbs("stay", "remain") + r"\s+(?:stopped|stationary|behind|still)\b",
        _verbs("be") + r"\s+(?:extra\s+|very\s+|more\s+)?(?:cautious|careful)\b",
    ],
    MetaAction.FAST: [
        _verbs("accelerate"),
        _verbs("speed") + r"\s+up\b",
        _verbs("increase", "raise", "gain", "build", "pick") + rf"\s+(?:up\s+)?{_DET}(?:driving\s+)?{_SPEED}",
        _verbs("go", "drive", "move", "travel", "proceed")
        + rf"\s+(?:faster|quicker|more\s+quickly|(?:at\s+)?(?:a\s+)?(?:higher|greater|faster)\s+{_SPEED})",
        _verbs("resume", "restore", "regain")
        + rf"\s+{_DET}(?:normal\s+|cruising\s+|target\s+|full\s+)?{_SPEED}",
        _verbs("keep", "maintain", "hold") + rf"\s+{_DET}(?:high|higher|fast)\s+{_SPEED}",
        _verbs("step", "press") + r"\s+on\s+the\s+(?:gas|accelerator|throttle)",
    ],
    MetaAction.LEFT: _directional("left"),
    MetaAction.RIGHT: _directional("right"),
    MetaAction.IDLE: [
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
}
#: One alternation of every phrase; group "<ACTION><i>" names the phrase, "v_<ACTION><i>" its verb.
_ALL = re.compile(
    "|".join(
        f"(?P<{a.name}{i}>{p.replace('(?P<v>', f'(?P<v_{a.name}{i}>')})"
        for a, ps in _PHRASES.items()
        for i, p in enumerate(ps)
    ),
    _F,
)
_GROUPS = {f"{a.name}{i}": (a, f"v_{a.name}{i}" if "(?P<v>" in p else None)
           for a, ps in _PHRASES.items() for i, p in enumerate(ps)}  # fmt: skip
_IMPERATIVE_VERBS = _BASES | {
    "follow", "be", "watch", "check", "allow", "remain", "ensure", "prepare", "try", "look", "monitor",
    "stay", "keep", "let", "give", "pay", "remember", "consider", "plan", "avoid", "pass", "overtake",
    "clear", "leave", "create", "make",
}  # fmt: skip

# --- context: clauses, negation, subjects, modals ------------------------------------------------------
_BOUNDARY = re.compile(
    r"[.!?;:\n,()\[\]]|\b(?:and|or|then|but|so|because|since|while|whereas|although|though|however|"
    r"otherwise|instead|unless|until|once|after|before|as|if|when)\b",
    _F,
)
_CONTINUES = {"and", "or", "then"}  # a bare verb after these shares the previous clause's subject
_NEGATION = re.compile(
    r"\b(?:not|never|avoid(?:s|ed|ing)?|without|no\s+(?:need|reason|point|longer)|neither|nor|"
    r"refrain(?:s|ing)?\s+from|instead\s+of|rather\s+than|unnecessary|needless)\b|n't\b|\bno\s+(?=\w+ing\b)",
    _F,
)
_SCOPE_BREAK = re.compile(r"\b(?:by|should|must|will|shall|can|could|would|may|might|but|instead)\b", _F)
_NEGATED_AFTER = re.compile(  # "slowing down is not necessary"
    r"^\s*(?:is|are|would\s+be|will\s+be|seems|appears)\s+(?:\w+\s+)?(?:not|un|n't)\s*(?:necessary|needed|"
    r"required|advisable|recommended|safe|possible|allowed|an\s+option|helpful|useful)|"
    r"^\s*(?:isn't|is\s+not)\b",
    _F,
)
_OTHERS = (
    "cars? vehicles? trucks? lorry lorries bus buses vans? taxis? suvs? sedans? pedestrians? walkers? "
    "cyclists? bicycles? bikes? bikers? motorcycles? motorbikes? motorcyclists? scooters? riders? drivers? "
    "persons? people man men woman women child children kids? objects? obstacles? cones? barriers? agents? "
    "traffic roads? streets? lanes? route path junction intersection cameras? views? they he she someone "
    "somebody others? leader"
)
_ADVICE = "best better safer safest wise wiser advisable necessary recommended important prudent appropriate"
_SUBJECT = re.compile(
    r"\b(?P<ego>ego(?:'s)?(?:[\s-]+(?:vehicle|car))?|we|i|you|(?:our|my)\s+(?:car|vehicle)|"
    r"the\s+(?:autonomous|self-driving|host)\s+(?:car|vehicle))\b|"
    r"\b(?P<it>it)\b(?=\s+(?:is|was|would|will|might|may|could|seems)\s+(?:be\s+)?(?:\w+\s+)?"
    rf"(?:{'|'.join(_ADVICE.split())}|time|good|needed|required)\b)|"
    rf"\b(?P<other>{'|'.join(_OTHERS.split())})\b|\b(?P<pron>it)\b",
    _F,
)
_ADV = r"(?:\s+(?:\w+ly|also|then|now|first|just|still|further|soon|again|to))*\s*$"
_STRONG_MODAL = re.compile(  # advice: about the ego whatever the sentence's subject
    rf"(?:\b(?:{'|'.join(_ADVICE.split())}|time|sensible|good\s+idea)\s+"
    r"(?:for\s+(?:the\s+)?\w+(?:\s+\w+)?\s+)?to|"
    r"\brecommend(?:s|ed)?|\bsuggest(?:s|ed)?|\badvise[sd]?|\blet's|\blet\s+us|\bplease|"
    r"\b(?:action|choice|option|decision|move|response|plan|maneuver|manoeuvre)\s+(?:is|would\s+be|will\s+be)"
    r"(?:\s+to)?)" + _ADV,
    _F,
)
_WEAK_MODAL = re.compile(  # about the ego only when the subject is
    r"(?:\b(?:should|must|shall|will|would|can|could|may|might|ought\s+to|needs?\s+to|has\s+to|have\s+to|"
    r"had\s+better|is\s+to|are\s+to|going\s+to|about\s+to|plans?\s+to|decides?\s+to|intends?\s+to|"
    r"prepared?\s+to|prepares\s+to|ready\s+to|tr(?:y|ies)\s+to|continues?\s+to|required\s+to|advised\s+to|"
    r"be|to)|'ll|'d)" + _ADV,
    _F,
)
_GERUND_ADVICE = re.compile(  # "slowing down is the safest option"
    r"^\s*(?:is|would\s+be|seems)\s+(?:the\s+)?(?:best|safest|safer|recommended|advisable|necessary|needed|"
    r"required|appropriate|prudent|wise|right)",
    _F,
)
_FILLERS = {
    "so", "then", "therefore", "thus", "hence", "and", "or", "please", "just", "now", "first", "firstly",
    "next", "also", "finally", "accordingly", "instead", "still", "simply", "ok", "okay", "yes", "plan",
    "planning", "recommendation", "answer", "action", "decision", "final", "step", "meta",
}  # fmt: skip
_WORDS = re.compile(r"[^\W\d_]+(?:'[^\W\d_]+)?")
_BY = re.compile(r"\bby\s*$", _F)
_SENTENCE_END = re.compile(r"[.!?;:\n]\s*$")
_WINDOW = 300  # context read around a phrase: bounds the work on huge clauses
_MARKDOWN = re.compile(r"[*_`#>~|\"]")

# DriveLM behaviour: "The ego vehicle is going straight. The ego vehicle is driving with normal speed."
_DRIVELM_SPAN = re.compile(
    r"\bego(?:[\s-]+(?:vehicle|car))?\s+(?:is|was|will\s+be|should\s+be|keeps|remains)\b[^.!?;\n]*", _F
)
_STEERING = r"\b(?:slightly\s+)?(?:steering|turning|veering)\s+(?:to\s+(?:the\s+)?)?"
_DRIVELM: dict[MetaAction, re.Pattern[str]] = {
    MetaAction.SLOW: re.compile(r"\b(?:driving|moving|going)\s+(?:very\s+)?slow(?:ly)?\b|\bnot\s+moving\b|"
                                r"\b(?:stopped|stationary|decelerating|slowing\s+down|braking)\b", _F),
    MetaAction.LEFT: re.compile(rf"{_STEERING}left\b", _F),
    MetaAction.RIGHT: re.compile(rf"{_STEERING}right\b", _F),
    MetaAction.FAST: re.compile(r"\bdriving\s+(?:very\s+)?fast\b|\bdriving\s+at\s+(?:a\s+)?high\s+speed\b|"
                                r"\baccelerating\b|\bspeeding\s+up\b", _F),
    MetaAction.IDLE: re.compile(r"\b(?:going|driving|moving)\s+straight\b|\bdriving\s+(?:with|at)\s+(?:a\s+)?"
                                r"(?:normal|constant|moderate|steady)\s+speed\b|\bdriving\s+normally\b", _F),
}  # fmt: skip


@dataclass(frozen=True)
class _Candidate:
    action: MetaAction
    rule: str
    start: int
    end: int


def _subject(prefix: str, antecedent: str | None = None) -> str | None:
    """'ego' or 'other' for the last subject-like word in the prefix ("it": its antecedent), else None."""
    last = None
    for m in _SUBJECT.finditer(prefix):
        if m.group("ego"):
            last = "ego"
        elif m.group("other"):
            last = "other"
        elif m.group("pron"):
            last = antecedent or "ego"  # a plan's bare "it should ..." is about the ego
    return last


def _negated(prefix: str, suffix: str) -> bool:
    """Whether a negation cue governs the phrase (just before, same scope) or follows it ("is not needed")."""
    if _NEGATED_AFTER.match(suffix):
        return True
    cues = list(_NEGATION.finditer(prefix))
    if not cues:
        return False
    between = prefix[cues[-1].end() :]
    return len(_WORDS.findall(between)) <= 6 and not _SCOPE_BREAK.search(between)


def _imperative_position(prefix: str) -> bool:
    """Whether only fillers (so, then, please, adverbs, 'steer or') come before the phrase in its clause."""
    words = [w.lower() for w in _WORDS.findall(prefix)]
    return all(w in _FILLERS or w.endswith("ly") or (i + 1 < len(words) and words[i + 1] == "or")
               for i, w in enumerate(words))  # fmt: skip


def _clause_mode(clause: str, inherited: str | None, antecedent: str | None) -> str | None:
    """Who a following bare verb ("... and turn left") is about: this clause's subject, or the inherited."""
    words = [w.lower() for w in _WORDS.findall(clause)]
    lead = next((w for w in words if w not in _FILLERS and not w.endswith("ly")), None)
    if lead in _IMPERATIVE_VERBS:
        return "ego"
    for m in _SUBJECT.finditer(clause):
        if m.group("ego") or m.group("other"):
            return "ego" if m.group("ego") else "other"
        if m.group("pron"):
            return antecedent or "ego"
    return inherited


def _accept(
    clause: str, m: re.Match[str], verb: str | None, inherited: str | None, antecedent: str | None
) -> bool:
    """Whether a phrase match is an instruction to the ego (not negated, not about another object)."""
    prefix, suffix = clause[max(0, m.start() - _WINDOW) : m.start()], clause[m.end() : m.end() + _WINDOW]
    if _negated(prefix, suffix):
        return False
    if _STRONG_MODAL.search(prefix):
        return True
    if _BY.search(prefix) and _clause_mode(prefix, inherited, antecedent) == "ego":
        return True  # "avoid the cones by steering to the right"
    subject = _subject(prefix, antecedent) or inherited
    if subject == "other":
        return False
    if subject == "ego" or _WEAK_MODAL.search(prefix):
        return True
    if m.start() > _WINDOW or not _imperative_position(prefix):
        return False
    return verb is None or verb.lower() in _BASES or bool(_GERUND_ADVICE.match(suffix))


def _clauses(text: str) -> list[tuple[int, str, bool]]:
    """(offset, clause, starts with and/or/then) for the text split at punctuation and conjunctions."""
    out, start, cont = [], 0, False
    for b in _BOUNDARY.finditer(text):
        if b.start() > start:
            out.append((start, text[start : b.start()], cont))
        word = b.group(0).lower()
        # "and"/"or"/"then" continue a clause, but not at a new sentence ("... is braking. Then turn left")
        cont = word in _CONTINUES and (
            cont or not _SENTENCE_END.search(text[max(0, b.start() - 8) : b.start()])
        )
        start = b.end()
    if start < len(text):
        out.append((start, text[start:], cont))
    return out


def _drivelm(text: str) -> list[_Candidate]:
    """Behaviour sentences about the ego ("the ego vehicle is steering to the left")."""
    found = []
    for span in _DRIVELM_SPAN.finditer(text):
        body = span.group(0)
        for action, pattern in _DRIVELM.items():
            for m in pattern.finditer(body):
                prefix = body[: m.start()]
                if _subject(prefix) == "other" or _negated(prefix, body[m.end() :]):
                    continue
                found.append(_Candidate(action, "drivelm", span.start() + m.start(), span.start() + m.end()))
    return found


def _instructions(text: str) -> list[_Candidate]:
    """Instructed ego actions in free text, clause by clause."""
    found = []
    mode: str | None = None  # who the previous clause was about ("it" refers to it too)
    for offset, clause, continues in _clauses(text):
        inherited = mode if continues else None
        end = 0
        for w in _WORDS.finditer(clause):
            if w.start() < end or w.group(0).lower() not in _TRIGGERS:
                continue
            m = _ALL.match(clause, w.start())
            if m is None:
                continue
            end = m.end()
            action, verb_group = _GROUPS[m.lastgroup or ""]
            verb = m.group(verb_group) if verb_group else None
            if _accept(clause, m, verb, inherited, mode):
                found.append(_Candidate(action, "instruction", offset + m.start(), offset + m.end()))
        if clause.strip():
            mode = _clause_mode(clause, inherited, mode) or mode
    return found


def _read(text: str) -> ParseResult:
    tagged = _tag(text)
    if tagged is not None:
        return tagged
    plain = _MARKDOWN.sub(" ", text)  # same length: offsets stay valid
    candidates = _drivelm(plain)
    masked = list(plain)
    for c in candidates:
        masked[c.start : c.end] = " " * (c.end - c.start)
    candidates += _instructions("".join(masked))
    if not candidates:
        return _UNPARSED
    best = min(candidates, key=lambda c: (PRIORITY[c.action], c.start))
    return ParseResult(best.action, True, " ".join(text[best.start : best.end].split()), best.rule)


def parse_plan(text: str) -> ParseResult:
    """Convert a plan text to a meta-action (see the module docstring); never raises."""
    if not isinstance(text, str):
        text = "" if text is None else str(text)
    if len(text) > MAX_CHARS:
        text = text[-MAX_CHARS:]
    try:
        return _read(text)
    except Exception as err:  # noqa: BLE001 - a parser bug must not stop a training run
        log.exception("plan parser failed (%s); using IDLE", type(err).__name__)
        return _UNPARSED
