"""`covlm report`: a static HTML report (one folder, opens from disk, no server, no network) of result
folders: the paper's tables with CIs (sortable) and CARLA's leaderboard metrics beside them (DS, RC-LB, IS,
infractions per km), Fig. 4 training curves with seed bands, Fig. 5 eval bars,
the stuck causes, a per-episode table, and recorded episodes whose VLM dialogues follow the video on a
time scrubber. Rendered with Jinja2 from `templates/index.html.j2`; figures are SVG. The same tables are
written as Markdown (`tables.md`), for READMEs and papers."""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2

from covlm_mj.atomic import atomic_write
from covlm_mj.evaluation.leaderboard import driving_score, infraction_penalty
from covlm_mj.evaluation.paper import PAPER_EPISODES, PAPER_TOWN, paper_row
from covlm_mj.evaluation.results import (
    INFRACTIONS_CAPTION,
    LEADERBOARD_CAPTION,
    collision_rows,
    collision_side_rows,
    group_rows,
    infraction_rows,
    leaderboard_rows,
    method_groups,
    run_rows,
    stuck_rows,
)
from covlm_mj.evaluation.rliable_stats import (
    RliableConfig,
    aggregate_rows,
    improvement_rows,
    rliable_summary,
    write_rliable,
)
from covlm_mj.evaluation.runner import scripted_driver
from covlm_mj.evaluation.stats import format_interval
from covlm_mj.report.collect import Clip, Evaluation, ReportInputs, collect, shown_path
from covlm_mj.report.compute import CAPTION as COMPUTE_CAPTION
from covlm_mj.report.compute import compute_rows
from covlm_mj.report.headline import headline
from covlm_mj.report.routes import CAPTION as ROUTES_CAPTION
from covlm_mj.report.routes import route_rows
from covlm_mj.viz.curves import plot_seed_bands
from covlm_mj.viz.eval_plots import METHOD_NAMES, plot_metrics, town_label
from covlm_mj.viz.rliable_plots import plot_aggregates, plot_improvement, plot_profiles
from covlm_mj.viz.video import timeline_path

EPISODE_COLUMNS = (  # (header, episodes.csv column) of the per-episode table
    ("episode", "episode"),
    ("route", "route"),
    ("seed", "seed"),
    ("outcome", "termination_reason"),
    ("route completion", "route_completion"),
    ("distance (m)", "distance_m"),
    ("speed mean (km/h)", "speed_mean"),
    ("steps", "steps"),
)


@dataclass(frozen=True)
class Table:
    """A table for the template: an id, a caption, the header and the rows (cells as text)."""

    id: str
    caption: str
    header: list[str]
    rows: list[list[str]]


def _results(evaluations: Sequence[Evaluation]) -> list[tuple[list[dict[str, Any]], dict[str, Any]]]:
    """(rows, metrics) pairs for the tables: method = the variant label, town = the condition (town plus
    scenario / traffic), so that each (variant, condition) is one row."""
    return [(e.rows, {**e.metrics, "method": e.label, "town": e.condition}) for e in evaluations if e.rows]


