"""Prompts, the three-turn dialogue driver, dialogue logs and the backend fallback mechanism."""

from __future__ import annotations

import numpy as np
import pytest

from covlm_mj.vlm.backends.base import Query, VLMBackend
from covlm_mj.vlm.dialogue import DialogueLog, converse, read_dialogues
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.prompts import DrivingContext, Prompts, load_prompts


def test_context_text_names_speed_and_route():
    ctx = DrivingContext(23.4, "LEFT", 19.6)
    assert (
        ctx.describe() == "The ego vehicle drives at 23 km/h. Route: turn left at the next junction in 20 m."
    )
    assert "destination is 120 m ahead" in DrivingContext(10, "LANEFOLLOW", 120).route


def test_history_grows_and_image_goes_with_the_first_message_only():
    seen: list[list] = []

    def ask(histories, images):
        seen.append([list(h) for h in histories])
        turn = len(seen)
        return [
            f"answer {turn} for {i}" + ("\nMeta-action: SLOW" if turn == 3 else "")
            for i in range(len(histories))
        ]

    contexts = [DrivingContext(20, "RIGHT", 30), DrivingContext(5)]
    dialogues = converse(ask, Prompts(), contexts, [None, None], "fake")
    assert [len(h) for h in seen[0]] == [2, 2] and [len(h) for h in seen[2]] == [6, 6]  # system + turns
    first_user = seen[2][0][1]
    assert first_user.image and "turn right at the next junction in 30 m" in first_user.content
    assert not any(m.image for m in seen[2][0][2:])
    assert seen[1][0][2].content == "answer 1 for 0"  # turn 2 sees turn 1's answer
    d = dialogues[0]
    assert len(d.messages) == 6 and d.meta_action == MetaAction.SLOW and d.parsed
    assert d.answers()[0] == "answer 1 for 0" and d.plan.endswith("SLOW")


def test_prompts_from_file_and_bad_keys(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("planning: 'Plan for {speed_kmh} km/h. End with Meta-action: X'\n")
    prompts = load_prompts(path)
    assert prompts.turns(DrivingContext(12))[2] == "Plan for 12 km/h. End with Meta-action: X"
    path.write_text("plan: x\n")
    with pytest.raises(ValueError, match=r"unknown prompt keys \['plan'\]"):
        load_prompts(path)
    path.write_text("planning: '{weather}'\n")
    with pytest.raises(ValueError, match="unknown template field"):
        load_prompts(path)


class FlakyBackend(VLMBackend):
    """Answers SLOW when healthy, raises when told to fail."""

    name = "flaky"

    def __init__(self):
        super().__init__()
        self.fail = False

    def _query(self, queries):
        if self.fail:
            raise TimeoutError("server down")
        ask = lambda hs, ims: ["ok" if len(h) < 6 else "Meta-action: SLOW" for h in hs]  # noqa: E731
        return converse(ask, self.prompts, [q.context for q in queries], [None] * len(queries), self.name)


def test_failures_fall_back_to_the_previous_plan_or_idle_and_are_counted():
    backend = FlakyBackend()
    q = [Query(np.zeros((6, 4, 8), np.uint8), DrivingContext(10), stream=s) for s in (0, 1)]
    backend.fail = True
    first = backend.query(q[:1])[0]
    assert first.fallback and first.meta_action == MetaAction.IDLE and "server down" in first.error
    backend.fail = False
    backend.query(q)
    backend.fail = True
    again = backend.query(q)
    assert all(d.fallback and d.meta_action == MetaAction.SLOW for d in again)
    assert backend.stats.queries == 5 and backend.stats.fallbacks == 3
    assert backend.stats.fallback_rate == pytest.approx(0.6)


def test_dialogue_log_round_trip(tmp_path):
    backend = FlakyBackend()
    d = backend.query([Query(np.zeros((6, 4, 8), np.uint8), DrivingContext(10))])[0]
    log = DialogueLog(tmp_path / "d.jsonl")
    log.write(d, env=0, step=10)
    log.close()
    (record,) = read_dialogues(tmp_path / "d.jsonl")
    assert record["meta_action"] == "SLOW" and record["step"] == 10 and len(record["messages"]) == 6
