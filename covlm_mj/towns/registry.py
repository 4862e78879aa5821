"""Town names, aliases and loading: a town is named (`town02`, alias `seen`) or given as a file path."""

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
ALIASES = {"seen": "town02", "unseen": "town03"}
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


def resolve_town(name_or_path: str | Path) -> Path:
    """The town file for a name, an alias (`seen`, `unseen`) or a path to a user's own town file."""
    text = str(name_or_path)
    towns = available_towns()
    name = ALIASES.get(text, text)
    if name in towns:
        return towns[name]
    path = Path(text).expanduser()
    if path.suffix in TOWN_SUFFIXES or os.sep in text:
        if path.is_file():
            return path.resolve()
        raise UnknownTownError(f"town file not found: {path}")
    valid = ", ".join([*towns, *(f"{a} (= {t})" for a, t in ALIASES.items())])
    raise UnknownTownError(f"unknown town {text!r}; valid names: {valid}; or pass a path to a town file")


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


def load_town(name_or_path: str | Path) -> Town:
    """Load (and cache per process) a town by name, alias or path."""
    path = resolve_town(name_or_path)
    return _load(path, path.stat().st_mtime)
