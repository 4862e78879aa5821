"""Critical-object reasoning shared by the `seg` and `oracle` backends: detections -> the three answers.

Both backends turn what they know into `Detection`s in the ego frame (x forward, y left) with a velocity
RELATIVE to the ego. The critical object is the one with the smallest time to conflict with the ego's
path (a corridor ahead of the car); the plan follows from it and from the route's next maneuver. A traffic
light ahead (a Detection of a lamp class, at its stop line) that is red, or yellow with room to stop,
outranks any object beyond its stop line: SLOW, and the plan says "stop" once the line is within the
stopping distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.prompts import NO_ROUTE_HINT, DrivingContext

KIND_NAMES = {
    SemanticClass.VEHICLE: "vehicle",
    SemanticClass.PEDESTRIAN: "pedestrian",
    SemanticClass.STATIC_OBSTACLE: "obstacle",
    SemanticClass.LIGHT_RED: "red traffic light",
    SemanticClass.LIGHT_YELLOW: "yellow traffic light",
    SemanticClass.LIGHT_GREEN: "green traffic light",
}
LIGHT_KINDS = (SemanticClass.LIGHT_RED, SemanticClass.LIGHT_YELLOW, SemanticClass.LIGHT_GREEN)
LIGHT_AHEAD_DEG = 40.0  # a lamp within this bearing of straight ahead is the ego's light
LIGHT_LOOK_M = 45.0  # lights farther than this are not acted on yet
LIGHT_JUNCTION_M = 10.0  # v5: in a junction, lamps within its maneuver's rest + this are its own
# v5: a lamp this far beyond the destination is not the route's (lamps are located to ~2 m)
LIGHT_PAST_GOAL_M = 3.0


@dataclass(frozen=True)
class Detection:
    """An object near the ego: class, ego-frame position (m) and velocity relative to the ego (m/s)."""

    kind: SemanticClass
    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0
    view: str | None = None
    tracked: bool = False  # velocity measured (True) or assumed static in the world (False)

    @property
    def distance(self) -> float:
        return math.hypot(self.x, self.y)


@dataclass(frozen=True)
class ReasonerConfig:
    """Geometry of the ego path and the decision thresholds."""

    half_width_m: float = 1.7  # corridor half width: half a lane plus a margin
    front_m: float = 2.3  # from the ego origin to its front bumper
    rear_m: float = 2.3
    safety_m: float = 2.5  # extra length in front of the bumper that counts as a conflict
    horizon_s: float = 6.0
    step_s: float = 0.25
    slow_ttc_s: float = 3.5  # slow down when a conflict is this close in time
    comfort_decel: float = 3.0  # m/s^2, for the stopping distance check
    # LEFT / RIGHT once the car must steer: within max(turn_within_m, turn_lead_s x speed) of the turn
    # (the connector's start) and inside it. Announcing it 30 m early asked for steering on a straight.
    turn_within_m: float = 5.0
    turn_lead_s: float = 1.0
    fast_below_kmh: float = 20.0  # clear road below this speed -> FAST
    # Reasoner v2 (off by default, so that every run trained before it reads the same plans; on with
    # REASONER_V2 or guidance.reasoner=v2). Bend the corridor through the next LEFT / RIGHT turn (its
    # length and heading change from the context): with a straight corridor, a car on the road the ego
    # turns into was "not on its path".
    follow_turns: bool = False
    path_step_m: float = 0.5
    # Yield at junctions, as the NPCs' rule and the expert do: about to enter the next junction, SLOW for a
    # moving vehicle predicted inside it (within junction_radius_m of its middle) in yield_horizon_s.
    # Cars going our way are the corridor's business; oncoming ones cross our path only on a left turn.
    yield_at_junctions: bool = False
    junction_radius_m: float = 8.0
    yield_horizon_s: float = 4.0
    yield_lead_s: float = 1.0  # the zone before the junction: this long at the current speed + stopping,
    yield_zone_min_m: float = 10.0  # and at least this (where a car waits to enter)
    yield_min_speed: float = 1.0  # m/s: a standing car waits for us (or for others): no yielding to it
    # A SLOW plan says "stop" when the ego must stop: the object is within its stopping distance +
    # stop_margin_m, or it yields within that distance of the junction (or in the zone's minimum, where
    # it waits); the meta-action stays SLOW, the plan embedding tells them apart
    stop_plans: bool = False
    stop_margin_m: float = 3.0
    # Reasoner v3 = v2 + plans that carry the critical object's distance, closing speed and urgency in
    # words (`plan_details`), which the meta-action's one-hot cannot
    plan_details: bool = False
    # Reasoner v4 = v3 whose detail sentence leads with what to do and says the distance as a band ("Stop
    # now: the vehicle is very close, about 2 m away, and not moving."). MiniLM maps v3's numbers to nearly
    # one vector (cosine 0.99 between 2 m and 9 m), the bands and the leading instruction it tells apart
    detail_bands: bool = False
    # Reasoner v5 = v4 whose traffic lights are the route's: `seg` drops lamps seen edge-on (they face
    # another road) and, by `route_light`, lamps past the junction's stop line or beyond the destination.
    # v4 slowed for those (22 of its 136 light plans on Town02: results/plans, part 9), and a policy bound
    # to its plans stood there.
    route_lights: bool = False


REASONER_V2 = ReasonerConfig(follow_turns=True, yield_at_junctions=True, stop_plans=True)
REASONER_V3 = ReasonerConfig(follow_turns=True, yield_at_junctions=True, stop_plans=True, plan_details=True)
REASONER_V4 = ReasonerConfig(
    follow_turns=True, yield_at_junctions=True, stop_plans=True, plan_details=True, detail_bands=True
)
REASONER_V5 = replace(REASONER_V4, route_lights=True)
REASONER_VERSIONS = {
    "v1": ReasonerConfig(), "v2": REASONER_V2, "v3": REASONER_V3, "v4": REASONER_V4, "v5": REASONER_V5,
}  # fmt: skip


def reasoner_rules(version: str) -> ReasonerConfig:
    """The rules of a named reasoner version (v1: every run before v2; v2: turns, yielding, stop; v3: v2
    with the critical object's distance, closing speed and urgency in the plan; v4: v3 in bands; v5: v4
    with the route's traffic lights only)."""
    if version not in REASONER_VERSIONS:
        raise ValueError(f"unknown reasoner {version!r}; choose one of {', '.join(REASONER_VERSIONS)}")
    return REASONER_VERSIONS[version]


@dataclass(frozen=True)
class Assessment:
    """The decision: critical object (or None), its time to conflict (s, inf if none) and the meta-action."""

    critical: Detection | None
    ttc: float
    meta_action: MetaAction
    yielding: bool = False  # SLOW to give way at the junction ahead (ttc: until the object is in it)
    stop: bool = False  # SLOW that must bring the ego to a stop (the plan says "stop")


def times_to_conflict(dets: list[Detection], cfg: ReasonerConfig) -> np.ndarray:
    """For each detection, the first time (s) its predicted position enters the ego corridor, or inf."""
    if not dets:
        return np.zeros(0)
    p = np.array([[d.x, d.y] for d in dets])
    v = np.array([[d.vx, d.vy] for d in dets])
    t = np.arange(0.0, cfg.horizon_s + 1e-9, cfg.step_s)
    x = p[:, :1] + v[:, :1] * t
    y = p[:, 1:] + v[:, 1:] * t
    inside = (x > -cfg.rear_m) & (x < cfg.front_m + cfg.safety_m) & (np.abs(y) < cfg.half_width_m)
    first = np.argmax(inside, axis=1)
    return np.where(inside.any(axis=1), t[first], np.inf)


def turn_path(context: DrivingContext, length_m: float, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The ego's path in its own frame, from `step_m` behind it to `length_m` ahead: points (P, 2) and unit
    tangents (P, 2), straight to the next turn, around it at constant curvature, then straight on."""
    s = np.arange(-step_m, length_m + step_m, step_m)
    d, turn_m = max(context.distance_m, 0.0), max(context.turn_m, 1e-3)
    k = math.radians(context.turn_deg) / turn_m  # curvature, + left
    u = np.clip(s - d, 0.0, turn_m)  # arc length into the turn
    heading = k * u
    if abs(k) > 1e-9:
        x, y = d + np.sin(heading) / k, (1.0 - np.cos(heading)) / k
    else:
        x, y = d + u, np.zeros_like(u)
    beyond = np.maximum(s - d - turn_m, 0.0)
    x = np.where(s < d, s, x + beyond * np.cos(heading))
    y = np.where(s < d, 0.0, y + beyond * np.sin(heading))
    return np.stack([x, y], axis=1), np.stack([np.cos(heading), np.sin(heading)], axis=1)


def times_to_conflict_on_path(
    dets: list[Detection], v_ego: float, path: tuple[np.ndarray, np.ndarray], cfg: ReasonerConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Like `times_to_conflict`, with the corridor following `path` as the ego drives along it at `v_ego`:
    each detection's first time (s) in it, or inf, and its distance along the path now (m).

    Objects keep their velocity in the path's frame (along and across it at their nearest point), so a
    car ahead in the turn is predicted to follow it, as a lead car does; on a straight path this is the
    constant velocity of `times_to_conflict`."""
    points, tangents = path
    p = np.array([[d.x, d.y] for d in dets])
    v = np.array([[d.vx + v_ego, d.vy] for d in dets])  # world velocity, ego-aligned
    rel = p[:, None, :] - points[None]  # (n, P, 2)
    k = np.argmin(np.einsum("npc,npc->np", rel, rel), axis=1)
    nearest, tangent = rel[np.arange(len(dets)), k], tangents[k]
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    along0 = (k - 1) * cfg.path_step_m + np.einsum("nc,nc->n", nearest, tangent)
    lateral0 = np.einsum("nc,nc->n", nearest, normal)
    t = np.arange(0.0, cfg.horizon_s + 1e-9, cfg.step_s)
    along = along0[:, None] + (np.einsum("nc,nc->n", v, tangent)[:, None] - v_ego) * t
    lateral = lateral0[:, None] + np.einsum("nc,nc->n", v, normal)[:, None] * t
    inside = (
        (along > -cfg.rear_m) & (along < cfg.front_m + cfg.safety_m) & (np.abs(lateral) < cfg.half_width_m)
    )
    first = np.argmax(inside, axis=1)
    return np.where(inside.any(axis=1), t[first], np.inf), along0


def _turn_ahead(context: DrivingContext, reach_m: float, cfg: ReasonerConfig) -> bool:
    """Whether the corridor bends: a LEFT / RIGHT turn of known shape starts within `reach_m`."""
    turning = context.next_option in ("LEFT", "RIGHT") and context.turn_m > 0 and abs(context.turn_deg) > 5
    return cfg.follow_turns and turning and context.distance_m < reach_m


def junction_middle(context: DrivingContext, cfg: ReasonerConfig) -> np.ndarray:
    """The middle of the next junction in the ego frame: halfway along its maneuver on the ego's path."""
    length = context.distance_m + max(context.turn_m, 2 * cfg.front_m) / 2
    if context.turn_m > 0 and abs(context.turn_deg) > 5:
        points, _ = turn_path(context, length, cfg.path_step_m)
        return points[-2]  # one path step (0.5 m) short of `length`, as the v2 runs trained with
    return np.array([length, 0.0])


def junction_conflict(
    dets: list[Detection], context: DrivingContext, v_ego: float, cfg: ReasonerConfig
) -> tuple[int, float] | None:
    """The vehicle to give way to before entering the next junction and the time (s) until it is in it;
    None to go on (no junction close ahead, already in it, or nobody to yield to)."""
    if not cfg.yield_at_junctions or context.next_option not in ("LEFT", "RIGHT", "STRAIGHT"):
        return None
    zone = max(v_ego * cfg.yield_lead_s + v_ego * v_ego / (2 * cfg.comfort_decel), cfg.yield_zone_min_m)
    if not 0.0 < context.distance_m <= zone:
        return None
    middle = junction_middle(context, cfg)
    t = np.arange(0.0, cfg.yield_horizon_s + 1e-9, cfg.step_s)
    best: tuple[int, float] | None = None
    for i, d in enumerate(dets):
        wx, wy = d.vx + v_ego, d.vy  # world velocity, ego-aligned
        if d.kind != SemanticClass.VEHICLE or not d.tracked or math.hypot(wx, wy) < cfg.yield_min_speed:
            continue
        if abs(wy) < 0.5 * abs(wx) and (wx > 0 or context.next_option != "LEFT" or d.y <= 0):
            continue  # going our way, or oncoming while we do not turn across it
        inside = np.hypot(d.x + wx * t - middle[0], d.y + wy * t - middle[1]) < cfg.junction_radius_m
        if inside.any() and (best is None or t[np.argmax(inside)] < best[1]):
            best = (i, float(t[np.argmax(inside)]))
    return best


def light_ahead(dets: list[Detection]) -> Detection | None:
    """The ego's traffic light: of the lamps ahead (within LIGHT_AHEAD_DEG and LIGHT_LOOK_M), the one most
    nearly straight ahead (a light across the junction faces the car waiting at the line; the crossing
    roads' lights stand off to the side)."""
    lamps = [
        d
        for d in dets
        if d.kind in LIGHT_KINDS
        and d.x > 0.0
        and abs(math.degrees(math.atan2(d.y, d.x))) < LIGHT_AHEAD_DEG
        and d.distance < LIGHT_LOOK_M
    ]
    return min(lamps, key=lambda d: abs(math.atan2(d.y, d.x))) if lamps else None


def route_light(lamp: Detection, context: DrivingContext, cfg: ReasonerConfig) -> bool:
    """Whether a lamp seen ahead can guard the ego's way, as the route hint tells (`seg` with reasoner v5;
    the oracle's light is the route's by construction): not while the ego is in a junction past its stop
    line (its front beyond the maneuver's start) within what is left of the maneuver plus
    LIGHT_JUNCTION_M, and not beyond the destination (LANEFOLLOW: `distance_m` to it)."""
    if context.next_option == "LANEFOLLOW":
        return lamp.x <= context.distance_m + cfg.front_m + LIGHT_PAST_GOAL_M
    in_junction = context.next_option != NO_ROUTE_HINT and context.distance_m < cfg.front_m
    return not in_junction or lamp.distance > context.turn_m + LIGHT_JUNCTION_M


def must_stop_for(light: Detection | None, v_ego: float, cfg: ReasonerConfig) -> bool:
    """Whether `light` holds the ego: red, or yellow while its stop line is beyond comfortable braking."""
    if light is None or light.kind == SemanticClass.LIGHT_GREEN:
        return False
    line = light.x - cfg.front_m
    return light.kind == SemanticClass.LIGHT_RED or line > v_ego * v_ego / (2 * cfg.comfort_decel)


def assess(
    dets: list[Detection], context: DrivingContext, cfg: ReasonerConfig = ReasonerConfig()
) -> Assessment:
    """Pick the critical object and the meta-action."""
    light = light_ahead(dets)
    dets = [d for d in dets if d.kind not in LIGHT_KINDS]
    v_ego = max(context.speed_kmh / 3.6, 0.0)
    reach = v_ego * cfg.horizon_s + cfg.front_m + cfg.safety_m + 1.0
    if dets and _turn_ahead(context, reach, cfg):
        path = turn_path(context, reach + cfg.rear_m, cfg.path_step_m)
        ttc, along = times_to_conflict_on_path(dets, v_ego, path, cfg)
    else:
        ttc, along = times_to_conflict(dets, cfg), np.array([d.x for d in dets])
    critical, best, critical_along = None, math.inf, math.inf
    if len(dets):
        i = int(np.argmin(ttc))
        if math.isfinite(ttc[i]):
            critical, best, critical_along = dets[i], float(ttc[i]), float(along[i])
        else:  # nothing conflicts: the nearest object ahead, for the narrative
            ahead = [d for d in dets if d.x > 0]
            critical = min(ahead, key=lambda d: d.distance) if ahead else None
    stopping = v_ego * v_ego / (2 * cfg.comfort_decel) + cfg.front_m + cfg.safety_m
    blocked = (
        critical is not None and math.isfinite(best) and (best <= cfg.slow_ttc_s or critical_along < stopping)
    )
    give_way = None if blocked else junction_conflict(dets, context, v_ego, cfg)
    if give_way is not None:
        critical, best = dets[give_way[0]], give_way[1]
    held = must_stop_for(light, v_ego, cfg) and (not blocked or light.x < critical_along)
    if held:  # the stop line comes before any object on the path
        critical, critical_along, give_way, blocked = light, light.x, None, True
        best = light.x / v_ego if v_ego > 0.1 else 0.0
    if blocked or give_way is not None:
        action = MetaAction.SLOW
    elif context.next_option in ("LEFT", "RIGHT") and context.distance_m <= max(
        cfg.turn_within_m, cfg.turn_lead_s * v_ego
    ):
        action = MetaAction[context.next_option]
    elif context.speed_kmh < cfg.fast_below_kmh:
        action = MetaAction.FAST
    else:
        action = MetaAction.IDLE
    braking = v_ego * v_ego / (2 * cfg.comfort_decel) + cfg.front_m + cfg.stop_margin_m
    stop = cfg.stop_plans and (
        (blocked and critical_along < braking + cfg.safety_m)
        or (give_way is not None and context.distance_m <= max(braking, cfg.yield_zone_min_m))
    )
    stop |= held and light.x - cfg.front_m <= braking  # a red light always gets a stop plan near its line
    if critical is None and light is not None:
        critical = light  # the narrative mentions a green light ahead
    return Assessment(critical, best, action, yielding=give_way is not None, stop=stop)


def _where(d: Detection) -> str:
    bearing = math.degrees(math.atan2(d.y, d.x))
    side = "on the left" if bearing > 15 else "on the right" if bearing < -15 else ""
    if abs(bearing) <= 45:
        return f"ahead {side}".strip()
    if abs(bearing) >= 135:
        return f"behind {side}".strip()
    return "to the left" if bearing > 0 else "to the right"


def _motion(d: Detection, v_ego: float) -> str:
    wx, wy = d.vx + v_ego, d.vy  # world velocity, ego-aligned (ego yaw rate neglected)
    speed = math.hypot(wx, wy)
    if not d.tracked or speed < 0.7:
        return "stationary" if d.tracked else "not yet tracked and assumed stationary"
    if abs(wy) > abs(wx):
        return f"crossing {'from right to left' if wy > 0 else 'from left to right'} at about {speed:.0f} m/s"
    heading = "in the same direction as the ego vehicle" if wx > 0 else "towards the ego vehicle"
    return f"moving {heading} at about {speed:.0f} m/s"


def _light_prediction(d: Detection) -> str:
    """Turn 2 for a traffic light: what its state means for the ego."""
    if d.kind == SemanticClass.LIGHT_RED:
        return "The traffic light is red; vehicles must stay behind its stop line until it turns green."
    if d.kind == SemanticClass.LIGHT_YELLOW:
        return "The traffic light is yellow and will turn red; a vehicle that can stop in time must stop."
    return "The traffic light is green; the ego vehicle may go on through the junction."


def narrate(a: Assessment, context: DrivingContext) -> tuple[str, str, str]:
    """The Identification, Prediction and Planning answers in natural language.

    Identification and Prediction carry the measurements; the plan is one of a few fixed sentences per
    meta-action and object class, as a driver's instruction would be."""
    v_ego = max(context.speed_kmh / 3.6, 0.0)
    d = a.critical
    if d is None:
        ident = "The road is clear: no vehicle, pedestrian or obstacle is close to the ego vehicle's path."
        pred = "With nothing on the ego vehicle's path, no conflict is expected in the next few seconds."
    else:
        kind = KIND_NAMES.get(d.kind, "object")
        view = f" in the {d.view.replace('_', '-')} view" if d.view else ""
        ident = f"The most critical object is a {kind}{view}, about {d.distance:.0f} m {_where(d)}."
        if d.kind in LIGHT_KINDS:
            pred = _light_prediction(d)
        elif a.yielding:
            pred = f"The {kind} is {_motion(d, v_ego)}; it will be in the junction ahead in {a.ttc:.1f} s."
        elif math.isfinite(a.ttc):
            pred = (
                f"The {kind} is {_motion(d, v_ego)}; it will reach the ego vehicle's path in {a.ttc:.1f} s."
            )
        else:
            pred = f"The {kind} is {_motion(d, v_ego)}; it is not expected to cross the ego vehicle's path."
    kind = KIND_NAMES.get(d.kind, "object") if d is not None else ""
    clear = "The path is clear, so the ego vehicle should"
    junction = "at the next junction"  # the plan carries no numbers: few distinct plans, cached embeddings
    plans = {
        MetaAction.SLOW: f"The ego vehicle should slow down and keep a safe distance from the {kind}.",
        "yield": f"The ego vehicle should slow down and give way to the {kind} {junction}.",
        "stop": f"The ego vehicle should stop and keep a safe distance from the {kind}.",
        "stop-yield": f"The ego vehicle should stop and give way to the {kind} {junction}.",
        MetaAction.LEFT: f"{clear} turn left {junction}.",
        MetaAction.RIGHT: f"{clear} turn right {junction}.",
        MetaAction.FAST: f"{clear} accelerate towards the target speed.",
        MetaAction.IDLE: f"{clear} keep its current speed and lane.",
    }
    key = "stop-yield" if a.stop and a.yielding else "stop" if a.stop else "yield" if a.yielding else None
    if d is not None and d.kind in LIGHT_KINDS and a.meta_action == MetaAction.SLOW:
        plans["stop"] = f"The ego vehicle should stop at the {kind} before the junction."
        plans[MetaAction.SLOW] = f"The ego vehicle should slow down for the {kind} ahead."
    plan = plans[key or a.meta_action]
    return ident, pred, f"{plan}\nMeta-action: {a.meta_action.name}"
