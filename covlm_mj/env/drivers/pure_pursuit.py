"""A scripted pure-pursuit driver that reads only the observation: a baseline and a test of the testbed."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PurePursuitConfig:
    """Lookahead, speed targets and gains; the car geometry matches `CarConfig`'s defaults."""

    target_speed_kmh: float = 25.0
    wheelbase_m: float = 2.7
    max_steer_deg: float = 35.0
    lookahead_min_m: float = 2.0
    lookahead_gain_s: float = 0.2  # lookahead grows with speed (m per m/s)
    max_lateral_accel: float = 5.0  # m/s^2: slows down for bends seen in the waypoints
    comfort_decel: float = 2.0  # m/s^2: how early it slows down before a bend
    speed_gain: float = 0.5  # throttle per km/h of speed error


class PurePursuitAgent:
    """Steers towards a waypoint one lookahead ahead and tracks a curvature-limited target speed."""

    def __init__(self, cfg: PurePursuitConfig = PurePursuitConfig()):
        self.cfg = cfg

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """[throttle, steer] in [-1, 1] from `waypoints` (ego frame) and `vehicle_measures`."""
        wps = np.asarray(obs["waypoints"], dtype=float)
        speed_kmh = float(obs["vehicle_measures"][2])
        target = min(self.cfg.target_speed_kmh, self.bend_speed_kmh(wps))
        throttle = self.cfg.speed_gain * (target - speed_kmh)
        return np.clip(np.array([throttle, self.steer(wps, speed_kmh)], np.float32), -1.0, 1.0)

    def steer(self, wps: np.ndarray, speed_kmh: float) -> float:
        """The steering command (+1 = full left) towards the waypoint one lookahead ahead (ego frame)."""
        cfg = self.cfg
        lookahead = cfg.lookahead_min_m + cfg.lookahead_gain_s * max(speed_kmh / 3.6, 0.0)
        dist = np.hypot(wps[:, 0], wps[:, 1])
        ahead = np.flatnonzero((dist >= lookahead) & (wps[:, 0] > 0))
        tx, ty = wps[ahead[0]] if len(ahead) else wps[-1]
        curvature = 2.0 * ty / max(tx * tx + ty * ty, 1e-6)
        return math.atan(cfg.wheelbase_m * curvature) / math.radians(cfg.max_steer_deg)

    def bend_speed_kmh(self, wps: np.ndarray) -> float:
        """The highest speed (km/h) from which every bend ahead can be reached braking gently and taken
        within the lateral-acceleration limit."""
        seg = np.diff(np.vstack([np.zeros(2), wps]), axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        keep = length > 0.1  # the route's end repeats its last waypoint
        seg, length = seg[keep], length[keep]
        if len(seg) < 3:
            return math.inf
        heading = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
        kappa = np.abs(np.diff(heading)) / (0.5 * (length[1:] + length[:-1]))
        if len(kappa) >= 3:
            kappa = np.convolve(kappa, np.ones(3) / 3, mode="same")  # one kink does not dominate
        dist = np.cumsum(length)[:-1]
        v_bend = np.sqrt(self.cfg.max_lateral_accel / np.maximum(kappa, 1e-4))
        return 3.6 * float(np.min(np.sqrt(v_bend**2 + 2.0 * self.cfg.comfort_decel * dist)))
