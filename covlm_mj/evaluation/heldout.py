"""The generalisation split: `--town heldout` = towns no policy here trains on, each with shipped v2 eval
routes (20 per town; 50 for carla_town03, the unseen town: `--episodes 20` takes the first 20), evaluated
one by one and pooled. The pool leaves the unseen town out: its routes are the unseen town's own eval
routes, so a pool with them would count those episodes twice beside the unseen row.

- Imported CARLA towns (`covlm towns import`, CARLA's MIT licence in `assets/towns/LICENSE-CARLA.txt`):
  Town01, Town03 (also the `unseen` alias) and Town10HD. Town02 is the training (`seen`) town; Town04 and
  Town06 (highway maps of several km) are not shipped.
- Generated towns (`covlm_mj.towns.procedural`), one per style, with seeds 10**6 + k: disjoint from the
  seeds `procedural:<style>` trains on (below 10**6). Their files are shipped, so a later change of the
  generator cannot move their lanes under the eval routes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from covlm_mj.env.metrics import EpisodeSummary, aggregate
from covlm_mj.evaluation.leaderboard import leaderboard_metrics
from covlm_mj.evaluation.results import Result
from covlm_mj.evaluation.runner import SUMMARY_FIELDS
from covlm_mj.evaluation.stats import episode_intervals
from covlm_mj.towns.registry import ALIASES

HELDOUT = "heldout"
HELDOUT_TOWNS = (
    "carla_town01",
    "carla_town03",
    "carla_town10hd",
    "proc_grid_1000000",
    "proc_suburb_1000001",
    "proc_downtown_1000002",
)
POOLED_TOWN = "heldout (pooled, unseen town apart)"


def pooled_towns() -> tuple[str, ...]:
    """The held-out towns the pool takes: all but the unseen town (the `unseen` alias's)."""
    return tuple(t for t in HELDOUT_TOWNS if t != ALIASES["unseen"])


def expand_towns(towns: Sequence[str]) -> list[str]:
    """The towns to evaluate: `heldout` replaced by its towns, each town once, in order."""
    out: list[str] = []
    for town in towns:
        out += list(HELDOUT_TOWNS) if str(town) == HELDOUT else [str(town)]
    return list(dict.fromkeys(out))


def with_pooled(results: list[Result], towns: Sequence[str]) -> list[Result]:
    """`results` plus, when `heldout` was asked for, one pooled result per run over its held-out towns but
    the unseen town (its rows carry `pooled: heldout`, so episodes.csv tells them from the per-town rows)."""
    if HELDOUT not in [str(t) for t in towns]:
        return results
    out, runs = list(results), list(dict.fromkeys(m["run"] for _, m in results))
    for run in runs:
        members = [(rows, m) for rows, m in results if m["run"] == run and m["town"] in pooled_towns()]
        if members:
            out.append(pooled(members))
    return out


def pooled(members: Sequence[Result]) -> Result:
    """One result over several towns' episodes: the paper's metrics and CIs over all of them."""
    rows = [{**r, "pooled": HELDOUT} for member_rows, _ in members for r in member_rows]
    first = members[0][1]
    keep = ("method", "run", "run_dir", "model", "model_is_checkpoint")
    metrics: dict[str, Any] = {k: first[k] for k in keep if k in first}
    metrics["town"] = POOLED_TOWN
    metrics["routes"] = "pooled: " + ", ".join(f"{m['town']} ({len(r)})" for r, m in members)
    metrics.update(aggregate([EpisodeSummary(**{k: r[k] for k in SUMMARY_FIELDS}) for r in rows]))
    for key in ("stuck_causes", "collision_classes"):  # the towns' counts, summed
        counts: dict[str, int] = {}
        for _, m in members:
            for label, n in m.get(key, {}).items():
                counts[label] = counts.get(label, 0) + n
        metrics[key] = counts
    metrics["ci"] = {c: [lo, hi] for c, (_, lo, hi) in episode_intervals(rows).items()}
    metrics["leaderboard"] = leaderboard_metrics(rows)
    return rows, metrics
