"""Read an OpenDRIVE (.xodr) file into plain dataclasses, checking what the converter relies on.

Only the parts a flat town needs are read: the plan view (line, arc, spiral, poly3, paramPoly3), the
elevation profile (for finding grade-separated crossings), lane offsets, lane sections with their lanes
(type, width or border polynomials, links, speed), road links, road types with speeds, and junction
connections. Every problem raises one :class:`XodrError` line that names the road (and lane) at fault.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from covlm_mj.towns.schema import TownFileError

GEOMETRY_KINDS = ("line", "arc", "spiral", "poly3", "paramPoly3")
SPEED_UNITS = {"km/h": 1.0, "mph": 1.609344, "m/s": 3.6}


class XodrError(TownFileError):
    """An OpenDRIVE file that cannot be converted; the message names the file, road and lane."""


@dataclass(frozen=True)
class Poly3:
    """a + b ds + c ds^2 + d ds^3, valid from `s` (relative to its parent's start) on."""

    s: float
    a: float
    b: float
    c: float
    d: float


@dataclass(frozen=True)
class Geometry:
    """One plan-view element: start s, pose, length, kind and its parameters."""

    s: float
    x: float
    y: float
    hdg: float
    length: float
    kind: str
    params: dict[str, float | str]


@dataclass(frozen=True)
class Link:
    """A road's predecessor or successor: a road (with contact point) or a junction."""

    element_type: str  # "road" or "junction"
    element_id: str
    contact: str | None  # "start" / "end" for roads


@dataclass
class LaneDef:
    """One lane of a lane section (id < 0 right of the reference line, > 0 left, 0 the centre)."""

    id: int
    type: str
    widths: list[Poly3]
    borders: list[Poly3]
    successors: list[int]
    predecessors: list[int]
    speed_kmh: float | None = None


@dataclass
class LaneSectionDef:
    """Lanes from `s` to the next section's s (or the road's end)."""

    s: float
    lanes: dict[int, LaneDef]


@dataclass
class RoadDef:
    """An OpenDRIVE road."""

    id: str
    length: float
    junction: str | None
    geometry: list[Geometry]
    elevation: list[Poly3]
    lane_offsets: list[Poly3]
    sections: list[LaneSectionDef]
    predecessor: Link | None = None
    successor: Link | None = None
    speed_kmh: float | None = None
    rule: str = "RHT"


@dataclass(frozen=True)
class Connection:
    """A junction connection: lanes of `incoming` continue on `connecting` at its `contact` end."""

    incoming: str
    connecting: str
    contact: str
    lane_links: tuple[tuple[int, int], ...]


@dataclass
class XodrMap:
    """A parsed OpenDRIVE file."""

    path: Path
    roads: dict[str, RoadDef]
    junctions: dict[str, list[Connection]] = field(default_factory=dict)


def _num(el: ET.Element, key: str, where: str, default: float | None = None) -> float:
    raw = el.get(key)
    if raw is None:
        if default is not None:
            return default
        raise XodrError(f"{where}: <{el.tag}> has no {key!r} attribute")
    try:
        value = float(raw)
    except ValueError:
        raise XodrError(f"{where}: <{el.tag}> {key}={raw!r} is not a number") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise XodrError(f"{where}: <{el.tag}> {key}={raw!r} is not finite")
    return value


def _polys(parent: ET.Element | None, tag: str, where: str) -> list[Poly3]:
    if parent is None:
        return []
    out = []
    for el in parent.findall(tag):
        s = _num(el, "sOffset", where) if el.get("s") is None else _num(el, "s", where)
        out.append(Poly3(s, *(_num(el, k, where, 0.0) for k in "abcd")))
    return sorted(out, key=lambda p: p.s)


def _link(el: ET.Element | None, where: str) -> Link | None:
    if el is None:
        return None
    kind, ident = el.get("elementType"), el.get("elementId")
    if kind not in ("road", "junction") or ident is None:
        raise XodrError(f"{where}: <{el.tag}> needs elementType road/junction and an elementId")
    contact = el.get("contactPoint")
    if kind == "road" and contact not in ("start", "end"):
        raise XodrError(f"{where}: <{el.tag}> to road {ident} has contactPoint {contact!r}, not start/end")
    return Link(kind, ident, contact)


def _speed(el: ET.Element | None, where: str) -> float | None:
    if el is None:
        return None
    unit = el.get("unit", "m/s")
    if unit not in SPEED_UNITS:
        raise XodrError(f"{where}: speed unit {unit!r} is not one of {', '.join(SPEED_UNITS)}")
    return _num(el, "max", where) * SPEED_UNITS[unit]


def _geometry(el: ET.Element, where: str) -> Geometry:
    kinds = [child for child in el if child.tag in GEOMETRY_KINDS]
    if len(kinds) != 1:
        found = ", ".join(child.tag for child in el) or "nothing"
        raise XodrError(
            f"{where}: unsupported plan-view geometry ({found}); supported: {', '.join(GEOMETRY_KINDS)}"
        )
    shape = kinds[0]
    params: dict[str, float | str] = {}
    for key, raw in shape.attrib.items():
        params[key] = raw if key == "pRange" else _num(shape, key, where)
    base = [_num(el, k, where) for k in ("s", "x", "y", "hdg", "length")]
    if base[4] < 0:
        raise XodrError(f"{where}: geometry at s={base[0]} has negative length {base[4]}")
    return Geometry(*base, kind=shape.tag, params=params)


def _lane(el: ET.Element, where: str) -> LaneDef:
    lane_id = int(_num(el, "id", where))
    where = f"{where} lane {lane_id}"
    link = el.find("link")
    ids = {"successor": [], "predecessor": []}
    if link is not None:
        for key, out in ids.items():
            out.extend(int(_num(x, "id", where)) for x in link.findall(key))
    lane = LaneDef(
        lane_id,
        el.get("type", "none"),
        _polys(el, "width", where),
        _polys(el, "border", where),
        [i for i in ids["successor"] if i != 0],
        [i for i in ids["predecessor"] if i != 0],
        _speed(el.find("speed"), where),
    )
    if lane_id != 0 and not lane.widths and not lane.borders:
        raise XodrError(f"{where}: lane has no <width> (or <border>): its width is unknown")
    return lane


def _road(el: ET.Element, path: Path) -> RoadDef:
    rid = el.get("id")
    if rid is None:
        raise XodrError(f"{path}: a <road> has no id")
    where = f"{path}: road {rid}"
    junction = el.get("junction", "-1")
    geometry = sorted((_geometry(g, where) for g in el.findall("planView/geometry")), key=lambda g: g.s)
    if not geometry:
        raise XodrError(f"{where}: no <planView> geometry")
    sections = []
    for sec in el.findall("lanes/laneSection"):
        lanes: dict[int, LaneDef] = {}
        for side in ("left", "center", "right"):
            for lane_el in sec.findall(f"{side}/lane"):
                lane = _lane(lane_el, where)
                lanes[lane.id] = lane
        sections.append(LaneSectionDef(_num(sec, "s", where), lanes))
    if not sections:
        raise XodrError(f"{where}: no <laneSection>")
    sections.sort(key=lambda s: s.s)
    road_type = el.find("type")
    road = RoadDef(
        rid,
        _num(el, "length", where),
        None if junction == "-1" else junction,
        geometry,
        _polys(el.find("elevationProfile"), "elevation", where),
        _polys(el.find("lanes"), "laneOffset", where),
        sections,
        _link(el.find("link/predecessor"), where),
        _link(el.find("link/successor"), where),
        _speed(road_type.find("speed") if road_type is not None else None, where),
        el.get("rule", "RHT"),
    )
    if road.rule != "RHT":
        raise XodrError(f"{where}: rule={road.rule!r}: only right-hand traffic (RHT) is supported")
    return road


def read_xodr(path: Path | str) -> XodrMap:
    """Parse and check an OpenDRIVE file; raises :class:`XodrError` (one line) on any problem."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except OSError as err:
        raise XodrError(f"{path}: cannot read ({err.strerror or err})") from None
    except ET.ParseError as err:
        raise XodrError(f"{path}: not an OpenDRIVE file: not well-formed XML ({err})") from None
    if root.tag != "OpenDRIVE":
        raise XodrError(f"{path}: not an OpenDRIVE file (root element <{root.tag}>, not <OpenDRIVE>)")
    roads: dict[str, RoadDef] = {}
    for el in root.findall("road"):
        road = _road(el, path)
        if road.id in roads:
            raise XodrError(f"{path}: road {road.id}: duplicate road id")
        roads[road.id] = road
    if not roads:
        raise XodrError(f"{path}: no <road> elements")
    out = XodrMap(path, roads)
    for j in root.findall("junction"):
        jid = j.get("id", "?")
        conns = []
        for c in j.findall("connection"):
            where = f"{path}: junction {jid} connection {c.get('id', '?')}"
            inc, con, contact = c.get("incomingRoad"), c.get("connectingRoad"), c.get("contactPoint")
            for ident in (inc, con):
                if ident not in roads:
                    raise XodrError(f"{where}: road {ident} does not exist (broken link)")
            if contact not in ("start", "end"):
                raise XodrError(f"{where}: contactPoint {contact!r} is not start/end")
            links = tuple(
                (int(_num(ll, "from", where)), int(_num(ll, "to", where))) for ll in c.findall("laneLink")
            )
            conns.append(Connection(str(inc), str(con), contact, links))
        out.junctions[jid] = conns
    _check_links(out)
    return out


def _check_links(m: XodrMap) -> None:
    """Road links must name existing roads / junctions; lane links must name existing lanes."""
    for road in m.roads.values():
        where = f"{m.path}: road {road.id}"
        if road.junction is not None and road.junction not in m.junctions:
            raise XodrError(f"{where}: junction {road.junction} does not exist (broken link)")
        for name, link in (("predecessor", road.predecessor), ("successor", road.successor)):
            if link is None:
                continue
            known = m.roads if link.element_type == "road" else m.junctions
            if link.element_id not in known:
                raise XodrError(
                    f"{where}: {name} {link.element_type} {link.element_id} does not exist (broken link)"
                )
        for k, sec in enumerate(road.sections):
            for lane in sec.lanes.values():
                for name, ids, target in (
                    ("successor", lane.successors, _neighbour_section(m, road, k, +1)),
                    ("predecessor", lane.predecessors, _neighbour_section(m, road, k, -1)),
                ):
                    if target is None:
                        continue
                    other, sec2 = target
                    for i in ids:
                        if i not in sec2.lanes:
                            raise XodrError(
                                f"{where} lane {lane.id} (section {k}): {name} lane {i} does not exist in "
                                f"road {other} (broken link)"
                            )


def _neighbour_section(m: XodrMap, road: RoadDef, k: int, step: int) -> tuple[str, LaneSectionDef] | None:
    """The lane section that lane links of section `k` point to (None: a junction, or nothing)."""
    if 0 <= k + step < len(road.sections):
        return road.id, road.sections[k + step]
    link = road.successor if step > 0 else road.predecessor
    if link is None or link.element_type != "road":
        return None
    other = m.roads[link.element_id]
    return other.id, other.sections[0 if link.contact == "start" else -1]
