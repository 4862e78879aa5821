"""Top-down town maps with OpenCV: a base picture drawn once per town, cheap per-frame overlays.

:class:`MapCanvas` draws the road network (surfaces, sidewalks, lane centrelines with direction arrows,
junction kinds), buildings, parks, trees, props and construction zones into a cached BGR image. World x
points right and world y points up in the picture. Overlays (routes, vehicle boxes, points) are drawn into a
copy from :meth:`MapCanvas.base`; :meth:`MapCanvas.crop` cuts a (rotated) window around the ego for a
bird's-eye view. :func:`save_map` writes a titled PNG with a legend.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from covlm_mj.towns.meshes import dedupe, rectangle, vertex_normals
from covlm_mj.towns.registry import Town
from covlm_mj.towns.scenery import (
    bend_path,
    crosswalk_spans,
    junction_polygons,
    place_scenery,
    road_ends,
    town_bounds,
)
from covlm_mj.towns.strips import KIND_STYLE, junction_hulls, strip_shapes


def _bgr(r: int, g: int, b: int) -> tuple[int, int, int]:
    return (b, g, r)


COLORS = {
    "grass": _bgr(146, 186, 116),
    "park": _bgr(112, 172, 88),
    "island": _bgr(112, 172, 88),
    "sidewalk": _bgr(208, 203, 192),
    "road": _bgr(88, 88, 94),
    "lane": _bgr(236, 236, 236),
    "connector": _bgr(150, 150, 156),
    "crosswalk": _bgr(245, 245, 245),
    "house": _bgr(214, 186, 150),
    "shop": _bgr(204, 146, 108),
    "office": _bgr(160, 170, 182),
    "tower": _bgr(112, 136, 162),
    "outline": _bgr(64, 64, 64),
    "tree": _bgr(46, 112, 44),
    "pole": _bgr(30, 30, 30),
    "cone": _bgr(255, 120, 0),
    "barrier": _bgr(220, 50, 40),
    "works": _bgr(255, 150, 40),
    "label": _bgr(20, 20, 20),
    "route": _bgr(230, 30, 200),
    "ego": _bgr(255, 255, 255),
    "light": _bgr(250, 170, 30),  # a traffic light (its state unknown: the static map)
    "stop_line": _bgr(250, 250, 250),
}
#: stop-line colours by light state (GREEN, YELLOW, RED), for maps of a moment (videos)
LIGHT_STATE_COLORS = (_bgr(40, 200, 60), _bgr(255, 200, 0), _bgr(230, 20, 20))
SHIFT = 2  # sub-pixel bits for OpenCV drawing
_SCALE = 1 << SHIFT
_JUNCTION_LABELS = {"T": "T", "4-way": "4-way", "multi": "multi", "roundabout": "roundabout"}


def _band(points: np.ndarray, d_right: float, d_left: float) -> np.ndarray:
    """Polygon of a band between lateral offsets d_right < d_left (left +) along `points`."""
    points = dedupe(points)
    vn = vertex_normals(points)
    return np.vstack([points + vn * d_right, (points + vn * d_left)[::-1]])


class MapCanvas:
    """A town map at `px_per_m` pixels per metre with `margin` metres around the town's content."""

    def __init__(self, town: Town, px_per_m: float = 3.0, margin: float = 10.0):
        self.town = town
        self.px_per_m = float(px_per_m)
        x0, y0, x1, y1 = town_bounds(town, margin)
        self.origin = np.array([x0, y1])  # world point at pixel (0, 0): top-left
        self.size = (int(np.ceil((x1 - x0) * px_per_m)), int(np.ceil((y1 - y0) * px_per_m)))  # (w, h)
        self._base = np.empty((self.size[1], self.size[0], 3), np.uint8)
        self._base[:] = COLORS["grass"]
        self._draw_base()

    # --- coordinates --------------------------------------------------------------------------
    def world_to_px(self, xy) -> np.ndarray:
        """(N, 2) integer pixel (column, row) of world points (N, 2) or one point (2,)."""
        return np.rint(self._px(xy)).astype(np.int32).reshape(-1, 2)

    def _px(self, xy) -> np.ndarray:
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return np.stack([xy[:, 0] - self.origin[0], self.origin[1] - xy[:, 1]], axis=1) * self.px_per_m

    def _fx(self, xy) -> np.ndarray:
        """Fixed-point pixels for OpenCV drawing with `shift=SHIFT`."""
        return np.rint(self._px(xy) * _SCALE).astype(np.int32)

    def px_to_world(self, px) -> np.ndarray:
        """(N, 2) world points of pixels (column, row)."""
        px = np.asarray(px, dtype=float).reshape(-1, 2) / self.px_per_m
        return np.stack([px[:, 0] + self.origin[0], self.origin[1] - px[:, 1]], axis=1)

    def base(self) -> np.ndarray:
        """A fresh BGR copy of the base map, to draw overlays on."""
        return self._base.copy()

    # --- base picture -------------------------------------------------------------------------
    def _fill(self, poly: np.ndarray, color) -> None:
        cv2.fillPoly(self._base, [self._fx(poly)], color, cv2.LINE_AA, SHIFT)

    def _line(self, img, pts, color, thickness: int = 1) -> None:
        cv2.polylines(img, [self._fx(pts)], False, color, thickness, cv2.LINE_AA, SHIFT)

    def _circle(self, img, xy, radius_m: float, color) -> None:
        r = max(int(radius_m * self.px_per_m * _SCALE), _SCALE)
        cv2.circle(img, tuple(int(v) for v in self._fx(xy)[0]), r, color, -1, cv2.LINE_AA, SHIFT)

    def _draw_base(self) -> None:
        town, net = self.town, self.town.network
        for park in town.spec.parks:
            self._fill(np.array(park.polygon, float), COLORS["park"])
        surfaces, sidewalks = [], []  # (polygon) lists
        if town.spec.lane_roads:
            self._draw_strips()
        explicit = {lr.id for lr in town.spec.lane_roads}
        explicit_junctions = {lr.junction for lr in town.spec.lane_roads}
        for road in (r for r in net.roads.values() if r.spec.id not in explicit):
            pts, rw, lw, sw = road.centerline.points, road.right_width, road.left_width, road.sidewalk
            surfaces.append(_band(pts, -rw, lw))
            if sw > 0:
                sidewalks.append(_band(pts, -rw - sw, lw + sw))
        rings = []
        for junction in net.junctions.values():
            if junction.kind == "dead_end" or not junction.roads:
                continue
            ends = road_ends(town, junction)
            if junction.kind == "bend":
                pts, lw, rw, sw = bend_path(ends)
                surfaces.append(_band(pts, -rw, lw))
                if sw > 0:
                    sidewalks.append(_band(pts, -rw - sw, lw + sw))
                continue
            roads, corners = junction_polygons(junction, ends)
            surfaces += roads
            sidewalks += corners
            if junction.kind == "roundabout":
                rings.append(junction)
        for lane in net.lanes:
            if lane.kind == "connector" and lane.junction not in explicit_junctions:
                surfaces.append(_band(lane.centerline.points, -lane.width / 2, lane.width / 2))
        for poly in sidewalks:
            self._fill(poly, COLORS["sidewalk"])
        for poly in surfaces:
            self._fill(poly, COLORS["road"])
        for j in rings:
            self._circle(self._base, j.center, j.ring_radius + j.ring_width / 2, COLORS["road"])
            self._circle(self._base, j.center, j.ring_radius - j.ring_width / 2, COLORS["island"])
        self._draw_crosswalks()
        self._draw_works()
        for lane in net.lanes:
            self._draw_lane(lane)
        sc = place_scenery(town)
        for b in sc.buildings:
            corners = rectangle(b.center, b.length, b.width, b.yaw)
            self._fill(corners, COLORS[b.kind])
            cv2.polylines(self._base, [self._fx(corners)], True, COLORS["outline"], 1, cv2.LINE_AA, SHIFT)
        for t in sc.trees:
            self._circle(self._base, t.xy, 0.8 * t.crown, COLORS["tree"])
        for p in sc.street_lights + sc.signs:
            self._circle(self._base, p.xy, 0.6, COLORS["pole"])
        for p in sc.cones:
            self._circle(self._base, p.xy, 0.6, COLORS["cone"])
        for p in sc.barriers:
            self._fill(rectangle(p.xy, 1.6, 0.5, p.yaw), COLORS["barrier"])
        for junction in net.junctions.values():
            label = _JUNCTION_LABELS.get(junction.kind)
            if label and junction.roads:
                at = self.world_to_px(junction.center)[0]
                put_label(self._base, f"{junction.node} {label}", (int(at[0]) + 4, int(at[1]) - 4), 0.4)

    def _draw_strips(self) -> None:
        """Lanes given one by one (imported towns): junction hulls, then every lane in its kind's colour."""
        for hull in junction_hulls(self.town.spec):
            self._fill(hull, COLORS["road"])
        shapes = strip_shapes(self.town.spec)
        for shape in sorted(shapes, key=lambda sh: KIND_STYLE[sh.kind][2]):  # kerbed surfaces on top
            self._fill(shape.polygon(), COLORS[KIND_STYLE[shape.kind][1]])

    def _draw_lane(self, lane) -> None:
        cl = lane.centerline
        color = COLORS["connector"] if lane.kind == "connector" else COLORS["lane"]
        self._line(self._base, cl.points, color, 1)
        if lane.kind == "connector":
            return
        for s in np.arange(min(10.0, cl.length / 2), cl.length, 20.0):
            p, h = cl.point_at(s), float(cl.heading_at(s))
            u, n = np.array([np.cos(h), np.sin(h)]), np.array([-np.sin(h), np.cos(h)])
            tri = np.array([p + u * 1.6, p - u * 0.8 + n * 0.9, p - u * 0.8 - n * 0.9])
            cv2.fillPoly(self._base, [self._fx(tri)], color, cv2.LINE_AA, SHIFT)

    def _draw_crosswalks(self) -> None:
        for road_id, spans in crosswalk_spans(self.town).items():
            road = self.town.network.roads[road_id]
            for s0, s1 in spans:
                sub = road.centerline.trimmed(s0, s1).points
                for d in np.arange(-road.right_width + 0.3, road.left_width - 0.8 + 1e-6, 1.1):
                    self._fill(_band(sub, d, d + 0.5), COLORS["crosswalk"])

    def _draw_works(self) -> None:
        overlay = self._base.copy()
        for zone in self.town.spec.construction_zones:
            road = self.town.network.roads[zone.road]
            cl = road.centerline
            sub = cl.trimmed(max(zone.start, 0.0), min(zone.end, cl.length)).points
            if zone.direction == "forward":
                d0, d1 = -road.right_width, -road.right_width + zone.intrusion
            else:
                d0, d1 = road.left_width - zone.intrusion, road.left_width
            cv2.fillPoly(overlay, [self._fx(_band(sub, d0, d1))], COLORS["works"], cv2.LINE_AA, SHIFT)
        cv2.addWeighted(overlay, 0.6, self._base, 0.4, 0.0, dst=self._base)

    # --- overlays -------------------------------------------------------------------------------
    def draw_route(self, img: np.ndarray, waypoints, color=COLORS["route"], thickness: int = 2) -> np.ndarray:
        """Draw a route polyline (world (N, 2) waypoints) into `img`; returns `img`."""
        pts = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        if len(pts) >= 2:
            self._line(img, pts, color, thickness)
        return img

    def draw_box(
        self,
        img: np.ndarray,
        x: float,
        y: float,
        yaw: float,
        length: float,
        width: float,
        color=COLORS["ego"],
    ) -> np.ndarray:
        """Draw a vehicle footprint centred at (x, y) with heading `yaw` and a dark mark at its front."""
        c, s = np.cos(yaw), np.sin(yaw)
        u, n = np.array([c, s]) * length / 2, np.array([-s, c]) * width / 2
        p = np.array([x, y])
        corners = np.array([p + u - n, p + u + n, p - u + n, p - u - n])
        cv2.fillPoly(img, [self._fx(corners)], color, cv2.LINE_AA, SHIFT)
        cv2.polylines(img, [self._fx(corners)], True, (0, 0, 0), 1, cv2.LINE_AA, SHIFT)
        self._line(img, np.array([p + 0.6 * u - n, p + 0.6 * u + n]), (0, 0, 0), 1)
        return img

    def draw_lights(self, img: np.ndarray, plan, states: np.ndarray | None = None) -> np.ndarray:
        """A `covlm_mj.towns.signals.SignalPlan`'s lights: a bar across each guarded lane at its stop line
        (coloured by `states`, GREEN / YELLOW / RED per light, else white) and a dot per light and
        repeater."""
        lanes = self.town.network.lanes
        for head, guarded in enumerate(plan.head_lanes):
            color = COLORS["stop_line"] if states is None else LIGHT_STATE_COLORS[int(states[head])]
            for i in guarded:
                p, h = lanes[i].centerline.points[0], float(lanes[i].centerline.seg_heading[0])
                n = np.array([-np.sin(h), np.cos(h)]) * lanes[i].width / 2
                self._line(img, np.array([p - n, p + n]), color, max(int(self.px_per_m * 0.5), 2))
            dot = COLORS["light"] if states is None else color
            for xy in (plan.head_xy[head], plan.far_xy[head]):
                self._circle(img, xy, 0.9, dot)
        return img

    def draw_point(self, img: np.ndarray, xy, color=COLORS["route"], radius: int = 3) -> np.ndarray:
        """Draw a filled dot of `radius` pixels at world point `xy`."""
        cv2.circle(img, tuple(self._fx(xy)[0]), int(radius * _SCALE), color, -1, cv2.LINE_AA, SHIFT)
        return img

    def crop(
        self, img: np.ndarray, center_xy, size_m: float, yaw: float | None = None, out_px: int | None = None
    ) -> np.ndarray:
        """A square window of `size_m` metres around `center_xy`; with `yaw`, rotated so the heading is up.

        The result is `out_px` pixels wide (default: `size_m * px_per_m`); outside the map is grass."""
        side = int(out_px or round(size_m * self.px_per_m))
        scale = side / (size_m * self.px_per_m)
        cx, cy = self._px(center_xy)[0]
        angle = 0.0 if yaw is None else np.rad2deg(yaw) - 90.0
        m = cv2.getRotationMatrix2D((float(cx), float(cy)), -angle, scale)
        m[:, 2] += np.array([side / 2, side / 2]) - np.array([cx, cy])
        return cv2.warpAffine(
            img,
            m,
            (side, side),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=COLORS["grass"],
        )


