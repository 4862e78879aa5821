"""The `covlm` command line: it parses arguments and calls the library, nothing more."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(help="COVLM-RL on a MuJoCo driving testbed.", no_args_is_help=True, add_completion=False)
towns_app = typer.Typer(help="List and draw towns.", no_args_is_help=True)
app.add_typer(towns_app, name="towns")
console = Console(soft_wrap=True)


def _fail(err: Exception) -> None:
    """Print a one-line error and exit with status 2."""
    console.print(f"[red]error:[/red] {err}", highlight=False)
    raise typer.Exit(2)


@towns_app.command("list")
def towns_list() -> None:
    """List the named towns (and aliases) with their size and junctions."""
    from covlm_mj.towns.registry import ALIASES, available_towns, load_town

    table = Table("town", "alias", "size (m)", "lanes", "junctions", "file")
    for name, path in available_towns().items():
        try:
            town = load_town(path)
        except ValueError as err:
            table.add_row(name, "", "", "", f"[red]{err}[/red]", str(path))
            continue
        xmin, ymin, xmax, ymax = town.network.bounds()
        kinds: dict[str, int] = {}
        for j in town.network.junctions.values():
            kinds[j.kind] = kinds.get(j.kind, 0) + 1
        alias = ", ".join(a for a, t in ALIASES.items() if t == name)
        junctions = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()) if k not in ("bend", "dead_end"))
        size = f"{xmax - xmin:.0f} x {ymax - ymin:.0f}"
        table.add_row(name, alias, size, str(len(town.network.lanes)), junctions, str(path))
    console.print(table)


@towns_app.command("show")
def towns_show(
    town: str = typer.Argument(..., help="Town name, alias (seen/unseen) or path to a town file."),
    out: Path = typer.Option(Path("map.png"), "--out", "-o", help="PNG file to write."),
    route_seed: int | None = typer.Option(None, help="Also draw a random route drawn with this seed."),
) -> None:
    """Draw a top-down map of a town (lanes, junctions, buildings, parks) to a PNG."""
    import numpy as np

    from covlm_mj.towns.mapview import save_map
    from covlm_mj.towns.registry import load_town

    try:
        loaded = load_town(town)
        route = None if route_seed is None else loaded.planner.random_route(np.random.default_rng(route_seed))
        save_map(loaded, out, route=route)
    except ValueError as err:
        _fail(err)
    console.print(f"wrote {out}")


@app.command()
def drive(
    town: str = typer.Option("seen", help="Town name, alias (seen/unseen) or path to a town file."),
    episodes: int = typer.Option(5, min=1, help="Number of episodes."),
    seed: int = typer.Option(0, help="Seed of the first episode (episode k uses seed + k)."),
    density: str = typer.Option(
        "empty", help="Traffic: empty, regular or dense (the driver ignores traffic)."
    ),
    out: Path | None = typer.Option(None, help="Write the per-episode summaries and the aggregate as JSON."),
) -> None:
    """Drive random routes with the scripted pure-pursuit agent and print the paper's metrics."""
    from covlm_mj.agents.rollout import run_episodes
    from covlm_mj.env.metrics import METRIC_COLUMNS

    try:
        summaries, metrics = run_episodes(town, episodes, seed, progress=True, density=density)
    except ValueError as err:
        _fail(err)
    table = Table(*METRIC_COLUMNS, "collisions", title=f"pure pursuit on {town}, {episodes} episodes")
    table.add_row(*(f"{metrics[c]:.2f}" for c in METRIC_COLUMNS), f"{metrics['collision_rate']:.2f}")
    console.print(table)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"episodes": summaries, "metrics": metrics}, indent=2))
        console.print(f"wrote {out}")


if __name__ == "__main__":
    app()
