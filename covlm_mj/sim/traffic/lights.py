"""Traffic lights in the simulator: their state over an episode and their bodies in the scene.

The plan (which lanes each light guards, the phases and timings) is the town's
(:func:`covlm_mj.towns.signals.signal_plan`). :class:`TrafficLights` turns it into the arrays the traffic
step reads: the state of every light and, per lane, the state of the light guarding its entry. The
states change only at phase boundaries, so `update` recomputes them only when one is passed (one float
comparison per step otherwise). Each light is drawn as a pole and a housing (class POLE, merged into one
mesh per 100 m chunk) and one lamp facing the traffic whose class, and colour in RGB views, is the light's
state (LIGHT_GREEN, LIGHT_YELLOW, LIGHT_RED): the state is in the camera images, as a colour camera
would show it.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.world import SpecExtension
from covlm_mj.towns.meshes import Layer, MeshAccumulator, box, frustum
from covlm_mj.towns.signals import GREEN, RED, YELLOW, SignalPlan

LAMP_PREFIX = "traffic_light_lamp_"
#: class of a lamp per light state (GREEN, YELLOW, RED)
LAMP_CLASS = np.array(
    [SemanticClass.LIGHT_GREEN, SemanticClass.LIGHT_YELLOW, SemanticClass.LIGHT_RED], np.uint8
)
#: colour of a lamp per light state, for RGB views
LAMP_RGBA = np.array([(0.1, 0.9, 0.2, 1.0), (1.0, 0.8, 0.0, 1.0), (0.95, 0.05, 0.05, 1.0)], np.float32)
POLE_HEIGHT_M = 3.0  # the housing's bottom
HOUSING_M = (0.45, 0.6, 1.2)  # depth, width, height
LAMP_M = (0.04, 0.5, 0.5)  # the lit face, half sunk into the housing's front
VISOR_M = 0.6  # the hood's depth in front of the lamp
LAMP_HEIGHT_M = POLE_HEIGHT_M + HOUSING_M[2] / 2  # the lamp's centre above the road (cameras use it)
_POLE_LAYER = {"traffic_light": Layer("traffic_light", int(SemanticClass.POLE), (0.2, 0.2, 0.22, 1.0))}


def traffic_lights_extension(plan: SignalPlan) -> SpecExtension:
    """A World extension drawing every light of `plan` beside its stop line and across the junction: pole +
    housing (visual meshes, class POLE) and a lamp box each, named LAMP_PREFIX + index (lights 0..H-1
    near, H..2H-1 their repeaters; visual only: nothing collides with a light)."""

    def extend(spec: mujoco.MjSpec) -> None:
        if not plan.n_heads:
            return
        spec.nuser_geom = max(spec.nuser_geom, 1)
        acc = MeshAccumulator(100.0)
        depth, width, height = HOUSING_M
        poses = list(
            zip(
                np.vstack([plan.head_xy, plan.far_xy]),
                np.concatenate([plan.head_heading, plan.far_heading]),
                strict=True,
            )
        )
        for xy, heading in poses:
            acc.add("traffic_light", frustum(xy, 0.09, 0.07, 0.0, POLE_HEIGHT_M, n=6))
            acc.add(
                "traffic_light", box(xy, depth, width, float(heading), POLE_HEIGHT_M, POLE_HEIGHT_M + height)
            )
            acc.add_parts(_visor(np.asarray(xy, float), float(heading)))
        if spec.material("mat_traffic_light") is None:
            spec.add_material(name="mat_traffic_light", rgba=list(_POLE_LAYER["traffic_light"].rgba))
        acc.emit(spec, _POLE_LAYER)
        ld, lw, lh = LAMP_M
        for k, (xy, heading) in enumerate(poses):
            c, s = math.cos(heading), math.sin(heading)
            front = depth / 2
            spec.worldbody.add_geom(
                name=f"{LAMP_PREFIX}{k}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[ld / 2, lw / 2, lh / 2],
                pos=[xy[0] + front * c, xy[1] + front * s, POLE_HEIGHT_M + height / 2],
                quat=[math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)],
                contype=0,
                conaffinity=0,
                group=1,
                rgba=list(LAMP_RGBA[RED]),
                userdata=[float(LAMP_CLASS[RED])],
            )

    return extend


def _visor(xy: np.ndarray, heading: float) -> list:
    """Four plates framing the lamp in front of the housing (a hood with a floor): the lamp shows only
    within ~40 deg of its axis, so a camera sees the lights facing it, not the crossing roads' ones."""
    ahead = np.array([math.cos(heading), math.sin(heading)])
    left = np.array([-math.sin(heading), math.cos(heading)])
    centre = xy + ahead * (HOUSING_M[0] / 2 + VISOR_M / 2)
    half, t = LAMP_M[1] / 2 + 0.01, 0.02
    z0, z1 = LAMP_HEIGHT_M - LAMP_M[2] / 2, LAMP_HEIGHT_M + LAMP_M[2] / 2
    return [
        ("traffic_light", box(centre + left * half, VISOR_M, t, heading, z0, z1 + t)),
        ("traffic_light", box(centre - left * half, VISOR_M, t, heading, z0, z1 + t)),
        ("traffic_light", box(centre, VISOR_M, 2 * half, heading, z1, z1 + t)),
        ("traffic_light", box(centre, VISOR_M, 2 * half, heading, z0 - t, z0)),
    ]


