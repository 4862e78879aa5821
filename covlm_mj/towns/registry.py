"""Town names, aliases and loading: a town is named (`carla_town02`, alias `seen`) or given as a file path.

Procedural towns need no file: `proc_<style>_<seed>[_m<size>]` is generated on first use (a file of that
name in the town folders wins, which is how the held-out towns are frozen), and `procedural:<style>[:<N>]`
names a family of them (see `covlm_mj.towns.procedural`): `load_town` gives its seed-0 town, the env draws
one per episode (:func:`town_family`)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from covlm_mj.resources import assets_dir
from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.routing import RoutePlanner
from covlm_mj.towns.schema import TownFileError, TownSpec, load_town_spec

TOWNS_DIR = assets_dir("towns")
#: The paper's towns: CARLA's Town02 (training) and Town03 (testing), imported from OpenDRIVE. The hand-made
#: look-alikes town02 / town03 were the aliases until 2026-12-18 (results/README.md: which results used them).
ALIASES = {"seen": "carla_town02", "unseen": "carla_town03"}
TOWN_SUFFIXES = (".yaml", ".yml", ".json", ".xodr")  # .xodr: OpenDRIVE, converted on first use


class UnknownTownError(ValueError):
    """A town name that is neither a shipped town, an alias nor an existing file."""


@dataclass(frozen=True)
class Town:
    """A loaded town: its file, validated spec, road network and route planner."""

    name: str
    path: Path
    spec: TownSpec
    network: RoadNetwork
    planner: RoutePlanner


def town_dirs() -> list[Path]:
    """Folders searched for named towns: `$COVLM_TOWNS_PATH` (os.pathsep-separated) then the shipped ones."""
    extra = [Path(p) for p in os.environ.get("COVLM_TOWNS_PATH", "").split(os.pathsep) if p]
    return [*extra, TOWNS_DIR]


def available_towns() -> dict[str, Path]:
    """Town name -> file, for every town file in :func:`town_dirs` (first folder wins)."""
    found: dict[str, Path] = {}
    for folder in reversed(town_dirs()):
        if folder.is_dir():
            for path in sorted(folder.iterdir()):
                if path.suffix in TOWN_SUFFIXES:
                    found[path.stem] = path
    return dict(sorted(found.items()))


def town_family(name: str | Path):
    """The procedural family (`procedural:<style>[:<N>]`) a town name stands for, or None."""
    from covlm_mj.towns.procedural import parse_family

    return parse_family(str(name))


def _generated_name(text: str, towns: dict[str, Path]) -> str | None:
    """The generated town's name for a procedural family or `proc_*` name without a file, else None."""
    from covlm_mj.towns.procedural import parse_family, parse_name

    family = parse_family(text)
    name = family.town_name(0) if family is not None else text
    return name if name not in towns and parse_name(name) is not None else None


def resolve_town(name_or_path: str | Path) -> Path:
    """The town file for a name, an alias (`seen`, `unseen`) or a path to a user's own town file; a
    generated town without a file (`proc_*`, `procedural:<style>[:<N>]`) resolves to its name as a Path."""
    text = str(name_or_path)
    towns = available_towns()
    name = ALIASES.get(text, text)
    if name in towns:
        return towns[name]
    if _generated_name(name, towns) is not None:
        return Path(name)
    path = Path(text).expanduser()
    if path.suffix in TOWN_SUFFIXES or os.sep in text:
        if path.is_file():
            return path.resolve()
        raise UnknownTownError(f"town file not found: {path}")
    valid = ", ".join([*towns, *(f"{a} (= {t})" for a, t in ALIASES.items())])
    raise UnknownTownError(
        f"unknown town {text!r}; valid names: {valid}, proc_<style>_<seed>, procedural:<style>[:<N>] "
        "(style grid, suburb or downtown); or pass a path to a town file"
    )


@lru_cache(maxsize=16)
def _load(path: Path, mtime: float) -> Town:
    if path.suffix == ".xodr":
        from covlm_mj.towns.opendrive.cache import cached_town_file

        spec = load_town_spec(cached_town_file(path))
    else:
        spec = load_town_spec(path)
    try:
        network = RoadNetwork(spec)
    except ValueError as err:
        raise TownFileError(f"{path}: {err}") from None
    return Town(spec.name, path, spec, network, RoutePlanner(network))


@lru_cache(maxsize=32)
def _generate(name: str) -> Town:
    from covlm_mj.towns.procedural import generate_town_data, parse_name

    style, seed, size = parse_name(name)
    spec = generate_town_data(seed, size, style).spec
    network = RoadNetwork(spec)
    return Town(spec.name, Path(name), spec, network, RoutePlanner(network))


def load_town(name_or_path: str | Path) -> Town:
    """Load (and cache per process) a town by name, alias or path, or generate a procedural one."""
    generated = _generated_name(str(name_or_path), available_towns())
    if generated is not None:
        return _generate(generated)
    path = resolve_town(name_or_path)
    return _load(path, path.stat().st_mtime)
