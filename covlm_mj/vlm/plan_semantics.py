"""The plan parser's semantic fallback: the meta-action whose prototype phrasings are nearest in MiniLM space.

Used when no rule reads the plan (and, as advice or with `decide_conflicts`, on conflicting instructions).
Each sentence of the plan (the last few) is embedded without its negated clauses (an embedding does not see
"not") and without the sentences about other objects ("the car on the left is slowing down"), then compared
with the Table I descriptions and a handful of phrasings per action; an action scores its best cosine over
sentences and prototypes. Actions the text negates are never chosen; an unread text must score above
`threshold` and beat the runner-up by `margin`, or the rules' IDLE stands. MiniLM barely separates "left"
from "right", so a lateral choice takes the side the sentence names. If the embedder cannot load, every
verdict says "unavailable" with the reason; nothing here raises.
"""

from __future__ import annotations

import functools
import logging
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from covlm_mj.vlm.meta_actions import DESCRIPTIONS, MetaAction
from covlm_mj.vlm.plan_context import about_others, has_negation

log = logging.getLogger(__name__)

S, F, L, R, I = MetaAction.SLOW, MetaAction.FAST, MetaAction.LEFT, MetaAction.RIGHT, MetaAction.IDLE  # noqa: E741

#: Table I first, then our own phrasings of each decision (no scene words: "the road is clear" is not a plan).
PROTOTYPES: dict[MetaAction, tuple[str, ...]] = {
    S: (DESCRIPTIONS[S], "slow down", "brake", "decelerate", "reduce speed", "yield and wait", "stop",
        "drive slowly", "ease off the gas", "be ready to stop"),
    F: (DESCRIPTIONS[F], "speed up", "accelerate", "increase speed", "drive faster", "go quickly",
        "pick up speed", "hurry", "get up to speed"),
    L: (DESCRIPTIONS[L], "turn left", "change to the left lane", "take a left", "merge left",
        "move over to the left", "pass on the left", "steer left"),
    R: (DESCRIPTIONS[R], "turn right", "change to the right lane", "take a right", "merge right",
        "move over to the right", "pull over to the right", "take the exit"),
    I: (DESCRIPTIONS[I], "keep going", "maintain the current speed and lane", "continue straight ahead",
        "no change is needed", "stay in the lane", "carry on as before", "follow the road"),
}  # fmt: skip

_SENTENCES = re.compile(r"[^.!?;\n]+")
_MARKS = re.compile(r"[*_`#>~|\"]+")
_CLAUSE_BREAK = re.compile(r",|\b(?:but|so|and|then|because|since|instead)\b", re.IGNORECASE)


def _affirmed(sentence: str) -> str:
    """The sentence without its negated clauses: an embedding does not see "not", so "do not turn right"
    must not count as "turn right" (nor, by elimination, as anything else)."""
    kept, start = [], 0
    for m in [*_CLAUSE_BREAK.finditer(sentence), None]:
        end = m.start() if m is not None else len(sentence)
        if not has_negation(sentence[start:end]):
            kept.append(sentence[start:end])
        start = m.end() if m is not None else end
    return " ".join(" ".join(kept).split())


