"""`covlm doctor`: argument parsing and printing only; the checks live in covlm_mj.bench.doctor."""

from __future__ import annotations

from typing import TYPE_CHECKING

import typer

from covlm_mj.cli.common import console, fail

if TYPE_CHECKING:
    from covlm_mj.bench.doctor import Check, Report

_TITLES = {
    "packages": "packages",
    "gl": "GL backends (each probed in its own process)",
    "environment": "environment",
    "embedder": "plan embedder (offline)",
}


def _status(check: Check) -> str:
    if check.ok:
        return "[green]ok  [/green]"
    return "[red]FAIL[/red]" if check.required else "[yellow]warn[/yellow]"


def _print_report(report: Report) -> None:
    """One line per check (installed packages on one line), a fix line under each failure, the verdict."""
    for section, title in _TITLES.items():
        checks = [c for c in report.checks if c.section == section]
        if not checks:
            continue
        console.print(f"[bold]{title}[/bold]", highlight=False)
        if section == "packages":
            console.print("  " + ", ".join(f"{c.name} {c.detail}" for c in checks if c.ok), highlight=False)
            checks = [c for c in checks if not c.ok]
        for c in checks:
            selected = " (selected)" if section == "gl" and c.name == report.backend else ""
            console.print(f"  {_status(c)}  {c.name}{selected}: {c.detail}", highlight=False)
            if c.fix:
                console.print(f"        {'tip' if c.ok else 'fix'}: {c.fix}", highlight=False)
    failed = [c.name for c in report.checks if c.required and not c.ok]
    if failed:
        console.print(f"[red]not ready:[/red] {', '.join(failed)} failed (fix lines above)", highlight=False)
    else:
        console.print(f"[green]ready:[/green] renders with {report.backend}", highlight=False)


def doctor(
    json_out: bool = typer.Option(False, "--json", help="Print the report as JSON (machine-readable)."),
    embedder: bool = typer.Option(
        True, "--embedder/--no-embedder", help="Also load the MiniLM plan embedder offline (~10 s)."
    ),
) -> None:
    """Check this machine: package versions, which GL backends make a context (with the GL renderer),
    MUJOCO_GL/PYOPENGL_PLATFORM, torch threads and the offline MiniLM weights; one fix line per failure.
    Exit status 0 when the selected backend (MUJOCO_GL, default egl) and every required check work, else 1."""
    from covlm_mj.bench.doctor import run_doctor

    try:
        report = run_doctor(embedder=embedder)
    except (OSError, ValueError) as err:
        fail(err)
    if json_out:
        print(report.to_json())
    else:
        _print_report(report)
    raise typer.Exit(0 if report.ok else 1)
