"""Tests for the plan parser's MiniLM semantic fallback: when it decides, what it ignores (descriptions,
negations, conflicts), the corpus with it, how it degrades without an embedder, and the CLI's report of it."""

from __future__ import annotations

import json
import logging
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.vlm.embedding import PlanEmbedder
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.parser import RULES, parse_plan
from covlm_mj.vlm.plan_semantics import SemanticFallback, _affirmed, default_fallback

S, L, I = MetaAction.SLOW, MetaAction.LEFT, MetaAction.IDLE  # noqa: E741
DATA = Path(__file__).parent / "data"
CORPUS: list[dict[str, str]] = yaml.safe_load((DATA / "plan_corpus.yaml").read_text(encoding="utf-8"))
HELDOUT: list[dict[str, str]] = yaml.safe_load((DATA / "plan_heldout.yaml").read_text(encoding="utf-8"))
_VOCAB = [
    "slow", "down", "left", "right", "turn", "car", "the", "ego", "vehicle", "should", "not", "no", "need",
    "to", "Meta-action:", "**", "\n", ".", ",", "and", "is", "driving", "fast", "IDLE", "keep", "going",
    "lane", "exit", "next", "although", "but", "instead", "or", "we", "it", "take", "proceed", "quickly",
]  # fmt: skip


def _accuracy(entries: list[dict[str, str]], fallback: SemanticFallback | None) -> tuple[float, list[str]]:
    misses = [f"{e['style']}: {e['label']} {e['text'][:80]!r}" for e in entries
              if parse_plan(e["text"], fallback).meta_action.name != e["label"]]  # fmt: skip
    return 1 - len(misses) / len(entries), misses


def _cli(*args: str, input: str | None = None) -> tuple[int, str]:
    result = CliRunner().invoke(app, ["vlm", "parse", *args], input=input)
    return result.exit_code, result.output


@pytest.fixture(scope="module")
def fallback() -> SemanticFallback:
    fb = default_fallback()
    if not fb.available:
        pytest.skip(f"MiniLM unavailable: {fb.error}")
    return fb


def test_corpus_accuracy_with_fallback(fallback: SemanticFallback) -> None:
    accuracy, misses = _accuracy(CORPUS, fallback)
    assert accuracy >= 0.97 and accuracy >= _accuracy(CORPUS, None)[0], misses


def test_heldout_accuracy(fallback: SemanticFallback) -> None:
    """Texts never used for tuning: a floor against regressions, not a target (see the benchmark)."""
    rules, _ = _accuracy(HELDOUT, None)
    with_fallback, misses = _accuracy(HELDOUT, fallback)
    assert rules >= 0.8 and with_fallback >= rules, misses


# --- the semantic fallback ----------------------------------------------------------------------------
def test_fallback_decides_what_the_rules_cannot_read(fallback: SemanticFallback) -> None:
    result = parse_plan("Nip into the left lane.", fallback)
    assert (result.meta_action, result.rule, result.parsed) == (L, "semantic_fallback", True)
    assert result.semantic is not None and result.semantic.status == "decided"
    assert dict(result.semantic.scores)["LEFT"] > dict(result.semantic.scores)["SLOW"]
    assert parse_plan("Nip into the left lane.").rule == "none"  # without it, the rules read nothing


@pytest.mark.parametrize(
    "text",
    [
        "The road is clear.",
        "The traffic light ahead is red.",
        "The car on the left is slowing down and the truck to the right is turning right.",
        "The road ahead bends to the left.",
        "There is a parked car on the right side of the street.",
        "asdf qwer zxcv",
        "",
    ],
)
def test_fallback_ignores_descriptions(fallback: SemanticFallback, text: str) -> None:
    result = parse_plan(text, fallback)
    assert result.meta_action == I and result.rule == "none"
    assert result.semantic is not None and result.semantic.status == "below_threshold"


def test_fallback_never_undoes_a_negation(fallback: SemanticFallback) -> None:
    assert _affirmed("Do not turn right yet, wait for the bus") == "wait for the bus"
    result = parse_plan("Do not turn right.", fallback)
    assert result.meta_action == I and result.rule == "negation" and result.semantic is None


