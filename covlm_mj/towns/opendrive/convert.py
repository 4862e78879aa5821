"""OpenDRIVE file -> town file mapping (``lane_roads`` + generated scenery), written as YAML.

What is kept, what is dropped and why:

- every lane section of every road becomes a ``lane_roads`` entry; its lanes keep their centre lines and
  widths along s (simplified to ``TOLERANCE_M``: a point is dropped only where position and width both stay
  within it); driving lanes keep their successors (the lane links and junction connections);
- lane types map to surfaces: driving/entry/exit/ramps are routed lanes; sidewalk/curb -> sidewalk,
  shoulder, median, parking; any other paved type -> ``road`` (drawn, not routed); ``none`` is dropped;
- speeds: the file's road/lane speed, capped at ``max_speed_kmh`` (CARLA's files say 50-55 mph on town
  streets, well above what its own traffic drives in towns); 30 km/h where a road has none;
- **elevation is dropped**: the car, the traffic and the cameras live on a flat ground plane today, so the
  towns are flattened (x, y kept exactly, slopes ignored); where two roads cross at different heights (a
  bridge), the lower road is dropped (see :mod:`covlm_mj.towns.opendrive.lanes`);
- traffic lights become ``signal_controllers`` (one per signalised junction) and ``signals`` (one per
  light head, with the lanes it guards), see :mod:`covlm_mj.towns.opendrive.signals`; other signals
  (stop and speed signs), objects (CARLA's props), road marks and lane changes are not read;
- a map is taken as it is: broken links, duplicate ids, zero-length pieces and unknown elements are
  repaired or dropped, each reported once (:mod:`covlm_mj.towns.opendrive.repair`; the report's lines
  and one :class:`~covlm_mj.towns.opendrive.problems.XodrWarning` per kind of problem); the import
  refuses (one line) only a file that is not OpenDRIVE or one that leaves no drivable network.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from covlm_mj.atomic import atomic_write
from covlm_mj.towns.opendrive.lanes import LaneMap, Section, Strip, lane_map
from covlm_mj.towns.opendrive.problems import XodrWarning
from covlm_mj.towns.opendrive.scenery_gen import generate_scenery
from covlm_mj.towns.opendrive.signals import SignalReport, town_signals
from covlm_mj.towns.opendrive.xodr import read_xodr
from covlm_mj.towns.strips import simplify_strip

TOLERANCE_M = 0.03  # simplification of centre lines and widths (m)
DEFAULT_SPEED_KMH = 30.0


@dataclass(frozen=True)
class ImportReport:
    """What an import made (one line each for the CLI)."""

    lanes: int
    connectors: int
    sections: int
    buildings: int
    trees: int
    poles: int
    dropped_roads: dict[str, str]
    contracted: int
    outside: int
    signals: SignalReport = field(default_factory=SignalReport)
    problems: list[str] = field(default_factory=list)  # one line per kind of repair (problems.Problems)

    def lines(self) -> list[str]:
        """Human-readable summary, elevation and drops included."""
        out = [
            f"{self.sections} lane sections: {self.lanes} routed road lanes, {self.connectors} junction "
            f"connectors; scenery: {self.buildings} buildings, {self.trees} trees, {self.poles} poles",
            "elevation dropped: the simulator is planar (x, y kept, slopes ignored)",
        ]
        for road, why in self.dropped_roads.items():
            out.append(f"road {road} dropped: it {why} (grade-separated crossing in a flat world)")
        if self.contracted:
            out.append(f"{self.contracted} lanes shorter than 1 m bypassed in the lane graph")
        if self.outside:
            out.append(f"{self.outside} driving lanes outside the strongly connected lane graph drawn only")
        out += self.signals.lines()
        out += [f"repaired: {line}" for line in self.problems]
        return out


def _pts(a: np.ndarray) -> list[list[float]]:
    """Points rounded to millimetres, as YAML lists."""
    return [[round(float(x), 3), round(float(y), 3)] for x, y in a]


def _strip(st: Strip) -> dict:
    """A strip's town-file mapping (one width where it does not change)."""
    out = {"id": st.lane, "kind": st.kind, "center": _pts(st.center)}
    widths = [round(float(w), 3) for w in st.widths]
    out["widths"] = widths[0] if max(widths) - min(widths) < 1e-3 else widths
    if st.successors:
        out["successors"] = list(st.successors)
    return out