def _cell(value: Any) -> str:
    """A per-episode value as table text (numbers to two decimals)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return str(value)
    return str(int(number)) if number.is_integer() else f"{number:.2f}"


def tables(
    inputs: ReportInputs,
    results: Sequence,
    groups: Sequence[dict[str, Any]],
    stats: dict[str, Any] | None = None,
) -> list[Table]:
    """The report's tables, in reading order (`results` from `_results`, `groups` their method_groups,
    `stats` their rliable summary); tables without rows are left out."""
    out = []
    if results:
        out.append(success_table(groups))
        if stats is not None:
            caption = f"rliable across seeds ({stats['metric']}): point [95% stratified-bootstrap CI]"
            out.append(Table("rliable", caption, *aggregate_rows(stats)))
            out.append(Table("improvement", "rliable: probability of improvement", *improvement_rows(stats)))
        out.append(
            Table("methods", "By method: mean [95% CI over seeds, then episodes]", *group_rows(groups))
        )
        out.append(
            Table("runs", "By run: mean [95% CI over episodes]; outcomes as fractions", *run_rows(results))
        )
        out.append(Table("leaderboard", LEADERBOARD_CAPTION, *leaderboard_rows(results)))
        out.append(Table("infractions", INFRACTIONS_CAPTION, *infraction_rows(results)))
        paper = paper_table(inputs.evaluations, groups)
        if paper.rows:
            out.append(paper)
        header, rows = stuck_rows(results)
        if rows:
            out.append(Table("stuck", "Why episodes ended stuck (what stood ahead)", header, rows))
        header, rows = collision_rows(results)
        if rows:
            out.append(Table("collisions", "What the ego hit (collision endings by class)", header, rows))
        header, rows = collision_side_rows(results)
        if rows:
            caption = "Where the ego was hit (collision endings; front: it drove into the object)"
            out.append(Table("collision-sides", caption, header, rows))
    header, rows = route_rows(inputs.evaluations)
    if rows:
        out.append(Table("routes", ROUTES_CAPTION, header, rows))
    if inputs.evaluations:
        out.append(provenance_table(inputs.evaluations))
    header, rows = compute_rows([folder for _, folder in inputs.sources])
    if rows:
        out.append(Table("compute", COMPUTE_CAPTION, header, rows))
    return out


def _commits(commits: Sequence[str | None]) -> str:
    """Short commit ids, oldest first, once each ('unknown' where none was recorded)."""
    return ", ".join(dict.fromkeys(c[:7] if c else "unknown" for c in commits)) or "unknown"


def provenance_table(evaluations: Sequence[Evaluation]) -> Table:
    """Which code trained and which evaluated each run (from provenance.json, metrics.json, sweep.json)."""
    seen: dict[tuple[str, str], list[list[str | None]]] = {}
    for e in evaluations:
        trained, evaluated = seen.setdefault((e.label, e.metrics["run"]), [[], []])
        trained += e.trained_at
        evaluated.append(e.evaluated_at)
    scripted = {(e.label, e.metrics["run"]) for e in evaluations if scripted_driver(e.metrics["run"])}
    rows = [
        [v, r, "- (scripted driver)" if (v, r) in scripted else _commits(t), _commits(ev)]
        for (v, r), (t, ev) in seen.items()
    ]
    header = ["variant", "run", "trained at commit", "evaluated at commit"]
    return Table(
        "provenance", "Where the numbers come from: the code that trained and evaluated", header, rows
    )


def success_table(groups: Sequence[dict[str, Any]]) -> Table:
    """SR [95% CI] with one row per variant and one column per condition (town, scenario, traffic): the
    comparison across towns at a glance."""
    conditions = list(dict.fromkeys(g["town"] for g in groups))
    variants = list(dict.fromkeys(g["method"] for g in groups))
    cells = {(g["method"], g["town"]): format_interval((g["SR"], *g["ci"]["SR"])) for g in groups}
    rows = [[v, *(cells.get((v, c), "") for c in conditions)] for v in variants]
    header = ["variant", *(town_label(c) for c in conditions)]
    return Table("success", "Success rate by condition: SR [95% CI over seeds, then episodes]", header, rows)


PAPER_COLUMNS = ("SR", "RC", "AD", "SM", "CDM", "RM")  # the paper's per-episode comparable metrics


def paper_table(evaluations: Sequence[Evaluation], groups: Sequence[dict[str, Any]]) -> Table:
    """Tables II and III: our rows (every variant of a method the paper reports) on the towns that stand
    for CARLA's Town02 / Town03, each metric beside the paper's (10 episodes, no interval)."""
    methods = {e.label: e.metrics["method"] for e in evaluations}
    header = ["paper town", "our town", "method"]
    header += [f"{c} {who}" for c in PAPER_COLUMNS for who in ("ours", "paper")]
    rows = []
    for g in groups:
        ref = paper_row(g["town"], methods.get(g["method"], ""))
        if ref is None:
            continue
        cells = [PAPER_TOWN[g["town"]], town_label(g["town"]), g["method"]]
        for c in PAPER_COLUMNS:
            cells += [format_interval((g[c], *g["ci"][c])), f"{ref[c]:.2f}"]
        rows.append(cells)
    caption = f"Tables II and III: ours (95% CI) beside the paper's ({PAPER_EPISODES} episodes, no interval)"
    return Table("paper", caption, header, rows)


def episode_table(inputs: ReportInputs, clip_ids: dict[str, str]) -> Table:
    """Every evaluated episode with its outcome, route and CARLA leaderboard IS and DS (computed from the
    row, so old result folders have them too); `clip_ids` maps a video name to its anchor."""
    header = ["variant", "run", "town", *(h for h, _ in EPISODE_COLUMNS), "IS", "DS", "video"]
    rows = []
    for ev in inputs.evaluations:
        for r in ev.rows:
            video = clip_ids.get(Path(r.get("video") or "").name, "")
            cells = [ev.label, ev.metrics["run"], town_label(ev.condition)]
            scores = [f"{infraction_penalty(r):.2f}", f"{driving_score(r):.2f}"]
            rows.append([*cells, *(_cell(r.get(c, "")) for _, c in EPISODE_COLUMNS), *scores, video])
    return Table("episodes", "Every evaluated episode", header, rows)


def figures(
    inputs: ReportInputs, groups: Sequence[dict[str, Any]], out: Path, stats: dict[str, Any] | None = None
) -> list[tuple[str, str]]:
    """Write the SVG figures into out/figures (rliable's from `stats`); returns (caption, path) pairs."""
    made = []
    by_label: dict[str, list[Path]] = {}
    for run in inputs.runs:
        by_label.setdefault(run.label, []).append(run.episodes_csv)
    if by_label:
        path = out / "figures" / "training_curves.svg"
        atomic_write(path, lambda p: plot_seed_bands(by_label, Path(p)), suffix=".svg")
        made.append(
            ("Fig. 4: training curves (mean over seeds, band = min to max)", "figures/training_curves.svg")
        )
    if stats is not None:
        for name, task in stats["tasks"].items():
            path = out / "figures" / f"rliable_{name}.svg"
            atomic_write(path, lambda p, t=task: plot_aggregates(t, stats["metric"], Path(p)), suffix=".svg")
            made.append((f"rliable aggregates across seeds, {name} (bars: 95% CIs)", f"figures/{path.name}"))
        path = out / "figures" / "rliable_profiles.svg"
        atomic_write(path, lambda p: plot_profiles(stats, Path(p)), suffix=".svg")
        made.append(
            (
                "rliable performance profiles: the distribution of per-run scores",
                "figures/rliable_profiles.svg",
            )
        )
        if any(t["improvement"] for t in stats["tasks"].values()):
            path = out / "figures" / "rliable_improvement.svg"
            atomic_write(path, lambda p: plot_improvement(stats, Path(p)), suffix=".svg")
            made.append(
                ("rliable probability of improvement P(X > Y), 95% CIs", "figures/rliable_improvement.svg")
            )
    if groups:
        path = out / "figures" / "eval_bars.svg"
        atomic_write(path, lambda p: plot_metrics(groups, Path(p)), suffix=".svg")
        made.append(("Fig. 5: evaluation metrics, error bars = 95% CIs", "figures/eval_bars.svg"))
    return made


def pick_clips(found: Sequence[Clip], limit: int) -> list[Clip]:
    """Up to `limit` recorded episodes, taken in turn from each (variant, outcome) in the order first
    found, so that a few videos show every method and every way an episode ended before any repeats."""
    groups: dict[tuple[str, str], list[Clip]] = {}
    for clip in found:
        groups.setdefault((clip.label, str(clip.row.get("termination_reason", ""))), []).append(clip)
    picked: list[Clip] = []
    for turn in range(max((len(g) for g in groups.values()), default=0)):
        picked += [g[turn] for g in groups.values() if turn < len(g)]
    return picked[:limit]


def clips(inputs: ReportInputs, out: Path, limit: int) -> list[dict[str, Any]]:
    """Copy up to `limit` recorded episodes (`pick_clips`) into out/videos; their template entries."""
    entries = []
    for k, clip in enumerate(pick_clips(inputs.clips, limit)):
        target = out / "videos" / clip.video.name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(clip.video, target)
        shutil.copyfile(timeline_path(clip.video), timeline_path(target))
        row = clip.row
        title = f"{clip.label}, {clip.run}, {town_label(row.get('town', ''))}, episode {row.get('episode')}"
        entries.append(
            {
                "id": f"clip-{k}",
                "title": title,
                "outcome": row.get("termination_reason", ""),
                "src": f"videos/{target.name}",
                "timeline": clip.timeline,
            }
        )
    return entries


def markdown(title: str, tables: Sequence[Table]) -> str:
    """The tables as GitHub Markdown, each under its caption (pipes in cells escaped)."""
    lines = [f"# {title}", ""]
    for t in tables:
        lines += [f"## {t.caption}", "", "| " + " | ".join(t.header) + " |", "|---" * len(t.header) + "|"]
        lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in t.rows]
        lines.append("")
    return "\n".join(lines)


