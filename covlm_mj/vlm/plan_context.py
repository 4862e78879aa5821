"""Context for the plan parser's phrases: who a phrase is about, whether it is negated, how much it counts.

A phrase match becomes a `Candidate` with a grade (`tier`): 2 for an instruction in a main clause, 1 for one
in a subordinate clause (conceded "although X", hedged "could X, but Y", purpose "... to X" after another
instruction), 0 for a description of the ego's current state ("we're going slowly"). Negated phrases are
kept, flagged, so that a plan that only forbids things reads as "keep the current state".
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass

from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.plan_phrases import ALL, BASES, GROUPS, IMPERATIVE_VERBS, KEYWORDS, PRIORITY, TRIGGERS

_F = re.IGNORECASE


@dataclass(frozen=True)
class Candidate:
    """One phrase read as an ego action: where it is, its grade, whether it is negated, which phrase."""

    action: MetaAction | None  # None: a maneuver without a direction ("change lanes"), only used negated
    rule: str  # "instruction" | "drivelm"
    start: int
    end: int
    tier: int
    negated: bool = False
    phrase: str = "behaviour"


# --- clauses, negation, subjects, modals -------------------------------------------------------------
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
_AGENTS = (
    "cars? vehicles? trucks? lorry lorries bus buses vans? taxis? suvs? sedans? pedestrians? walkers? "
    "cyclists? bicycles? bikes? bikers? motorcycles? motorbikes? motorcyclists? scooters? riders? drivers? "
    "persons? people man men woman women child children kids? agents? they he she someone somebody others? "
    "leader ambulances? tractors?"
)
_PLACES = (
    "objects? obstacles? cones? barriers? traffic roads? streets? lanes? route path junction intersection "
    "cameras? views? light signal"
)
_ADVICE = "best better safer safest wise wiser advisable necessary recommended important prudent appropriate"
_MODAL_AHEAD = (r"(?=\s+(?:should|must|shall|can|could|would|will|may|might|ought|needs?\s+to|has\s+to|"
                r"have\s+to|is\s+(?:advised|required|supposed)\s+to)\b)")  # fmt: skip
_SUBJECT = re.compile(
    r"\b(?P<ego>ego(?:'s)?(?:[\s-]+(?:vehicle|car))?|we|i|you|(?:our|my)\s+(?:car|vehicle)|"
    r"the\s+(?:autonomous|self-driving|host)\s+(?:car|vehicle)|"  # LLaVA: "the car should", "the driver can"
    rf"the\s+(?:driver(?:\s+of\s+the\s+(?:car|vehicle))?|car|vehicle){_MODAL_AHEAD})\b|"
    r"\b(?P<it>it)\b(?=\s+(?:is|was|would|will|might|may|could|seems)\s+(?:be\s+)?(?:\w+\s+)?"
    rf"(?:{'|'.join(_ADVICE.split())}|time|good|needed|required)\b)|"
    rf"\b(?P<other>{'|'.join(_AGENTS.split())})\b|\b(?P<place>{'|'.join(_PLACES.split())})\b|\b(?P<pron>it)\b",
    _F,
)
_ADV = r"(?:\s+(?:\w+ly|also|then|now|first|just|still|further|soon|again|to))*\s*$"
_ADVICE_CUE = (  # advice: about the ego whatever the sentence's subject
    rf"(?:\b(?:{'|'.join(_ADVICE.split())}|time|sensible|good\s+idea)\s+"
    r"(?:for\s+(?:the\s+)?\w+(?:\s+\w+)?\s+)?to|"
    r"\brecommend(?:s|ed)?|\bsuggest(?:s|ed)?|\badvise[sd]?|\blet's|\blet\s+us|\bplease|"
    r"\b(?:action|choice|option|decision|move|response|plan|maneuver|manoeuvre)\s+(?:is|would\s+be|will\s+be)"
    r"(?:\s+to)?)"
)
_STRONG_MODAL = re.compile(_ADVICE_CUE + _ADV, _F)
_ADVICE_ANYWHERE = re.compile(_ADVICE_CUE, _F)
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
_DESCRIPTIVE = re.compile(  # "we're going slowly", "the ego is currently driving slowly": its state now
    r"(?:\b(?:is|are|am|was|were)|'re|'m)(?:\s+(?:\w+ly|still|now|already|just))*\s*$", _F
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
_ATTRIBUTIVE = re.compile(r"\b(?:the|a|an|this|that|its|their|any)\s+$", _F)
_PURPOSE = re.compile(r"(?:\b(?:in\s+order|so\s+as)\s+to|\b(?P<pre>[^\W\d_]+)\s+to)\s*$", _F)
_NOT_PURPOSE = set(
    "need needs needed has have had ought going about able want wants plan plans planned decide decides "
    "decided try tries tried is are be been was were best better wise wiser safest safer safe time important "
    "necessary recommended advisable prepare prepares prepared ready intend intends choose chooses option "
    "action choice decision move continue continues start starts begin begins required advised allowed "
    "likely supposed free okay ok fine possible tempting wish hope expect seems appears".split()
)


def subject(prefix: str, antecedent: str | None = None) -> str | None:
    """'ego', 'other' (an agent) or 'place' for the last subject-like word in the prefix, else None; a bare
    "it" is its antecedent when that is an agent, else the ego (a plan's "it should ..."; lanes don't act)."""
    last = None
    for m in _SUBJECT.finditer(prefix):
        if m.group("ego"):
            last = "ego"
        elif m.group("other"):
            last = "other"
        elif m.group("place"):
            last = "place"
        elif m.group("pron"):
            last = "other" if antecedent == "other" else "ego"
    return last


def negated(prefix: str, suffix: str, phrase: str = "") -> bool:
    """Whether a negation cue governs the phrase (just before, same scope) or follows it ("is not needed");
    the phrase itself is passed so that "no" + gerund ("no braking") can see its gerund."""
    if _NEGATED_AFTER.match(suffix):
        return True
    cues = [c for c in _NEGATION.finditer(prefix + phrase[:40]) if c.start() < len(prefix)]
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
    if lead in IMPERATIVE_VERBS:
        return "ego"
    for m in _SUBJECT.finditer(clause):
        for kind in ("ego", "other", "place"):
            if m.group(kind):
                return kind
        if m.group("pron"):
            return "other" if antecedent == "other" else "ego"
    return inherited


def _about_ego(
    prefix: str, suffix: str, start: int, verb: str | None, ctx: tuple[str | None, str | None]
) -> bool:
    """Whether a phrase is about the ego: advice, a modal with an ego subject, or an imperative."""
    inherited, antecedent = ctx
    if _STRONG_MODAL.search(prefix):
        return True
    if _BY.search(prefix) and _clause_mode(prefix, inherited, antecedent) == "ego":
        return True  # "avoid the cones by steering to the right"
    who = subject(prefix, antecedent) or inherited
    if who in ("other", "place"):
        return False
    if who == "ego" or _WEAK_MODAL.search(prefix):
        return True
    if start > _WINDOW or not _imperative_position(prefix):
        return False
    return verb is None or verb.lower() in BASES or bool(_GERUND_ADVICE.match(suffix))


def _clauses(text: str) -> list[tuple[int, str, str | None]]:
    """(offset, clause, the and/or/then it continues with, else None) for the text split at punctuation
    and conjunctions."""
    out: list[tuple[int, str, str | None]] = []
    start, cont = 0, None
    for b in _BOUNDARY.finditer(text):
        if b.start() > start:
            out.append((start, text[start : b.start()], cont))
        word = b.group(0).lower()
        # "and"/"or"/"then" continue a clause, but not at a new sentence ("... is braking. Then turn left")
        same = cont is not None or not _SENTENCE_END.search(text[max(0, b.start() - 8) : b.start()])
        cont = word if word in _CONTINUES and same else None
        start = b.end()
    if start < len(text):
        out.append((start, text[start:], cont))
    return out


def _grade(prefix: str, verb: str | None, start: int, spans: list[tuple[int, int]]) -> int:
    """2 main clause, 1 inside a subordinate span, 0 a description of the ego's current state."""
    if verb is not None and verb.lower().endswith(("ing", "ed")) and _DESCRIPTIVE.search(prefix):
        return 0  # "we're going slowly", "we are stopped": the state now, not what to do
    return 1 if any(a <= start < b for a, b in spans) else 2