def _lane_road(sec: Section, max_speed_kmh: float) -> dict:
    """A lane section's `lane_roads` entry: its reference line, speed and strips."""
    speeds = [st.speed_kmh for st in sec.strips if st.kind == "driving" and st.speed_kmh]
    speed = min(min(speeds) if speeds else DEFAULT_SPEED_KMH, max_speed_kmh)
    idx = simplify_strip(sec.line, np.zeros(len(sec.line)), TOLERANCE_M)
    out: dict = {"id": sec.id}
    if sec.junction is not None:
        out["junction"] = sec.junction
    out["speed_limit_kmh"] = round(float(speed), 1)
    out["line"] = _pts(sec.line[idx])
    out["lanes"] = [_strip(st) for st in sec.strips]
    return out


def convert_xodr(
    path: Path | str, name: str | None = None, seed: int = 0, max_speed_kmh: float = 40.0
) -> tuple[dict, ImportReport]:
    """The town mapping for an OpenDRIVE file and a report; raises a one-line ValueError on a bad file."""
    path = Path(path)
    m = read_xodr(path)
    lm: LaneMap = lane_map(m)
    controllers, signals, signal_report = town_signals(m, lm)
    sections = [sec for sec in lm.sections if sec.strips]
    for sec in sections:
        for st in sec.strips:
            idx = simplify_strip(st.center, st.widths, TOLERANCE_M)
            st.center, st.widths, st.z = st.center[idx], st.widths[idx], st.z[idx]
    scenery = generate_scenery(sections, seed)
    town = {
        "name": name or _stem(path).lower(),
        "description": f"Imported from OpenDRIVE {path.name} (flattened: elevation dropped).",
        "seed": seed,
        "lane_roads": [_lane_road(sec, max_speed_kmh) for sec in sections],
        "buildings": scenery.buildings,
        "trees": scenery.trees,
        "props": scenery.props,
    }
    if signals:
        town |= {"signal_controllers": controllers, "signals": signals}
    drive = [(sec, st) for sec in sections for st in sec.strips if st.kind == "driving"]
    report = ImportReport(
        sum(sec.junction is None for sec, _ in drive),
        sum(sec.junction is not None for sec, _ in drive),
        len(sections),
        len(scenery.buildings),
        len(scenery.trees),
        len(scenery.props),
        lm.dropped_roads,
        lm.contracted,
        lm.outside,
        signal_report,
        m.problems.lines(),
    )
    m.problems.warn(path.name)
    return town, report


def _stem(path: Path) -> str:
    """The file's name without .xodr (and .gz)."""
    name = path.name.removesuffix(".gz")
    return name.removesuffix(".xodr") if name.endswith(".xodr") else Path(name).stem


def dump_town(town: dict, header: str = "") -> str:
    """YAML text of a town mapping: one line per lane list (flow style for points and widths)."""
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    body = yaml.dump(town, Dumper=dumper, sort_keys=False, default_flow_style=None, width=100_000)
    return "".join(f"# {line}\n" for line in header.splitlines()) + body


def import_xodr(
    path: Path | str, out: Path | str, name: str | None = None, seed: int = 0, max_speed_kmh: float = 40.0
) -> ImportReport:
    """Convert `path` and write the town file `out` (atomically; nothing is written on an error). The
    repairs are in the report (and the file's header), not repeated as warnings."""
    path, out = Path(path), Path(out)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", XodrWarning)
        town, report = convert_xodr(path, name or out.stem, seed, max_speed_kmh)
    header = f"{town['name']}: imported from {path.name} by `covlm towns import`.\n" + "\n".join(
        report.lines()
    )
    text = dump_town(town, header)
    atomic_write(out, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    return report
