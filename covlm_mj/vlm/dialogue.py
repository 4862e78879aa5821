"""The CO-CoT dialogue record (six messages, timings, backend, the parsed plan) and the turn driver.

`converse` runs Identification -> Prediction -> Planning for a batch of conversations at once: turn 2
sees turn 1's answer and turn 3 sees both (the whole history is passed each turn); the image goes with
the first user message only. Any backend that can answer a batch of chat histories plugs in as `ask`.
"""

from __future__ import annotations

import json
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.parser import parse_plan
from covlm_mj.vlm.prompts import DrivingContext, Prompts

if TYPE_CHECKING:
    from covlm_mj.vlm.plan_semantics import SemanticFallback

TURNS = ("identification", "prediction", "planning")
#: The plan's tag that a constrained choice of the meta-action continues.
META_KEY = "Meta-action:"


def plan_prefix(plan: str) -> str:
    """The plan up to and including its last `Meta-action:`, or the plan with such a line added."""
    at = plan.rfind(META_KEY)
    if at >= 0:
        return plan[: at + len(META_KEY)]
    return (plan.rstrip() + "\n" if plan.strip() else "") + META_KEY


@dataclass(frozen=True)
class Message:
    """One chat message; `image` marks the user message that carries the panorama."""

    role: str  # "system" | "user" | "assistant"
    content: str
    image: bool = False


#: Answers one turn for a batch of conversations: histories (system first) and each one's image -> replies.
AskBatch = Callable[[list[list[Message]], Sequence[Any]], list[str]]


@dataclass
class Dialogue:
    """One VLM decision: the three turns, the meta-action parsed from the plan, and how it was made."""

    backend: str
    context: DrivingContext
    messages: list[Message]  # user, assistant, user, assistant, user, assistant (system prompt excluded)
    turn_seconds: list[float]
    meta_action: MetaAction
    parsed: bool
    evidence: str
    fallback: bool = False
    error: str | None = None
    critical_object: str | None = None  # class of the critical object, when the backend knows it
    choice: dict[str, Any] | None = None  # constrained choice: free-text parse, chosen label (hf: scores)
    id: str = field(default_factory=lambda: uuid.uuid4().hex[:12])

    @property
    def plan(self) -> str:
        """The planning answer (the paper's v_out_Plan)."""
        return self.messages[-1].content if self.messages else ""

    def answers(self) -> list[str]:
        """The three assistant answers in turn order."""
        return [m.content for m in self.messages if m.role == "assistant"]

    def take_choice(self, best: MetaAction, scores: dict[str, float] | None = None) -> bool:
        """Let a constrained choice decide the meta-action; `choice` keeps the free-text parse (None when
        unparsed) beside it, and the label scores where there are some. True when the two differ."""
        free = self.meta_action.name if self.parsed else None
        self.choice = {"free": free, "constrained": best.name}
        if scores is not None:
            self.choice["scores"] = scores
        self.meta_action = best
        return free != best.name

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly record."""
        d = asdict(self)
        d["meta_action"] = self.meta_action.name
        return d

    def fallback_copy(self, backend: str, context: DrivingContext, error: str) -> Dialogue:
        """This decision reused because a new query failed: same plan, marked as a fallback."""
        return Dialogue(
            backend, context, list(self.messages), [0.0, 0.0, 0.0], self.meta_action, self.parsed,
            self.evidence, True, error, self.critical_object,
        )  # fmt: skip


def idle_fallback(backend: str, context: DrivingContext, error: str) -> Dialogue:
    """The decision used when a query fails and there is no earlier plan: IDLE, marked as a fallback."""
    return Dialogue(backend, context, [], [0.0, 0.0, 0.0], MetaAction.IDLE, False, "", True, error)


def converse(
    ask: AskBatch,
    prompts: Prompts,
    contexts: Sequence[DrivingContext],
    images: Sequence[Any],
    backend: str,
    fallback: SemanticFallback | None = None,
) -> list[Dialogue]:
    """Run the three turns for every conversation of the batch; parse each final plan (with the semantic
    fallback for plans no rule reads, when given)."""
    histories = [[Message("system", prompts.system)] for _ in contexts]
    user_turns = [prompts.turns(c) for c in contexts]
    seconds: list[float] = []
    for k in range(len(TURNS)):
        for history, turns in zip(histories, user_turns, strict=True):
            history.append(Message("user", turns[k], image=k == 0))
        start = time.perf_counter()
        replies = ask(histories, images)
        seconds.append(time.perf_counter() - start)
        if len(replies) != len(histories):
            raise RuntimeError(f"backend answered {len(replies)} of {len(histories)} conversations")
        for history, reply in zip(histories, replies, strict=True):
            history.append(Message("assistant", str(reply)))
    dialogues = []
    for context, history in zip(contexts, histories, strict=True):
        result = parse_plan(history[-1].content, fallback)
        per_conversation = [s / max(len(contexts), 1) for s in seconds]
        dialogues.append(
            Dialogue(
                backend,
                context,
                history[1:],
                per_conversation,
                result.meta_action,
                result.parsed,
                result.evidence,
            )
        )
    return dialogues


class DialogueLog:
    """Appends dialogues as JSON lines (one decision per line, with the env step and episode it served)."""

    def __init__(self, path: Path | str):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("a", encoding="utf-8")

    def write(self, dialogue: Dialogue, **extra: Any) -> None:
        """Append one record; `extra` (e.g. env index, step, episode) is stored beside it."""
        self._file.write(json.dumps({**extra, **dialogue.to_dict()}) + "\n")
        self._file.flush()

    def close(self) -> None:
        """Close the file."""
        self._file.close()


def read_dialogues(path: Path | str) -> list[dict[str, Any]]:
    """Read a dialogue JSONL file back as dicts."""
    with Path(path).open(encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]
