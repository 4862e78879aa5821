"""Procedural towns: a seeded street grid composed of blocks, in the spirit of MetaDrive's PG maps.

:func:`generate_town_data` lays out a jittered grid of `size` x `size` blocks and composes it from the
block kinds MetaDrive chains: straight roads, curves (bumped roads and rounded outer corners), T and 4-way
junctions (interior roads dropped at random), roundabouts, roads of one or two lanes each way and
construction zones; :mod:`covlm_mj.towns.procedural_scenery` fills the blocks with buildings, parks,
trees, street lights and poles. The result is an ordinary town mapping in the node/road/junction form of
`town02.yaml`, so the network builder makes the lanes and everything downstream works unchanged.

One (style, size, seed) always gives the same town, named `proc_<style>_<seed>` (`_m<size>` appended
for a size other than the style's default). A layout that fails :func:`town_problems` (lane graph not
strongly connected, a lane bending tighter than `MIN_RADIUS_M`, no route) is redrawn from the next
attempt's stream, deterministically.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import networkx as nx
import numpy as np

from covlm_mj.towns.geometry import wrap_angle
from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.procedural_scenery import STYLE_SCENERY, add_scenery
from covlm_mj.towns.routing import NoRouteError, RoutePlanner
from covlm_mj.towns.schema import TownSpec, parse_town_spec

STYLES = ("grid", "suburb", "downtown")
MIN_RADIUS_M = 5.0  # no lane of a generated town bends tighter (the shipped towns' test bound)
MAX_ATTEMPTS = 25
JUNCTION_EXTRA_M = 6.0  # roads stop this far beyond the widest road's half width from a junction's node
NAME_RE = re.compile(r"^proc_(grid|suburb|downtown)_(\d+)(?:_m(\d+))?$")
FAMILY_RE = re.compile(r"^procedural:(grid|suburb|downtown)(?::(\d+))?$")
TRAINING_SEEDS = 10**6  # `procedural:<style>` draws town seeds below this; held-out towns use seeds above


@dataclass(frozen=True)
class LayoutStyle:
    """How a style composes its blocks (probabilities per road, line, corner or town)."""

    size: int  # default blocks per side
    cell_m: tuple[float, float]  # block pitch range (m)
    jitter_m: float  # node displacement (m)
    drop_road: float  # an interior road left out (T-junctions, larger blocks)
    bump: float  # a road gets a smooth sideways curve
    bump_frac: tuple[float, float]  # its amplitude as a fraction of the road's length
    round_corner: float  # an outer corner becomes a quarter-circle road
    two_lane_line: float  # a grid line has two lanes each way
    roundabout: float  # the town has a roundabout at an interior 4-way node
    construction: int  # construction zones (on two-lane roads)
    speed_kmh: tuple[float, float]  # speed limits of one- and two-lane roads
    lane_width: float = 3.5
    sidewalk: float = 2.5


STYLES_CONFIG: dict[str, LayoutStyle] = {
    "grid": LayoutStyle(3, (85.0, 110.0), 5.0, 0.25, 0.15, (0.05, 0.09), 0.25, 0.15, 0.3, 1, (30.0, 40.0)),
    "suburb": LayoutStyle(
        3, (100.0, 130.0), 9.0, 0.3, 0.45, (0.06, 0.11), 0.6, 0.0, 0.5, 0, (30.0, 30.0), sidewalk=2.0
    ),
    "downtown": LayoutStyle(
        3, (80.0, 100.0), 3.0, 0.15, 0.1, (0.04, 0.07), 0.25, 0.5, 0.7, 2, (30.0, 40.0), sidewalk=3.0
    ),
}


@dataclass(frozen=True)
class ProceduralFamily:
    """`procedural:<style>` (a new town per episode, seed drawn below TRAINING_SEEDS) or
    `procedural:<style>:<N>` (a pool of N towns, seeds 0..N-1)."""

    style: str
    pool: int | None = None

    def draw_seed(self, rng: np.random.Generator) -> int:
        """The town seed of an episode, drawn from the episode's generator."""
        return int(rng.integers(self.pool if self.pool is not None else TRAINING_SEEDS))

    def town_name(self, seed: int) -> str:
        """The name of this family's town with this seed."""
        return town_name(self.style, seed)


