"""Planar geometry for lanes: arc-length polylines, projection, offsets and smooth curves."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (rad) to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class Projection:
    """A point expressed in a polyline's frame: arc length s, signed lateral offset d (left +), heading."""

    s: float
    d: float
    heading: float
    segment: int


class Polyline:
    """A 2-D polyline with arc-length parametrisation; points are (N, 2), N >= 2, no zero-length segments."""

    def __init__(self, points: np.ndarray):
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        keep = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6]
        pts = pts[keep]
        if len(pts) < 2:
            raise ValueError("a polyline needs at least two distinct points")
        self.points = pts
        seg = np.diff(pts, axis=0)
        self.seg_len = np.linalg.norm(seg, axis=1)
        self.seg_dir = seg / self.seg_len[:, None]
        self.seg_heading = np.arctan2(self.seg_dir[:, 1], self.seg_dir[:, 0])
        self.s = np.r_[0.0, np.cumsum(self.seg_len)]

    @property
    def length(self) -> float:
        """Total arc length (m)."""
        return float(self.s[-1])

    def _segment(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.seg_len) - 1)

    def point_at(self, s: float | np.ndarray) -> np.ndarray:
        """Point(s) at arc length s (clamped to the ends)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        i = self._segment(s)
        return self.points[i] + self.seg_dir[i] * (s - self.s[i])[..., None]

    def heading_at(self, s: float | np.ndarray) -> np.ndarray:
        """Heading(s) (rad) of the segment at arc length s."""
        return self.seg_heading[self._segment(np.clip(np.asarray(s, dtype=float), 0.0, self.length))]

    def sample(self, step: float) -> np.ndarray:
        """Arc lengths every `step` metres from 0, always including the end."""
        n = max(int(np.ceil(self.length / step)), 1)
        return np.linspace(0.0, self.length, n + 1)

    def resample(self, step: float) -> Polyline:
        """The same curve with vertices about `step` metres apart."""
        return Polyline(self.point_at(self.sample(step)))

    def project(self, p: np.ndarray) -> Projection:
        """Nearest point on the polyline to p: arc length, signed lateral offset (left +) and heading."""
        rel = np.asarray(p, dtype=float) - self.points[:-1]
        t = np.clip(np.einsum("ij,ij->i", rel, self.seg_dir), 0.0, self.seg_len)
        foot = self.points[:-1] + self.seg_dir * t[:, None]
        i = int(np.argmin(np.sum((p - foot) ** 2, axis=1)))
        r = rel[i]
        d = float(self.seg_dir[i, 0] * r[1] - self.seg_dir[i, 1] * r[0])
        return Projection(float(self.s[i] + t[i]), d, float(self.seg_heading[i]), i)

    def offset(self, d: float) -> Polyline:
        """A parallel curve at lateral offset d (left +), with mitred vertex normals."""
        normals = np.stack([-self.seg_dir[:, 1], self.seg_dir[:, 0]], axis=1)
        vn = np.vstack([normals[:1], normals[:-1] + normals[1:], normals[-1:]])
        vn /= np.linalg.norm(vn, axis=1, keepdims=True)
        cos_half = np.einsum("ij,ij->i", vn, np.vstack([normals, normals[-1:]]))
        return Polyline(self.points + vn * (d / np.clip(cos_half, 0.3, None))[:, None])

    def reversed(self) -> Polyline:
        """The same curve traversed from its end to its start."""
        return Polyline(self.points[::-1])

    def trimmed(self, start: float, end: float) -> Polyline:
        """The part between arc lengths start and end (end measured from the start, end > start)."""
        inner = self.s[(self.s > start) & (self.s < end)]
        return Polyline(self.point_at(np.r_[start, inner, end]))


def catmull_rom(points: np.ndarray, step: float = 1.0) -> np.ndarray:
    """A smooth curve through `points` (centripetal-free uniform Catmull-Rom), about `step` m apart."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 3:
        return Polyline(pts).resample(step).points
    ext = np.vstack([2 * pts[0] - pts[1], pts, 2 * pts[-1] - pts[-2]])
    out = [pts[:1]]
    for i in range(1, len(ext) - 2):
        p0, p1, p2, p3 = ext[i - 1 : i + 3]
        n = max(int(np.ceil(np.linalg.norm(p2 - p1) / step)), 1)
        t = np.linspace(0, 1, n + 1)[1:, None]
        seg = 0.5 * (
            2 * p1
            + (p2 - p0) * t
            + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t**2
            + (3 * p1 - p0 - 3 * p2 + p3) * t**3
        )
        out.append(seg)
    return np.vstack(out)


def bezier_connector(p0: np.ndarray, h0: float, p3: np.ndarray, h3: float, step: float = 1.0) -> np.ndarray:
    """A junction connector from p0 (heading h0) to p3 (heading h3), points about `step` m apart.

    A turn is a fillet: straight, then the widest circular arc tangent to both headings' rays, then
    straight (its radius is the shorter distance to the rays' corner). Nearly parallel headings, or rays
    that do not meet ahead, get a cubic Bezier instead.
    """
    d0, d3 = np.array([np.cos(h0), np.sin(h0)]), np.array([np.cos(h3), np.sin(h3)])
    turn = float(wrap_angle(h3 - h0))
    cross = d0[0] * d3[1] - d0[1] * d3[0]
    if np.deg2rad(10) < abs(turn) < np.deg2rad(170):
        rhs = p3 - p0  # corner c = p0 + a d0 = p3 - b d3
        a = (rhs[0] * d3[1] - rhs[1] * d3[0]) / cross
        b = (d0[0] * rhs[1] - d0[1] * rhs[0]) / cross
        if a > 0 and b > 0:
            tan_half = np.tan(abs(turn) / 2)
            r = min(a, b) / tan_half
            q0 = p0 + (a - r * tan_half) * d0  # where the arc starts
            side = 1.0 if turn > 0 else -1.0
            center = q0 + side * r * np.array([-d0[1], d0[0]])
            start = float(np.arctan2(*(q0 - center)[::-1]))
            n = max(int(np.ceil(r * abs(turn) / step)), 2)
            ang = start + np.linspace(0.0, turn, n + 1)
            bend = center + r * np.stack([np.cos(ang), np.sin(ang)], axis=1)
            return np.vstack([p0[None], bend, p3[None]])
    chord = float(np.linalg.norm(p3 - p0))
    p1, p2 = p0 + chord / 3 * d0, p3 - chord / 3 * d3
    n = max(int(np.ceil(chord * 1.2 / step)), 2)
    t = np.linspace(0, 1, n + 1)[:, None]
    return (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3


def arc(center: np.ndarray, radius: float, a0: float, a1: float, step: float = 1.0) -> np.ndarray:
    """Points on a counter-clockwise circular arc from angle a0 to a1 (a1 > a0), about `step` m apart."""
    n = max(int(np.ceil(radius * (a1 - a0) / step)), 2)
    a = np.linspace(a0, a1, n + 1)
    return center + radius * np.stack([np.cos(a), np.sin(a)], axis=1)


def point_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Boolean mask: which of `points` (N, 2) lie inside `polygon` (M, 2) (even-odd rule)."""
    x, y = points[:, 0:1], points[:, 1:2]
    xa, ya = polygon[:, 0], polygon[:, 1]
    xb, yb = np.roll(xa, -1), np.roll(ya, -1)
    crosses = ((ya > y) != (yb > y)) & (x < (xb - xa) * (y - ya) / np.where(yb == ya, 1e-12, yb - ya) + xa)
    return np.count_nonzero(crosses, axis=1) % 2 == 1
