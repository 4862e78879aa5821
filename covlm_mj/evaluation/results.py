"""Evaluation results: per-method pooling over seeds, the table cells, and the result files (episodes.csv,
metrics.json, metrics.md, metrics.png); the CLI prints the same rows as metrics.md holds."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from covlm_mj.atomic import atomic_write
from covlm_mj.env.metrics import METRIC_COLUMNS
from covlm_mj.evaluation.leaderboard import INFRACTIONS, LEADERBOARD_COLUMNS, leaderboard_metrics
from covlm_mj.evaluation.stats import bootstrap_settings, format_interval, seed_intervals
from covlm_mj.provenance import provenance
from covlm_mj.viz.eval_plots import plot_metrics, town_label

Result = tuple[list[dict[str, Any]], dict[str, Any]]  # per-episode rows, metrics of one (model, town)
#: Outcome columns beside the paper's table: (header, metrics key); the VLM ones exist for covlm only.
OUTCOME_COLUMNS = (
    ("collisions", "rate_collision"),
    ("off-route", "rate_off_route"),
    ("stuck", "rate_stuck"),
    ("timeouts", "rate_timeout"),
    ("VLM fallbacks", "vlm_fallback_rate"),
    ("agreement", "meta_action_agreement"),
)


def method_groups(results: Sequence[Result]) -> list[dict[str, Any]]:
    """One entry per (method, town): the runs' mean metrics, CIs over seeds then episodes."""
    groups: dict[tuple[str, str], list[Result]] = {}
    for rows, m in results:
        groups.setdefault((m["method"], m["town"]), []).append((rows, m))
    out = []
    for (method, town), members in groups.items():
        intervals = seed_intervals([rows for rows, _ in members])
        entry: dict[str, Any] = {
            "method": method,
            "town": town,
            "runs": [m["run"] for _, m in members],
            "seeds": len(members),
            "episodes": sum(len(rows) for rows, _ in members),
        }
        entry.update({c: v[0] for c, v in intervals.items()})
        entry["ci"] = {c: [v[1], v[2]] for c, v in intervals.items()}
        out.append(entry)
    return out


def outcome_cells(metrics: dict[str, Any]) -> list[str]:
    """Episode-outcome rates (0 when no episode ended so) and, for covlm, the VLM fallback rate and how
    often the policy's action agreed with the meta-action (`-` for methods without guidance)."""
    vlm = "vlm_queries" in metrics
    return [
        f"{metrics.get(key, 0.0):.2f}" if vlm or not key.startswith(("vlm", "meta")) else "-"
        for _, key in OUTCOME_COLUMNS
    ]


def cell(metrics: dict[str, Any], column: str) -> str:
    """`mean [lo, hi]` of one metric."""
    return format_interval((metrics[column], *metrics["ci"][column]))


