"""Traffic lights from OpenDRIVE: CARLA's Town02 (shipped gzipped in tests/data, MIT) gives one controller
per signalised junction and one light per head, guarding the junction's connectors; the fallback without
signalReferences, skipped signal types, dense phases, and the shipped towns' lights match the importer."""

from __future__ import annotations

import gzip
import math
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.opendrive.convert import convert_xodr
from covlm_mj.towns.registry import load_town
from covlm_mj.towns.schema import parse_town_spec

TOWN02 = Path(__file__).parent / "data" / "carla_Town02.xodr.gz"
CARLA = Path("/work/shared/maps/carla")


def _convert(path: Path) -> tuple[dict, object]:
    """The town and report of `path`, its warnings silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return convert_xodr(path, name="t")


def _edited(tmp_path: Path, edit) -> Path:
    """Town02 with `edit(root)` applied, written to tmp_path."""
    root = ET.fromstring(gzip.decompress(TOWN02.read_bytes()))
    edit(root)
    path = tmp_path / "edited.xodr"
    ET.ElementTree(root).write(path)
    return path


@pytest.fixture(scope="module")
def town02():
    """Town02's town mapping, report and road network (converted once)."""
    town, report = _convert(TOWN02)
    return town, report, RoadNetwork(parse_town_spec(town, "town02.yaml"))


def test_town02_lights_guard_their_junctions_connectors(town02):
    """24 lights in 8 T junctions, 3 phases each, on connectors, by their stop lines, facing the traffic."""
    town, report, net = town02
    assert len(town["signal_controllers"]) == 8 and len(town["signals"]) == 24
    assert report.signals.lines()[0] == "traffic lights: 24 lights in 8 signalised junctions guard 48 lanes"
    lanes = {ln.key: ln for ln in net.lanes}
    for sig in town["signals"]:
        ctrl = [s for s in town["signals"] if s["controller"] == sig["controller"]]
        assert sorted(s["phase"] for s in ctrl) == [0, 1, 2]  # a T junction: one phase per approach
        for key in sig["lanes"]:
            assert lanes[key].kind == "connector" and lanes[key].junction == sig["controller"]
        first = lanes[sig["lanes"][0]]
        start, h = first.centerline.points[0], float(first.centerline.seg_heading[0])
        assert np.linalg.norm(np.asarray(sig["at"]) - start) < 10.0  # beside its stop line
        assert math.cos(math.radians(sig["heading_deg"]) - h) < -0.9  # facing the traffic


def test_fallback_without_signal_references_guards_the_same_lanes(town02, tmp_path):
    """Without signalReferences a light guards the connectors its incoming lanes lead into: the same lanes."""

    def strip_refs(root):
        """Remove every signalReference."""
        for sigs in root.iter("signals"):
            for ref in sigs.findall("signalReference"):
                sigs.remove(ref)

    town, report = _convert(_edited(tmp_path, strip_refs))
    by_id = {s["id"]: s for s in town02[0]["signals"]}
    assert len(town["signals"]) == 24 and all(
        set(s["lanes"]) == set(by_id[s["id"]]["lanes"]) for s in town["signals"]
    )


def test_other_signal_types_are_skipped_and_counted(tmp_path):
    """Stop signs are not lights: skipped, and the report counts them by type."""

    def stop_signs(root):
        """Make the first three signals stop signs (type 206)."""
        for sig in list(root.iter("signal"))[:3]:
            sig.set("type", "206")

    town, report = _convert(_edited(tmp_path, stop_signs))
    assert len(town["signals"]) == 21
    assert any("3 of type 206 (stop sign)" in line for line in report.lines())


def test_phases_are_renumbered_densely_in_sequence_order(tmp_path):
    """Junction sequences 10, 7, 4 become phases 2, 1, 0 (dense, in sequence order)."""

    def sparse(root):
        """Renumber every junction's controller sequences 0, 1, 2 -> 10, 7, 4."""
        for j in root.iter("junction"):
            for c in j.findall("controller"):
                c.set("sequence", str(10 - 3 * int(c.get("sequence"))))  # 0, 1, 2 -> 10, 7, 4

    town, _ = _convert(_edited(tmp_path, sparse))
    base, _ = _convert(TOWN02)
    phase = {s["id"]: s["phase"] for s in base["signals"]}
    assert all(s["phase"] == 2 - phase[s["id"]] for s in town["signals"])


def test_a_signal_in_two_controllers_warns_and_is_kept_once(tmp_path):
    """A signal listed by two controllers (as Town10HD's 958) is kept once, with a warning."""

    def twice(root):
        """List the first controller's signal in the second controller too."""
        ctrls = root.findall("controller")
        ET.SubElement(ctrls[1], "control", {"signalId": ctrls[0].find("control").get("signalId")})

    with pytest.warns(UserWarning, match=r"signal problems \(1\): signal \S+ is in controllers"):
        town, _ = convert_xodr(_edited(tmp_path, twice))
    assert len(town["signals"]) == 24


def test_shipped_carla_town02_has_the_importers_lights(town02):
    """assets/towns/carla_town02.yaml holds exactly the lights the importer makes."""
    spec = load_town("carla_town02").spec
    assert [s.model_dump() for s in spec.signals] == [
        parse_town_spec(town02[0], "x").signals[i].model_dump() for i in range(24)
    ]
    assert len(spec.signal_controllers) == 8


@pytest.mark.skipif(not CARLA.is_dir(), reason="no shared CARLA maps here")
@pytest.mark.parametrize(
    ("name", "lights", "junctions"),
    [("Town01", 36, 12), ("Town03", 0, 0), ("Town04", 39, 11), ("Town06", 17, 8), ("Town10HD", 15, 5)],
)
def test_carla_maps_lights(name, lights, junctions):
    """Lights and signalised junctions per CARLA map; every guarded lane is a lane of the town."""
    town, report = _convert(CARLA / f"{name}.xodr")
    net = RoadNetwork(parse_town_spec(town, name))
    keys = {ln.key for ln in net.lanes}
    assert len(town.get("signals", [])) == lights and len(town.get("signal_controllers", [])) == junctions
    assert all(set(s["lanes"]) <= keys for s in town.get("signals", []))
    if name == "Town06":  # road 764 has 3 lane sections; its light guards lane -3 where traffic enters
        assert [s["lanes"] for s in town["signals"] if s["id"] == "1233"] == [["764.0:-3"]]