def test_conflicts_keep_the_safety_order(fallback: SemanticFallback) -> None:
    text = "Slow down, then turn left at the junction."
    result = parse_plan(text, fallback)
    assert (result.meta_action, result.rule) == (S, "instruction")
    assert result.semantic is not None and result.semantic.status == "advisory"
    assert {name for name, _ in result.semantic.scores} == {"SLOW", "LEFT"}
    deciding = SemanticFallback(fallback.embedder, decide_conflicts=True)
    decided = parse_plan(text, deciding)
    assert decided.rule == "semantic_fallback" and decided.meta_action in (S, L)


class _BrokenEmbedder:
    """An embedder that fails on every call, or (after `ok` calls) starts failing."""

    def __init__(self, ok: int = 0) -> None:
        self.calls, self.ok = 0, ok

    def embed(self, texts: list[str]) -> np.ndarray:
        self.calls += 1
        if self.calls > self.ok:
            raise RuntimeError("weights are gone")
        return np.eye(len(texts), 8, dtype=np.float32)


def test_fallback_unavailable_degrades_to_the_rules(tmp_path: Path) -> None:
    for fb in (SemanticFallback(PlanEmbedder(tmp_path)), SemanticFallback(_BrokenEmbedder())):
        for text in ("Nip into the left lane.", "Slow down, then turn left."):
            result = parse_plan(text, fb)
            assert replace(result, semantic=None) == parse_plan(text)
            assert result.semantic is not None and result.semantic.status == "unavailable"
            assert result.semantic.reason
    broken = SemanticFallback(_BrokenEmbedder())
    parse_plan("Nip into the left lane.", broken)
    parse_plan("Scoot over.", broken)
    assert broken.embedder.calls == 1 and not broken.available  # tried once, not on every plan


def test_fallback_failing_mid_run_is_reported() -> None:
    fb = SemanticFallback(_BrokenEmbedder(ok=1))  # the prototypes embed, the plan does not
    result = parse_plan("Nip into the left lane.", fb)
    assert result.rule == "none" and result.semantic is not None and result.semantic.status == "unavailable"


_FUZZ = st.one_of(st.text(), st.lists(st.sampled_from(_VOCAB), max_size=30).map(" ".join))


class _Failures(logging.Handler):
    """Collects the parser's last-resort exception logs: a fuzz must not reach them either."""

    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.records: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record.getMessage())


_FAILURES = _Failures()
logging.getLogger("covlm_mj.vlm").addHandler(_FAILURES)


@settings(max_examples=100, deadline=None)
@given(_FUZZ)
def test_no_text_raises_with_the_fallback(text: str) -> None:
    for fb in (default_fallback(), SemanticFallback(_BrokenEmbedder(ok=1)), None):
        result = parse_plan(text, fb)
        assert not _FAILURES.records, _FAILURES.records
        assert isinstance(result.meta_action, MetaAction) and result.rule in RULES
        json.dumps(result.to_dict(full=True))
        if result.rule == "semantic_fallback":
            verdict = result.semantic
            assert verdict is not None and verdict.status == "decided" and verdict.scores


# --- covlm vlm parse with the fallback ---------------------------------------------------------------
def test_cli_fallback_scores(fallback: SemanticFallback) -> None:
    code, out = _cli("Nip into the left lane.")
    data = json.loads(out)
    assert code == 0 and data["meta_action"] == "LEFT" and data["rule"] == "semantic_fallback"
    assert data["fallback"]["status"] == "decided"
    assert set(data["fallback"]["scores"]) == {a.name for a in MetaAction}


def test_cli_fallback_unavailable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import covlm_mj.vlm.plan_semantics as semantics

    monkeypatch.setattr(semantics, "default_fallback", lambda: SemanticFallback(PlanEmbedder(tmp_path)))
    code, out = _cli("Nip into the left lane.")
    data = json.loads(out)
    assert code == 0 and data["rule"] == "none" and data["fallback"]["status"] == "unavailable"
