"""The Intelligent Driver Model (Treiber et al. 2000), vectorised over vehicles and candidate leaders."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class IDMParams:
    """Car-following parameters; desired speed = lane limit x a per-vehicle factor from `speed_factor`."""

    speed_factor: tuple[float, float] = (0.75, 1.0)
    time_headway: float = 1.5  # s
    min_gap: float = 2.0  # m, bumper to bumper when stopped
    max_accel: float = 1.5  # m/s^2
    comfort_decel: float = 2.0  # m/s^2
    max_decel: float = 8.0  # m/s^2, hard limit on braking
    delta: float = 4.0
    lateral_accel: float = 2.5  # m/s^2: speed limit in bends, sqrt(lateral_accel * radius)

    def __post_init__(self) -> None:
        lo, hi = self.speed_factor
        if not 0 < lo <= hi:
            raise ValueError(f"speed_factor must be (lo, hi) with 0 < lo <= hi, got {self.speed_factor}")
        for name in ("time_headway", "min_gap", "max_accel", "comfort_decel", "max_decel", "lateral_accel"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


def idm_acceleration(
    p: IDMParams, v: np.ndarray, v0: np.ndarray, gaps: np.ndarray, lead_v: np.ndarray
) -> np.ndarray:
    """IDM acceleration of vehicles at speed v (N,) with desired speed v0 (N,), given K candidate leaders
    per vehicle: bumper gaps (N, K) (inf = none) and their speeds (N, K); the most restrictive one wins."""
    a = p.max_accel
    vv = v[:, None]
    s_star = vv - lead_v
    s_star *= 0.5 / math.sqrt(a * p.comfort_decel)
    s_star += p.time_headway
    s_star *= vv
    np.maximum(s_star, 0.0, out=s_star)
    s_star += p.min_gap
    s_star /= np.maximum(gaps, 0.05)
    inter = s_star.max(axis=1)
    free = v / np.maximum(v0, 0.1)
    free *= free
    acc = 1.0 - free * free if p.delta == 4.0 else 1.0 - free ** (p.delta / 2)
    acc -= inter * inter
    acc *= a
    return np.minimum(np.maximum(acc, -p.max_decel), a)