def parse_family(name: str) -> ProceduralFamily | None:
    """The family a `procedural:<style>[:<N>]` town name stands for, or None for any other name."""
    m = FAMILY_RE.match(str(name))
    if m is None:
        return None
    pool = None if m.group(2) is None else int(m.group(2))
    if pool is not None and pool < 1:
        raise ValueError(f"{name}: a pool needs at least one town (procedural:<style>:<N>, N >= 1)")
    return ProceduralFamily(m.group(1), pool)


def town_name(style: str, seed: int, size: int | None = None) -> str:
    """`proc_<style>_<seed>`, with `_m<size>` when the size is not the style's default."""
    default = STYLES_CONFIG[style].size
    return f"proc_{style}_{seed}" + ("" if size in (None, default) else f"_m{size}")


def parse_name(name: str) -> tuple[str, int, int] | None:
    """(style, seed, size) of a `proc_<style>_<seed>[_m<size>]` name, or None."""
    m = NAME_RE.match(str(name))
    if m is None:
        return None
    style = m.group(1)
    return style, int(m.group(2)), int(m.group(3) or STYLES_CONFIG[style].size)


# --- layout ---------------------------------------------------------------------------------------
Edge = tuple[str, str]


def _node(i: int, j: int) -> str:
    return f"n{i}_{j}"


def _connected(nodes: list[str], edges: set[Edge]) -> bool:
    graph = nx.Graph(list(edges))
    graph.add_nodes_from(nodes)
    return nx.is_connected(graph)


def _bump_via(a: np.ndarray, b: np.ndarray, amp: float) -> list[list[float]]:
    """Points of a smooth sideways bump (offset amp * sin^2(pi t)): it leaves both nodes straight."""
    u = (b - a) / np.linalg.norm(b - a)
    n = np.array([-u[1], u[0]])
    t = np.linspace(0.0, 1.0, 9)[1:-1]
    pts = a + (b - a) * t[:, None] + n * (amp * np.sin(np.pi * t) ** 2)[:, None]
    return [[round(float(x), 2), round(float(y), 2)] for x, y in pts]


def _corner_via(a: np.ndarray, c: np.ndarray, b: np.ndarray) -> list[list[float]]:
    """Points of a quarter-circle-like cubic from a to b with the corner c as its tangents' meeting point."""
    k = 0.55
    p1, p2 = a + k * (c - a), b + k * (c - b)
    t = np.linspace(0.0, 1.0, 11)[1:-1, None]
    pts = (1 - t) ** 3 * a + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * b
    return [[round(float(x), 2), round(float(y), 2)] for x, y in pts]


