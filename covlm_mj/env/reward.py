"""The paper's lane-keeping reward (`reward_fn5` of the CARLA-SB3 lineage), cheap enough to call every step.

r = speed_factor * centering_factor * angle_factor * std_factor, and `penalty` on a terminal failure step.
In the paper's words r = r_collision + r_eff + r_lane: collision -> penalty, efficiency -> the speed factor,
lane -> centering * angle * std.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "LaneReward",
    "RewardConfig",
    "RewardTerms",
    "angle_factor",
    "centering_factor",
    "hazard_speed_factor",
    "speed_factor",
    "std_factor",
]


@dataclass(frozen=True)
class RewardConfig:
    """Reward parameters; the defaults are the paper's (DESIGN.md, "The paper, in numbers") except the
    minimum speed: with the paper's 0 km/h the speed factor is 1 at any speed below the target, standing
    still included, so a policy earns full reward by braking. 15 km/h (CARLA-SB3's reward_fn5 default)
    makes the speed factor v / 15 below it; `configs/paper.yaml` restores 0 for exact reproduction."""

    min_speed_kmh: float = 15.0
    max_speed_kmh: float = 28.8
    target_speed_kmh: float = 25.0
    max_distance_m: float = 4.0  # max distance from the lane centre
    max_std_center_lane_m: float = 0.4
    max_angle_center_lane_deg: float = 90.0
    penalty: float = -10.0  # reward of a terminal failure step
    std_window: int = 30  # number of last |lateral deviations| for the std factor
    # Hazard-aware efficiency (not the paper's; off by default): where a leader in the path or a red light
    # caps the speed from which the ego can still stop `hazard_margin_m` short of it at `hazard_decel`
    # (`covlm_mj.env.hazards`), any speed up to that cap earns the full speed factor, and each km/h above
    # it costs 1 / target_speed_kmh (`hazard_speed_factor`): standing behind a stopped car pays.
    hazard_speed: bool = False
    hazard_decel: float = 2.5  # m/s^2, the expert's comfortable braking
    hazard_margin_m: float = 2.0  # bumper gap left to the hazard

    def __post_init__(self) -> None:
        """Reject configs that would divide by zero or invert the reward's shape."""
        for name in (
            "min_speed_kmh",
            "max_speed_kmh",
            "target_speed_kmh",
            "max_distance_m",
            "max_std_center_lane_m",
            "max_angle_center_lane_deg",
            "penalty",
            "hazard_decel",
            "hazard_margin_m",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"RewardConfig.{name} must be a finite number, got {value!r}")
        if self.min_speed_kmh < 0.0:
            raise ValueError(f"RewardConfig.min_speed_kmh must be >= 0, got {self.min_speed_kmh!r}")
        if self.target_speed_kmh < self.min_speed_kmh:
            raise ValueError(
                f"RewardConfig.target_speed_kmh must be >= min_speed_kmh ({self.min_speed_kmh!r}), "
                f"got {self.target_speed_kmh!r}"
            )
        if self.max_speed_kmh <= self.target_speed_kmh:
            raise ValueError(
                f"RewardConfig.max_speed_kmh must be > target_speed_kmh ({self.target_speed_kmh!r}), "
                f"got {self.max_speed_kmh!r}"
            )
        if not isinstance(self.hazard_speed, bool):
            raise ValueError(f"RewardConfig.hazard_speed must be true or false, got {self.hazard_speed!r}")
        if self.hazard_margin_m < 0.0:
            raise ValueError(f"RewardConfig.hazard_margin_m must be >= 0, got {self.hazard_margin_m!r}")
        for name in ("max_distance_m", "max_std_center_lane_m", "max_angle_center_lane_deg", "hazard_decel"):
            value = getattr(self, name)
            if value <= 0.0:
                raise ValueError(f"RewardConfig.{name} must be > 0, got {value!r}")
        window = self.std_window
        if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
            raise ValueError(f"RewardConfig.std_window must be an integer >= 1, got {window!r}")


def speed_factor(v_kmh: float, cfg: RewardConfig) -> float:
    """Efficiency term: v/min below min speed (min > 0 only), 1 up to target, linear fall above target.

    Above max speed it goes negative; that is the paper's shape and is kept.
    """
    if cfg.min_speed_kmh > 0.0 and v_kmh < cfg.min_speed_kmh:
        return v_kmh / cfg.min_speed_kmh
    if v_kmh > cfg.target_speed_kmh:
        return 1.0 - (v_kmh - cfg.target_speed_kmh) / (cfg.max_speed_kmh - cfg.target_speed_kmh)
    return 1.0


def hazard_speed_factor(v_kmh: float, cap_kmh: float, cfg: RewardConfig) -> float:
    """Efficiency term under a hazard that caps the safe speed at `cap_kmh`: 1 at any speed up to the cap
    (standing included), then 1 / target_speed_kmh less per km/h above it; never above `speed_factor`.
    A cap at or above the target speed changes nothing."""
    plain = speed_factor(v_kmh, cfg)
    if cap_kmh >= cfg.target_speed_kmh:
        return plain
    if v_kmh <= cap_kmh:
        return 1.0
    return min(plain, 1.0 - (v_kmh - cap_kmh) / cfg.target_speed_kmh)


def centering_factor(d_m: float, cfg: RewardConfig) -> float:
    """Lane term: 1 on the centre line, 0 at (and beyond) max_distance_m either side."""
    return max(1.0 - abs(d_m) / cfg.max_distance_m, 0.0)


def angle_factor(angle_rad: float, cfg: RewardConfig) -> float:
    """Lane term: 1 when aligned with the lane, 0 at (and beyond) max_angle_center_lane_deg."""
    return max(1.0 - abs(math.degrees(angle_rad)) / cfg.max_angle_center_lane_deg, 0.0)


def std_factor(std_m: float, cfg: RewardConfig) -> float:
    """Lane term: 1 for a steady lateral position, 0 when the deviations' std reaches max_std."""
    return max(1.0 - std_m / cfg.max_std_center_lane_m, 0.0)


@dataclass(frozen=True, slots=True)
class RewardTerms:
    """The factors behind one step's reward, for the env's `info` (the paper's r_eff / r_lane)."""

    speed: float = 0.0
    centering: float = 0.0
    angle: float = 0.0
    std: float = 0.0
    deviation_std_m: float = 0.0  # std of the last min(n, std_window) |lateral deviations|
    failed: bool = False
    reward: float = 0.0

    @property
    def r_eff(self) -> float:
        """Efficiency part of the reward (the speed factor)."""
        return self.speed

    @property
    def r_lane(self) -> float:
        """Lane part of the reward (centering * angle * std)."""
        return self.centering * self.angle * self.std

    def to_dict(self) -> dict[str, float | bool]:
        """Plain dict (with r_eff and r_lane) for the env's info."""
        out: dict[str, float | bool] = {name: getattr(self, name) for name in self.__slots__}
        out["r_eff"] = self.r_eff
        out["r_lane"] = self.r_lane
        return out


class LaneReward:
    """Per-episode stateful reward; a ring buffer holds the last |lateral deviations| for the std factor."""

    __slots__ = ("cfg", "_buf", "_count", "_pos", "terms")

    def __init__(self, cfg: RewardConfig | None = None) -> None:
        """Preallocate the deviation buffer; call reset() at each episode start."""
        self.cfg = cfg if cfg is not None else RewardConfig()
        self._buf = np.zeros(int(self.cfg.std_window), dtype=np.float64)
        self._count = 0
        self._pos = 0
        self.terms = RewardTerms()

    def reset(self) -> None:
        """Forget the deviation history and the last terms (new episode)."""
        self._buf.fill(0.0)
        self._count = 0
        self._pos = 0
        self.terms = RewardTerms()

    @property
    def history_len(self) -> int:
        """Number of deviations currently in the std window (min(steps, std_window))."""
        return self._count

    def history(self) -> np.ndarray:
        """Copy of the deviations in the window, oldest first."""
        n = self._count
        if n < self._buf.shape[0]:
            return self._buf[:n].copy()
        return np.roll(self._buf, -self._pos)

    def deviation_std(self) -> float:
        """Population std of the |deviations| in the window (0 when empty)."""
        n = self._count
        if n <= 1:
            return 0.0
        window = self._buf.tolist()[:n]  # 30 floats: plain Python beats numpy's per-call overhead 4x
        mean = math.fsum(window) / n
        return math.sqrt(math.fsum((x - mean) ** 2 for x in window) / n)

    def __call__(
        self,
        speed_kmh: float,
        center_distance_m: float,
        heading_error_rad: float,
        failed: bool,
        cap_kmh: float = math.inf,
    ) -> float:
        """Record |center_distance_m|; return `penalty` if failed, else the product of the four factors
        (`cap_kmh`: the hazard's cap on the safe speed, for `hazard_speed`; inf: none)."""
        cfg = self.cfg
        buf = self._buf
        buf[self._pos] = abs(center_distance_m)
        self._pos += 1
        if self._pos == buf.shape[0]:
            self._pos = 0
        if self._count < buf.shape[0]:
            self._count += 1

        dev_std = self.deviation_std()
        f_speed = hazard_speed_factor(speed_kmh, cap_kmh, cfg)
        f_center = centering_factor(center_distance_m, cfg)
        f_angle = angle_factor(heading_error_rad, cfg)
        f_std = std_factor(dev_std, cfg)
        reward = float(cfg.penalty) if failed else f_speed * f_center * f_angle * f_std
        self.terms = RewardTerms(
            speed=f_speed,
            centering=f_center,
            angle=f_angle,
            std=f_std,
            deviation_std_m=dev_std,
            failed=bool(failed),
            reward=reward,
        )
        return reward
