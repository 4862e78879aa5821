"""What a plan says beyond its meta-action (reasoners v3 and v4): the critical object's distance, how fast
the gap closes and how urgent it is, in words. v3: "The car is about 4 m away and not moving: act now.";
v4 leads with what to do and says the distance as a band: "Stop now: the car is very close, about 4 m
away, and not moving." (MiniLM, the plan embedding, hardly tells v3's numbers apart; v4's words it does).

The meta-action's one-hot says SLOW alike at 30 m and at 3 m; the plan embedding (the paper's omega_t)
can say more only if the plan's words do. Numbers are rounded to a few steps, so that plans repeat and
their MiniLM embeddings stay cached: 1 m below 10 m, 5 m below 30 m, then 10 m; speeds to 1 m/s.
"""

from __future__ import annotations

import math

from covlm_mj.vlm.prompts import DrivingContext
from covlm_mj.vlm.reasoning import KIND_NAMES, LIGHT_KINDS, Assessment, ReasonerConfig, narrate

STILL_MPS = 0.7  # an object slower than this in the world is "not moving"
URGENT_S = 1.5  # a conflict sooner than this: "act now"


def rounded_distance(m: float) -> int:
    """The distance as the plan says it: 1 m steps below 10 m, 5 m below 30 m, then 10 m."""
    step = 1 if m < 10 else 5 if m < 30 else 10
    return max(1, int(round(m / step)) * step)


def motion_words(a: Assessment, v_ego: float) -> str:
    """`not moving`, `closing in at about 3 m/s`, `moving away` or `keeping its distance`."""
    d = a.critical
    assert d is not None
    if d.kind in LIGHT_KINDS or not d.tracked or math.hypot(d.vx + v_ego, d.vy) < STILL_MPS:
        closing = v_ego * d.x / max(d.distance, 0.1)  # a standing object: the ego closes the gap
        return "not moving" if closing < 0.5 else f"not moving, the gap closing at about {closing:.0f} m/s"
    closing = -(d.x * d.vx + d.y * d.vy) / max(d.distance, 0.1)  # relative speed towards the ego
    if closing > 0.5:
        return f"closing in at about {closing:.0f} m/s"
    return "moving away" if closing < -0.5 else "keeping its distance"


def urgency(a: Assessment, cfg: ReasonerConfig) -> int:
    """0: the conflict is within URGENT_S, 1: within the slow-down horizon, 2: later or never."""
    return 0 if a.ttc < URGENT_S else 1 if a.ttc <= cfg.slow_ttc_s else 2


def urgency_words(a: Assessment, cfg: ReasonerConfig) -> str:
    """v3's words for `urgency`: `act now`, `act soon` or `no hurry`."""
    return ("act now", "act soon", "no hurry")[urgency(a, cfg)]


BANDS = ((5.0, "very close"), (15.0, "close"), (30.0, "some way off"))  # upper bound (m), words; else far
CLOSE_STOP_M = 8.0  # a stop plan nearer than this: "Stop now", farther: "Brake to a stop"


def distance_band(m: float) -> str:
    """`very close` (< 5 m), `close` (< 15 m), `some way off` (< 30 m) or `far away`."""
    return next((words for upper, words in BANDS if m < upper), "far away")


def instruction_words(a: Assessment, cfg: ReasonerConfig) -> str:
    """v4's leading instruction: a stop plan's `Stop now` / `Brake to a stop`, else by `urgency`
    `Brake now`, `Brake soon` or `No hurry`."""
    assert a.critical is not None
    if a.stop:
        return "Stop now" if a.critical.distance < CLOSE_STOP_M else "Brake to a stop"
    return ("Brake now", "Brake soon", "No hurry")[urgency(a, cfg)]


def details(a: Assessment, context: DrivingContext, cfg: ReasonerConfig) -> str:
    """The sentence a v3 / v4 plan adds about its critical object; '' without one."""
    d = a.critical
    if d is None:
        return ""
    v_ego = max(context.speed_kmh / 3.6, 0.0)
    kind, metres = KIND_NAMES.get(d.kind, "object"), rounded_distance(d.distance)
    motion = motion_words(a, v_ego)
    if cfg.detail_bands:
        return (
            f"{instruction_words(a, cfg)}: the {kind} is {distance_band(d.distance)}, about {metres} m away, "
            f"and {motion}."
        )
    return f"The {kind} is about {metres} m away and {motion}: {urgency_words(a, cfg)}."


def answers(a: Assessment, context: DrivingContext, cfg: ReasonerConfig) -> tuple[str, str, str]:
    """The three answers of the reasoner `cfg`: `narrate`'s, the plan with its details when
    `cfg.plan_details` (before the final meta-action line)."""
    ident, pred, plan = narrate(a, context)
    extra = details(a, context, cfg) if cfg.plan_details else ""
    if extra:
        sentence, _, tag = plan.rpartition("\n")
        plan = f"{sentence} {extra}\n{tag}"
    return ident, pred, plan