def put_label(img: np.ndarray, text: str, org: tuple[int, int], scale: float = 0.5, color=COLORS["label"]):
    """Text with a white halo, readable on any map colour."""
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 3, cv2.LINE_AA)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color, 1, cv2.LINE_AA)


_LEGEND = [
    ("road", "road"),
    ("sidewalk", "sidewalk"),
    ("park", "park / grass"),
    ("tree", "tree"),
    ("house", "house"),
    ("shop", "shop"),
    ("office", "office"),
    ("tower", "tower"),
    ("works", "construction"),
    ("cone", "cone"),
    ("light", "traffic light"),
    ("stop_line", "stop line"),
    ("route", "route"),
]


def save_map(town: Town, out: Path | str, route=None, px_per_m: float = 3.0, lights: str = "auto") -> Path:
    """Write the town map as a PNG with a title and a legend; `route` is a Route or (N, 2) waypoints;
    `lights`: which traffic lights to draw (a `covlm_mj.towns.signals` mode; "off": none)."""
    from covlm_mj.towns.signals import signal_plan

    canvas = MapCanvas(town, px_per_m=px_per_m)
    img = canvas.base()
    plan = signal_plan(town.network, lights)
    if plan.n_heads:
        canvas.draw_lights(img, plan)
    if route is not None:
        wps = getattr(route, "waypoints", route)
        canvas.draw_route(img, wps)
        canvas.draw_point(img, wps[0], _bgr(40, 200, 40), 5)
        canvas.draw_point(img, wps[-1], _bgr(220, 30, 30), 5)
    title_h, legend_w = 44, 150
    h, w = img.shape[:2]
    page = np.full((h + title_h, w + legend_w, 3), 255, np.uint8)
    page[title_h:, :w] = img
    title = f"{town.name}: {town.spec.description}" if town.spec.description else town.name
    if plan.n_heads:
        title += f" | {plan.n_heads} traffic lights ({'town file' if plan.source == 'town' else 'by rule'})"
    cv2.putText(page, title, (10, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    y = title_h + 20
    for key, label in _LEGEND:
        cv2.rectangle(page, (w + 12, y - 10), (w + 30, y + 4), COLORS[key], -1)
        cv2.rectangle(page, (w + 12, y - 10), (w + 30, y + 4), COLORS["outline"], 1)
        cv2.putText(page, label, (w + 38, y + 2), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        y += 22
    cv2.putText(page, f"{px_per_m:g} px/m", (w + 12, y + 10), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (80, 80, 80), 1)
    metres = max((m for m in (5, 10, 20, 25, 50, 100) if m * px_per_m <= legend_w - 24), default=5)
    cv2.line(page, (w + 12, y + 30), (w + 12 + int(metres * px_per_m), y + 30), (0, 0, 0), 2)
    cv2.putText(
        page, f"{metres} m", (w + 12, y + 48), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA
    )
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), page):
        raise OSError(f"could not write {out}")
    return out
