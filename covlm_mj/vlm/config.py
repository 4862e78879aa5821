"""How the VLM guides an episode: which backend, how often, and how its plan is embedded."""

from __future__ import annotations

from dataclasses import dataclass

from covlm_mj.vlm.backends.guided_choice import check_mode
from covlm_mj.vlm.reasoning import reasoner_rules

BACKENDS = ("seg", "oracle", "hf", "openai")
EMBEDDINGS = ("minilm", "hashing")


@dataclass(frozen=True)
class GuidanceConfig:
    """Backend and query rate of the CO-CoT step; model/device/server options apply to hf and openai."""

    backend: str = "seg"
    every_n_steps: int = 10  # the paper's N: the VLM is queried every N env steps, reused in between
    view_width: int = 256  # per-view size of the images the VLM sees (the RL camera stays 128 x 64)
    view_height: int = 128
    embedding: str = "minilm"
    plan_embedding: bool = True  # add omega_t to the observation
    route_hint: bool = True  # tell the VLM the route's next maneuver (False: M-RL's prior withheld)
    # The seg / oracle rules (`vlm.reasoning`): v1, those of every run before reasoner v2 (default, so
    # that their configs, which lack this key, replay the plans they trained with); v2: the corridor
    # follows the next turn, SLOW to give way at junctions, "stop" in the plan when close; v3: v2 whose
    # plans also say the critical object's distance, closing speed and urgency (`vlm.plan_details`); v4:
    # v3's details led by what to do, the distance as a band, in words MiniLM tells apart.
    reasoner: str = "v1"
    # A SLOW plan that says "stop" ("should stop", "Stop now", "brake to a stop": v2-v4's stop plans, or a
    # VLM's) asks the consistency loss for the brake until the car stands, not just a lower speed: the
    # plan's words reach the loss through the reference's third entry. Off: every run before it.
    stop_reference: bool = False
    # With stop_reference: a stop plan that states the distance ("about 7 m away") asks for the brake pedal
    # that stops the car 1 m short of it, from that distance counted down by the car's own travel since the
    # plan (the reference's fourth entry), not just any brake (u <= -0.1 brakes at 0.3 m/s^2). Off: before.
    brake_reference: bool = False
    # A LEFT / RIGHT plan ("turn right at the next junction", Table I's "steer / move left or right") also
    # asks a car slower than 5 km/h for throttle, so that a policy bound to its plans moves off into a
    # turn instead of standing (the reference's fifth entry). Off: every run before it.
    turn_move_off: bool = False
    model: str | None = None  # hf: hub id or local folder (None: the shipped one); openai: served name
    device: str = "cpu"
    dtype: str = "float32"
    max_new_tokens: int = 96
    base_url: str | None = None  # openai: e.g. http://127.0.0.1:8000/v1
    timeout_s: float = 30.0  # openai: read timeout of one request
    connect_timeout_s: float = 3.0  # openai: connecting to the server
    deadline_s: float = 60.0  # openai: a whole three-turn query
    breaker_failures: int = 3  # openai: failed queries in a row that open the circuit breaker
    breaker_cooldown_s: float = 30.0  # openai: how long an open breaker stops calling the server
    # openai: the meta-action by the server's guided choice over the five labels (vLLM), continuing the
    # plan's "Meta-action:": auto (whichever of the two vLLM fields the server honours), off, or one field
    guided_choice: str = "auto"
    prompts_file: str | None = None
    # A run whose VLM keeps failing is not guided: abort when more than this share of the last
    # `fallback_window` queries fell back (1.0 never aborts).
    max_fallback_rate: float = 0.2
    fallback_window: int = 100

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"unknown VLM backend {self.backend!r}; choose one of {', '.join(BACKENDS)}")
        reasoner_rules(self.reasoner)  # an unknown name: ValueError naming the known ones
        check_mode(self.guided_choice)
        if self.embedding not in EMBEDDINGS:
            raise ValueError(f"unknown embedding {self.embedding!r}; choose one of {', '.join(EMBEDDINGS)}")
        if not 0.0 <= self.max_fallback_rate <= 1.0:
            raise ValueError(f"max_fallback_rate must be in [0, 1], got {self.max_fallback_rate}")
        if self.fallback_window < 1:
            raise ValueError(f"fallback_window must be >= 1, got {self.fallback_window}")
        if self.brake_reference and not self.stop_reference:
            raise ValueError("guidance.brake_reference needs guidance.stop_reference=true (it grades stops)")
        if self.every_n_steps < 1:
            raise ValueError(f"every_n_steps must be >= 1, got {self.every_n_steps}")