def lamp_geoms(model: mujoco.MjModel, n_heads: int) -> np.ndarray:
    """Model geom ids of the lamps of lights 0..n_heads-1, then of their repeaters (empty: none drawn)."""
    ids = [
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{LAMP_PREFIX}{k}") for k in range(2 * n_heads)
    ]
    if ids and min(ids) < 0:
        return np.zeros(0, np.intp)
    return np.asarray(ids, np.intp)


class TrafficLights:
    """The state of a plan's lights over one episode: per light and per guarded lane (see the module)."""

    def __init__(self, plan: SignalPlan, n_lanes: int):
        """`n_lanes`: lanes of the network (the traffic's lane arrays have one more, the dummy lane)."""
        self.plan = plan
        self.offsets = np.zeros(len(plan.controller_ids))
        self.head_state = np.full(plan.n_heads, RED, np.uint8)
        # the traffic kernels read this (empty: no lights, the kernels skip the light code)
        self.lane_light = np.zeros(n_lanes + 1 if plan.n_heads else 0, np.uint8)
        self.next_change_s = math.inf
        self.time_s = 0.0
        self.changes = 0  # bumped whenever a state changes (renderers refresh lamp classes on it)

    @property
    def enabled(self) -> bool:
        """Whether there is any light."""
        return self.plan.n_heads > 0

    def reset(self, rng: np.random.Generator) -> None:
        """Draws the episode's cycle offsets from `rng` (the fixed ones stay) and sets the states at t = 0."""
        if not self.enabled:
            return
        self.offsets = self.plan.draw_offsets(rng)
        self.next_change_s = -math.inf
        self.update(0.0)

    def update(self, time_s: float) -> bool:
        """The states at `time_s` (seconds since the episode's start); True when some state changed."""
        self.time_s = time_s
        if time_s < self.next_change_s - 1e-9 or not self.enabled:
            return False
        plan = self.plan
        state = plan.head_states(time_s, self.offsets)
        self.next_change_s = plan.next_change_s(time_s, self.offsets)
        if np.array_equal(state, self.head_state) and self.changes:
            return False
        self.head_state[:] = state
        guarded = plan.lane_head >= 0
        self.lane_light[:-1] = np.where(guarded, state[np.maximum(plan.lane_head, 0)], GREEN)
        self.changes += 1
        return True

    def shift(self, controller: int, offset_s: float) -> None:
        """Sets one controller's cycle offset for this episode (a scenario timing a junction) and the
        states that follow from it now."""
        self.offsets[controller] = offset_s
        self.next_change_s = -math.inf
        self.update(self.time_s)

    def lane_state(self, lane: int) -> int:
        """State of the light guarding `lane`'s entry (GREEN when none guards it)."""
        head = int(self.plan.lane_head[lane]) if self.enabled else -1
        return GREEN if head < 0 else int(self.head_state[head])

    def lamp_classes(self) -> np.ndarray:
        """(2H,) segmentation class of each light's lamp now, then of its repeater's (lamp_geoms' order)."""
        return np.tile(LAMP_CLASS[self.head_state], 2)


__all__ = [
    "GREEN",
    "YELLOW",
    "RED",
    "LAMP_HEIGHT_M",
    "TrafficLights",
    "lamp_geoms",
    "traffic_lights_extension",
]
