"""OpenDRIVE plan-view geometry and polynomials evaluated at arc lengths.

:func:`reference_line` gives the road's reference line (x, y, heading) at any arc lengths s, exactly for
lines and arcs and by dense numerical integration (errors well below a millimetre) for spirals (clothoids),
poly3 and paramPoly3, which are re-parametrised by arc length. :func:`poly_at` evaluates piecewise cubic
records (lane offsets, widths, elevation).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from covlm_mj.towns.opendrive.model import Geometry, Poly3, XodrError

DENSE_STEP_M = 0.05  # integration step for curves without a closed form


def poly_at(records: Sequence[Poly3], s: np.ndarray, default: float = 0.0) -> np.ndarray:
    """Piecewise cubic value at `s` (same frame as the records' own s); `default` where none applies."""
    s = np.asarray(s, dtype=float)
    if not records:
        return np.full(s.shape, default)
    starts = np.array([r.s for r in records])
    idx = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(records) - 1)
    coef = np.array([(r.a, r.b, r.c, r.d) for r in records])[idx]
    t = s - starts[idx]
    return coef[..., 0] + t * (coef[..., 1] + t * (coef[..., 2] + t * coef[..., 3]))


def _dense_local(g: Geometry, where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local (u, v), tangent angle and arc length on a dense parameter grid of a curved element."""
    p = g.params
    n = max(int(np.ceil(max(g.length, 1e-9) / DENSE_STEP_M)), 8)
    if g.kind == "spiral":
        k0, k1 = float(p["curvStart"]), float(p["curvEnd"])
        s = np.linspace(0.0, g.length, n + 1)
        theta = k0 * s + (k1 - k0) * s**2 / (2 * max(g.length, 1e-12))
        ds = np.diff(s)
        c, sn = np.cos(theta), np.sin(theta)
        u = np.r_[0.0, np.cumsum(0.5 * (c[1:] + c[:-1]) * ds)]
        v = np.r_[0.0, np.cumsum(0.5 * (sn[1:] + sn[:-1]) * ds)]
        return np.stack([u, v], axis=1), theta, s
    if g.kind == "poly3":
        a, b, c, d = (float(p.get(k, 0.0)) for k in "abcd")
        # u runs along the local x axis; a poly3 never turns back, so u is at most the length
        uu = np.linspace(0.0, g.length, n + 1)
        vv = a + b * uu + c * uu**2 + d * uu**3
        dv = b + 2 * c * uu + 3 * d * uu**2
        uv, theta = np.stack([uu, vv], axis=1), np.arctan(dv)
    elif g.kind == "paramPoly3":
        coef = {k: float(p.get(k, 0.0)) for k in ("aU", "bU", "cU", "dU", "aV", "bV", "cV", "dV")}
        prange = p.get("pRange", "normalized")
        if prange not in ("normalized", "arcLength"):
            raise XodrError(f"{where}: paramPoly3 pRange {prange!r} is not normalized/arcLength")
        pp = np.linspace(0.0, 1.0 if prange == "normalized" else g.length, n + 1)
        uu = coef["aU"] + coef["bU"] * pp + coef["cU"] * pp**2 + coef["dU"] * pp**3
        vv = coef["aV"] + coef["bV"] * pp + coef["cV"] * pp**2 + coef["dV"] * pp**3
        du = coef["bU"] + 2 * coef["cU"] * pp + 3 * coef["dU"] * pp**2
        dv = coef["bV"] + 2 * coef["cV"] * pp + 3 * coef["dV"] * pp**2
        uv, theta = np.stack([uu, vv], axis=1), np.arctan2(dv, du)
    else:
        raise XodrError(f"{where}: unsupported plan-view geometry {g.kind!r}")
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(uv, axis=0), axis=1))]
    if arc[-1] > 1e-9:
        arc *= g.length / arc[-1]  # the file's length is the truth; the curve's own differs by rounding
    return uv, theta, arc


def _element(g: Geometry, ds: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    """Global (x, y) and heading at offsets `ds` (0..length) along one plan-view element."""
    ch, sh = np.cos(g.hdg), np.sin(g.hdg)
    if g.kind == "line":
        return np.stack([g.x + ch * ds, g.y + sh * ds], axis=1), np.full(ds.shape, g.hdg)
    if g.kind == "arc":
        k = float(g.params.get("curvature", 0.0))
        if abs(k) < 1e-12:
            return np.stack([g.x + ch * ds, g.y + sh * ds], axis=1), np.full(ds.shape, g.hdg)
        h = g.hdg + k * ds
        xy = np.stack([g.x + (np.sin(h) - sh) / k, g.y - (np.cos(h) - ch) / k], axis=1)
        return xy, h
    uv, theta, arc = _dense_local(g, where)
    u, v, th = (np.interp(ds, arc, col) for col in (uv[:, 0], uv[:, 1], np.unwrap(theta)))
    xy = np.stack([g.x + ch * u - sh * v, g.y + sh * u + ch * v], axis=1)
    return xy, g.hdg + th


def reference_line(geometry: Sequence[Geometry], s: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) (N, 2) and heading (N,) of a road's reference line at arc lengths `s` (N,)."""
    s = np.asarray(s, dtype=float)
    xy, hdg = np.zeros((len(s), 2)), np.zeros(len(s))
    starts = np.array([g.s for g in geometry])
    idx = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(geometry) - 1)
    for i, g in enumerate(geometry):
        mask = idx == i
        if mask.any():
            ds = np.clip(s[mask] - g.s, 0.0, g.length)
            xy[mask], hdg[mask] = _element(g, ds, f"{where} geometry at s={g.s:g}")
    return xy, hdg