@dataclass(frozen=True)
class SemanticVerdict:
    """What the fallback did: status ("decided"; "below_threshold"; "advisory": scored a conflict that the
    safety order keeps; "unavailable": no embedder, or it failed), the action it chose, each allowed action's
    best cosine, the nearest prototype, the sentence that matched it, and why."""

    status: str
    action: MetaAction | None = None
    scores: tuple[tuple[str, float], ...] = ()
    prototype: str = ""
    evidence: str = ""
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form (scores as {action: cosine})."""
        return {
            "status": self.status, "action": self.action.name if self.action is not None else None,
            "scores": dict(self.scores), "prototype": self.prototype, "sentence": self.evidence,
            "reason": self.reason,
        }  # fmt: skip


class SemanticFallback:
    """Nearest-prototype meta-action for a plan text; the embedder (MiniLM) loads on first use."""

    def __init__(
        self, embedder: Any = None, threshold: float = 0.5, margin: float = 0.05, threads: int | None = 1,
        max_sentences: int = 8, decide_conflicts: bool = False,
    ):  # fmt: skip
        self.embedder = embedder
        self.decide_conflicts = bool(decide_conflicts)
        self.threshold, self.margin = float(threshold), float(margin)
        self.threads, self.max_sentences = threads, int(max_sentences)
        self._protos: np.ndarray | None = None
        self._owners: list[MetaAction] = [a for a in MetaAction for _ in PROTOTYPES[a]]
        self._texts: list[str] = [t for a in MetaAction for t in PROTOTYPES[a]]
        self._error: str | None = None

    @property
    def available(self) -> bool:
        """Whether the embedder loads (tries once; the reason for a failure is kept in `error`)."""
        return self._load()

    @property
    def error(self) -> str | None:
        """Why the embedder is unavailable, or None."""
        return self._error

    def _load(self) -> bool:
        if self._protos is not None:
            return True
        if self._error is not None:
            return False
        try:
            if self.threads is not None:
                import torch

                torch.set_num_threads(int(self.threads))
            if self.embedder is None:
                from covlm_mj.vlm.embedding import PlanEmbedder

                self.embedder = PlanEmbedder()
            self._protos = np.asarray(self.embedder.embed(self._texts), np.float32)
            return True
        except Exception as err:  # noqa: BLE001 - unavailable is a verdict, not a crash
            self._error = f"{type(err).__name__}: {err}"
            log.warning("plan parser: semantic fallback unavailable (%s)", self._error)
            return False

    def choose(
        self,
        text: str,
        choices: tuple[MetaAction, ...] | None = None,
        exclude: frozenset[MetaAction] = frozenset(),
    ) -> SemanticVerdict:
        """The nearest allowed action: among `choices` (a conflict: always decides) or all but `exclude`
        (nothing read: decides only above the threshold and margin)."""
        allowed = [a for a in (choices or tuple(MetaAction)) if a not in exclude]
        if not allowed:
            return SemanticVerdict("below_threshold", reason="every action is ruled out by a negation")
        if not self._load():
            return SemanticVerdict("unavailable", reason=self._error or "")
        units = _units(text)[-self.max_sentences :]
        if not units:
            return SemanticVerdict("below_threshold", reason="no affirmative sentence about the ego vehicle")
        sentences = [u for _, u in units]
        try:
            sims = np.asarray(self.embedder.embed(sentences), np.float32) @ self._protos.T  # (units, protos)
        except Exception as err:  # noqa: BLE001 - an embedder failing mid-run is a verdict too
            log.warning("plan parser: semantic fallback failed (%s: %s)", type(err).__name__, err)
            return SemanticVerdict("unavailable", reason=f"embedding failed: {type(err).__name__}: {err}")
        best = self._best(sims, allowed)
        ranked = sorted(allowed, key=lambda a: -best[a][0])
        scores = tuple((a.name, round(best[a][0], 4)) for a in ranked)
        top, (score, i, j) = ranked[0], best[ranked[0]]
        sentence, prototype = units[i][0], self._texts[j]
        rivals = [best[a][0] for a in ranked if a is not top and not (top in (L, R) and a in (L, R))]
        if choices is None and (score < self.threshold or score - max(rivals, default=-1.0) < self.margin):
            why = f"best {top.name} {score:.3f} (threshold {self.threshold}, margin {self.margin})"
            return SemanticVerdict("below_threshold", None, scores, prototype, sentence, why)
        side, why = self._side(top, sentences[i], best, choices is not None)
        if side is None:
            return SemanticVerdict("below_threshold", None, scores, prototype, sentence, why)
        return SemanticVerdict("decided", side, scores, prototype, sentence, why)

    def _best(self, sims: np.ndarray, allowed: list[MetaAction]) -> dict[MetaAction, tuple[float, int, int]]:
        """Per allowed action: its best cosine over sentences and prototypes, that sentence and prototype."""
        best: dict[MetaAction, tuple[float, int, int]] = {}
        for j, owner in enumerate(self._owners):
            i = int(np.argmax(sims[:, j]))
            if owner in allowed and (owner not in best or sims[i, j] > best[owner][0]):
                best[owner] = (float(sims[i, j]), i, j)
        return best

    def _side(
        self, top: MetaAction, sentence: str, best: dict[MetaAction, tuple[float, int, int]], forced: bool
    ) -> tuple[MetaAction | None, str]:
        """MiniLM barely tells "left" from "right": a lateral winner takes the side the sentence names, and
        with no single side named it needs a clear margin over the other side (or a forced choice)."""
        if top not in (L, R):
            return top, ""
        side, mirror = _named_side(sentence), R if top is L else L
        if side is not None and side in best:
            return side, "side named in the sentence" if side is not top else ""
        if forced or mirror not in best or best[top][0] - best[mirror][0] >= self.margin:
            return top, ""
        return None, "left/right unclear: the sentence names no single side"


def _units(text: str) -> list[tuple[str, str]]:
    """(sentence as written, what is embedded): affirmative clauses of sentences about the ego's action."""
    units = []
    for m in _SENTENCES.finditer(text):
        unit = _affirmed(_MARKS.sub(" ", m.group(0)))[:400]
        if unit and not about_others(unit):
            units.append((m.group(0).strip(), unit))
    return units


_SIDE = re.compile(r"\b(left|right)\b(?!\s+(?:away|now\b(?!\s+that)))", re.IGNORECASE)


def _named_side(sentence: str) -> MetaAction | None:
    """LEFT or RIGHT when the sentence names only that side: MiniLM barely tells "left" from "right"."""
    sides = {m.group(1).lower() for m in _SIDE.finditer(sentence)}
    return (L if "left" in sides else R) if len(sides) == 1 else None


@functools.lru_cache(maxsize=1)
def default_fallback() -> SemanticFallback:
    """One shared fallback with the default MiniLM embedder (loaded on first use), for the CLI and tests."""
    return SemanticFallback()
