"""Evaluation routes as data: a fixed, versioned set of routes per town in `assets/eval_routes/<town>.yaml`.

Each entry names its start and goal by lane key and arc length (keys are stable across processes, lane
indices are not promised to be), the route length it had when generated, the traffic density, an optional
critical-object scenario and the episode seed. Loading validates the file against the town and rebuilds every
`Route` with the town's planner; a key that no longer exists, or a route whose length changed because the
town was edited, is an error naming the file and the entry. The shipped files were generated once with
`python -m covlm_mj.evaluation.routes town02` (and town03) from seeds 10**6 + k, disjoint from training
seeds. The training towns also ship validation routes (`--split validation`, seeds 2 * 10**6 + k), the set
on which settings are chosen so that the eval routes are never tuned on.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from covlm_mj.env.driving_env import EnvConfig
from covlm_mj.resources import assets_dir
from covlm_mj.sim.traffic.config import DENSITY_NAMES
from covlm_mj.towns.network import RoadOption
from covlm_mj.towns.registry import Town, load_town
from covlm_mj.towns.routing import Route, junctions_crossed

ROUTES_DIR = assets_dir("eval_routes")
ROUTES_VERSION = 2  # the current format and selection; v1 files stay readable
READABLE_VERSIONS = (1, 2)
#: v2 keeps only candidate routes that cross at least this many junctions and turn at least this often
#: (v1 took every random route, and the unseen town's came out easier than the seen town's). A town's
#: file records the selection it was made with; town03's was raised to (4, 2), the first of (3, 3),
#: (4, 2) whose route set is at least as hard as town02's on every feature (`route_features`).
V2_SELECTION = {"min_junctions": 3, "min_turns": 2}
ROUTES_SEED = 1_000_000  # evaluation seeds start here: training seeds are small integers
VALIDATION_SEED = 2_000_000  # validation routes: for choosing hyper-parameters, never the eval routes
#: route splits and the seed of their route 0: `test` is the eval set of every table, `validation` the
#: set to choose settings on (the training town's), disjoint from training seeds and from `test`
SPLITS = {"test": ROUTES_SEED, "validation": VALIDATION_SEED}
LENGTH_TOLERANCE_M = 0.05  # a rebuilt route may differ from its stored length by this much (rounding)
ENTRY_KEYS = {"start", "goal", "length_m", "density", "scenario", "seed"}


class EvalRoutesError(ValueError):
    """An eval-routes file that cannot be read, does not validate, or does not fit its town."""


@dataclass(frozen=True)
class EvalRoute:
    """One evaluation episode: the rebuilt route, where it was stored, traffic, scenario and seed."""

    index: int
    route: Route
    start: tuple[str, float]
    goal: tuple[str, float]
    length_m: float
    density: str | None
    scenario: str | None
    seed: int
    name: str | None = None  # a CARLA leaderboard route's id (its file's routes have no other name)


@dataclass(frozen=True)
class EvalRouteSet:
    """All routes of one file, with the file and version they came from."""

    town: str
    version: int
    path: Path | None
    routes: tuple[EvalRoute, ...]
    selection: dict[str, int] | None = None  # v2: the junction and turn minimums the routes were drawn with
    leaderboard: str | None = None  # "1.0" / "2.0" (or "1.0+2.0"): read from a CARLA leaderboard XML file

    def __len__(self) -> int:
        """Number of routes."""
        return len(self.routes)

    @property
    def source(self) -> str:
        """Where the routes came from, for the results: file and version, or 'generated'."""
        where = str(self.path) if self.path is not None else "generated"
        if self.leaderboard is not None:
            return f"{where} (CARLA leaderboard {self.leaderboard} routes)"
        picked = "" if self.selection is None else f", selection {self.selection or 'none'}"
        return f"{where} (v{self.version}{picked})"


def check_split(split: str) -> str:
    """`split` if it names a route split; else a ValueError naming it and the splits."""
    if split not in SPLITS:
        raise ValueError(f"unknown route split {split!r}; valid splits: {', '.join(SPLITS)}")
    return split


def routes_path(town: str, version: int = ROUTES_VERSION, split: str = "test") -> Path:
    """The shipped eval-routes file of a town name, version and split (it may not exist): v1 files are
    `<town>.yaml`, later versions `v<N>/<town>.yaml`, validation routes `validation/<town>.yaml`."""
    if check_split(split) == "validation":
        return ROUTES_DIR / f"validation/{town}.yaml"
    return ROUTES_DIR / (f"{town}.yaml" if version == 1 else f"v{version}/{town}.yaml")


def _selected(town: Town, route: Route, selection: dict[str, int]) -> bool:
    """Whether a candidate route passes a version's selection (junctions crossed, turns)."""
    if not selection:
        return True
    crossed = junctions_crossed(town.network, route)
    turns = sum(option in (RoadOption.LEFT, RoadOption.RIGHT) for _, option in crossed)
    return len(crossed) >= selection["min_junctions"] and turns >= selection["min_turns"]


