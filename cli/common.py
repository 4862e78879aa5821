"""What every command shares: the consoles, the one-line error, the table printers."""

from __future__ import annotations

import os
import sys
import warnings
from typing import Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

console = Console(soft_wrap=True, width=None if sys.stdout.isatty() else 160)
err_console = Console(stderr=True, soft_wrap=True, highlight=False)
DEBUG_ENV = "COVLM_DEBUG"  # =1: show tracebacks (as --debug does)


def debugging() -> bool:
    """Whether the user asked for tracebacks (--debug or COVLM_DEBUG=1)."""
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


def error_line(message: object) -> None:
    """Print `error: ...` as one line on stderr (newlines in the message folded)."""
    err_console.print(f"[red]error:[/red] {escape(' '.join(str(message).split()))}")


def fail(err: Exception | str, code: int = 2) -> None:
    """Print a one-line error on stderr and exit with status `code` (2: bad input)."""
    error_line(err)
    raise typer.Exit(code)


def command_path(ctx: Any) -> str:
    """`covlm vlm dataset` for a click context of that subcommand, whatever the program was called."""
    names = []
    while ctx.parent is not None:
        names.append(ctx.info_name)
        ctx = ctx.parent
    return " ".join(["covlm", *reversed(names)])


def usage_error(err: typer.TyperException) -> int:
    """Print a usage error (bad option value, unknown option) as one line naming the command's --help;
    returns its exit status."""
    ctx = getattr(err, "ctx", None)
    hint = f" (see {command_path(ctx)} --help)" if ctx is not None else ""
    error_line(f"{err.format_message()}{hint}")
    return getattr(err, "exit_code", 2)


WIDE_OPTION = typer.Option(
    False, "--wide", help="Print each table whole, however wide (default: in parts that fit COLUMNS)."
)
DENSITY_HELP = (
    "Traffic: empty, regular, dense (vehicles and pedestrians: 0, 20, 40), or matched, matched_dense "
    "(the seen town's regular / dense per km of road lane, scaled to the town)."
)
PRESET_HELP = (
    "paper, fast, seg-image-mix (the best COVLM-RL here), stop-mix (the best with the paper's observation), "
    "or a YAML file."
)


def at_least(low: float):
    """A Typer option callback that rejects values below `low`, naming the value given."""

    def check(value):
        if value is not None and value < low:
            raise typer.BadParameter(f"{value} is too small (the minimum is {low})")
        return value

    return check


TABLE_WIDTH = 100  # a table's width where neither COLUMNS nor a terminal says (logs, pipes)
KEY_COLUMNS = 3  # method, run, town: repeated in each part of a table split to fit


def table_width() -> int:
    """The width tables fit: `COLUMNS`, else the terminal's, else TABLE_WIDTH."""
    columns = os.environ.get("COLUMNS", "")
    if columns.isdigit() and int(columns) > 0:
        return int(columns)
    return console.width if console.is_terminal else TABLE_WIDTH


def _natural(cells: list[str], fold_words: bool) -> int:
    """A column's width when no cell is folded: its widest line (`fold_words`: its widest word, the key
    columns wrap at spaces)."""
    parts = (p for c in cells for p in (c.split() if fold_words else c.split("\n")))
    return max((len(p) for p in parts), default=0)


def split_columns(
    header: list[str], rows: list[list[str]], width: int, keys: int = KEY_COLUMNS
) -> list[list[int]]:
    """The column indices of each part of a table that must fit `width` characters: the first `keys`
    columns in every part, the others in order, as many to a part as fit (always at least one)."""
    cells = [[h, *(r[i] for r in rows)] for i, h in enumerate(header)]
    widths = [_natural(c, i < keys) + 3 for i, c in enumerate(cells)]  # padding 2 + one border each
    base = sum(widths[:keys]) + 1
    parts: list[list[int]] = []
    for i in range(keys, len(header)):
        if parts and base + sum(widths[j] for j in parts[-1][keys:]) + widths[i] <= width:
            parts[-1].append(i)
        else:
            parts.append([*range(keys), i])
    return parts or [list(range(len(header)))]


