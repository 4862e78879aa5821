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


PRESET_HELP = "paper, fast, seg-image-mix (the best COVLM-RL here), or a YAML file."


def at_least(low: float):
    """A Typer option callback that rejects values below `low`, naming the value given."""

    def check(value):
        if value is not None and value < low:
            raise typer.BadParameter(f"{value} is too small (the minimum is {low})")
        return value

    return check


def _table_console() -> Console:
    """The console tables go to: the terminal's, else one 240 wide (logs, pipes: the tables unwrapped)."""
    return console if console.is_terminal else Console(width=240)


def _show(out_console: Console, title: str, header: list[str], rows: list[list[str]]) -> None:
    """Print one table of `mean [CI]` cells, each CI on the line below its mean."""
    table = Table(title=title)
    for name in header:
        table.add_column(name, overflow="fold")
    for row in rows:
        table.add_row(*(c.replace(" [", "\n[") for c in row))  # mean, then its CI below it
    out_console.print(table)


def print_leaderboard_tables(results: list) -> None:
    """The CARLA leaderboard tables (DS, RC-LB, IS as mean [95% CI]; infractions per km), one row per run
    and town: `eval`, `sweep` and `drive` print them, with the rows of metrics.md."""
    from covlm_mj.evaluation.results import (
        INFRACTIONS_CAPTION,
        LEADERBOARD_CAPTION,
        infraction_rows,
        leaderboard_rows,
    )

    out_console = _table_console()
    _show(out_console, LEADERBOARD_CAPTION, *leaderboard_rows(results))
    _show(out_console, INFRACTIONS_CAPTION, *infraction_rows(results))


def print_eval_tables(results: list, episodes: int) -> None:
    """The eval table (one row per run and town), the stuck causes, the by-method table when a method has
    several seeds, then the leaderboard tables; `eval` and `sweep` both print these, as metrics.md has."""
    from covlm_mj.evaluation.results import group_rows, method_groups, run_rows, stuck_rows

    out_console = _table_console()
    _show(out_console, f"{episodes} episodes per row: mean [95% CI over episodes]", *run_rows(results))
    header, rows = stuck_rows(results)
    if rows:
        _show(out_console, "why episodes ended stuck (what stood ahead, within 20 m)", header, rows)
    groups = method_groups(results)
    if any(g["seeds"] > 1 for g in groups):
        _show(out_console, "by method: mean [95% CI over training seeds, then episodes]", *group_rows(groups))
    print_leaderboard_tables(results)


def print_drive_tables(policy: str, town: str, summaries: list[dict], metrics: dict) -> None:
    """`covlm drive`'s tables: the paper's metrics and collision rate, then the leaderboard tables."""
    from covlm_mj.env.metrics import METRIC_COLUMNS

    table = Table(*METRIC_COLUMNS, "collisions", title=f"{policy} on {town}, {len(summaries)} episodes")
    table.add_row(*(f"{metrics[c]:.2f}" for c in METRIC_COLUMNS), f"{metrics['collision_rate']:.2f}")
    console.print(table)
    print_leaderboard_tables([(summaries, {"method": policy, "run": policy, "town": town, **metrics})])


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