def generate_entries(
    town: str | Town,
    n: int = 50,
    seed: int = ROUTES_SEED,
    route_length_m: tuple[float, float] | None = None,
    density: str | None = "regular",
    scenario: str | None = None,
    selection: dict[str, int] | None = None,
) -> list[dict[str, Any]]:
    """`n` file entries from the random routes of `default_rng(seed + j)`, j = 0, 1, ..., each with seed
    seed + j, that pass `selection` (default `V2_SELECTION`; {} takes every candidate, as v1 did)."""
    loaded = town if isinstance(town, Town) else load_town(town)
    lo, hi = route_length_m or EnvConfig().route_length_m
    maker = None
    if scenario is not None:
        from covlm_mj.sim.scenarios import make_scenario

        maker = make_scenario(scenario, route_length_m=(lo, hi))
    lanes, entries = loaded.network.lanes, []
    selection = V2_SELECTION if selection is None else selection
    for k in range(100 * n):
        if len(entries) == n:
            break
        rng = np.random.default_rng(seed + k)
        route = maker.plan_route(loaded, rng) if maker is not None else None
        if route is None:
            route = loaded.planner.random_route(rng, lo, hi)
        if not _selected(loaded, route, selection):
            continue
        start = (lanes[route.lane_path[0]].key, round(float(_lane_s(loaded, route, 0)), 3))
        goal = (lanes[route.lane_path[-1]].key, round(float(_lane_s(loaded, route, -1)), 3))
        rebuilt = _plan(loaded, start, goal)
        entries.append(
            {
                "start": {"lane": start[0], "s": start[1]},
                "goal": {"lane": goal[0], "s": goal[1]},
                "length_m": round(rebuilt.length, 3),
                "density": density,
                "scenario": scenario,
                "seed": seed + k,
            }
        )
    return entries


def _lane_s(town: Town, route: Route, end: int) -> float:
    """Arc length on its lane of the route's first (end=0) or last (end=-1) point."""
    lane = town.network.lanes[route.lane_path[end]]
    return lane.centerline.project(route.waypoints[end]).s


def _plan(town: Town, start: tuple[str, float], goal: tuple[str, float]) -> Route:
    """The planner's route between two (lane key, s) points."""
    index = {lane.key: lane.index for lane in town.network.lanes}
    return town.planner.plan((index[start[0]], start[1]), (index[goal[0]], goal[1]))


def generate_eval_routes(
    town: str | Town,
    n: int = 50,
    seed: int = ROUTES_SEED,
    route_length_m: tuple[float, float] | None = None,
    density: str | None = "regular",
    scenario: str | None = None,
    selection: dict[str, int] | None = None,
) -> EvalRouteSet:
    """A route set built in memory exactly as the shipped files were generated (not written anywhere).
    Without an explicit `selection`, a town too small for `V2_SELECTION` gets every candidate route
    (selection {}), which the set's `selection` and `source` then say."""
    loaded = town if isinstance(town, Town) else load_town(town)
    tries = [selection] if selection is not None else [V2_SELECTION, {}]
    for chosen in tries:
        entries = generate_entries(loaded, n, seed, route_length_m, density, scenario, chosen)
        if len(entries) == n:
            data = route_file_data(loaded, entries, seed, chosen)
            return parse_routes(data, loaded, "generated routes", None)
    raise EvalRoutesError(f"{loaded.name}: only {len(entries)} of {n} candidate routes pass {tries[-1]}")