def _show(
    title: str, header: list[str], rows: list[list[str]], wide: bool = False, keys: int = KEY_COLUMNS
) -> None:
    """Print one table of `mean [CI]` cells, each CI on the line below its mean; split into parts that
    fit table_width() (each repeating the first `keys` columns, which wrap at spaces), or whole with
    `wide`."""
    rows = [[c.replace(" [", "\n[") for c in row] for row in rows]  # mean, then its CI below it
    parts = [list(range(len(header)))] if wide else split_columns(header, rows, table_width(), keys)
    out_console = Console(width=10_000 if wide else table_width(), soft_wrap=False)
    key_widths = [_natural([h, *(r[i] for r in rows)], True) for i, h in enumerate(header[:keys])]
    for n, columns in enumerate(parts, 1):
        table = Table(title=title if len(parts) == 1 else f"{title} ({n}/{len(parts)})")
        for i in columns:
            table.add_column(
                header[i], overflow="fold", max_width=None if wide or i >= keys else key_widths[i]
            )
        for row in rows:
            table.add_row(*(row[i] for i in columns))
        out_console.print(table)


def print_leaderboard_tables(results: list, wide: bool = False) -> None:
    """The CARLA leaderboard tables (DS, RC-LB, IS as mean [95% CI]; infractions per km), one row per run
    and town: `eval`, `sweep` and `drive` print them, with the rows of metrics.md."""
    from covlm_mj.evaluation.results import (
        INFRACTIONS_CAPTION,
        LEADERBOARD_CAPTION,
        infraction_rows,
        leaderboard_rows,
    )

    _show(LEADERBOARD_CAPTION, *leaderboard_rows(results), wide=wide)
    _show(INFRACTIONS_CAPTION, *infraction_rows(results), wide=wide)


def print_eval_tables(results: list, episodes: int, wide: bool = False, stats: dict | None = None) -> None:
    """The eval table (one row per run and town), the stuck causes, the by-method table when a method has
    several seeds, rliable's `stats` when given, then the leaderboard tables; `eval` and `sweep` both print
    these, as metrics.md and rliable.md have. Each fits the terminal's width (COLUMNS) in parts, or is
    whole with `wide`."""
    from covlm_mj.evaluation.results import group_rows, method_groups, run_rows, stuck_rows
    from covlm_mj.evaluation.rliable_stats import aggregate_rows, improvement_rows

    _show(f"{episodes} episodes per row: mean [95% CI over episodes]", *run_rows(results), wide=wide)
    header, rows = stuck_rows(results)
    if rows:
        _show("why episodes ended stuck (what stood ahead, within 20 m)", header, rows, wide=wide)
    groups = method_groups(results)
    if any(g["seeds"] > 1 for g in groups):
        title = "by method: mean [95% CI over training seeds, then episodes]"
        _show(title, *group_rows(groups), wide=wide)
    if stats is not None:
        what = f"rliable, {stats['metric']} over runs (training seeds): point [95% stratified-bootstrap CI]"
        _show(what, *aggregate_rows(stats), wide=wide, keys=2)
        _show("rliable: probability of improvement", *improvement_rows(stats), wide=wide, keys=1)
    print_leaderboard_tables(results, wide)


def print_drive_tables(
    policy: str, town: str, summaries: list[dict], metrics: dict, wide: bool = False
) -> None:
    """`covlm drive`'s tables: the paper's metrics and collision rate, then the leaderboard tables."""
    from covlm_mj.env.metrics import METRIC_COLUMNS

    row = [*(f"{metrics[c]:.2f}" for c in METRIC_COLUMNS), f"{metrics['collision_rate']:.2f}"]
    title = f"{policy} on {town}, {len(summaries)} episodes"
    _show(title, [*METRIC_COLUMNS, "collisions"], [row], wide=wide, keys=0)
    print_leaderboard_tables([(summaries, {"method": policy, "run": policy, "town": town, **metrics})], wide)


def print_notes(caught: list[warnings.WarningMessage], category: type[Warning]) -> None:
    """The `category` warnings caught as one `note:` line each (repeats once); the others as Python shows
    them."""
    for note in dict.fromkeys(str(w.message) for w in caught if w.category is category):
        console.print(f"note: {note}")
    for w in caught:
        if w.category is not category:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def print_training_plan(cfg: Any, planned: int, rollout: int, seed: int) -> None:
    """`covlm train`'s first line, and a note when PPO's whole rollouts (`rollout` steps) make the steps
    run (`planned`) differ from those asked (cfg.run.timesteps)."""
    console.print(f"training {cfg.method} on {cfg.env.town} for {planned:,} steps (seed {seed})")
    if planned != cfg.run.timesteps:
        console.print(
            f"note: {cfg.run.timesteps:,} steps asked; PPO trains whole rollouts of {rollout:,} steps "
            f"(ppo.n_steps {cfg.ppo.n_steps} x {cfg.run.n_envs} envs), so it runs {planned:,}"
        )
