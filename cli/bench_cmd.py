"""`covlm bench`: argument parsing only; the suite lives in covlm_mj.bench."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from covlm_mj.cli.common import at_least, console, fail


def bench(
    quick: bool = typer.Option(False, help="A ~20-second run: one town, small budgets, one env per run."),
    out: Path = typer.Option(Path("bench.json"), "--out", "-o", help="JSON file to write (atomically)."),
    towns: list[str] = typer.Option([], "--town", help="Towns to measure (repeatable; default per budget)."),
    sections: list[str] = typer.Option(
        [],
        "--section",
        help="Only these: physics, env, render, vlm, train, memory, peers, batched (repeatable).",
    ),
    repeats: int | None = typer.Option(
        None, callback=at_least(1), help="Repeats per figure (median and spread)."
    ),
    markdown: Path | None = typer.Option(None, "--md", help="Also write the table as Markdown here."),
) -> None:
    """Benchmark the testbed: physics floor, env steps/s per sensor mode, overhead ratio, panoramas/s,
    dialogues/s, PPO training steps/s, memory, and highway-env beside it when installed."""
    from covlm_mj.bench.suite import BenchConfig, run_bench, table_rows, write_json, write_markdown

    overrides: dict = {}
    if towns:
        overrides["towns"] = tuple(towns)
    if sections:
        overrides["sections"] = tuple(sections)
    if repeats is not None:
        overrides["repeats"] = repeats
    try:
        cfg = BenchConfig.quick(**overrides) if quick else BenchConfig(**overrides)
    except ValueError as err:
        fail(err)
    result = run_bench(cfg, log=lambda line: console.print(f"[dim]{line}[/dim]"))
    m = result["machine"]
    title = (
        f"{m['cpu']}, {m['cores']} cores, mujoco {m['mujoco']}, torch {m['torch']}, "
        f"GL {m['MUJOCO_GL']} ({m['gl_renderer']}), load {m['load_avg']}"
    )
    table = Table(title=title, caption="median [min-max] over repeats")
    for name in ("section", "what", "figure"):
        table.add_column(name)
    for row in table_rows(result):
        table.add_row(*row)
    console.print(table)
    console.print(f"wrote {write_json(result, out)} ({result['wall_s']} s)")
    if markdown is not None:
        console.print(f"wrote {write_markdown(result, markdown)}")