def route_file_data(
    town: Town, entries: list[dict[str, Any]], seed: int, selection: dict[str, int]
) -> dict[str, Any]:
    """The mapping written to an eval-routes file (current version)."""
    return {
        "version": ROUTES_VERSION,
        "town": town.name,
        "generator_seed": seed,
        "selection": dict(selection),
        "routes": entries,
    }


def write_routes(path: Path, data: dict[str, Any]) -> Path:
    """Write an eval-routes file (YAML, one flow-style line per entry)."""
    sel = data.get("selection") or {}
    flags = "".join(f" --{k.replace('_', '-')} {v}" for k, v in sel.items())
    flags += " --split validation" if data.get("generator_seed") == VALIDATION_SEED else ""
    header = (
        f"# Evaluation routes of {data['town']} (format v{data['version']}): generated once by\n"
        f"# `python -m covlm_mj.evaluation.routes {data['town']}{flags}`; committed data, do not edit.\n"
    )
    routes = "".join(
        "  - " + yaml.safe_dump(e, default_flow_style=True, sort_keys=False, width=1000).strip() + "\n"
        for e in data["routes"]
    )
    head = {k: v for k, v in data.items() if k != "routes"}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + yaml.safe_dump(head, sort_keys=False) + "routes:\n" + routes)
    return path


def yaml_problem(err: yaml.YAMLError) -> str:
    """A YAML error in one line: the problem and where it is."""
    mark, problem = getattr(err, "problem_mark", None), getattr(err, "problem", None)
    text = problem or " ".join(str(err).split())
    return f"{text} at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else text


def _read(path: Path) -> Any:
    """The parsed YAML of an eval-routes file."""
    try:
        return yaml.safe_load(path.read_text())
    except OSError as err:
        raise EvalRoutesError(f"{path}: cannot read eval routes ({err.strerror})") from None
    except yaml.YAMLError as err:
        raise EvalRoutesError(f"{path}: not valid YAML ({yaml_problem(err)})") from None


def routes_town(path: Path | str) -> str | None:
    """The town an eval-routes file is for (its `town` key), or None when it has none."""
    data = _read(Path(path))
    return data.get("town") if isinstance(data, dict) else None


def load_eval_routes(town: str | Town, path: Path | str | None = None) -> EvalRouteSet:
    """The validated route set of `town` from `path` (default: its shipped file), routes rebuilt."""
    loaded = town if isinstance(town, Town) else load_town(town)
    path = Path(path) if path is not None else routes_path(loaded.name)
    return parse_routes(_read(path), loaded, source=str(path), path=path)


def parse_routes(data: Any, town: Town, source: str, path: Path | None) -> EvalRouteSet:
    """Validate an eval-routes mapping against `town` and rebuild its routes."""
    if not isinstance(data, dict) or not isinstance(data.get("routes"), list):
        raise EvalRoutesError(f"{source}: expected a mapping with version, town and a list of routes")
    if data.get("version") not in READABLE_VERSIONS:
        readable = ", ".join(f"v{v}" for v in READABLE_VERSIONS)
        raise EvalRoutesError(f"{source}: version {data.get('version')!r}, this code reads {readable}")
    if data.get("town") != town.name:
        raise EvalRoutesError(f"{source}: routes of town {data.get('town')!r}, not of {town.name!r}")
    if not data["routes"]:
        raise EvalRoutesError(f"{source}: no routes")
    lanes = {lane.key: lane for lane in town.network.lanes}
    routes = [_parse_entry(e, k, lanes, town, source) for k, e in enumerate(data["routes"])]
    selection = data.get("selection")
    return EvalRouteSet(town.name, int(data["version"]), path, tuple(routes), selection)


