"""What every command shares: the console, the one-line error, the eval table printers."""

from __future__ import annotations

import sys

import typer
from rich.console import Console
from rich.table import Table

console = Console(soft_wrap=True, width=None if sys.stdout.isatty() else 160)


def fail(err: Exception) -> None:
    """Print a one-line error and exit with status 2."""
    console.print(f"[red]error:[/red] {err}", highlight=False)
    raise typer.Exit(2)


def print_eval_tables(results: list, episodes: int) -> None:
    """The eval table (one row per run and town) and, when a method has several seeds, the by-method
    table; `eval` and `sweep` both print these."""
    from covlm_mj.agents.eval_plots import town_label
    from covlm_mj.agents.evaluate import OUTCOME_COLUMNS, cell, method_groups, outcome_cells
    from covlm_mj.env.metrics import METRIC_COLUMNS

    def two_lines(m: dict, column: str) -> str:
        return cell(m, column).replace(" [", "\n[")  # mean, then its CI below it

    out_console = console if console.is_terminal else Console(width=240)  # logs, pipes: the table unwrapped

    table = Table(title=f"{episodes} episodes per row: mean [95% CI over episodes]")
    for name in ("method", "run", "town", *METRIC_COLUMNS, *(h for h, _ in OUTCOME_COLUMNS)):
        table.add_column(name, overflow="fold")
    for _, m in results:
        cells = [two_lines(m, c) for c in METRIC_COLUMNS]
        table.add_row(m["method"], m["run"], town_label(m["town"]), *cells, *outcome_cells(m))
    out_console.print(table)
    groups = method_groups(results)
    if any(g["seeds"] > 1 for g in groups):
        table = Table(title="by method: mean [95% CI over training seeds, then episodes]")
        for name in ("method", "seeds", "town", *METRIC_COLUMNS):
            table.add_column(name, overflow="fold")
        for g in groups:
            cells = [two_lines(g, c) for c in METRIC_COLUMNS]
            table.add_row(g["method"], str(g["seeds"]), town_label(g["town"]), *cells)
        out_console.print(table)
