"""The three CO-CoT prompts (Identification -> Prediction -> Planning) and the driving context they carry.

Users override the prompts from a YAML/JSON file with the same keys; templates may use `{context}`
(the text from :class:`DrivingContext`), `{speed_kmh}` and `{route}`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path

import yaml

ROUTE_PHRASES = {
    "LANEFOLLOW": "follow the lane",
    "LEFT": "turn left",
    "RIGHT": "turn right",
    "STRAIGHT": "go straight",
}


NO_ROUTE_HINT = "NONE"  # next_option when the VLM is told nothing of the route (the route-hint ablation)
NO_ROUTE_CONTEXT = {"next_option": NO_ROUTE_HINT, "distance_m": 0.0, "turn_m": 0.0, "turn_deg": 0.0}


@dataclass(frozen=True)
class DrivingContext:
    """What a real car knows besides its cameras: its speed and the route's next maneuver."""

    speed_kmh: float
    next_option: str = "LANEFOLLOW"  # a RoadOption name
    distance_m: float = 0.0  # to the next maneuver (or to the goal when LANEFOLLOW)
    turn_m: float = 0.0  # what is left of that maneuver: its length (m) and heading change (deg, + left),
    turn_deg: float = 0.0  # as a navigation map knows them (the prompt does not show them)

    @property
    def route(self) -> str:
        """The route hint, e.g. 'turn left at the next junction in 20 m'."""
        if self.next_option == NO_ROUTE_HINT:
            return "not given"
        if self.next_option == "LANEFOLLOW":
            return f"follow the lane; the destination is {self.distance_m:.0f} m ahead"
        phrase = ROUTE_PHRASES.get(self.next_option, self.next_option.lower())
        return f"{phrase} at the next junction in {self.distance_m:.0f} m"

    def describe(self) -> str:
        """One sentence for the prompt."""
        return f"The ego vehicle drives at {self.speed_kmh:.0f} km/h. Route: {self.route}."


@dataclass(frozen=True)
class Prompts:
    """System prompt and the three turn templates of the critical-object chain of thought."""

    system: str = (
        "You are the driving brain of an autonomous car. The image is a panorama of six segmentation "
        "camera views around the ego car: top row front-left, front, front-right; bottom row rear-left, "
        "rear, rear-right. Colours: purple road, green-yellow lane markings, pink sidewalk, grey building, "
        "olive vegetation, blue vehicle, red pedestrian, yellow pole, orange obstacle, light green terrain."
    )
    identification: str = (
        "{context} Identification: which object in the scene is the most critical for the ego vehicle "
        "right now (a vehicle, a pedestrian or an obstacle), in which camera view, how far away and in "
        "which direction? If nothing matters, say the road is clear."
    )
    prediction: str = (
        "Prediction: given the critical object you identified, how will it behave in the next few "
        "seconds, and will it conflict with the ego vehicle's path?"
    )
    planning: str = (
        "Planning: given the critical object and its predicted behaviour, what should the ego vehicle do "
        "next? Answer in one or two sentences, then end with a final line "
        "'Meta-action: <SLOW|FAST|LEFT|RIGHT|IDLE>'."
    )

    def turns(self, context: DrivingContext) -> tuple[str, str, str]:
        """The three user messages with the context filled in."""
        values = {
            "context": context.describe(),
            "speed_kmh": f"{context.speed_kmh:.0f}",
            "route": context.route,
        }
        return tuple(t.format(**values) for t in (self.identification, self.prediction, self.planning))


def load_prompts(path: Path | str) -> Prompts:
    """Prompts from a YAML/JSON file whose keys are any of system, identification, prediction, planning."""
    path = Path(path)
    try:
        text = path.read_text()
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (OSError, ValueError, yaml.YAMLError) as err:
        raise ValueError(f"{path}: cannot read prompts ({err})") from None
    allowed = {f.name for f in fields(Prompts)}
    if not isinstance(data, dict) or not set(data) <= allowed:
        bad = sorted(set(data) - allowed) if isinstance(data, dict) else type(data).__name__
        raise ValueError(f"{path}: unknown prompt keys {bad}; allowed: {sorted(allowed)}")
    prompts = Prompts(**data)
    try:
        prompts.turns(DrivingContext(0.0))
    except (KeyError, IndexError) as err:
        raise ValueError(
            f"{path}: unknown template field {err}; allowed: context, speed_kmh, route"
        ) from None
    return prompts