def _parse_entry(entry: Any, k: int, lanes: dict, town: Town, source: str) -> EvalRoute:
    """One validated entry with its rebuilt route."""
    where = f"{source}: route {k}"
    if not isinstance(entry, dict) or set(entry) != ENTRY_KEYS:
        got = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
        raise EvalRoutesError(f"{where}: expected keys {sorted(ENTRY_KEYS)}, got {got}")
    ends = []
    for name in ("start", "goal"):
        point = entry[name]
        if not isinstance(point, dict) or set(point) != {"lane", "s"}:
            raise EvalRoutesError(f"{where}: {name} must be {{lane: <key>, s: <m>}}, got {point!r}")
        key, s = point["lane"], point["s"]
        if key not in lanes:
            raise EvalRoutesError(f"{where}: {name} lane {key!r} does not exist in town {town.name!r}")
        if not isinstance(s, (int, float)) or not 0.0 <= s <= lanes[key].length:
            length = lanes[key].length
            raise EvalRoutesError(f"{where}: {name} s={s!r} is not within lane {key!r} (0-{length:.1f} m)")
        ends.append((str(key), float(s)))
    density, scenario, seed = entry["density"], entry["scenario"], entry["seed"]
    if density is not None and density not in DENSITY_NAMES:
        raise EvalRoutesError(
            f"{where}: density {density!r} is not one of {', '.join(DENSITY_NAMES)} or null"
        )
    if scenario is not None and not known_scenario(scenario):
        raise EvalRoutesError(
            f"{where}: scenario {scenario!r} is neither a registered scenario, a preset nor a file"
        )
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise EvalRoutesError(f"{where}: seed must be an integer >= 0, got {seed!r}")
    try:
        route = _plan(town, ends[0], ends[1])
    except ValueError as err:
        raise EvalRoutesError(f"{where}: {err}") from None
    stored = entry["length_m"]
    if not isinstance(stored, (int, float)) or not math.isclose(
        route.length, stored, abs_tol=LENGTH_TOLERANCE_M
    ):
        raise EvalRoutesError(
            f"{where}: the rebuilt route is {route.length:.2f} m long, the file says {stored!r} m "
            f"(was the town edited? regenerate with `python -m covlm_mj.evaluation.routes {town.name}`)"
        )
    return EvalRoute(k, route, ends[0], ends[1], float(stored), density, scenario, seed)


def known_scenario(spec: Any) -> bool:
    """Whether `spec` names a registered scenario or preset, or a scenario file."""
    """Whether `make_scenario` can build this spec: a registered name, a preset or a YAML file[:preset]."""
    from covlm_mj.sim.scenarios import available_scenarios

    if not isinstance(spec, str):
        return False
    return spec in available_scenarios() or Path(spec).is_file() or Path(spec.rpartition(":")[0]).is_file()


def main(argv: list[str] | None = None) -> int:
    """`python -m covlm_mj.evaluation.routes TOWN`: write the town's eval-routes file (once)."""
    p = argparse.ArgumentParser(description=main.__doc__)
    p.add_argument("town", help="town name or alias")
    p.add_argument("-n", type=int, default=50, help="number of routes (default 50)")
    p.add_argument("--split", default="test", choices=list(SPLITS), help="which set (seed and folder)")
    p.add_argument("--seed", type=int, default=None, help="seed of route 0 (default: the split's)")
    p.add_argument("--density", default="regular", help="traffic density of every entry")
    p.add_argument("--out", type=Path, default=None, help="file to write (default: the shipped one)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.add_argument("--min-junctions", type=int, default=V2_SELECTION["min_junctions"])
    p.add_argument("--min-turns", type=int, default=V2_SELECTION["min_turns"])
    args = p.parse_args(argv)
    town = load_town(args.town)
    seed = SPLITS[args.split] if args.seed is None else args.seed
    out = args.out or routes_path(town.name, split=args.split)
    if out.exists() and not args.force:
        print(f"{out} exists: the eval routes are versioned data; pass --force to replace them")
        return 1
    selection = {"min_junctions": args.min_junctions, "min_turns": args.min_turns}
    entries = generate_entries(town, args.n, seed, None, args.density, None, selection)
    write_routes(out, route_file_data(town, entries, seed, selection))
    print(f"wrote {out}: {len(load_eval_routes(town, out))} routes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
