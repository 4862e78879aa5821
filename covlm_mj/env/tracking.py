"""Where the ego is on its route: progress, centreline deviation and heading error, updated every step."""

from __future__ import annotations

import math

import numpy as np

from covlm_mj.towns.routing import Route


class RouteTracker:
    """Projects the ego onto its route's dense waypoint polyline, searching a small window ahead.

    Searching only near the last match keeps a step O(1) and stops the ego "jumping" to a part of the
    route that passes close by (a loop, the other side of a junction).
    """

    def __init__(self, route: Route, window_back: int = 2, window_ahead: int = 8):
        self.route = route
        pts = route.waypoints
        self._start = pts[:-1]
        seg = np.diff(pts, axis=0)
        self._len = np.linalg.norm(seg, axis=1)
        self._dir = seg / self._len[:, None]
        self._back, self._ahead = window_back, window_ahead
        # per segment: start x, y, unit direction x, y, length (Python floats for the per-step loop)
        self._seg = np.column_stack([self._start, self._dir, self._len]).tolist()
        self._s = np.asarray(route.s, float).tolist()
        self.index = 0  # segment the ego is on
        self.s = 0.0  # arc length of the ego's projection
        self.deviation = 0.0  # signed lateral offset (m), left +
        self.heading_error = 0.0  # ego yaw - route heading (rad)
        self.max_s = 0.0

    def update(self, x: float, y: float, yaw: float) -> None:
        """Project (x, y) onto the route near the previous match and update the ego's route state.

        Plain Python over the ~10 candidate segments: ten tiny numpy calls cost more than the loop.
        """
        lo = max(self.index - self._back, 0)
        hi = min(self.index + self._ahead, len(self._seg))
        best, best_d2, best_t, best_r = lo, math.inf, 0.0, (0.0, 0.0)
        for i in range(lo, hi):
            sx, sy, dx, dy, length = self._seg[i]
            rx, ry = x - sx, y - sy
            t = min(max(rx * dx + ry * dy, 0.0), length)
            fx, fy = rx - dx * t, ry - dy * t
            d2 = fx * fx + fy * fy
            if d2 < best_d2:
                best, best_d2, best_t, best_r = i, d2, t, (rx, ry)
        self.index = best
        _, _, dx, dy, _ = self._seg[best]
        self.s = self._s[best] + best_t
        self.max_s = max(self.max_s, self.s)
        self.deviation = dx * best_r[1] - dy * best_r[0]
        err = yaw - math.atan2(dy, dx)
        self.heading_error = (err + math.pi) % (2 * math.pi) - math.pi

    def mark_complete(self) -> None:
        """The route is done (the ego reached its goal): completion becomes 1."""
        self.max_s = self.route.length

    @property
    def completion(self) -> float:
        """Fraction of the route covered so far (0-1), by the furthest projection reached."""
        return min(self.max_s / self.route.length, 1.0)

    def distance_to_goal(self, x: float, y: float) -> float:
        """Straight-line distance (m) from (x, y) to the route's last waypoint."""
        gx, gy = self.route.waypoints[-1]
        return math.hypot(gx - x, gy - y)

    def waypoints_ahead(self, n: int) -> np.ndarray:
        """The next n waypoints after the ego's segment (padded with the last one), world frame, (n, 2)."""
        pts = self.route.waypoints
        idx = np.minimum(np.arange(self.index + 1, self.index + 1 + n), len(pts) - 1)
        return pts[idx]
