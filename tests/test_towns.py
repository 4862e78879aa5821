"""Town files, lane geometry, the lane graph and routing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from covlm_mj.towns.geometry import Polyline, bezier_connector, wrap_angle
from covlm_mj.towns.network import RoadNetwork, RoadOption
from covlm_mj.towns.registry import UnknownTownError, load_town, resolve_town
from covlm_mj.towns.routing import WAYPOINT_SPACING, RoutePlanner
from covlm_mj.towns.schema import TownFileError, load_town_spec, parse_town_spec

GRID = Path(__file__).parent / "grid_town.yaml"
TOWNS = ["town02", "town03"]


def small_town(**extra) -> dict:
    """A 4-way junction with four arms, as a plain mapping."""
    data = {
        "name": "cross",
        "nodes": {"C": [0, 0], "N": [0, 80], "S": [0, -80], "E": [80, 0], "W": [-80, 0]},
        "roads": [
            {"id": "cn", "from": "C", "to": "N"},
            {"id": "cs", "from": "C", "to": "S"},
            {"id": "ce", "from": "C", "to": "E"},
            {"id": "wc", "from": "W", "to": "C"},
        ],
    }
    data.update(extra)
    return data


# --- geometry -----------------------------------------------------------------------------------
def test_polyline_arc_length_and_projection():
    line = Polyline(np.array([[0, 0], [10, 0], [10, 10]]))
    assert line.length == pytest.approx(20.0)
    np.testing.assert_allclose(line.point_at(15.0), [10, 5])
    p = line.project(np.array([4.0, 1.5]))
    assert (p.s, p.d, p.heading) == pytest.approx((4.0, 1.5, 0.0))
    p = line.project(np.array([11.0, 6.0]))  # right of the second segment (heading +y)
    assert (p.s, p.d) == pytest.approx((16.0, -1.0))
    assert p.heading == pytest.approx(np.pi / 2)


def test_polyline_offset_is_parallel():
    line = Polyline(np.array([[0, 0], [10, 0], [20, 0]]))
    left = line.offset(2.0)
    np.testing.assert_allclose(left.points[:, 1], 2.0)
    assert left.reversed().points[0] == pytest.approx([20.0, 2.0])


def test_fillet_connector_is_a_tangent_arc():
    pts = bezier_connector(np.array([0.0, -1.75]), 0.0, np.array([7.5, -9.25]), -np.pi / 2)
    line = Polyline(pts)
    assert line.seg_heading[0] == pytest.approx(0.0, abs=0.1)
    assert line.seg_heading[-1] == pytest.approx(-np.pi / 2, abs=0.1)
    center = np.array([0.0, -9.25])  # radius 7.5 around the rays' corner offset
    radii = np.linalg.norm(line.points - center, axis=1)
    np.testing.assert_allclose(radii, 7.5, atol=1e-6)


# --- schema and registry ------------------------------------------------------------------------
def test_unknown_node_names_file_key_and_value(tmp_path):
    data = small_town()
    data["roads"][2]["to"] = "Q"
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(TownFileError, match=r"bad\.yaml: roads\[2\]\.to: unknown node 'Q'"):
        load_town_spec(path)


@pytest.mark.parametrize(
    ("patch", "match"),
    [
        ({"lane_width": -3}, r"lane_width: Input should be greater than 2"),
        ({"roads": [{"id": "x", "from": "C", "to": "N", "lanes": [0, 0]}]}, r"roads\[0\]\.lanes"),
        ({"roads": [{"id": "x", "from": "C", "to": "N", "lanse": [1, 1]}]}, r"roads\[0\]\.lanse: Extra"),
        ({"crosswalks": [{"road": "nope", "s": 3}]}, r"crosswalks\[0\]\.road: unknown road 'nope'"),
    ],
)
def test_malformed_town_messages(patch, match):
    with pytest.raises(TownFileError, match=match):
        parse_town_spec(small_town(**patch), "t.yaml")


def test_unreadable_and_non_mapping_files(tmp_path):
    with pytest.raises(TownFileError, match="cannot read"):
        load_town_spec(tmp_path / "missing.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(TownFileError, match="mapping at top level"):
        load_town_spec(tmp_path / "list.yaml")


def test_unknown_town_lists_valid_names():
    with pytest.raises(UnknownTownError, match=r"unknown town 'town99'.*town02.*town03.*seen"):
        resolve_town("town99")


def test_aliases_and_paths():
    assert resolve_town("seen").stem == "carla_town02"
    assert resolve_town("unseen").stem == "carla_town03"
    assert resolve_town(str(GRID)) == GRID.resolve()
    with pytest.raises(UnknownTownError, match="not found"):
        resolve_town("/no/such/town.yaml")


# --- network ------------------------------------------------------------------------------------
def test_four_way_junction_connectors():
    net = RoadNetwork(parse_town_spec(small_town()))
    junction = net.junctions["C"]
    assert junction.kind == "4-way"
    connectors = [lane for lane in net.lanes if lane.junction == "C"]
    assert len(connectors) == 12  # 4 incoming lanes x 3 exits, no U-turns
    options = [lane.option for lane in connectors]
    assert options.count(RoadOption.LEFT) == options.count(RoadOption.RIGHT) == 4
    # from the west arm heading east: turning to the north road is a left turn
    west_in = net.lanes[net.roads["wc"].forward[0]]
    to_north = [
        net.lanes[c] for c in west_in.successors if net.lanes[c].successors[0] in net.roads["cn"].forward
    ]
    assert len(to_north) == 1 and to_north[0].option == RoadOption.LEFT


def test_projection_signs():
    net = RoadNetwork(parse_town_spec(small_town()))
    # east road, forward lane (heading +x) lies at y = -1.75
    p = net.project(np.array([40.0, -1.0]), heading=0.1)
    lane = net.lanes[p.lane]
    assert lane.road == "ce" and lane.key.endswith("f0")
    assert p.d == pytest.approx(0.75)
    assert p.heading_error == pytest.approx(0.1)
    # the same spot driving west prefers the backward lane
    q = net.project(np.array([40.0, 1.0]), heading=np.pi)
    assert net.lanes[q.lane].key.endswith("b0")


@pytest.mark.parametrize("name", TOWNS)
def test_shipped_towns_meet_the_brief(name):
    town = load_town(name)
    net = town.network
    kinds = [j.kind for j in net.junctions.values()]
    xmin, ymin, xmax, ymax = net.bounds()
    if name == "town02":
        assert kinds.count("T") >= 3 and kinds.count("4-way") >= 1
        assert 180 <= xmax - xmin <= 240 and 180 <= ymax - ymin <= 240
        assert all(r.spec.lanes == (1, 1) for r in net.roads.values())
    else:
        assert "roundabout" in kinds and xmax - xmin >= 300 and ymax - ymin >= 300
        assert any(r.spec.lanes == (2, 2) for r in net.roads.values())
        assert any(r.spec.via for r in net.roads.values())
        assert town.spec.construction_zones
    # every lane is reachable and leads somewhere: the lane graph is strongly connected
    import networkx as nx

    assert nx.is_strongly_connected(town.planner.graph)


@pytest.mark.parametrize("name", [*TOWNS, str(GRID)])
def test_lanes_are_drivable_curves(name):
    """No lane bends tighter than a 5 m radius (measured on a 1 m resampling)."""
    for lane in load_town(name).network.lanes:
        line = lane.centerline.resample(1.0)
        turn = np.abs(wrap_angle(np.diff(line.seg_heading)))
        if len(turn) and name != str(GRID):  # the test grid has deliberately acute corners
            assert (turn / line.seg_len[1:]).max() < 1 / 5.0, lane.key


# --- routing ------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", TOWNS)
def test_random_routes_are_dense_continuous_and_seeded(name):
    planner = load_town(name).planner
    rng = np.random.default_rng(7)
    for _ in range(30):
        route = planner.random_route(rng, 150, 400)
        assert 150 <= route.length <= 400
        gaps = np.linalg.norm(np.diff(route.waypoints, axis=0), axis=1)
        assert gaps.max() <= WAYPOINT_SPACING + 1e-6 and gaps.min() > 1.0
        assert np.abs(wrap_angle(np.diff(route.headings))).max() < 0.8
        # consecutive lanes of the path are linked in the graph
        for a, b in zip(route.lane_path, route.lane_path[1:], strict=False):
            assert b in planner.network.lanes[a].successors
    a = planner.random_route(np.random.default_rng(3))
    b = planner.random_route(np.random.default_rng(3))
    np.testing.assert_array_equal(a.waypoints, b.waypoints)


def test_route_options_and_maneuver_ahead():
    net = RoadNetwork(parse_town_spec(small_town()))
    planner = RoutePlanner(net)
    start = net.roads["wc"].forward[0]
    goal = net.roads["cn"].forward[0]
    route = planner.plan((start, 10.0), (goal, 30.0))
    options = set(route.options.tolist())
    assert options == {RoadOption.LANEFOLLOW, RoadOption.LEFT}
    option, dist = route.maneuver_ahead(0)
    assert option == RoadOption.LEFT
    # the west road starts at x = -80 and stops 7.5 m before the junction centre
    assert dist == pytest.approx(80 - 7.5 - 10.0, abs=2.0)
    assert route.maneuver_ahead(len(route.s) - 1)[0] == RoadOption.LANEFOLLOW
    # the left turn: a quarter circle ahead of the start; inside it, only what is left of it
    length, degrees = route.turn_ahead(0)
    assert degrees == pytest.approx(90.0, abs=3.0) and 5.0 < length < 30.0
    inside = int(np.flatnonzero(route.options == RoadOption.LEFT)[len(route.s) // 100 + 1])
    rest, rest_degrees = route.turn_ahead(inside)
    assert rest < length and 0.0 < rest_degrees < degrees
    assert route.turn_ahead(len(route.s) - 1) == (0.0, 0.0)


def test_route_length_bounds_are_checked():
    planner = load_town("town02").planner
    with pytest.raises(ValueError, match="min=50.*max=10"):
        planner.random_route(np.random.default_rng(0), 50, 10)