def _layout(style: str, size: int, rng: np.random.Generator) -> dict[str, Any]:
    """Nodes, roads, junctions and construction zones of one attempt (no scenery yet)."""
    cfg = STYLES_CONFIG[style]
    m = size
    xs = np.r_[0.0, np.cumsum(rng.uniform(*cfg.cell_m, size=m))]
    ys = np.r_[0.0, np.cumsum(rng.uniform(*cfg.cell_m, size=m))]
    nodes = {
        _node(i, j): np.array([xs[i], ys[j]]) + rng.uniform(-cfg.jitter_m, cfg.jitter_m, 2)
        for i in range(m + 1)
        for j in range(m + 1)
    }
    lanes_row = [2 if rng.random() < cfg.two_lane_line else 1 for _ in range(m + 1)]
    lanes_col = [2 if rng.random() < cfg.two_lane_line else 1 for _ in range(m + 1)]
    if cfg.two_lane_line >= 0.5 and max(lanes_row[1:-1] + lanes_col[1:-1]) < 2:
        lanes_row[int(rng.integers(1, m))] = 2  # a downtown has at least one avenue
    lanes: dict[Edge, int] = {}
    for i in range(m + 1):
        for j in range(m + 1):
            if i < m:
                lanes[(_node(i, j), _node(i + 1, j))] = lanes_row[j]
            if j < m:
                lanes[(_node(i, j), _node(i, j + 1))] = lanes_col[i]
    edges = set(lanes)
    interior = [e for e in sorted(edges) if not _on_boundary(e, m)]
    rng.shuffle(interior)
    degree = {n: sum(n in e for e in edges) for n in nodes}
    for e in interior:
        if rng.random() < cfg.drop_road and degree[e[0]] > 2 and degree[e[1]] > 2:
            edges.discard(e)
            if _connected(list(nodes), edges):
                degree[e[0]] -= 1
                degree[e[1]] -= 1
            else:
                edges.add(e)
    junctions = []
    ring_nodes: set[str] = set()
    fours = [n for n in sorted(nodes) if degree[n] == 4]
    if fours and rng.random() < cfg.roundabout:
        centre = np.mean([nodes[n] for n in fours], axis=0)
        node = min(fours, key=lambda n: float(np.linalg.norm(nodes[n] - centre)) + rng.uniform(0, 30))
        junctions.append({"node": node, "type": "roundabout", "radius": round(float(rng.uniform(12, 16)), 1)})
        ring_nodes.add(node)
    roads: list[dict[str, Any]] = []
    corners = {
        (0, 0): (1, 0, 0, 1),
        (m, 0): (m - 1, 0, m, 1),
        (0, m): (1, m, 0, m - 1),
        (m, m): (m - 1, m, m, m - 1),
    }
    removed: set[str] = set()
    for (ci, cj), (ai, aj, bi, bj) in corners.items():
        if rng.random() >= cfg.round_corner:
            continue
        c, a, b = _node(ci, cj), _node(ai, aj), _node(bi, bj)
        if degree[a] < 3 or degree[b] < 3:
            continue
        for e in [e for e in edges if c in e]:
            edges.discard(e)
        removed.add(c)
        n_lanes = min(lanes_row[cj], lanes_col[ci])
        via = _corner_via(nodes[a], nodes[c], nodes[b])
        roads.append(_road(f"r{len(roads)}", a, b, n_lanes, cfg, via))
    for e in sorted(edges):
        via: list[list[float]] = []
        if not (set(e) & ring_nodes) and rng.random() < cfg.bump:
            length = float(np.linalg.norm(nodes[e[1]] - nodes[e[0]]))
            amp = length * rng.uniform(*cfg.bump_frac) * rng.choice([-1.0, 1.0])
            via = _bump_via(nodes[e[0]], nodes[e[1]], amp)
        roads.append(_road(f"r{len(roads)}", e[0], e[1], lanes[e], cfg, via))
    zones = []
    wide = [r for r in roads if r["lanes"][0] == 2 and not r["via"] and not {r["from"], r["to"]} & ring_nodes]
    for k in rng.permutation(len(wide))[: cfg.construction]:
        r = wide[int(k)]
        start = round(float(rng.uniform(8.0, 14.0)), 1)
        zones.append(
            {
                "road": r["id"],
                "start": start,
                "end": round(start + float(rng.uniform(18.0, 28.0)), 1),
                "intrusion": 1.2,
                "direction": str(rng.choice(["forward", "backward"])),
            }
        )
    for node in sorted(n for n in nodes if n not in removed | ring_nodes):
        touching = [r for r in roads if node in (r["from"], r["to"])]
        if len(touching) >= 2:  # wider than the builder's default: turns on >= 5 m at skewed corners
            half = max(r["lanes"][0] for r in touching) * cfg.lane_width
            junctions.append({"node": node, "radius": round(half + JUNCTION_EXTRA_M, 1)})
    return {
        "lane_width": cfg.lane_width,
        "sidewalk_width": cfg.sidewalk,
        "nodes": {
            n: [round(float(p[0]), 2), round(float(p[1]), 2)] for n, p in nodes.items() if n not in removed
        },
        "roads": roads,
        "junctions": junctions,
        "construction_zones": zones,
    }