def render(context: dict[str, Any]) -> str:
    """The page: the package's Jinja2 template filled with `context` (autoescaped)."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("covlm_mj.report", "templates"),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined,
    )
    return env.get_template("index.html.j2").render(**context)


def build_report(
    specs: Sequence[str], out: Path, title: str = "covlm-mj results", videos: int = 6, reps: int = 2000
) -> Path:
    """Read the result folders `specs` (DIR or LABEL=DIR) and write `out/index.html` with its figures and
    videos, `out/tables.md` and, over several seeds, `out/rliable.json` and `.md`; returns the index path.
    Written file by file, the index last, so a stopped build leaves no page that points at missing files."""
    if videos < 0:
        raise ValueError(f"--videos must be >= 0, got {videos}")
    inputs = collect(specs)
    out.mkdir(parents=True, exist_ok=True)
    entries = clips(inputs, out, videos)
    names = {Path(e["src"]).name: e["id"] for e in entries}
    results = _results(inputs.evaluations)
    groups = method_groups(results) if results else []  # the bootstrap, once for tables and figures
    stats = (
        rliable_summary(results, RliableConfig(reps=reps), first=METHOD_NAMES["covlm"]) if results else None
    )
    methods = {e.label: e.metrics["method"] for e in inputs.evaluations}
    context = {
        "title": title,
        "sources": [(label or "", shown_path(folder)) for label, folder in inputs.sources],
        "headline": headline(groups, stats, methods) if groups else None,
        "tables": tables(inputs, results, groups, stats),
        "figures": figures(inputs, groups, out, stats),
        "episodes": episode_table(inputs, names),
        "clips": entries,
    }
    write_rliable(out, stats)  # rliable.json / rliable.md beside tables.md
    text = markdown(title, context["tables"])
    atomic_write(out / "tables.md", lambda p: Path(p).write_text(text, encoding="utf-8"), suffix=".md")
    index = out / "index.html"
    atomic_write(index, lambda p: Path(p).write_text(render(context), encoding="utf-8"), suffix=".html")
    return index
