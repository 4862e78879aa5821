"""Guided choice for the openai backend: the server picks the label that continues the plan (vLLM's fields),
against the local fake chat server of test_openai_backend."""

from __future__ import annotations

import logging

import pytest
from test_openai_backend import ANSWERS, _reply, backend_for, make_queries, oa, server_factory  # noqa: F401

pytest.importorskip("openai")

PLAN_PREFIX = ANSWERS[2][: ANSWERS[2].rindex("Meta-action:") + len("Meta-action:")]


def choice_server(server_factory, honours: str | None, label: str = " FAST", status: int = 400):  # noqa: F811
    """A fake server that answers the three turns, and choice requests in the flavour it `honours` (else
    refuses them with `status`, or answers free text when status is 200: a server that ignores the field)."""
    server = server_factory()
    turns = server.respond
    server.choice_requests = []

    def respond(path, body):
        if not body.get("continue_final_message"):
            return turns(path, body)
        server.choice_requests.append(body)
        flavour = next(f for f in ("structured_outputs", "guided_choice") if f in body)
        if flavour != honours:
            return (200, _reply(ANSWERS[0])) if status == 200 else (status, {"error": {"message": "extra"}})
        return 200, _reply(label)

    server.respond = respond
    return server


def test_the_server_chooses_the_label_that_continues_the_plan(oa, server_factory):  # noqa: F811
    server = choice_server(server_factory, honours="structured_outputs")
    backend = backend_for(oa, server.url, guided_choice="auto")
    dialogues = backend.query(make_queries(3))
    assert server.problems == [] and len(server.choice_requests) == 3
    body = server.choice_requests[0]
    msgs = body["messages"]
    assert [m["role"] for m in msgs] == [
        "system",
        "user",
        "assistant",
        "user",
        "assistant",
        "user",
        "assistant",
    ]
    assert msgs[-1]["content"] == PLAN_PREFIX  # the plan, open after its tag
    assert isinstance(msgs[1]["content"], list) and all(isinstance(m["content"], str) for m in msgs[2:])
    assert body["structured_outputs"] == {"choice": [" SLOW", " FAST", " LEFT", " RIGHT", " IDLE"]}
    assert body["add_generation_prompt"] is False and body["max_tokens"] == 4 and body["temperature"] == 0
    for d in dialogues:
        assert d.meta_action.name == "FAST" and d.choice == {"free": "SLOW", "constrained": "FAST"}
    s = backend.stats
    assert (s.constrained, s.disagreements, s.choice_failures, s.fallbacks) == (3, 3, 0, 0)


def test_auto_falls_back_to_the_older_field_and_keeps_it(oa, server_factory):  # noqa: F811
    server = choice_server(server_factory, honours="guided_choice", label=" SLOW")
    backend = backend_for(oa, server.url, guided_choice="auto")
    backend.query(make_queries(2))
    first = [
        next(f for f in ("structured_outputs", "guided_choice") if f in b) for b in server.choice_requests
    ]
    assert first.count("guided_choice") == 2  # each dialogue got its label with the older field
    server.choice_requests.clear()
    dialogues = backend.query(make_queries(2))
    assert all("guided_choice" in b and "structured_outputs" not in b for b in server.choice_requests)
    assert len(server.choice_requests) == 2  # the refused field is not asked again
    assert all(d.meta_action.name == "SLOW" and d.choice["free"] == "SLOW" for d in dialogues)
    assert backend.stats.constrained == 4 and backend.stats.disagreements == 0


@pytest.mark.parametrize("status", [400, 200])
def test_a_server_without_guided_choice_is_said_once_then_left_alone(oa, server_factory, status, caplog):  # noqa: F811
    server = choice_server(server_factory, honours=None, status=status)  # 200: it ignores the field
    backend = backend_for(oa, server.url, guided_choice="auto")
    with caplog.at_level(logging.WARNING):
        first = backend.query(make_queries(2))
        asked = len(server.choice_requests)
        second = backend.query(make_queries(2))
    assert 2 <= asked <= 4 and len(server.choice_requests) == asked  # both fields tried, then never again
    warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warnings) == 1 and server.url in warnings[0] and "free-text" in warnings[0]
    for d in first + second:
        assert d.meta_action.name == "SLOW" and d.parsed and d.choice is None and not d.fallback
    assert backend.stats.constrained == 0 and backend.stats.choice_failures == 0


def test_a_failed_choice_request_keeps_the_free_text_plan_and_is_counted(oa, server_factory, caplog):  # noqa: F811
    server = choice_server(server_factory, honours=None, status=500)
    backend = backend_for(oa, server.url, guided_choice="auto")
    with caplog.at_level(logging.WARNING):
        dialogues = backend.query(make_queries(3))
    assert all(d.meta_action.name == "SLOW" and not d.fallback and d.choice is None for d in dialogues)
    assert backend.stats.choice_failures == 3 and backend.stats.fallbacks == 0
    assert backend.choice.flavour == "structured_outputs"  # a server error is not a refused field
    assert sum("guided choice request" in r.getMessage() for r in caplog.records) == 1


def test_off_sends_only_the_three_turns(oa, server_factory):  # noqa: F811
    server = choice_server(server_factory, honours="structured_outputs")
    backend = backend_for(oa, server.url, guided_choice="off")
    (dialogue,) = backend.query(make_queries(1))
    assert len(server.requests) == 3 and server.choice_requests == [] and dialogue.choice is None


def test_auto_is_the_default_and_an_unknown_mode_is_one_clear_error(oa):  # noqa: F811
    from covlm_mj.vlm.config import GuidanceConfig

    assert GuidanceConfig().guided_choice == "auto"
    assert oa.OpenAIBackend(model="m", client=object()).choice.flavour == "structured_outputs"

    with pytest.raises(ValueError, match="unknown guided choice 'vllm'; choose one of auto, off"):
        GuidanceConfig(backend="openai", guided_choice="vllm")