def run_rows(results: Sequence[Result]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the per-run table: method, run, town, the paper's metrics, the outcomes."""
    header = ["method", "run", "town", *METRIC_COLUMNS, *(h for h, _ in OUTCOME_COLUMNS)]
    rows = [
        [
            m["method"],
            m["run"],
            town_label(m["town"]),
            *(cell(m, c) for c in METRIC_COLUMNS),
            *outcome_cells(m),
        ]
        for _, m in results
    ]
    return header, rows


def cause_rows(results: Sequence[Result], key: str, total: str) -> tuple[list[str], list[list[str]]]:
    """Header and rows of a table of episode endings by cause: per run and town, the count under `total`
    and per label of `metrics[key]` (`stuck_causes`, `collision_classes`); no rows when none ended so."""
    labels = sorted({k for _, m in results for k in m.get(key, {})})
    header = ["method", "run", "town", total, *labels]
    rows = [
        [
            m["method"],
            m["run"],
            town_label(m["town"]),
            str(sum(m[key].values())),
            *(str(m[key].get(k, 0)) for k in labels),
        ]
        for _, m in results
        if m.get(key)
    ]
    return header, rows


def stuck_rows(results: Sequence[Result]) -> tuple[list[str], list[list[str]]]:
    """The stuck-cause table: per run and town, stuck episodes by what stood ahead."""
    return cause_rows(results, "stuck_causes", "stuck")


def collision_rows(results: Sequence[Result]) -> tuple[list[str], list[list[str]]]:
    """The collision table: per run and town, collision endings by the class the ego hit."""
    return cause_rows(results, "collision_classes", "collisions")


def collision_side_rows(results: Sequence[Result]) -> tuple[list[str], list[list[str]]]:
    """Collision endings by where on the ego the contact was (front: it drove into the object)."""
    return cause_rows(results, "collision_sides", "collisions")


#: the per-km table's headers of the leaderboard's infraction types (INFRACTIONS order)
INFRACTION_HEADERS = (
    "ped/km", "veh/km", "layout/km", "red/km", "stop/km", "dev/km", "blocked/km", "timeout/km",
)  # fmt: skip


def leaderboard(result: Result) -> dict[str, Any]:
    """The evaluation's leaderboard metrics: from metrics.json, else computed from its episode rows (result
    folders written before they existed)."""
    rows, metrics = result
    return metrics.get("leaderboard") or leaderboard_metrics(rows)


def leaderboard_rows(results: Sequence[Result]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the CARLA leaderboard table: per run and town, DS, RC-LB and IS as mean [95% CI]
    over episodes, and the km driven (route length x RC-LB, summed)."""
    header = ["method", "run", "town", *(h for h, _ in LEADERBOARD_COLUMNS), "km driven"]
    rows = []
    for result in results:
        m, lb = result[1], leaderboard(result)
        cells = [format_interval((lb[k], *lb["ci"][k])) for _, k in LEADERBOARD_COLUMNS]
        rows.append([m["method"], m["run"], town_label(m["town"]), *cells, f"{lb['km_driven']:.2f}"])
    return header, rows


def infraction_rows(results: Sequence[Result]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the leaderboard's infractions per km driven (count over all episodes / km
    driven), per run and town, and the km driven off-road."""
    header = ["method", "run", "town", *INFRACTION_HEADERS, "off-road km"]
    rows = []
    for result in results:
        m, lb = result[1], leaderboard(result)
        per_km = [f"{lb['per_km'][k]:.2f}" for k in INFRACTIONS]
        rows.append([m["method"], m["run"], town_label(m["town"]), *per_km, f"{lb['offroad_km']:.3f}"])
    return header, rows


def group_rows(groups: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the by-method table (runs of one method pooled over their seeds)."""
    header = ["method", "seeds", "town", *METRIC_COLUMNS]
    rows = [
        [g["method"], str(g["seeds"]), town_label(g["town"]), *(cell(g, c) for c in METRIC_COLUMNS)]
        for g in groups
    ]
    return header, rows


LEADERBOARD_CAPTION = "CARLA leaderboard scores (per episode DS = RC-LB x IS, then the mean [95% CI])"
INFRACTIONS_CAPTION = "CARLA leaderboard infractions per km driven (all episodes' count / km driven)"


def _markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(r) + " |" for r in rows]


def _markdown(results: Sequence[Result], groups: Sequence[dict[str, Any]]) -> str:
    header, rows = run_rows(results)
    metrics_end = 3 + len(METRIC_COLUMNS)
    lines = _markdown_table(header[:metrics_end], [r[:metrics_end] for r in rows])
    if any(g["seeds"] > 1 for g in groups):
        lines += ["", "By method (95% CI over training seeds, then episodes):", ""]
        lines += _markdown_table(*group_rows(groups))
    lines += ["", "Outcomes (fraction of episodes; agreement: fraction of steps):", ""]
    lines += _markdown_table(header[:3] + header[metrics_end:], [r[:3] + r[metrics_end:] for r in rows])
    header, rows = stuck_rows(results)
    if rows:
        lines += ["", "Why episodes ended stuck (episodes; what stood ahead of the ego, within 20 m):", ""]
        lines += _markdown_table(header, rows)
    header, rows = collision_rows(results)
    if rows:
        lines += ["", "What the ego hit (collision endings, by the class of the object):", ""]
        lines += _markdown_table(header, rows)
    header, rows = collision_side_rows(results)
    if rows:
        lines += ["", "Where the ego was hit (collision endings; front: it drove into the object):", ""]
        lines += _markdown_table(header, rows)
    lines += ["", LEADERBOARD_CAPTION + ":", ""]
    lines += _markdown_table(*leaderboard_rows(results))
    lines += ["", INFRACTIONS_CAPTION + ":", ""]
    lines += _markdown_table(*infraction_rows(results))
    note = "Cells: mean [95% percentile-bootstrap CI over episodes]."
    return "\n".join([*lines, "", note]) + "\n"


def write_results(out_dir: Path, results: Sequence[Result]) -> list[Path]:
    """episodes.csv (all episodes of all evaluations), metrics.json, metrics.md and metrics.png, atomically.

    metrics.json holds `evaluations` (one per model and town), `methods` (per method and town, pooled over
    runs) and `bootstrap`; with a single evaluation its metrics are also at the top level."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / n for n in ("episodes.csv", "metrics.json", "metrics.md", "metrics.png")]
    table = [{"run": m["run"], "method": m["method"], **r} for rows, m in results for r in rows]
    fields = list(dict.fromkeys(k for r in table for k in r))

    def write_csv(tmp: str) -> None:
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields, restval="")
            writer.writeheader()
            writer.writerows(table)

    groups = method_groups(results)
    data: dict[str, Any] = {}
    if len(results) == 1:
        data.update(results[0][1])
    data.update(
        {
            "bootstrap": bootstrap_settings(),
            "evaluations": [m for _, m in results],
            "methods": groups,
            "provenance": provenance(),
        }
    )
    atomic_write(paths[0], write_csv)
    atomic_write(paths[1], lambda p: Path(p).write_text(json.dumps(data, indent=2)))
    atomic_write(paths[2], lambda p: Path(p).write_text(_markdown(results, groups)))
    atomic_write(paths[3], lambda p: plot_metrics(groups, Path(p)), suffix=".png")
    return paths
