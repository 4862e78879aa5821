"""What every command shares: the consoles, the one-line error, the eval table printers."""

from __future__ import annotations

import os
import sys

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


PRESET_HELP = "paper, fast, seg-image-mix (the best COVLM-RL here), or a YAML file."


def at_least(low: float):
    """A Typer option callback that rejects values below `low`, naming the value given."""

    def check(value):
        if value is not None and value < low:
            raise typer.BadParameter(f"{value} is too small (the minimum is {low})")
        return value

    return check


def print_eval_tables(results: list, episodes: int) -> None:
    """The eval table (one row per run and town) and, when a method has several seeds, the by-method
    table; `eval` and `sweep` both print these, with the rows of metrics.md."""
    from covlm_mj.evaluation.results import group_rows, method_groups, run_rows, stuck_rows

    out_console = console if console.is_terminal else Console(width=240)  # logs, pipes: the table unwrapped

    def show(title: str, header: list[str], rows: list[list[str]]) -> None:
        table = Table(title=title)
        for name in header:
            table.add_column(name, overflow="fold")
        for row in rows:
            table.add_row(*(c.replace(" [", "\n[") for c in row))  # mean, then its CI below it
        out_console.print(table)

    show(f"{episodes} episodes per row: mean [95% CI over episodes]", *run_rows(results))
    header, rows = stuck_rows(results)
    if rows:
        show("why episodes ended stuck (what stood ahead, within 20 m)", header, rows)
    groups = method_groups(results)
    if any(g["seeds"] > 1 for g in groups):
        show("by method: mean [95% CI over training seeds, then episodes]", *group_rows(groups))
