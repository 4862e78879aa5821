"""The backend interface: a batch of queries (six class images + driving context) in, dialogues out.

A backend never raises into the training loop: a failed batch (timeout, bad reply, server down, model
error) yields each stream's previous plan, or IDLE, marked as a fallback, logged and counted.
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from covlm_mj.vlm.dialogue import Dialogue, idle_fallback
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.prompts import DrivingContext, Prompts

log = logging.getLogger(__name__)


@dataclass
class Query:
    """What the VLM step sees at one decision: six class images (rig order) and the driving context."""

    views: np.ndarray  # (6, H, W) uint8 semantic class ids
    context: DrivingContext
    stream: int = 0  # which environment the query comes from (trackers and fallbacks are per stream)
    time_s: float = 0.0  # simulated time, for tracking objects between queries
    privileged: dict[str, Any] | None = None  # simulator state, for the oracle backend only
    rig: Any = None  # the CameraRigConfig the views were rendered with (the seg backend's camera model)

    @classmethod
    def from_inputs(cls, inputs: dict[str, Any], stream: int = 0) -> Query:
        """The query of one env's `DrivingEnv.vlm_inputs()`: the one place a Query is built from an env."""
        x = inputs
        context = DrivingContext(**x["context"])
        return cls(x["views"], context, int(stream), float(x["time_s"]), x.get("privileged"), x.get("rig"))


@dataclass
class BackendStats:
    """Counters a run reports: queries answered, fallbacks, plans the parser could not read."""

    queries: int = 0
    fallbacks: int = 0
    unparsed: int = 0
    seconds: float = 0.0
    constrained: int = 0  # meta-actions taken by constrained choice over the five labels (hf, openai)
    disagreements: int = 0  # ... where that choice differs from the free-text parse
    choice_failures: int = 0  # openai: guided choice requests that failed (the free-text parse decided)
    errors: list[str] = field(default_factory=list)

    def take_choice(
        self, dialogue: Dialogue, best: MetaAction, scores: dict[str, float] | None = None
    ) -> None:
        """Let a constrained choice decide `dialogue`'s meta-action (`Dialogue.take_choice`), counted."""
        self.constrained += 1
        self.disagreements += dialogue.take_choice(best, scores)

    @property
    def fallback_rate(self) -> float:
        """Fraction of queries that fell back to the previous plan / IDLE."""
        return self.fallbacks / self.queries if self.queries else 0.0


class VLMBackend(ABC):
    """Base class: subclasses implement `_query`; `query` adds fallbacks, counting and per-stream memory."""

    name = "base"
    model_id: str | None = None  # the model a served or in-process backend runs, for the run's record
    plan_fallback: Any = None  # a SemanticFallback for free-text plans no parser rule reads (hf, openai)
    stream_memory: tuple[str, ...] = ("_last",)  # attributes holding per-stream dicts, cleared by `reset`

    def __init__(self, prompts: Prompts | None = None):
        self.prompts = prompts or Prompts()
        self.stats = BackendStats()
        self._last: dict[int, Dialogue] = {}
        self._logged: set[str] = set()

    @abstractmethod
    def _query(self, queries: list[Query]) -> list[Dialogue]:
        """Answer every query (same order); may raise on failure."""

    def query(self, queries: list[Query]) -> list[Dialogue]:
        """Answer a batch; on failure return fallbacks instead of raising."""
        if not queries:
            return []
        try:
            dialogues = self._query(queries)
            if len(dialogues) != len(queries):
                raise RuntimeError(f"{self.name} answered {len(dialogues)} of {len(queries)} queries")
        except Exception as err:  # noqa: BLE001 - any backend failure degrades, it never kills a run
            message = f"{type(err).__name__}: {err}"
            if type(err).__name__ not in self._logged and not getattr(err, "quiet", False):
                self._logged.add(type(err).__name__)  # once per kind of failure; all are counted
                log.warning("VLM backend %s failed, using fallback plans (further %s failures are counted, "
                            "not logged): %s", self.name, type(err).__name__, message)  # fmt: skip
            if len(self.stats.errors) < 20:
                self.stats.errors.append(message)
            dialogues = [self._fallback(q, message) for q in queries]
        for q, d in zip(queries, dialogues, strict=True):
            self.stats.queries += 1
            self.stats.fallbacks += d.fallback
            self.stats.unparsed += not d.parsed and not d.fallback
            self.stats.seconds += sum(d.turn_seconds)
            if not d.fallback:
                self._last[q.stream] = d
        return dialogues

    def _fallback(self, query: Query, error: str) -> Dialogue:
        previous = self._last.get(query.stream)
        if previous is None:
            return idle_fallback(self.name, query.context, error)
        return previous.fallback_copy(self.name, query.context, error)

    def reset(self, stream: int | None = None) -> None:
        """Forget a stream's history (a new episode), or every stream's: every dict named in
        `stream_memory`, keyed by stream."""
        for name in self.stream_memory:
            memory = getattr(self, name)
            if stream is None:
                memory.clear()
            else:
                memory.pop(stream, None)

    def close(self) -> None:  # noqa: B027 - optional hook, most backends hold nothing to release
        """Release resources (models, sessions)."""
