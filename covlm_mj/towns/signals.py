"""A town's traffic lights as arrays: which lanes each light guards, its controller's phases and timings.

A *controller* is a signalised junction (CARLA's traffic-light group). Its phases get green one after
another: green, then yellow, then an all-red clearance, then the next phase. A *light* (a signal head)
is green in one phase of its controller and guards the entry of some lanes: a vehicle must not enter a
guarded lane while its light is red (the lane's start is the stop line). Each light is drawn twice: beside
its stop line and, as a repeater showing the same state, across the junction, where a car waiting at the
line still sees it. The plan is static; the state
at a time comes from `head_states`, given per-controller offsets drawn from the episode's seed.

Where the lights come from (`SignalMode`):
- ``town``: the town file's `signal_controllers` / `signals` (imported from OpenDRIVE, or hand-written);
- ``rule``: lights placed by a rule at every junction where three or four roads enter (not roundabouts,
  nor the larger junctions that are roundabouts or ramps in imported maps): one phase per entering road,
  in counter-clockwise order around the junction, CARLA's default timings (10 s green, 3 s yellow, 2 s
  all red);
- ``auto``: the town's lights where it has any, else the rule;
- ``off``: no lights.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from covlm_mj.towns.network import Lane, RoadNetwork
from covlm_mj.towns.schema import SignalControllerSpec, SignalSpec

SignalMode = Literal["auto", "town", "rule", "off"]
SIGNAL_MODES: tuple[str, ...] = ("auto", "town", "rule", "off")
GREEN, YELLOW, RED = 0, 1, 2
STATE_NAMES = ("green", "yellow", "red")
RULE_APPROACHES = (3, 4)  # the rule signalises junctions where three or four roads enter
HEAD_SIDE_OFFSET_M = 1.2  # a drawn light stands this far right of its lane's edge


@dataclass(frozen=True, eq=False)
class SignalPlan:
    """The lights of a town: controller timings (C,), heads (H,) and the head guarding each lane."""

    source: str  # "town", "rule" or "off"
    controller_ids: tuple[str, ...]
    green_s: np.ndarray  # (C,)
    yellow_s: np.ndarray  # (C,)
    all_red_s: np.ndarray  # (C,)
    fixed_offset_s: np.ndarray  # (C,) NaN: drawn per episode
    n_phases: np.ndarray  # (C,) int
    head_ids: tuple[str, ...]
    head_controller: np.ndarray  # (H,) int
    head_phase: np.ndarray  # (H,) int
    head_xy: np.ndarray  # (H, 2) where the light stands
    head_heading: np.ndarray  # (H,) the direction it faces (rad)
    far_xy: np.ndarray  # (H, 2) its repeater across the junction (seen from the stop line)
    far_heading: np.ndarray  # (H,)
    head_lanes: tuple[tuple[int, ...], ...]  # lanes each head guards
    lane_head: np.ndarray  # (n_lanes,) the head guarding each lane's entry, -1 if none

    @property
    def n_heads(self) -> int:
        """Number of lights."""
        return len(self.head_ids)

    @property
    def cycle_s(self) -> np.ndarray:
        """(C,) the length of each controller's cycle."""
        return self.n_phases * (self.green_s + self.yellow_s + self.all_red_s)

    def draw_offsets(self, rng: np.random.Generator) -> np.ndarray:
        """(C,) cycle offsets for an episode: the fixed ones, the others uniform over the cycle."""
        if not len(self.controller_ids):
            return np.zeros(0)
        drawn = rng.uniform(0.0, 1.0, len(self.controller_ids)) * self.cycle_s
        return np.where(np.isnan(self.fixed_offset_s), drawn, self.fixed_offset_s)

    def head_states(self, time_s: float, offsets: np.ndarray) -> np.ndarray:
        """(H,) uint8 state of each light (GREEN, YELLOW, RED) at `time_s`."""
        slot = self.green_s + self.yellow_s + self.all_red_s
        t = np.mod(time_s + offsets, self.cycle_s)
        phase = np.floor(t / slot).astype(np.int64)
        within = t - phase * slot
        c = self.head_controller
        active = self.head_phase == phase[c]
        state = np.where(
            within[c] < self.green_s[c], GREEN, np.where(within[c] < (slot - self.all_red_s)[c], YELLOW, RED)
        )
        return np.where(active, state, RED).astype(np.uint8)

    def next_change_s(self, time_s: float, offsets: np.ndarray) -> float:
        """The earliest time after `time_s` at which some light changes (inf without lights)."""
        if not len(self.controller_ids):
            return math.inf
        slot = self.green_s + self.yellow_s + self.all_red_s
        t = np.mod(time_s + offsets, slot)
        bounds = np.stack([self.green_s, self.green_s + self.yellow_s, slot], axis=1)
        ahead = np.where(bounds > t[:, None] + 1e-9, bounds - t[:, None], bounds + slot[:, None] - t[:, None])
        return float(time_s + ahead.min())


