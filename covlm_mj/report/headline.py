"""The report's first screen: SR and rliable's IQM per variant and town with their CIs, the paper's SR
beside them, and one sentence per finding, each written from the numbers (none is typed in by hand)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from covlm_mj.evaluation.paper import PAPER_EPISODES, paper_row
from covlm_mj.evaluation.rliable_stats import HELDOUT_POOL, IMPROVES, POOLED, interval_text
from covlm_mj.towns.registry import ALIASES
from covlm_mj.viz.eval_plots import town_label


@dataclass(frozen=True)
class Headline:
    """The headline table (as the other tables: header and text rows) and the findings, in order."""

    header: list[str]
    rows: list[list[str]]
    findings: list[str]


def _sr(g: Mapping[str, Any]) -> str:
    return interval_text((g["SR"], *g["ci"]["SR"]))


def _overlap(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    (lo_a, hi_a), (lo_b, hi_b) = a["ci"]["SR"], b["ci"]["SR"]
    return lo_a <= hi_b and lo_b <= hi_a


def town_findings(groups: Sequence[Mapping[str, Any]]) -> list[str]:
    """Per town: the best variant by SR and whether its CI overlaps the runner-up's."""
    out = []
    for town in dict.fromkeys(g["town"] for g in groups):
        ranked = sorted((g for g in groups if g["town"] == town), key=lambda g: -g["SR"])
        if len(ranked) < 2:
            continue
        best, second = ranked[0], ranked[1]
        verdict = (
            "their SR intervals overlap" if _overlap(best, second) else "their SR intervals do not overlap"
        )
        out.append(
            f"On {town_label(town)}, {best['method']} has the highest SR, {_sr(best)} over {best['seeds']} "
            f"seed(s), against {second['method']}'s {_sr(second)}: {verdict}."
        )
    return out


def improvement_findings(stats: Mapping[str, Any] | None) -> list[str]:
    """Per town (and pooled): P(x > y) with its CI and whether the CI excludes 0.5."""
    out = []
    for task, t in (stats or {}).get("tasks", {}).items():
        pairs = t["improvement"]
        if not pairs:
            continue
        parts = [f"P({pair}) = {interval_text(v)}" for pair, v in pairs.items()]
        decided = [pair.split(IMPROVES) for pair, (_, lo, hi) in pairs.items() if lo > 0.5 or hi < 0.5]
        where = {POOLED: "pooled over the towns", HELDOUT_POOL: "over the held-out pool"}.get(
            task, f"on {town_label(task)}"
        )
        if not decided:
            verdict = "every interval includes 0.5, so no comparison is decided"
        else:
            verdict = "decided: " + ", ".join(
                f"{x} {'beats' if pairs[f'{x}{IMPROVES}{y}'][1] > 0.5 else 'loses to'} {y}"
                for x, y in decided
            )
        out.append(f"rliable, {where}: {'; '.join(parts)}; {verdict}.")
    return out


def difficulty_finding(groups: Sequence[Mapping[str, Any]]) -> list[str]:
    """Whether the unseen town is harder (lower SR) than the seen one for each variant evaluated on both."""
    seen, unseen = ALIASES["seen"], ALIASES["unseen"]
    sr = {(g["method"], g["town"]): g["SR"] for g in groups}
    both = [m for m in dict.fromkeys(g["method"] for g in groups) if (m, seen) in sr and (m, unseen) in sr]
    if not both:
        return []
    harder = [m for m in both if sr[(m, unseen)] < sr[(m, seen)]]
    if len(harder) == len(both):
        how = "the unseen town is the harder one for every variant, as in the paper"
    elif not harder:
        how = "the unseen town is the easier one for every variant (in the paper it is the harder one)"
    else:
        how = f"the unseen town is the harder one for {len(harder)} of {len(both)} variants"
    return [f"The seen town ({seen}) against the unseen ({unseen}): {how}."]


def paper_findings(groups: Sequence[Mapping[str, Any]], methods: Mapping[str, str]) -> list[str]:
    """Ours against the paper's SR: a sentence per variant the paper reports, its towns side by side."""
    parts: dict[str, list[str]] = {}
    for g in groups:
        ref = paper_row(g["town"], methods.get(g["method"], ""))
        if ref is not None:
            lo, hi = g["ci"]["SR"]
            where = "inside" if lo <= ref["SR"] <= hi else "outside"
            parts.setdefault(g["method"], []).append(
                f"{short_town(g['town'])} {_sr(g)} against {ref['SR']:.2f} ({where} our interval)"
            )
    return [
        f"{v} beside the paper's SR ({PAPER_EPISODES} episodes): {', '.join(p)}." for v, p in parts.items()
    ]


def short_town(town: str) -> str:
    """`seen` / `unseen` for the aliased towns, else the town's name (the headline's column labels)."""
    return next((alias for alias, name in ALIASES.items() if name == town), town)


def headline(
    groups: Sequence[Mapping[str, Any]], stats: Mapping[str, Any] | None, methods: Mapping[str, str]
) -> Headline:
    """The first screen from the by-method groups (SR with CIs over seeds, then episodes), rliable's
    summary (IQM, P(x > y)) and `methods` (variant label -> method, for the paper's rows)."""
    towns = list(dict.fromkeys(g["town"] for g in groups))
    variants = list(dict.fromkeys(g["method"] for g in groups))
    by_key = {(g["method"], g["town"]): g for g in groups}
    tasks = (stats or {}).get("tasks", {})
    header = ["variant", "seeds"]
    for town in towns:
        header += [f"SR {short_town(town)}"]
        header += [f"IQM {short_town(town)}"] if town in tasks else []
        header += (
            [f"paper SR {short_town(town)}"] if any(paper_row(town, m) for m in methods.values()) else []
        )
    rows = []
    for v in variants:
        row = [v, str(max((g["seeds"] for g in groups if g["method"] == v), default=0))]
        for town in towns:
            g = by_key.get((v, town))
            row.append(_sr(g) if g else "")
            if town in tasks:
                iqm = tasks[town]["methods"].get(v, {}).get("IQM")
                row.append(interval_text(iqm) if iqm else "")
            if any(paper_row(town, m) for m in methods.values()):
                ref = paper_row(town, methods.get(v, ""))
                row.append(f"{ref['SR']:.2f}" if ref else "")
        rows.append(row)
    findings = [
        *town_findings(groups),
        *improvement_findings(stats),
        *difficulty_finding(groups),
        *paper_findings(groups, methods),
    ]
    return Headline(header, rows, findings)
