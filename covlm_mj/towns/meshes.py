"""Triangle-mesh helpers for town scenery: prisms, ribbons, low-poly solids and a per-(layer, chunk) merger.

Every builder returns ``(vertices (N, 3), faces (M, 3))`` with counter-clockwise faces seen from outside,
so MuJoCo's normals point outwards. :class:`MeshAccumulator` collects such pieces per layer (a semantic class
with one colour) and per square chunk of the ground, and emits one visual mesh geom per (layer, chunk).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import mujoco

Piece = tuple[np.ndarray, np.ndarray]
THIN_M = 0.05  # pieces thinner than this are drawn as their top face only


# --- 2-D helpers ---------------------------------------------------------------------------------
def simplify_strip(center: np.ndarray, widths: np.ndarray | None, tol: float) -> np.ndarray:
    """Indices of the points to keep: Douglas-Peucker on position (and width, when given) together."""
    n = len(center)
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        a, b = center[i], center[j]
        ab = b - a
        length = float(np.hypot(*ab))
        rel = center[i + 1 : j] - a
        if length > 1e-9:
            t = np.clip(rel @ ab / length**2, 0.0, 1.0)
            dist = np.abs(ab[0] * rel[:, 1] - ab[1] * rel[:, 0]) / length
        else:
            t, dist = np.zeros(len(rel)), np.linalg.norm(rel, axis=1)
        if widths is not None:
            dist = np.maximum(dist, np.abs(widths[i + 1 : j] - (widths[i] + t * (widths[j] - widths[i]))))
        k = int(np.argmax(dist))
        if dist[k] > tol:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return np.flatnonzero(keep)


def simplify(points: np.ndarray, tol: float = 0.05, max_len: float = 25.0) -> np.ndarray:
    """Drop nearly collinear vertices (Douglas-Peucker, `tol` m); split segments longer than `max_len`."""
    pts = np.asarray(points, dtype=float)
    keep = simplify_strip(pts, None, tol).tolist()
    out = [pts[keep[0]]]
    for a, b in zip(keep[:-1], keep[1:], strict=True):
        seg = pts[b] - pts[a]
        n = int(np.ceil(np.linalg.norm(seg) / max_len))
        out += [pts[a] + seg * t for t in np.arange(1, n + 1) / n]
    return np.array(out)


def dedupe(points: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """The polyline without repeated consecutive points."""
    pts = np.asarray(points, dtype=float)
    return pts[np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > eps]]


def vertex_normals(points: np.ndarray) -> np.ndarray:
    """Left unit normals at the vertices of a polyline, mitred (scaled by 1/cos of half the turn)."""
    seg = np.diff(points, axis=0)
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    normals = np.stack([-seg[:, 1], seg[:, 0]], axis=1)
    vn = np.vstack([normals[:1], normals[:-1] + normals[1:], normals[-1:]])
    vn /= np.linalg.norm(vn, axis=1, keepdims=True)
    cos_half = np.einsum("ij,ij->i", vn, np.vstack([normals, normals[-1:]]))
    return vn / np.clip(cos_half, 0.3, None)[:, None]


def signed_area(poly: np.ndarray) -> float:
    """Signed area of a closed polygon (positive when counter-clockwise)."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of 2-D points (monotone chain)."""
    pts = sorted({(round(float(x), 6), round(float(y), 6)) for x, y in points})
    if len(pts) < 3:
        return np.array(pts, dtype=float)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    upper: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def triangulate(poly: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of a simple counter-clockwise polygon: (N - 2, 3) vertex indices."""
    idx = list(range(len(poly)))
    tris = []
    guard = 0
    while len(idx) > 3 and guard < 10 * len(poly):
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = poly[i0], poly[i1], poly[i2]
            if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) <= 1e-12:
                continue  # reflex or degenerate corner
            others = [poly[j] for j in idx if j not in (i0, i1, i2)]
            if others and _inside_triangle(np.array(others), a, b, c).any():
                continue
            tris.append((i0, i1, i2))
            idx.pop(k)
            break
        else:
            break  # no ear found (self-intersecting input): fan the rest
    tris += [(idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1)]
    return np.array(tris, dtype=int)


def _inside_triangle(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    def side(u, v):
        return (v[0] - u[0]) * (p[:, 1] - u[1]) - (v[1] - u[1]) * (p[:, 0] - u[0])

    return (side(a, b) >= 0) & (side(b, c) >= 0) & (side(c, a) >= 0)


def circle(center: np.ndarray, radius: float, n: int = 8) -> np.ndarray:
    """A regular counter-clockwise n-gon."""
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.asarray(center, float) + radius * np.stack([np.cos(a), np.sin(a)], axis=1)


def rectangle(center: np.ndarray, length: float, width: float, yaw: float) -> np.ndarray:
    """Counter-clockwise corners of a `length` x `width` rectangle whose length axis points along `yaw`."""
    c, s = np.cos(yaw), np.sin(yaw)
    half = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]]) * [length / 2, width / 2]
    return np.asarray(center, float) + half @ np.array([[c, s], [-s, c]])


# --- 3-D pieces ----------------------------------------------------------------------------------
def prism(
    loop: np.ndarray,
    top: np.ndarray,
    z0: float,
    z1: float,
    z1_loop: np.ndarray | None = None,
    walls: np.ndarray | None = None,
) -> Piece:
    """Extrude a counter-clockwise loop with top-face triangles `top` from z0 to z1 (no bottom face).

    Pieces thinner than THIN_M (road surfaces, markings) get no side walls: a 1-2 cm wall is below a
    pixel in every camera, and walls were two thirds of the triangles the renderer rasterised.
    `walls` (a bool per loop edge k -> k+1) keeps only some walls, e.g. a kerb's road-facing side.
    """
    n = len(loop)
    zt = np.full(n, z1) if z1_loop is None else z1_loop
    verts = np.vstack([np.c_[loop, zt], np.c_[loop, np.full(n, z0)]])
    if float(np.max(zt)) - z0 < THIN_M:
        return verts, np.asarray(top)  # the bottom ring stays: it keeps the mesh a solid for MuJoCo
    k = np.arange(n) if walls is None else np.flatnonzero(walls)
    k1 = (k + 1) % n
    sides = np.vstack([np.stack([n + k, n + k1, k1], 1), np.stack([n + k, k1, k], 1)])
    return verts, np.vstack([top, sides])


def polygon_prism(poly: np.ndarray, z0: float, z1: float) -> Piece:
    """A flat-topped prism over a simple polygon (either orientation)."""
    poly = np.asarray(poly, float)
    if signed_area(poly) < 0:
        poly = poly[::-1]
    return prism(poly, triangulate(poly), z0, z1)


def ribbon(left: np.ndarray, right: np.ndarray, z0: float, z1: float, walls: str = "both") -> Piece:
    """A thin prism between two paired edge polylines (left and right seen in the direction of travel);
    `walls` = "left" or "right" keeps the side wall of that edge only (plus the two end caps)."""
    n = len(left)
    loop = np.vstack([right, left[::-1]])  # counter-clockwise seen from above
    i = np.arange(n - 1)
    li, li1 = 2 * n - 1 - i, 2 * n - 2 - i
    top = np.vstack([np.stack([i, i + 1, li1], 1), np.stack([i, li1, li], 1)])
    if walls not in ("both", "left", "right"):
        raise ValueError(f"walls must be 'both', 'left' or 'right', got {walls!r}")
    keep = None
    if walls != "both":
        keep = np.ones(2 * n, bool)  # edge k joins loop vertices k and k+1: 0..n-2 right, n..2n-2 left
        keep[n : 2 * n - 1] = walls == "left"
        keep[: n - 1] = walls == "right"
    return prism(loop, top, z0, z1, walls=keep)


def offset_ribbon(
    points: np.ndarray, d_right: float, d_left: float, z0: float, z1: float, walls: str = "both"
) -> Piece:
    """A ribbon between lateral offsets d_right < d_left (left +) of a centreline."""
    points = dedupe(points)
    vn = vertex_normals(points)
    return ribbon(points + vn * d_left, points + vn * d_right, z0, z1, walls)


def box(center: np.ndarray, length: float, width: float, yaw: float, z0: float, z1: float) -> Piece:
    """An upright box standing on z0."""
    return polygon_prism(rectangle(center, length, width, yaw), z0, z1)


def frustum(center: np.ndarray, r0: float, r1: float, z0: float, z1: float, n: int = 8) -> Piece:
    """A cylinder (r0 == r1) or truncated cone standing on z0, with n sides and a flat top."""
    bottom = circle(center, r0, n)
    top_ring = circle(center, max(r1, 1e-3), n)
    verts = np.vstack([np.c_[top_ring, np.full(n, z1)], np.c_[bottom, np.full(n, z0)]])
    k = np.arange(n)
    k1 = (k + 1) % n
    walls = np.vstack([np.stack([n + k, n + k1, k1], 1), np.stack([n + k, k1, k], 1)])
    top = np.stack([np.zeros(n - 2, int), np.arange(1, n - 1), np.arange(2, n)], 1)
    return verts, np.vstack([top, walls])


_ICO_V = None
_ICO_F = None


def _icosahedron() -> Piece:
    global _ICO_V, _ICO_F
    if _ICO_V is None:
        t = (1 + 5**0.5) / 2
        v = np.array(
            [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t]]
            + [[0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
            dtype=float,
        )
        _ICO_V = v / np.linalg.norm(v, axis=1, keepdims=True)
        _ICO_F = np.array(
            [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4]]
            + [[11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8]]
            + [[3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
        )
    return _ICO_V, _ICO_F


def blob(center: np.ndarray, radii: tuple[float, float, float]) -> Piece:
    """A low-poly ellipsoid (icosahedron, 20 faces): tree canopies."""
    v, f = _icosahedron()
    return np.asarray(center, float) + v * np.asarray(radii), f.copy()


def gable_roof(center: np.ndarray, length: float, width: float, yaw: float, z0: float, rise: float) -> Piece:
    """A gable roof over a `length` x `width` footprint, ridge along the length axis."""
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, s], [-s, c]])
    base = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1], [1, 0], [-1, 0]]) * [length / 2, width / 2]
    xy = np.asarray(center, float) + base @ rot
    z = np.array([z0, z0, z0, z0, z0 + rise, z0 + rise])
    faces = np.array([[0, 4, 3], [3, 4, 5], [1, 2, 4], [2, 5, 4], [0, 1, 4], [2, 3, 5]])
    return np.c_[xy, z], faces


# --- scenery objects (lists of (layer name, piece)) -----------------------------------------------------
Parts = list[tuple[str, Piece]]


def building_parts(center, length: float, width: float, yaw: float, height: float, kind: str) -> Parts:
    """A box in the `kind` layer; houses get a gable roof, shops a window, offices and towers window bands."""
    parts: Parts = [(kind, box(center, length, width, yaw, 0.0, height))]
    if kind == "house":
        if length >= width:
            parts.append(("roof", gable_roof(center, length, width, yaw, height, min(0.35 * width, 3.5))))
        else:
            roof = gable_roof(center, width, length, yaw + np.pi / 2, height, min(0.35 * length, 3.5))
            parts.append(("roof", roof))
    elif kind == "shop":
        parts.append(("glass", box(center, length + 0.1, width + 0.1, yaw, 0.6, min(2.6, height - 0.5))))
    else:
        for z in np.arange(1.2, height - 1.5, 3.5):
            parts.append(("glass", box(center, length + 0.1, width + 0.1, yaw, z, z + 1.5)))
    return parts


def tree_parts(xy, radius: float, trunk: float, crown: float, z0: float = 0.0) -> Parts:
    """A six-sided trunk and a low-poly canopy of radius `crown` above it."""
    return [
        ("trunk", frustum(xy, radius, 0.8 * radius, z0, z0 + trunk + 0.5 * crown, n=6)),
        ("canopy", blob((*xy, z0 + trunk + 0.7 * crown), (crown, crown, 0.85 * crown))),
    ]


def street_light_parts(xy, lamp_dir: np.ndarray, height: float = 6.5) -> Parts:
    """A pole with an arm and a lamp pointing along the unit vector `lamp_dir`."""
    yaw = float(np.arctan2(lamp_dir[1], lamp_dir[0]))
    return [
        ("pole", frustum(xy, 0.1, 0.07, 0.0, height, n=6)),
        ("pole", box(xy + lamp_dir * 0.9, 1.8, 0.12, yaw, height - 0.2, height - 0.05)),
        ("pole", box(xy + lamp_dir * 1.7, 0.6, 0.3, yaw, height - 0.4, height - 0.15)),
    ]


def sign_parts(xy, yaw: float, height: float = 3.2) -> Parts:
    """A sign post with a plate facing `yaw`."""
    return [
        ("pole", frustum(xy, 0.07, 0.06, 0.0, height, n=6)),
        ("pole", box(xy, 0.06, 0.7, yaw, height - 0.8, height)),
    ]


def cone_parts(xy, yaw: float) -> Parts:
    """A 0.7 m traffic cone on a square base."""
    return [("cone", frustum(xy, 0.2, 0.03, 0.0, 0.7, n=8)), ("cone", box(xy, 0.45, 0.45, yaw, 0.0, 0.04))]


def barrier_parts(xy, yaw: float, length: float = 1.6) -> Parts:
    """A 0.9 m high, 0.35 m thick barrier block along `yaw`."""
    return [("barrier", box(xy, length, 0.35, yaw, 0.0, 0.9))]


# --- merging ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Layer:
    """One kind of scenery: its semantic class and colour (one mesh per layer and chunk)."""

    name: str
    cls: int
    rgba: tuple[float, float, float, float]
    specular: float = 0.1
    shininess: float = 0.1


class MeshAccumulator:
    """Collects triangles per (layer, chunk) and emits one visual mesh geom for each at the end."""

    def __init__(self, chunk: float = 100.0, origin: tuple[float, float] = (0.0, 0.0)):
        self.chunk = chunk
        self.origin = np.asarray(origin, float)
        self._parts: dict[tuple[str, int, int], list[Piece]] = {}

    def _chunk_of(self, xy: np.ndarray) -> np.ndarray:
        return np.floor((xy - self.origin) / self.chunk).astype(int)

    def add_parts(self, parts: Parts) -> None:
        """Add (layer, piece) pairs, each piece whole."""
        for layer, piece in parts:
            self.add(layer, piece)

    def add(self, layer: str, piece: Piece, split: bool = False) -> None:
        """Add a piece; `split` puts each face in the chunk of its centroid, else the whole piece in one."""
        verts, faces = piece
        if split:
            cent = verts[faces, :2].mean(axis=1)
            keys = self._chunk_of(cent)
            uniq, inv = np.unique(keys, axis=0, return_inverse=True)
            inv = inv.ravel()
            if len(uniq) > 1:
                # chunks that would get fewer than 4 vertices (MuJoCo's minimum) join the biggest one
                nvert = np.array([len(np.unique(faces[inv == u])) for u in range(len(uniq))])
                inv = np.where(nvert[inv] < 4, int(np.argmax(nvert)), inv)
                for u in np.unique(inv):
                    used, remap = np.unique(faces[inv == u], return_inverse=True)
                    self._store(layer, tuple(uniq[u]), (verts[used], remap.reshape(-1, 3)))
                return
            self._store(layer, tuple(uniq[0]), piece)
            return
        key = self._chunk_of(verts[:, :2].mean(axis=0))
        self._store(layer, (int(key[0]), int(key[1])), piece)

    def _store(self, layer: str, key: tuple[int, int], piece: Piece) -> None:
        self._parts.setdefault((layer, int(key[0]), int(key[1])), []).append(piece)

    def meshes(self) -> dict[tuple[str, int, int], Piece]:
        """The merged (vertices, faces) per (layer, chunk x, chunk y), degenerate faces removed."""
        out = {}
        for key in sorted(self._parts):
            parts = self._parts[key]
            offsets = np.cumsum([0] + [len(v) for v, _ in parts])
            verts = np.vstack([v for v, _ in parts])
            faces = np.vstack([f + o for (_, f), o in zip(parts, offsets[:-1], strict=True)])
            tri = verts[faces]
            area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
            faces = faces[area > 1e-8]
            if len(faces):
                out[key] = (verts, faces)
        return out

    def emit(self, spec: mujoco.MjSpec, layers: dict[str, Layer], group: int = 0) -> int:
        """Add one mesh + visual geom (contype = conaffinity = 0) per (layer, chunk); returns the count."""
        import mujoco  # here, so that 2-D users of this module (maps) need no MuJoCo

        count = 0
        for (layer_name, cx, cy), (verts, faces) in self.meshes().items():
            layer = layers[layer_name]
            name = f"{layer_name}@{cx}_{cy}"
            mesh = spec.add_mesh(name=name)
            mesh.uservert = verts.astype(np.float32).ravel()
            mesh.userface = faces.astype(np.int32).ravel()
            mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
            spec.worldbody.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=name,
                material=f"mat_{layer_name}",
                contype=0,
                conaffinity=0,
                group=group,
                userdata=[float(layer.cls)],
            )
            count += 1
        return count