def no_signals(network: RoadNetwork) -> SignalPlan:
    """The empty plan (mode ``off``, or a town without junctions)."""
    z = np.zeros(0)
    i0, xy0 = np.zeros(0, np.int64), np.zeros((0, 2))
    return SignalPlan(
        "off", (), z, z, z, z, i0, (), i0, i0, xy0, z, xy0, z, (), np.full(len(network.lanes), -1, np.int64),
    )  # fmt: skip


@lru_cache(maxsize=16)
def signal_plan(network: RoadNetwork, mode: str = "auto") -> SignalPlan:
    """The (cached) lights of `network` in `mode` (see the module docstring)."""
    if mode not in SIGNAL_MODES:
        raise ValueError(f"unknown traffic-light mode {mode!r}; allowed: {', '.join(SIGNAL_MODES)}")
    spec = network.spec
    if mode == "off" or (mode == "town" and not spec.signals):
        return no_signals(network)
    if mode == "town" or (mode == "auto" and spec.signals):
        return _from_town(network, spec.signal_controllers, spec.signals)
    return _by_rule(network)


def _from_town(
    network: RoadNetwork, controllers: tuple[SignalControllerSpec, ...], signals: tuple[SignalSpec, ...]
) -> SignalPlan:
    """The plan written in the town file; an unknown lane key is a one-line error naming the light."""
    keys = {ln.key: ln.index for ln in network.lanes}
    cidx = {c.id: k for k, c in enumerate(controllers)}
    heads: list[tuple[str, int, int, tuple[int, ...], np.ndarray, float]] = []
    for sig in signals:
        missing = [k for k in sig.lanes if k not in keys]
        if missing:
            raise ValueError(
                f"{network.spec.name}: signal {sig.id!r} guards lane {missing[0]!r}, which is not a lane of "
                "the town (lane keys are '<lane road>:<lane id>', e.g. a junction's connecting lane)"
            )
        lanes = tuple(keys[k] for k in sig.lanes)
        xy, heading = _default_pose(network.lanes[lanes[0]])
        if sig.at is not None:
            xy = np.array(sig.at, float)
        if sig.heading_deg is not None:
            heading = math.radians(sig.heading_deg)
        heads.append((sig.id, cidx[sig.controller], sig.phase, lanes, xy, heading))
    used = sorted({h[1] for h in heads})
    n_phases = np.ones(len(controllers), np.int64)
    for h in heads:
        n_phases[h[1]] = max(n_phases[h[1]], h[2] + 1)
    return _plan("town", network, list(controllers), n_phases, heads, used)


def _by_rule(network: RoadNetwork) -> SignalPlan:
    """Lights at every junction with RULE_APPROACHES entering roads: one phase per road."""
    by_junction: dict[str, dict[str, list[int]]] = {}
    for lane in network.lanes:
        if lane.kind != "connector" or lane.junction is None:
            continue
        for p in lane.predecessors:
            if network.lanes[p].kind != "road":
                continue  # a connector after a connector: inside the junction, no light
            approach = _approach(network, network.lanes[p])
            by_junction.setdefault(lane.junction, {}).setdefault(approach, []).append(lane.index)
    controllers, heads, n_phases = [], [], []
    for jid in sorted(by_junction):
        junction = network.junctions.get(jid)
        approaches = by_junction[jid]
        if (junction is not None and junction.kind == "roundabout") or len(approaches) not in RULE_APPROACHES:
            continue
        center = np.mean(
            [network.lanes[c].centerline.points[0] for cs in approaches.values() for c in cs], axis=0
        )

        c = len(controllers)
        controllers.append(SignalControllerSpec(id=f"rule:{jid}"))
        ordered = sorted(approaches.items(), key=lambda item, o=center: _bearing(network, item[1][0], o))
        n_phases.append(len(ordered))
        for phase, (approach, lanes) in enumerate(ordered):
            first = min(lanes, key=lambda i: _right_of(network.lanes[i]))
            xy, heading = _default_pose(network.lanes[first])
            heads.append((f"rule:{jid}:{approach}", c, phase, tuple(sorted(lanes)), xy, heading))
    if not heads:
        return no_signals(network)
    return _plan(
        "rule", network, controllers, np.array(n_phases, np.int64), heads, list(range(len(controllers)))
    )


