"""Top-down town maps: coordinates, cached base picture, overlays, crops, PNG output and overlay speed."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from covlm_mj.towns.mapview import COLORS, MapCanvas, save_map
from covlm_mj.towns.registry import available_towns, load_town
from covlm_mj.towns.scenery import place_scenery

GRID = Path(__file__).with_name("grid_town.yaml")
NAMES = [str(GRID), *[n for n in ("town02", "town03") if n in available_towns()]]


@pytest.fixture(scope="module")
def canvases() -> dict[str, MapCanvas]:
    return {name: MapCanvas(load_town(name)) for name in NAMES}


def _close(pixel: np.ndarray, color) -> bool:
    return bool(np.abs(pixel.astype(int) - np.array(color)).max() <= 12)


@pytest.mark.parametrize("name", NAMES)
def test_base_is_cached(name: str) -> None:
    canvas = MapCanvas(load_town(name), px_per_m=3.0, margin=10.0)
    img = canvas.base()
    h, w = img.shape[:2]
    assert img.dtype == np.uint8 and img.shape[2] == 3 and (w, h) == canvas.size
    img[:] = 0
    assert canvas.base().any(), "base() must return a copy"


def test_world_to_px_y_up_and_round_trip(canvases) -> None:
    canvas = canvases[str(GRID)]
    a, b = canvas.world_to_px([[10.0, 10.0], [10.0, 20.0]])
    assert a[0] == b[0] and b[1] == a[1] - 30  # 10 m up = 30 px up at 3 px/m
    c = canvas.world_to_px([20.0, 10.0])[0]
    assert c[0] == a[0] + 30 and c[1] == a[1]
    assert canvas.world_to_px(np.zeros((5, 2))).shape == (5, 2)
    xy = np.array([[12.3, -45.6], [100.0, 150.0]])
    np.testing.assert_allclose(canvas.px_to_world(canvas._px(xy)), xy)


@pytest.mark.parametrize("name", NAMES)
def test_roads_buildings_parks_where_the_town_says(name: str, canvases) -> None:
    canvas, town = canvases[name], canvases[name].town
    img = canvas.base()
    road = max(town.network.roads.values(), key=lambda r: r.centerline.length)
    s = road.centerline.length / 2 + 4.0  # clear of crosswalks and arrows near the middle
    h = float(road.centerline.heading_at(s))
    p = road.centerline.point_at(s) + 0.3 * road.lane_width * np.array([np.sin(h), -np.cos(h)])
    col, row = canvas.world_to_px(p)[0]
    assert _close(img[row, col], COLORS["road"]) or _close(img[row, col], COLORS["lane"])
    for b in place_scenery(town).buildings[:20]:
        col, row = canvas.world_to_px(b.center)[0]
        assert _close(img[row, col], COLORS[b.kind])
    if town.spec.parks:
        poly = np.array(town.spec.parks[0].polygon, float)
        col, row = canvas.world_to_px(poly.mean(axis=0))[0]
        assert _close(img[row, col], COLORS["park"]) or _close(img[row, col], COLORS["tree"])


def test_overlays_and_crop(canvases) -> None:
    canvas = canvases[NAMES[-1]]
    town = canvas.town
    lane = max(town.network.road_lanes(), key=lambda ln: ln.length)
    wps = lane.centerline.point_at(np.linspace(0, lane.length, 50))
    img = canvas.base()
    canvas.draw_route(img, wps)
    mid = wps[25]
    col, row = canvas.world_to_px(mid)[0]
    assert _close(img[row, col], COLORS["route"])
    canvas.draw_box(img, *mid, 0.0, 4.5, 1.8, (0, 0, 255))
    col, row = canvas.world_to_px(mid + [-1.5, 0.0])[0]
    assert tuple(img[row, col]) == (0, 0, 255)
    canvas.draw_point(img, wps[0], (255, 0, 0), 4)
    col, row = canvas.world_to_px(wps[0])[0]
    assert tuple(img[row, col]) == (255, 0, 0)
    # a crop centred on the box, heading up: the box's rear (1.5 m behind) lies straight below the centre
    win = canvas.crop(img, mid, 40.0, yaw=0.0, out_px=200)
    assert win.shape == (200, 200, 3)
    assert tuple(win[100 + 6, 100]) == (0, 0, 255)  # 1.5 m below at 5 px/m
    plain = canvas.crop(img, mid, 40.0)
    assert plain.shape == (120, 120, 3) and tuple(plain[60, 60 - 4]) == (0, 0, 255)
    far = canvas.crop(img, (1e4, 1e4), 20.0)
    assert np.all(far == np.array(COLORS["grass"], np.uint8))


def test_overlay_frame_draws_route_boxes_and_crop(canvases) -> None:
    """A bird's-eye frame: route and boxes change the pixels under them; the crop is square (its speed is
    measured in benchmarks, not asserted here)."""
    canvas = canvases[NAMES[-1]]
    town = canvas.town
    lanes = town.network.road_lanes()
    route = town.planner.plan((lanes[0].index, 1.0), (lanes[len(lanes) // 2].index, 5.0))
    ego = route.waypoints[len(route.waypoints) // 3]
    img = canvas.base()
    canvas.draw_route(img, route.waypoints)
    canvas.draw_box(img, *ego, 0.0, 4.5, 1.8, (0, 0, 255))
    px = canvas.world_to_px(np.array([ego]))[0]
    assert tuple(img[px[1], px[0]]) == (0, 0, 255)
    assert (img != canvas.base()).any(axis=2).sum() > 100
    crop = canvas.crop(img, ego, 60.0, yaw=0.3, out_px=256)
    assert crop.shape == (256, 256, 3) and (crop == (0, 0, 255)).all(axis=2).any()


@pytest.mark.parametrize("name", NAMES)
def test_save_map(name: str, tmp_path: Path) -> None:
    town = load_town(name)
    lanes = town.network.road_lanes()
    route = town.planner.plan((lanes[0].index, 1.0), (lanes[-1].index, 5.0))
    out = save_map(town, tmp_path / "maps" / f"{town.name}.png", route=route)
    img = cv2.imread(str(out))
    canvas = MapCanvas(town)
    assert img is not None and img.shape[0] > canvas.size[1] and img.shape[1] > canvas.size[0]
    assert save_map(town, tmp_path / "plain.png").exists()
