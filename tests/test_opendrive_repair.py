"""The OpenDRIVE importer takes real maps as they are: every CARLA map imports, loads and is driven by the
expert; a seeded fuzzer breaks links, lanes, sections, ids and attributes of CARLA's Town02 (shipped
gzipped in tests/data, MIT, see LICENSE_carla.txt) and the import repairs it, warns, and the expert still
drives what remains."""

from __future__ import annotations

import copy
import gzip
import json
import random
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import networkx as nx
import pytest

from covlm_mj.env.drivers.expert import ExpertDriver
from covlm_mj.env.drivers.rollout import rollout
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.towns.opendrive.convert import convert_xodr
from covlm_mj.towns.opendrive.problems import XodrWarning
from covlm_mj.towns.registry import load_town

DATA = Path(__file__).parent / "data"
TOWN02 = DATA / "carla_Town02.xodr.gz"
CARLA = Path("/work/shared/maps/carla")
MAPS = ["Town01", "Town02", "Town03", "Town04", "Town06", "Town10HD"]
HEAVY = {"Town03", "Town04", "Town06"}
NUMBERS = ("abc", "nan", "", "1e400", "-5")


def _convert(path: Path, name: str) -> tuple[dict, list[str]]:
    """The converted town and the warnings the import gave (as text)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        town, _ = convert_xodr(path, name=name)
    return town, [str(w.message) for w in caught if issubclass(w.category, XodrWarning)]


def _drive(town: dict, tmp_path: Path, seeds: range, traffic: TrafficConfig) -> list[dict]:
    """Expert episodes (one per seed, a random 100-250 m route) in `town`, written as a JSON town."""
    path = tmp_path / f"{town['name']}.json"
    path.write_text(json.dumps(town))
    env = DrivingEnv(EnvConfig(town=str(path), traffic=traffic, route_length_m=(100.0, 250.0)))
    try:
        return [rollout(env, ExpertDriver(), seed) for seed in seeds]
    finally:
        env.close()


def _check_town(town: dict, path: Path) -> None:
    """The town loads, its lane graph is strongly connected, its lights guard lanes of the town."""
    loaded = load_town(str(path))
    assert nx.is_strongly_connected(loaded.planner.graph)
    keys = {ln.key for ln in loaded.network.lanes}
    for sig in town.get("signals", []):
        assert set(sig["lanes"]) <= keys, sig


# --- every CARLA map -----------------------------------------------------------------------------
@pytest.mark.skipif(not CARLA.is_dir(), reason="no shared CARLA maps here")
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in HEAVY else n for n in MAPS])
def test_expert_drives_every_carla_map(name, tmp_path, record_property):
    """Each CARLA map imports with few warnings, loads, and the expert completes most of 5 random routes."""
    town, warned = _convert(CARLA / f"{name}.xodr", f"{name.lower()}_check")
    assert len(warned) <= 3, warned  # CARLA's maps: a few zero-length pieces at most
    summaries = _drive(town, tmp_path, range(5), TrafficConfig(density="regular"))  # lights on (auto)
    _check_town(town, tmp_path / f"{town['name']}.json")
    rate = sum(s["termination_reason"] == "success" for s in summaries) / len(summaries)
    record_property("expert_success_rate", rate)
    assert rate >= 0.8, [(s["termination_reason"], round(s["distance_m"])) for s in summaries]


# --- the fuzzer ----------------------------------------------------------------------------------
def _pick(rng: random.Random, items: list):
    """A random item (None from an empty list)."""
    return rng.choice(items) if items else None


def _parent_map(root: ET.Element) -> dict[ET.Element, ET.Element]:
    """Element -> its parent."""
    return {child: parent for parent in root.iter() for child in parent}


def _mutate(root: ET.Element, rng: random.Random) -> str:
    """Break one thing in the map (seeded); returns what was broken."""
    parents = _parent_map(root)
    roads = root.findall("road")
    road = rng.choice(roads)
    lanes = [ln for ln in road.iter("lane") if ln.get("id") != "0"]
    kind = rng.choice(
        ["drop road link", "break road link", "break lane link", "drop lane", "drop section", "drop road"]
        + ["corrupt number", "duplicate road", "duplicate lane", "zero length", "unknown", "drop junction"]
        + ["drop connection", "break connection", "break signal"]
    )
    if kind == "drop road link" and road.find("link") is not None and len(road.find("link")):
        road.find("link").remove(rng.choice(list(road.find("link"))))
    elif kind == "break road link" and road.find("link") is not None and len(road.find("link")):
        rng.choice(list(road.find("link"))).set("elementId", "99999")
    elif kind == "break lane link" and (links := [x for ln in lanes for x in ln.findall("link/*")]):
        rng.choice(links).set("id", str(rng.choice([9, -9, 7])))
    elif kind == "drop lane" and lanes:
        lane = rng.choice(lanes)
        parents[lane].remove(lane)
    elif kind == "drop section" and (secs := road.findall("lanes/laneSection")):
        parents[secs[0]].remove(rng.choice(secs))
    elif kind == "drop road":
        root.remove(road)
    elif kind == "corrupt number":
        tags = ["geometry", "width", "laneSection", "lane", "road", "elevation", "laneOffset", "arc"]
        el = _pick(rng, [e for e in road.iter() if e.tag in tags and e.attrib])
        if el is not None:
            key = rng.choice(sorted(el.attrib))
            if rng.random() < 0.2:
                del el.attrib[key]
            else:
                el.set(key, rng.choice(NUMBERS))
            return f"{kind}: road {road.get('id')} <{el.tag}> {key}"
    elif kind == "duplicate road":
        root.insert(list(root).index(road) + 1, copy.deepcopy(road))
    elif kind == "duplicate lane" and lanes:
        lane = rng.choice(lanes)
        parents[lane].append(copy.deepcopy(lane))
    elif kind == "zero length" and road.find("planView/geometry") is not None:
        twin = copy.deepcopy(rng.choice(road.findall("planView/geometry")))
        twin.set("length", "0")
        road.find("planView").insert(0, twin)
        if secs := road.findall("lanes/laneSection"):  # a second section at the same s: zero length
            road.find("lanes").append(copy.deepcopy(rng.choice(secs)))
    elif kind == "unknown":
        ET.SubElement(road, "bogusElement", {"x": "1"})
        if lanes:
            rng.choice(lanes).set("bogusAttribute", "1")
    elif kind == "drop junction" and (junctions := root.findall("junction")):
        root.remove(rng.choice(junctions))
    elif kind in ("drop connection", "break connection") and (
        conns := [(j, c) for j in root.findall("junction") for c in j.findall("connection")]
    ):
        junction, conn = rng.choice(conns)
        if kind == "drop connection":
            junction.remove(conn)
        else:
            conn.set("incomingRoad", "99999")
    elif kind == "break signal":
        ref = _pick(rng, list(root.iter("signalReference")))
        if ref is not None:
            ref.set("id", "99999")
        ctrl = _pick(rng, root.findall("controller"))
        if ctrl is not None:
            root.remove(ctrl)
    return f"{kind}: road {road.get('id')}"


@pytest.mark.parametrize("seed", [s if s < 8 else pytest.param(s, marks=pytest.mark.slow) for s in range(20)])
def test_fuzzed_town02_imports_warns_and_drives(seed, tmp_path):
    """Six seeded breakages of Town02: the import warns but does not raise, and the expert drives on."""
    root = ET.fromstring(gzip.decompress(TOWN02.read_bytes()))
    rng = random.Random(seed)
    done = [_mutate(root, rng) for _ in range(6)]
    ET.SubElement(root.find("road"), "bogusElement")  # at least one problem to warn about, whatever broke
    path = tmp_path / "fuzzed.xodr"
    ET.ElementTree(root).write(path)
    town, warned = _convert(path, f"fuzz{seed}")
    assert warned, done
    assert all("\n" not in w for w in warned) and len(warned) <= 12
    (summary,) = _drive(town, tmp_path, range(seed, seed + 1), TrafficConfig(density="empty"))
    _check_town(town, tmp_path / f"{town['name']}.json")
    ok = summary["termination_reason"] == "success" or (
        summary["distance_m"] >= 100.0 and summary["termination_reason"] not in ("collision", "off_route")
    )
    assert ok, (done, summary["termination_reason"], summary["distance_m"])


def test_warnings_are_aggregated_one_line_per_kind(tmp_path):
    """A problem in every road reads as one warning line, the first few named and the rest counted."""
    root = ET.fromstring(gzip.decompress(TOWN02.read_bytes()))
    for road in root.iter("road"):
        twin = copy.deepcopy(road.find("planView/geometry"))
        twin.set("length", "0")
        road.find("planView").insert(0, twin)
    path = tmp_path / "many.xodr"
    ET.ElementTree(root).write(path)
    _, warned = _convert(path, "many")
    assert len(warned) == 1 and warned[0].count("road ") == 6, warned
    assert "zero-length geometries dropped (84)" in warned[0] and warned[0].endswith("+78 more")


def test_nothing_drivable_left_is_one_line(tmp_path):
    """A map without driving lanes is refused in one line naming the file."""
    root = ET.fromstring(gzip.decompress(TOWN02.read_bytes()))
    for lane in root.iter("lane"):
        if lane.get("type") == "driving":
            lane.set("type", "shoulder")
    path = tmp_path / "nodrive.xodr"
    ET.ElementTree(root).write(path)
    with pytest.raises(ValueError, match="no drivable network") as err:
        convert_xodr(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_gzipped_map_imports_with_its_stem_as_name():
    """A .xodr.gz imports as is, named after its stem, without warnings (CARLA's Town02 is clean)."""
    town, warned = _convert(TOWN02, None)
    assert town["name"] == "carla_town02" and not warned and len(town["signals"]) == 24
