"""`covlm report`: a static HTML report of result folders (opens from disk, no server, no network)."""

from __future__ import annotations

from pathlib import Path

import typer

from covlm_mj.cli.common import at_least, console, fail


def report(
    sources: list[str] = typer.Argument(
        ..., help="Result folders (covlm eval --out, covlm sweep --out, run dirs); LABEL=DIR names a variant."
    ),
    out: Path = typer.Option(
        Path("report"), "--out", "-o", help="Folder for index.html, figures and videos."
    ),
    title: str = typer.Option("covlm-mj results", help="The page title."),
    videos: int = typer.Option(
        6,
        help="Recorded episodes to include at most (covlm eval --video-episodes), taken in turn from "
        "each method and outcome.",
    ),
    reps: int = typer.Option(
        2000, callback=at_least(100), help="rliable's bootstrap replicates (fewer: a faster preview)."
    ),
) -> None:
    """Write OUT/index.html: tables with CIs (sortable), Fig. 4 and 5 as SVG, every episode, and videos
    whose VLM dialogues follow a time scrubber."""
    from covlm_mj.report.html import build_report

    try:
        index = build_report(sources, out, title, videos, reps)
    except ValueError as err:
        fail(err)
    console.print(f"wrote {index}")
