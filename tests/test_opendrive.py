"""OpenDRIVE import: the reader's geometry, the lane graph of a hand-written map, bad files, the CLI, the
cache of converted towns, and the shipped CARLA towns."""

from __future__ import annotations

import re
import time
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.towns import registry
from covlm_mj.towns.geometry import wrap_angle
from covlm_mj.towns.network import RoadNetwork, RoadOption
from covlm_mj.towns.opendrive import cache
from covlm_mj.towns.opendrive.convert import convert_xodr, dump_town
from covlm_mj.towns.opendrive.planview import reference_line
from covlm_mj.towns.opendrive.problems import XodrWarning
from covlm_mj.towns.opendrive.xodr import read_xodr
from covlm_mj.towns.registry import load_town
from covlm_mj.towns.routing import RoutePlanner
from covlm_mj.towns.schema import load_town_spec, parse_town_spec

FIXTURE = Path(__file__).parent / "data" / "fixture_town.xodr"
CARLA = Path("/work/shared/maps/carla")
CARLA_MAPS = ["Town01", "Town02", "Town03", "Town04", "Town06", "Town10HD"]


@pytest.fixture(scope="module")
def fixture_town():
    """The hand-written fixture converted once: mapping, report, spec and network."""
    data, report = convert_xodr(FIXTURE, name="fixture")
    spec = parse_town_spec(data, "fixture.yaml")
    return data, report, spec, RoadNetwork(spec)


def lane(net: RoadNetwork, key: str):
    """The lane with this key."""
    return next(ln for ln in net.lanes if ln.key == key)


# --- reader -------------------------------------------------------------------------------------
def test_plan_view_elements_join_up():
    """Each element's end (evaluated) is where the file says the next one starts: line, spiral, arc,
    spiral, poly3 and paramPoly3; the fixture's starts were integrated independently (200k steps)."""
    road = read_xodr(FIXTURE).roads["1"]
    assert [g.kind for g in road.geometry] == ["line", "spiral", "arc", "spiral", "poly3", "paramPoly3"]
    for nxt in road.geometry[1:]:
        xy, hdg = reference_line(road.geometry, np.array([nxt.s - 1e-9]), "road 1")
        np.testing.assert_allclose(xy[0], [nxt.x, nxt.y], atol=2e-4)
        assert hdg[0] == pytest.approx(nxt.hdg, abs=1e-4)
    xy, hdg = reference_line(road.geometry, np.array([80.0]), "road 1")
    np.testing.assert_allclose(xy[0], [46.91454381, 43.70542293], atol=2e-4)
    assert hdg[0] == pytest.approx(1.5, abs=1e-6)


def test_fixture_lane_graph_lengths_and_widths(fixture_town):
    """The fixture's lane graph, lengths, widths, junctions and speeds are what the file describes."""
    _, report, spec, net = fixture_town
    keys = {ln.key for ln in net.lanes}
    assert keys == {"1.0:-1", "1.1:-1", "1.0:1", "1.1:1", "10.0:-1", "20.0:-1"}
    chain = ["1.0:-1", "1.1:-1", "20.0:-1", "1.1:1", "1.0:1", "10.0:-1", "1.0:-1"]
    for a, b in zip(chain, chain[1:], strict=False):
        assert [net.lanes[i].key for i in lane(net, a).successors] == [b]
    # right lane, section 0: 20 m line + spiral (0 -> 0.05 /m over 10 m) + 10 m of arc, 1.75 m outside
    assert lane(net, "1.0:-1").length == pytest.approx(20 + 10 + 1.75 * 0.25 + 10 + 1.75 * 0.5, abs=0.01)
    assert lane(net, "1.0:1").length == pytest.approx(20 + 10 - 1.75 * 0.25 + 10 - 1.75 * 0.5, abs=0.01)
    # section 1: the right lane widens 3.5 -> 4.5 m, its centre moves out from 1.75 to 2.25 m
    assert lane(net, "1.1:-1").length == pytest.approx(10.90625 + 10.479167 + 20.0, abs=0.02)
    strip = next(ln for lr in spec.lane_roads if lr.id == "1.1" for ln in lr.lanes if ln.id == -1)
    widths = strip.width_at_points()
    assert widths[0] == pytest.approx(3.5, abs=1e-3) and widths[-1] == pytest.approx(4.5, abs=1e-3)
    assert lane(net, "10.0:-1").length == pytest.approx(np.pi * (5 + 1.75), abs=0.02)  # arc r 5, lane outside
    # junctions: connectors of the two U-turns; roads keep their forward / backward lanes
    assert {j: net.junctions[j].kind for j in net.junctions} == {"100": "dead_end", "200": "dead_end"}
    assert lane(net, "20.0:-1").kind == "connector" and lane(net, "20.0:-1").junction == "200"
    assert lane(net, "10.0:-1").option == RoadOption.LEFT
    road = net.roads["1.0"]
    assert [net.lanes[i].key for i in road.forward] == ["1.0:-1"]
    assert [net.lanes[i].key for i in road.backward] == ["1.0:1"]
    assert road.sidewalk == pytest.approx(2.0)
    assert lane(net, "1.0:-1").speed_limit_kmh == pytest.approx(40.0)  # 30 mph capped at 40 km/h
    assert nx.is_strongly_connected(RoutePlanner(net).graph)
    assert report.lanes == 4 and report.connectors == 2 and report.dropped_roads == {}


