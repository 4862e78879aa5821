"""The report's first screen: the headline table and the findings, written from the numbers."""

from __future__ import annotations

from covlm_mj.report.headline import (
    difficulty_finding,
    headline,
    improvement_findings,
    paper_findings,
    town_findings,
)


def group(method: str, town: str, sr: float, lo: float, hi: float, seeds: int = 3) -> dict:
    return {"method": method, "town": town, "SR": sr, "ci": {"SR": [lo, hi]}, "seeds": seeds}


GROUPS = [
    group("COVLM-RL", "carla_town02", 0.6, 0.5, 0.7),
    group("RL", "carla_town02", 0.3, 0.2, 0.4),
    group("COVLM-RL", "carla_town03", 0.5, 0.3, 0.7),
    group("RL", "carla_town03", 0.25, 0.1, 0.4),
]
METHODS = {"COVLM-RL": "covlm", "RL": "rl"}


def test_town_findings_name_the_best_and_whether_the_intervals_overlap():
    seen, unseen = town_findings(GROUPS)
    assert seen.startswith("On carla_town02 (seen), COVLM-RL has the highest SR, 0.60 [0.50, 0.70]")
    assert "their SR intervals do not overlap" in seen
    assert "RL's 0.25 [0.10, 0.40]" in unseen and "their SR intervals overlap" in unseen


def test_improvement_findings_decide_only_when_the_interval_excludes_half():
    stats = {
        "tasks": {
            "carla_town02": {"improvement": {"COVLM-RL > RL": [0.9, 0.7, 1.0]}},
            "pooled": {"improvement": {"COVLM-RL > RL": [0.6, 0.3, 0.9]}},
            "x": {"improvement": {"COVLM-RL > RL": [0.1, 0.0, 0.3]}},
        }
    }
    town, pooled, x = improvement_findings(stats)
    assert "P(COVLM-RL > RL) = 0.90 [0.70, 1.00]" in town and "decided: COVLM-RL beats RL" in town
    assert pooled.startswith("rliable, pooled over the towns") and "no comparison is decided" in pooled
    assert "COVLM-RL loses to RL" in x
    assert improvement_findings(None) == []


def test_difficulty_and_paper_findings():
    (difficulty,) = difficulty_finding(GROUPS)
    assert "harder one for every variant, as in the paper" in difficulty
    flipped = [group(g["method"], g["town"], 1 - g["SR"], 0, 1) for g in GROUPS]
    assert "easier one for every variant" in difficulty_finding(flipped)[0]
    covlm, rl = paper_findings(GROUPS, METHODS)  # the paper: COVLM-RL 0.70 / 0.70, RL 0.40 / 0.20
    assert covlm.startswith(
        "COVLM-RL beside the paper's SR (10 episodes): seen 0.60 [0.50, 0.70] against 0.70"
    )
    assert "unseen 0.25 [0.10, 0.40] against 0.20 (inside our interval)" in rl
    assert "seen 0.30 [0.20, 0.40] against 0.40 (inside our interval)" in rl
    assert (
        "(outside our interval)" in paper_findings([group("RL", "carla_town02", 0.9, 0.8, 1.0)], METHODS)[0]
    )


def test_headline_table_has_sr_iqm_and_the_papers_sr_per_town():
    stats = {
        "tasks": {"carla_town03": {"methods": {"COVLM-RL": {"IQM": [0.52, 0.4, 0.6]}}, "improvement": {}}}
    }
    h = headline(GROUPS, stats, METHODS)
    assert h.header == [
        "variant",
        "seeds",
        "SR seen",
        "paper SR seen",
        "SR unseen",
        "IQM unseen",
        "paper SR unseen",
    ]
    assert h.rows[0] == [
        "COVLM-RL",
        "3",
        "0.60 [0.50, 0.70]",
        "0.70",
        "0.50 [0.30, 0.70]",
        "0.52 [0.40, 0.60]",
        "0.70",
    ]
    assert h.rows[1][-2:] == ["", "0.20"]  # no IQM for RL in these stats
    assert len(h.findings) == 2 + 1 + 2  # two towns, the difficulty, two variants beside the paper