def _purpose(prefix: str) -> bool:
    """Whether the phrase is an infinitive of purpose ("move right to let it pass"), not "need to X"."""
    m = _PURPOSE.search(prefix[-60:])
    return m is not None and (m.group("pre") is None or m.group("pre").lower() not in _NOT_PURPOSE)


def _phrases(clause: str) -> Iterator[re.Match[str]]:
    """Non-overlapping phrase matches in a clause, tried only at words a phrase can start with."""
    end = 0
    for w in _WORDS.finditer(clause):
        if w.start() >= end and w.group(0).lower() in TRIGGERS:
            m = ALL.match(clause, w.start())
            if m is not None:
                end = m.end()
                yield m


def _attributive(clause: str, m: re.Match[str], verb: str | None) -> bool:
    """ "the stopped truck", "a braking car": a participle used as an adjective, not an action."""
    return (
        verb is not None
        and verb.lower().endswith(("ed", "ing"))
        and bool(_ATTRIBUTIVE.search(clause, 0, m.start()))
    )


def _candidate(
    clause: str, offset: int, m: re.Match[str], ctx: tuple[str | None, str | None, bool],
    spans: list[tuple[int, int]], assume_ego: bool,
) -> tuple[Candidate, bool] | None:  # fmt: skip
    """The phrase as a candidate (and whether it is a purpose infinitive), or None if not about the ego;
    `ctx` is (inherited subject, previous clause's subject, negation carried over by "or")."""
    inherited, antecedent, denied = ctx
    action, verb_group = GROUPS[m.lastgroup or ""]
    verb = m.group(verb_group) if verb_group else None
    if _attributive(clause, m, verb):
        return None
    prefix = clause[max(0, m.start() - _WINDOW) : m.start()]
    suffix = clause[m.end() : m.end() + _WINDOW]
    no = denied or negated(prefix, suffix, m.group(0))
    who = subject(prefix, antecedent) or inherited
    keep = (no and who not in ("other", "place")) or (assume_ego and who != "other")
    if not (keep or _about_ego(prefix, suffix, m.start(), verb, (inherited, antecedent))):
        return None
    start = offset + m.start()
    tier = _grade(prefix, verb, start, spans)
    candidate = Candidate(action, "instruction", start, offset + m.end(), tier, no, m.lastgroup or "")
    return candidate, not no and action is not None and _purpose(prefix)


