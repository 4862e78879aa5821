"""Numba kernel of the pedestrians' per-step walk (:mod:`covlm_mj.sim.traffic.pedestrians` is its caller).

A normal step moves every walker along its sidewalk polyline: ~a dozen numpy calls on ~20 elements, where
numpy's fixed cost per call was most of the time. The loop does the same IEEE operations in the same order
(a product, then a sum; no fastmath, no FMA contraction), so positions are bit for bit numpy's.
"""

from __future__ import annotations

import numpy as np

from covlm_mj.sim.traffic.kernels import traffic_jit

WALK = 0  # the pedestrians' walking mode (pedestrians.WALK)


@traffic_jit
def walk_sidewalks(
    s: np.ndarray,
    rate: np.ndarray,
    c_inv: np.ndarray,
    c_kmax: np.ndarray,
    c_off: np.ndarray,
    pts: np.ndarray,
    dpts: np.ndarray,
    xy: np.ndarray,
    mode: np.ndarray,
    active: np.ndarray,
    m: int,
    dt: float,
    still: bool,
) -> None:
    """Advance arc length s by rate * dt for the first m slots and put each on its sidewalk polyline
    (segment floor(s / ds), capped at the last one); with `still`, slots off the sidewalk or parked keep
    their xy (they are moved elsewhere, or not at all)."""
    for i in range(m):
        si = s[i] + rate[i] * dt
        s[i] = si
        u = si * c_inv[i]
        k = int(u)  # numpy's astype(intp): truncation toward zero
        if c_kmax[i] < k:
            k = c_kmax[i]
        idx = c_off[i] + k
        if still and (mode[i] != WALK or not active[i]):
            continue
        f = u - k
        xy[i, 0] = pts[idx, 0] + dpts[idx, 0] * f
        xy[i, 1] = pts[idx, 1] + dpts[idx, 1] * f
