"""Per-step records and episode summaries with the paper's metric definitions, so evaluation only aggregates.

Paper columns: SR success rate; TD total distance over all episodes (m); AD = TD / episodes; RC route
completion (0-1); SM/SS speed mean/std (km/h); CDM/CDS centre-line deviation mean/std (m); RM/RS reward
mean/std. Means and stds are per episode (population std over its steps), then averaged over episodes;
TD is summed.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass

import numpy as np

__all__ = [
    "METRIC_COLUMNS",
    "EpisodeRecorder",
    "EpisodeSummary",
    "StepRecord",
    "aggregate",
]

METRIC_COLUMNS: tuple[str, ...] = ("SR", "TD", "AD", "RC", "SM", "SS", "CDM", "CDS", "RM", "RS")


@dataclass(frozen=True, slots=True)
class StepRecord:
    """One env step as the metrics see it."""

    speed_kmh: float
    center_deviation_m: float  # absolute distance from the lane centre line
    reward: float
    distance_m: float  # distance travelled during this step


@dataclass(frozen=True)
class EpisodeSummary:
    """One episode's metrics; `aggregate` turns a list of these into the paper's table row."""

    steps: int
    distance_m: float  # survived distance: sum of the steps' distance_m
    route_length_m: float
    route_completion: float  # 0-1
    success: bool
    termination_reason: str
    collided: bool
    speed_mean: float  # km/h
    speed_std: float
    cd_mean: float  # m
    cd_std: float
    reward_mean: float
    reward_std: float
    reward_total: float
    red_lights: int = 0  # times the ego crossed a stop line while its light was red
    offroad_m: float = 0.0  # distance driven with the car's centre outside every driving lane

    def to_dict(self) -> dict[str, float | int | bool | str]:
        """Plain dict (JSON-friendly) of all fields."""
        return asdict(self)


def _mean_std(values: list[float]) -> tuple[float, float]:
    """Mean and population std of a list, (0.0, 0.0) when empty."""
    if not values:
        return 0.0, 0.0
    arr = np.asarray(values, dtype=np.float64)
    return float(arr.mean()), float(arr.std())


class EpisodeRecorder:
    """Collects per-step values during one episode and summarises them at its end."""

    __slots__ = ("_speed", "_cd", "_reward", "_dist")

    def __init__(self) -> None:
        """Start empty; call reset() at each episode start."""
        self._speed: list[float] = []
        self._cd: list[float] = []
        self._reward: list[float] = []
        self._dist: list[float] = []

    def reset(self) -> None:
        """Forget all recorded steps (new episode)."""
        self._speed.clear()
        self._cd.clear()
        self._reward.clear()
        self._dist.clear()

    def __len__(self) -> int:
        """Number of steps recorded so far."""
        return len(self._speed)

    def record(self, speed_kmh: float, center_deviation_m: float, reward: float, distance_m: float) -> None:
        """Append one step (the centre deviation is stored as its absolute value)."""
        self._speed.append(float(speed_kmh))
        self._cd.append(abs(float(center_deviation_m)))
        self._reward.append(float(reward))
        self._dist.append(float(distance_m))

    def record_step(self, step: StepRecord) -> None:
        """Append one StepRecord."""
        self.record(step.speed_kmh, step.center_deviation_m, step.reward, step.distance_m)

    def records(self) -> Iterator[StepRecord]:
        """The recorded steps, in order."""
        for s, c, r, d in zip(self._speed, self._cd, self._reward, self._dist, strict=True):
            yield StepRecord(s, c, r, d)

    @property
    def distance_m(self) -> float:
        """Distance travelled so far in this episode (m)."""
        return math.fsum(self._dist)

    def summary(
        self,
        route_length_m: float,
        route_completion: float,
        success: bool,
        termination_reason: str,
        collided: bool,
        red_lights: int = 0,
        offroad_m: float = 0.0,
    ) -> EpisodeSummary:
        """Summarise the recorded steps; an episode with no steps has means/stds of 0.0."""
        if not math.isfinite(route_length_m) or route_length_m < 0.0:
            raise ValueError(f"route_length_m must be finite and >= 0, got {route_length_m!r}")
        if not math.isfinite(route_completion) or not 0.0 <= route_completion <= 1.0:
            raise ValueError(f"route_completion must be in [0, 1], got {route_completion!r}")
        if not isinstance(termination_reason, str) or not termination_reason:
            raise ValueError(f"termination_reason must be a non-empty string, got {termination_reason!r}")
        speed_mean, speed_std = _mean_std(self._speed)
        cd_mean, cd_std = _mean_std(self._cd)
        reward_mean, reward_std = _mean_std(self._reward)
        return EpisodeSummary(
            steps=len(self._speed),
            distance_m=math.fsum(self._dist),
            route_length_m=float(route_length_m),
            route_completion=float(route_completion),
            success=bool(success),
            termination_reason=termination_reason,
            collided=bool(collided),
            speed_mean=speed_mean,
            speed_std=speed_std,
            cd_mean=cd_mean,
            cd_std=cd_std,
            reward_mean=reward_mean,
            reward_std=reward_std,
            reward_total=math.fsum(self._reward),
            red_lights=int(red_lights),
            offroad_m=float(offroad_m),
        )


def aggregate(summaries: Sequence[EpisodeSummary]) -> dict[str, float]:
    """The paper's table row (METRIC_COLUMNS) plus episodes, collision_rate and rate_<reason> per reason."""
    n = len(summaries)
    if n == 0:
        raise ValueError("aggregate() needs at least one EpisodeSummary, got an empty sequence")

    def mean_of(field: str) -> float:
        return math.fsum(float(getattr(s, field)) for s in summaries) / n

    td = math.fsum(s.distance_m for s in summaries)
    out: dict[str, float] = {
        "SR": sum(1 for s in summaries if s.success) / n,
        "TD": td,
        "AD": td / n,
        "RC": mean_of("route_completion"),
        "SM": mean_of("speed_mean"),
        "SS": mean_of("speed_std"),
        "CDM": mean_of("cd_mean"),
        "CDS": mean_of("cd_std"),
        "RM": mean_of("reward_mean"),
        "RS": mean_of("reward_std"),
        "episodes": n,
        "collision_rate": sum(1 for s in summaries if s.collided) / n,
    }
    counts: dict[str, int] = {}
    for s in summaries:
        counts[s.termination_reason] = counts.get(s.termination_reason, 0) + 1
    for reason in sorted(counts):
        out[f"rate_{reason}"] = counts[reason] / n
    return out