def instructions(text: str, spans: list[tuple[int, int]], assume_ego: bool = False) -> list[Candidate]:
    """Ego actions read from free text, clause by clause (negated ones flagged); `spans` are subordinate."""
    found: list[Candidate] = []
    purposes: list[int] = []
    mode: str | None = None  # who the previous clause was about ("it" refers to it too)
    denied = False  # the previous clause was negated: "do not accelerate or turn right" denies both
    for offset, clause, continues in _clauses(text):
        inherited = mode if continues else None
        ctx = (inherited, mode, denied and continues == "or")
        denied = False
        for m in _phrases(clause):
            read = _candidate(clause, offset, m, ctx, spans, assume_ego)
            if read is not None:
                purposes += [len(found)] if read[1] else []
                found.append(read[0])
                denied = denied or read[0].negated
        if clause.strip():
            mode = _clause_mode(clause, inherited, mode) or mode
    return _demote_purposes(text, found, purposes)


def _demote_purposes(text: str, found: list[Candidate], purposes: list[int]) -> list[Candidate]:
    """A purpose phrase after another instruction in its sentence serves that one: grade it subordinate."""
    for i in purposes:
        c = found[i]
        sentence_start = max(text.rfind(p, 0, c.start) for p in ".!?\n;") + 1
        if any(o.start >= sentence_start and o.start < c.start and not o.negated and o.action is not None
               for o in found):  # fmt: skip
            found[i] = Candidate(c.action, c.rule, c.start, c.end, min(c.tier, 1), c.negated, c.phrase)
    return found