def test_speed_cap_and_yaml_round_trip(tmp_path, fixture_town):
    """Speeds are capped as asked, and the dumped YAML reads back as the same town."""
    data, _ = convert_xodr(FIXTURE, name="fixture", max_speed_kmh=100.0)
    assert data["lane_roads"][0]["speed_limit_kmh"] == pytest.approx(30 * 1.609344, abs=0.1)
    path = tmp_path / "fixture.yaml"
    path.write_text(dump_town(fixture_town[0], "header"))
    assert load_town_spec(path) == fixture_town[2]


# --- bad files ----------------------------------------------------------------------------------
def _broken(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    """The fixture with `old` replaced by `new`, written to tmp_path."""
    text = FIXTURE.read_text()
    assert old in text
    path = tmp_path / "bad.xodr"
    path.write_text(text.replace(old, new, count))
    return path


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ('elementId="200"/>', 'elementId="999"/>', r"road 1: successor junction 999 does not exist"),
        (
            '<successor id="-1"/></link><width',
            '<successor id="-7"/></link><width',
            r"road 1 lane -1 \(section 0\): successor lane -7 does not exist in road 1",
        ),
        (
            '<lane id="2" type="sidewalk"><link><successor id="2"/>',
            '<lane id="x" type="sidewalk"><link>',
            r"road 1: <lane> id='x' is not a number",
        ),
        ('length="20"><line/>', 'length="20" bogus="1"><line/><bogus/>', r"attribute 'bogus' of <geometry>"),
    ],
)
def test_broken_files_are_repaired_with_a_warning(tmp_path, old, new, match):
    """A broken link, a bad lane id or an unknown attribute: one warning line naming the road and lane;
    the rest of the map imports."""
    path = _broken(tmp_path, old, new)
    with pytest.warns(XodrWarning, match=match) as caught:
        data, report = convert_xodr(path)
    assert all("\n" not in str(w.message) and "bad.xodr" in str(w.message) for w in caught)
    assert any(re.search(match, line) for line in report.problems)
    assert len(RoadNetwork(parse_town_spec(data, "bad.yaml")).lanes) >= 4


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        (
            "<line/>",
            "<clothoid/>",
            r"no drivable network.*road 1: unsupported plan-view geometry \(clothoid\)",
        ),
        (
            '<lane id="-1" type="driving"><link><successor id="-1"/></link><width sOffset="0" a="3.5" b="0" '
            'c="0" d="0"/></lane>',
            '<lane id="-1" type="driving"><link><successor id="-1"/></link></lane>',
            r"no drivable network.*road 1 lane -1: no <width>",
        ),
        (
            'x="0" y="5"',
            'x="zero" y="5"',
            r"no drivable network.*road 10: <geometry> x='zero' is not a number",
        ),
        ("<OpenDRIVE>", "<OpenDRIVE", r"not an OpenDRIVE file: not well-formed XML"),
    ],
)
def test_files_leaving_nothing_to_drive_raise_one_line(tmp_path, old, new, match):
    """The fixture is one loop: a road dropped (or its only lane each way) leaves nothing to drive round;
    the one-line error says why."""
    path = _broken(tmp_path, old, new)
    with pytest.raises(ValueError, match=match) as err:
        convert_xodr(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_not_opendrive_and_missing(tmp_path):
    """A file that is not OpenDRIVE, and a missing one: one line each."""
    (tmp_path / "x.xodr").write_text("<html></html>")
    with pytest.raises(ValueError, match=r"root element <html>"):
        read_xodr(tmp_path / "x.xodr")
    with pytest.raises(ValueError, match="cannot read"):
        read_xodr(tmp_path / "missing.xodr")


# --- CLI and cache ------------------------------------------------------------------------------
def test_cli_import_writes_a_town(tmp_path):
    """`covlm towns import` writes a town that loads."""
    out = tmp_path / "fix.yaml"
    result = CliRunner().invoke(app, ["towns", "import", str(FIXTURE), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "elevation dropped" in result.output
    town = load_town(out)
    assert town.name == "fix" and len(town.network.lanes) == 6


def test_cli_import_bad_file_is_one_line_exit_2(tmp_path):
    """A map that leaves nothing to drive: one line, exit 2, nothing written."""
    bad = _broken(tmp_path, "<line/>", "<clothoid/>")
    out = tmp_path / "bad.yaml"
    result = CliRunner().invoke(app, ["towns", "import", str(bad), "--out", str(out)])
    assert result.exit_code == 2
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and re.search(
        r"no drivable network.*road 1: unsupported plan-view geometry", lines[0]
    )
    assert not out.exists()


def test_xodr_path_loads_through_the_cache(tmp_path, monkeypatch):
    """A .xodr path loads as a town, converted once and then read from the cache."""
    monkeypatch.setenv("COVLM_CACHE_DIR", str(tmp_path / "cache"))
    src = tmp_path / "fixture.xodr"
    src.write_bytes(FIXTURE.read_bytes())
    registry._load.cache_clear()
    town = load_town(str(src))
    cached = list((tmp_path / "cache" / "towns").glob("*.json"))
    assert len(cached) == 1 and town.name == "fixture_xodr" and len(town.network.lanes) == 6
    registry._load.cache_clear()

    def no_convert(*_a, **_k):
        """Fail: the cache should have answered."""
        raise AssertionError("converted again")

    monkeypatch.setattr(cache, "convert_xodr", no_convert)
    assert len(load_town(str(src)).network.lanes) == 6  # from the cache
    registry._load.cache_clear()


# --- shipped CARLA towns (from assets) -----------------------------------------------------------
@pytest.mark.parametrize("name", ["carla_town02", "carla_town03"])
def test_shipped_carla_towns_route(name):
    """The shipped CARLA towns route: strongly connected, CARLA's tight turns, smooth routes."""
    town = load_town(name)
    net = town.network
    assert nx.is_strongly_connected(town.planner.graph)
    assert town.spec.buildings and town.spec.trees and town.spec.props
    kinds = [j.kind for j in net.junctions.values()]
    assert kinds.count("T") >= 3 if name == "carla_town02" else len(kinds) >= 20
    # CARLA's right turns are 3.3-3.6 m in radius (our hand-written towns: 5 m or more); a few of its
    # connecting roads start with a kink (Town03 road 233: a 9 cm-radius arc), kept as CARLA has them
    tight = []
    for ln in net.lanes:
        line = ln.centerline.resample(1.0)
        turn = np.abs(wrap_angle(np.diff(line.seg_heading)))
        if len(turn) and (turn / line.seg_len[1:]).max() > 1 / 3.0:
            tight.append(ln.key)
    assert len(tight) <= 0.02 * len(net.lanes), tight
    rng = np.random.default_rng(7)
    for _ in range(20):
        route = town.planner.random_route(rng, 150, 400)
        gaps = np.linalg.norm(np.diff(route.waypoints, axis=0), axis=1)
        assert gaps.max() <= 2.0 + 1e-6 and gaps.min() > 1.0
        assert np.abs(wrap_angle(np.diff(route.headings))).max() < 0.8
        for a, b in zip(route.lane_path, route.lane_path[1:], strict=False):
            assert b in net.lanes[a].successors


@pytest.mark.parametrize("name", ["carla_town02", "carla_town03"])
def test_pedestrians_walk_on_the_imported_sidewalks(name):
    """Walkers use the towns' own sidewalk strips: 30 % of carla_town03's walking points lay on a driving
    lane when they were placed beside the road's reference line (pedestrians walked into stopped cars)."""
    from covlm_mj.sim.traffic.pedestrians import sidewalks

    net = load_town(name).network
    walks = sidewalks(net)
    assert len(walks.lines) >= 40
    on_lane = 0
    for p in walks.pts[::2]:
        lp = net.project(p)
        on_lane += abs(lp.d) < net.lanes[lp.lane].width / 2
    assert on_lane <= 0.003 * len(walks.pts[::2])  # a few sidewalk ends touch the next road at corners


def test_carla_town02_scene_has_a_town():
    """carla_town02's scene has roads, markings, sidewalks, buildings, vegetation and poles."""
    from covlm_mj.semantics import SemanticClass as C
    from covlm_mj.towns.scene import build_scene

    model = build_scene(load_town("carla_town02")).compile()
    classes = set(model.geom_user[:, 0].astype(int).tolist())
    assert {C.ROAD, C.LANE_MARKING, C.SIDEWALK, C.BUILDING, C.VEGETATION, C.POLE} <= classes


@pytest.mark.slow
@pytest.mark.skipif(not CARLA.is_dir(), reason="no shared CARLA maps here")
@pytest.mark.parametrize("name", CARLA_MAPS)
def test_every_carla_map_imports(name, tmp_path):
    """Every CARLA map imports into a strongly connected network in reasonable time."""
    t0 = time.perf_counter()
    data, report = convert_xodr(CARLA / f"{name}.xodr")
    seconds = time.perf_counter() - t0
    net = RoadNetwork(parse_town_spec(data, name))
    assert nx.is_strongly_connected(RoutePlanner(net).graph) and report.connectors > 0
    assert seconds < 120  # Town03: ~15 s here (benchmarks/carla_towns.py); generous against a busy machine
