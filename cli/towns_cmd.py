"""`covlm towns`: list, draw and import (OpenDRIVE) towns."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from covlm_mj.cli.common import console, fail

towns_app = typer.Typer(help="List, draw and import towns.", no_args_is_help=True)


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
    lanes: Path | None = typer.Option(None, help="Also draw the lane graph (lanes, connectors) to this PNG."),
    lights: str = typer.Option(
        "auto",
        help="Traffic lights to draw: auto (the town's, else by rule), town, rule or off "
        "(the env's --set env.traffic.lights modes).",
    ),
) -> None:
    """Draw a top-down map of a town (lanes, junctions, buildings, parks, traffic lights) to a PNG."""
    import numpy as np

    from covlm_mj.towns.lanegraph import save_lane_graph
    from covlm_mj.towns.mapview import save_map
    from covlm_mj.towns.registry import load_town

    try:
        loaded = load_town(town)
        route = None if route_seed is None else loaded.planner.random_route(np.random.default_rng(route_seed))
        save_map(loaded, out, route=route, lights=lights)
        if lanes is not None:
            save_lane_graph(loaded, lanes)
    except ValueError as err:
        fail(err)
    console.print(f"wrote {out}" + (f" and {lanes}" if lanes is not None else ""))


@towns_app.command("import")
def towns_import(
    xodr: Path = typer.Argument(..., help="OpenDRIVE file (.xodr), e.g. one of CARLA's towns."),
    out: Path = typer.Option(
        ..., "--out", "-o", help="Town file to write (.yaml), e.g. assets/towns/NAME.yaml."
    ),
    name: str | None = typer.Option(None, help="Town name (default: the output file's stem)."),
    seed: int = typer.Option(0, help="Seed of the generated scenery (buildings, trees, poles)."),
    max_speed: float = typer.Option(40.0, "--max-speed", help="Cap on the file's speed limits (km/h)."),
) -> None:
    """Convert an OpenDRIVE map into a town file: lanes, junctions, surfaces and seeded scenery (flat)."""
    from covlm_mj.towns.opendrive.convert import import_xodr

    if out.suffix not in (".yaml", ".yml"):
        fail(f"--out {out}: the town file must end in .yaml or .yml")
    try:
        report = import_xodr(xodr, out, name=name, seed=seed, max_speed_kmh=max_speed)
    except ValueError as err:
        fail(err)
    for line in report.lines():
        console.print(line)
    console.print(f"wrote {out}")


@towns_app.command("generate")
def towns_generate(
    seed: int = typer.Option(..., "--seed", help="Town seed: one seed, style and size always give one town."),
    out: Path = typer.Option(..., "--out", "-o", help="Town file to write (.yaml)."),
    size: int | None = typer.Option(None, "--size", help="Blocks per side, 2-8 (default: the style's, 3)."),
    style: str = typer.Option("grid", "--style", help="grid, suburb or downtown."),
    png: Path | None = typer.Option(None, "--png", help="Also draw the town's map to this PNG."),
) -> None:
    """Compose a procedural town (straights, curves, T and 4-way junctions, roundabouts, 1-2 lanes each
    way, construction zones, buildings, parks, trees, poles) and write it as a town file."""
    from covlm_mj.towns.procedural_io import write_generated

    if out.suffix not in (".yaml", ".yml"):
        fail(f"--out {out}: the town file must end in .yaml or .yml")
    try:
        summary = write_generated(out, seed, size, style)
        if png is not None:
            from covlm_mj.towns.mapview import save_map
            from covlm_mj.towns.registry import load_town

            save_map(load_town(out), png)
    except ValueError as err:
        fail(err)
    console.print(summary)
    console.print(f"wrote {out}" + (f" and {png}" if png is not None else ""))