# --- subordinate spans: concessions, hedged alternatives before a contrast ---------------------------
_CONCESSION = re.compile(
    r"(?:^|(?<=[.!?;:\n,])\s*)(?:although|though|even\s+though|even\s+if|despite|in\s+spite\s+of|while|whilst|"
    r"granted)\b[^.!?;:\n,]*",
    _F | re.M,
)
_CONTRAST = re.compile(
    r"\b(?:but|however|yet(?=\s*,)|nevertheless|nonetheless|on\s+the\s+other\s+hand)\b|"
    r"\binstead\b(?!\s+of\b)(?!\s*[.!?]|\s*$)",
    _F,
)
_HEDGE = re.compile(
    r"\b(?:could|might|may|would|option|alternative|possible|possibly|tempting|consider|considering)\b", _F
)
_SENTENCE = re.compile(r"[.!?;\n]")


def subordinate_spans(text: str) -> list[tuple[int, int]]:
    """Spans whose instructions yield to the main clause: "although X", "could X" before "but"/"instead"."""
    spans = [(m.start(), m.end()) for m in _CONCESSION.finditer(text)]
    ends = [m.end() for m in _SENTENCE.finditer(text)]
    for m in _CONTRAST.finditer(text):
        start = max((e for e in ends if e <= m.start()), default=0)
        if not text[start : m.start()].strip(" \t,"):  # "... . However, Y": the previous sentence yields
            start = max((e for e in ends if e < start), default=0)
        region = text[start : m.start()]
        if m.group(0).lower() == "instead" or _HEDGE.search(region):
            spans.append((start, m.start()))
    return spans


def has_negation(clause: str) -> bool:
    """Whether a clause holds a negation cue ("do not", "no need to", "never")."""
    return _NEGATION.search(clause) is not None


def about_others(sentence: str) -> bool:
    """Whether a sentence describes another object or a place rather than the ego's action: it names no
    ego subject, starts with another's ("The light ahead is red.") or with "There is", and is neither a known
    imperative nor advice."""
    lead = next((w.lower() for w in _WORDS.findall(sentence) if w.lower() not in _FILLERS), None)
    if lead is None or lead in IMPERATIVE_VERBS or _ADVICE_ANYWHERE.search(sentence[:300]):
        return False
    subjects = list(_SUBJECT.finditer(sentence[:300]))
    if not subjects or any(m.group("ego") for m in subjects):
        return False
    if lead == "there":  # "There is a parked car on the right."
        return True
    first = subjects[0]
    leading = len(_WORDS.findall(sentence[: first.start()]))  # a description starts with its subject
    return bool(first.group("other") or first.group("place")) and leading <= 3


# --- fragments and tag values ------------------------------------------------------------------------
_KEYWORD = re.compile(r"[^\W\d_]+")
_NOT_DIRECTION = re.compile(r"\s+(?:away|now|here|there)\b", _F)  # "right now" is not a direction
_OTHER_WORD = re.compile(rf"\b(?:{'|'.join(_AGENTS.split())})\b", _F)
MAX_FRAGMENT_WORDS = 6


def keyword(text: str, max_words: int = MAX_FRAGMENT_WORDS) -> tuple[MetaAction, int, int] | None:
    """A short fragment's leading decision word ("Right lane.", "left lane change"), after fillers only."""
    words = list(_KEYWORD.finditer(text))
    if not words or len(words) > max_words:
        return None
    lead = next((w for w in words if w.group(0).lower() not in _FILLERS), None)
    if lead is None or _NOT_DIRECTION.match(text, lead.end()):
        return None
    action = KEYWORDS.get(lead.group(0).lower())
    return None if action is None else (action, lead.start(), lead.end())


def value_action(value: str) -> tuple[MetaAction, str] | None:
    """A tag's value ("TURN LEFT", "Lane change to the left"): its phrases, else its decision keywords."""
    found = [c for c in instructions(value, [], assume_ego=True) if not c.negated and c.action is not None]
    if found:
        return min(found, key=lambda c: (PRIORITY[c.action], c.start)).action, "phrase"  # type: ignore[index]
    words = [w.lower() for w in _KEYWORD.findall(value)]
    named = {KEYWORDS[w] for w in words if w in KEYWORDS}
    if len(named) == 1 and len(words) <= MAX_FRAGMENT_WORDS and not _OTHER_WORD.search(value):
        return named.pop(), "keyword"
    return None
