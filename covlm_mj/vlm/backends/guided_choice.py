"""Constrained choice for served models: the server picks the meta-action label that continues the plan.

The `hf` backend scores the five labels itself (`constrained`); a served model is asked instead. After the
three turns, one more request per dialogue resends the conversation with the plan cut after its last
`Meta-action:` as an open assistant message (vLLM's `continue_final_message`) and restricts the reply to
the five labels: `structured_outputs: {"choice": [...]}` (vLLM 0.10.2 on) or the older `guided_choice`
(vLLM up to 0.11). `auto` tries both and keeps the first that the server honours. A server that refuses a
field (HTTP 400 / 422), or answers outside the labels (it ignored the field), loses that flavour; when none
is left this is said once and the free-text parse decides, as with `off`.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

from covlm_mj.vlm.dialogue import Dialogue, Message, plan_prefix
from covlm_mj.vlm.meta_actions import MetaAction

log = logging.getLogger(__name__)

FLAVOURS = ("structured_outputs", "guided_choice")
MODES = ("auto", "off", *FLAVOURS)
#: HTTP statuses with which a server refuses a request field it does not know.
REFUSED = (400, 422)


def check_mode(mode: str) -> str:
    """The mode, or ValueError naming the allowed ones."""
    if mode not in MODES:
        raise ValueError(f"unknown guided choice {mode!r}; choose one of {', '.join(MODES)}")
    return mode


def choice_body(flavour: str) -> dict[str, Any]:
    """The request fields that continue the open plan with exactly one label (each after a space)."""
    options = [" " + a.name for a in MetaAction]
    body: dict[str, Any] = {"continue_final_message": True, "add_generation_prompt": False}
    body[flavour] = {"choice": options} if flavour == "structured_outputs" else options
    return body


def choice_history(system: str, dialogue: Dialogue) -> list[Message]:
    """The dialogue's conversation with its plan cut after `Meta-action:`, left open for the label."""
    open_plan = Message("assistant", plan_prefix(dialogue.plan))
    return [Message("system", system), *dialogue.messages[:-1], open_plan]


def read_label(text: str) -> MetaAction | None:
    """The meta-action a guided reply names (the label alone), or None for anything else."""
    word = text.strip().upper()
    return MetaAction[word] if word in MetaAction.__members__ else None


class GuidedChoice:
    """Which flavour a server honours, learned from its replies; thread-safe (the requests run in a pool)."""

    def __init__(self, mode: str, url: str):
        check_mode(mode)
        self.url = url
        self.flavours = list(FLAVOURS) if mode == "auto" else [] if mode == "off" else [mode]
        self._lock = threading.Lock()

    @property
    def flavour(self) -> str | None:
        """The flavour to ask with next (None: no constrained choice)."""
        with self._lock:
            return self.flavours[0] if self.flavours else None

    def refused(self, flavour: str, why: str) -> None:
        """The server does not honour `flavour`; once no flavour is left, say so (once)."""
        with self._lock:
            if flavour not in self.flavours:
                return
            self.flavours.remove(flavour)
            left = bool(self.flavours)
        log.log(
            logging.INFO if left else logging.WARNING,
            "VLM server %s does not honour %s (%s)%s", self.url, flavour, why,
            "" if left else ": meta-actions come from the free-text plans (guided choice off)",
        )  # fmt: skip

    def ask(self, complete: Any, system: str, dialogue: Dialogue, image: Any) -> MetaAction | None:
        """The label the server chooses for one dialogue, trying the flavours left; None when none is.
        `complete(history, image, max_tokens=..., extra=...)` sends one request and returns its text."""
        history = choice_history(system, dialogue)
        while (flavour := self.flavour) is not None:
            try:
                text = complete(history, image, max_tokens=4, extra=choice_body(flavour))
            except Exception as err:
                if getattr(err, "status_code", None) not in REFUSED:
                    raise  # a failed request, not a refused field: counted by the caller
                self.refused(flavour, f"HTTP {err.status_code}")  # type: ignore[attr-defined]
                continue
            label = read_label(text)
            if label is not None:
                return label
            self.refused(flavour, f"it answered {text[:40]!r}")
        return None