def _bearing(network: RoadNetwork, lane: int, origin: np.ndarray) -> float:
    """Direction (rad) from `origin` to the start of `lane`: orders a junction's approaches around it."""
    d = network.lanes[lane].centerline.points[0] - origin
    return float(math.atan2(d[1], d[0]))


def _approach(network: RoadNetwork, lane: Lane) -> str:
    """The entering road of a lane feeding a junction: its road and direction."""
    if lane.road is None or lane.road not in network.roads:
        return lane.key
    return f"{lane.road}:{'b' if lane.index in network.roads[lane.road].backward else 'f'}"


def _right_of(lane: Lane) -> float:
    """Ordering key: lanes further right of their start heading come first (the light stands right)."""
    p = lane.centerline.points[0]
    h = float(lane.centerline.seg_heading[0])
    return -(p[0] * math.sin(h) - p[1] * math.cos(h))


def _default_pose(lane: Lane) -> tuple[np.ndarray, float]:
    """Beside the stop line (the lane's start), right of the lane, facing the oncoming traffic."""
    p = lane.centerline.points[0]
    h = float(lane.centerline.seg_heading[0])
    side = lane.width / 2.0 + HEAD_SIDE_OFFSET_M
    return np.array([p[0] + side * math.sin(h), p[1] - side * math.cos(h)]), h + math.pi


def _far_pose(network: RoadNetwork, lanes: tuple[int, ...]) -> tuple[np.ndarray, float]:
    """A repeater's pose: beyond the farthest end of the guarded lanes along the approach's heading, right
    of the approach's line, facing the stop line (a light there stays in view of a car at the line)."""
    first = network.lanes[lanes[0]]
    p0, h = first.centerline.points[0], float(first.centerline.seg_heading[0])
    ahead, right = np.array([math.cos(h), math.sin(h)]), np.array([math.sin(h), -math.cos(h)])
    depth = max(float((network.lanes[i].centerline.points[-1] - p0) @ ahead) for i in lanes)
    side = first.width / 2.0 + HEAD_SIDE_OFFSET_M
    return p0 + ahead * (max(depth, 3.0) + 1.0) + right * side, h + math.pi


def _plan(source, network, controllers, n_phases, heads, used) -> SignalPlan:
    """Packs controllers and heads into a SignalPlan (controllers without a head are dropped)."""
    remap = {c: k for k, c in enumerate(used)}
    ctrl = [controllers[c] for c in used]
    lane_head = np.full(len(network.lanes), -1, np.int64)
    for k, head in enumerate(heads):
        for lane in head[3]:
            if lane_head[lane] < 0:
                lane_head[lane] = k
    nan = float("nan")
    far = [_far_pose(network, h[3]) for h in heads]
    return SignalPlan(
        source=source,
        controller_ids=tuple(c.id for c in ctrl),
        green_s=np.array([c.green_s for c in ctrl], float),
        yellow_s=np.array([c.yellow_s for c in ctrl], float),
        all_red_s=np.array([c.all_red_s for c in ctrl], float),
        fixed_offset_s=np.array([nan if c.offset_s is None else c.offset_s for c in ctrl], float),
        n_phases=np.asarray(n_phases, np.int64)[used],
        head_ids=tuple(h[0] for h in heads),
        head_controller=np.array([remap[h[1]] for h in heads], np.int64),
        head_phase=np.array([h[2] for h in heads], np.int64),
        head_xy=np.array([h[4] for h in heads], float).reshape(-1, 2),
        head_heading=np.array([h[5] for h in heads], float),
        far_xy=np.array([f[0] for f in far], float).reshape(-1, 2),
        far_heading=np.array([f[1] for f in far], float),
        head_lanes=tuple(h[3] for h in heads),
        lane_head=lane_head,
    )