def _on_boundary(e: Edge, m: int) -> bool:
    (i0, j0), (i1, j1) = (tuple(int(v) for v in n[1:].split("_")) for n in e)
    return (i0 == i1 and i0 in (0, m)) or (j0 == j1 and j0 in (0, m))


def _road(rid: str, a: str, b: str, n_lanes: int, cfg: LayoutStyle, via: list) -> dict[str, Any]:
    speed = cfg.speed_kmh[1] if n_lanes == 2 else cfg.speed_kmh[0]
    return {"id": rid, "from": a, "to": b, "lanes": [n_lanes, n_lanes], "via": via, "speed_limit_kmh": speed}


# --- validity -------------------------------------------------------------------------------------
def min_lane_radius(network: RoadNetwork) -> tuple[float, str]:
    """The tightest bend radius (m) of any lane (on a 1 m resampling) and that lane's key."""
    best, key = np.inf, ""
    for lane in network.lanes:
        line = lane.centerline.resample(1.0)
        turn = np.abs(wrap_angle(np.diff(line.seg_heading)))
        if len(turn):
            k = float((turn / line.seg_len[1:]).max())
            if k > 0 and 1.0 / k < best:
                best, key = 1.0 / k, lane.key
    return float(best), key


def town_problems(network: RoadNetwork, planner: RoutePlanner, route_seed: int = 0) -> list[str]:
    """What makes a town unusable: a lane graph that is not strongly connected, a lane bending tighter
    than MIN_RADIUS_M, or no random route of the env's default length (150-400 m)."""
    problems = []
    if not nx.is_strongly_connected(planner.graph):
        n = nx.number_strongly_connected_components(planner.graph)
        problems.append(f"lane graph not strongly connected ({n} components)")
    radius, key = min_lane_radius(network)
    if radius < MIN_RADIUS_M:
        problems.append(f"lane {key} bends on a {radius:.1f} m radius (< {MIN_RADIUS_M} m)")
    try:
        planner.random_route(np.random.default_rng(route_seed), 150.0, 400.0)
    except NoRouteError as err:
        problems.append(str(err))
    return problems


@dataclass(frozen=True)
class GeneratedTown:
    """A generated town: its mapping (what `covlm towns generate` writes), spec and the attempt used."""

    data: dict[str, Any]
    spec: TownSpec
    attempt: int


def generate_town_data(seed: int, size: int | None = None, style: str = "grid") -> GeneratedTown:
    """The town of (style, size, seed): the first attempt whose layout validates and passes
    :func:`town_problems`. Raises ValueError for a bad style or size, or when every attempt fails."""
    if style not in STYLES:
        raise ValueError(f"unknown style {style!r}; valid styles: {', '.join(STYLES)}")
    size = STYLES_CONFIG[style].size if size is None else size
    if not 2 <= size <= 8:
        raise ValueError(f"size must be 2-8 blocks per side, got {size}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    name = town_name(style, seed, size)
    last = ""
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng([seed, size, STYLES.index(style), attempt])
        data = {
            "name": name,
            "description": f"Procedural {style} town ({size} x {size} blocks), seed {seed}.",
            "seed": int(seed % 2**31),
            **_layout(style, size, rng),
        }
        try:
            spec = parse_town_spec(data, name)
            network = RoadNetwork(spec)
        except ValueError as err:
            last = str(err)
            continue
        problems = town_problems(network, RoutePlanner(network))
        if problems:
            last = "; ".join(problems)
            continue
        data.update(add_scenery(network, STYLE_SCENERY[style], rng))
        return GeneratedTown(data, parse_town_spec(data, name), attempt)
    raise ValueError(f"{name}: no valid layout in {MAX_ATTEMPTS} attempts (last: {last})")
