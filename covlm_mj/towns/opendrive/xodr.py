"""Read an OpenDRIVE (.xodr) file into plain dataclasses (:mod:`.model`), repairing what is broken.

Only the parts a flat town needs are read: the plan view (line, arc, spiral, poly3, paramPoly3), the
elevation profile (for finding grade-separated crossings), lane offsets, lane sections with their lanes
(type, width or border polynomials, links, speed), road links, road types with speeds, junction
connections, and the traffic signals with their controllers (:mod:`.signals`).

Real maps are taken as they are: a bad value, a broken link, a duplicate id or an unknown element is
recorded once in the map's :class:`~.problems.Problems` (road and lane named) and repaired (:mod:`.repair`)
or the broken part dropped (the record, the lane, the section, the road). Only a file that is not
OpenDRIVE, or one without a single usable road, raises one :class:`XodrError` line naming the file.
"""

from __future__ import annotations

import gzip
import xml.etree.ElementTree as ET
from pathlib import Path

from covlm_mj.towns.opendrive import problems as P
from covlm_mj.towns.opendrive.model import (
    Connection,
    Geometry,
    LaneDef,
    LaneSectionDef,
    Link,
    Poly3,
    RoadDef,
    XodrError,
    XodrMap,
    attr_int,
    attr_num,
)
from covlm_mj.towns.opendrive.problems import Problems
from covlm_mj.towns.opendrive.repair import check_vocabulary, repair_links
from covlm_mj.towns.opendrive.signals import read_signals

__all__ = ["XodrError", "XodrMap", "read_xodr", "GEOMETRY_KINDS"]

GEOMETRY_KINDS = ("line", "arc", "spiral", "poly3", "paramPoly3")
SPEED_UNITS = {"km/h": 1.0, "mph": 1.609344, "m/s": 3.6}
ZERO_M = 1e-6  # geometries shorter than this are dropped
NEAR_ZERO_M = 0.01  # lane sections shorter than this are reported (their lanes get bypassed)
MAX_LENGTH_M = 100_000.0  # a geometry longer than this (100 km) is corrupt
LENGTH_SLACK_M = 1.0  # a road's length may differ this much (or 1 %) from its geometry's end


def _polys(parent: ET.Element | None, tag: str, where: str, pr: Problems) -> list[Poly3]:
    """The `tag` cubic records under `parent`, sorted by s; a record with a bad number is dropped."""
    if parent is None:
        return []
    out = []
    for el in parent.findall(tag):
        try:
            s = attr_num(el, "sOffset", where) if el.get("s") is None else attr_num(el, "s", where)
            out.append(Poly3(s, *(attr_num(el, k, where, 0.0) for k in "abcd")))
        except XodrError as err:
            pr.add(P.VALUES, f"{err}: record dropped")
    return sorted(out, key=lambda p: p.s)


def _link(el: ET.Element | None, where: str, pr: Problems) -> Link | None:
    """A road link, or None (absent, or broken: recorded)."""
    if el is None:
        return None
    kind, ident, contact = el.get("elementType"), el.get("elementId"), el.get("contactPoint")
    if kind not in ("road", "junction") or ident is None:
        pr.add(P.LINKS, f"{where}: <{el.tag}> needs elementType road/junction and an elementId")
        return None
    if kind == "road" and contact not in ("start", "end"):
        pr.add(P.LINKS, f"{where}: <{el.tag}> to road {ident} has contactPoint {contact!r}, not start/end")
        return None
    return Link(kind, ident, contact)


def _speed(el: ET.Element | None, where: str, pr: Problems) -> float | None:
    """A `<speed>` in km/h, or None (absent, or unusable: recorded)."""
    if el is None:
        return None
    unit = el.get("unit", "m/s")
    try:
        if unit not in SPEED_UNITS:
            raise XodrError(f"{where}: speed unit {unit!r} is not one of {', '.join(SPEED_UNITS)}")
        value = attr_num(el, "max", where) * SPEED_UNITS[unit]
    except XodrError as err:
        pr.add(P.VALUES, f"{err}: speed ignored")
        return None
    return value if value > 0 else None


def _geometry(el: ET.Element, where: str) -> Geometry:
    """One plan-view element; XodrError if its kind is unsupported or a number is bad."""
    kinds = [child for child in el if child.tag in GEOMETRY_KINDS]
    if len(kinds) != 1:
        found = ", ".join(child.tag for child in el) or "nothing"
        raise XodrError(
            f"{where}: unsupported plan-view geometry ({found}); supported: {', '.join(GEOMETRY_KINDS)}"
        )
    shape = kinds[0]
    params: dict[str, float | str] = {}
    for key, raw in shape.attrib.items():
        params[key] = raw if key == "pRange" else attr_num(shape, key, where)
    base = [attr_num(el, k, where) for k in ("s", "x", "y", "hdg", "length")]
    if not (0 <= base[4] <= MAX_LENGTH_M and -ZERO_M <= base[0] <= MAX_LENGTH_M):
        raise XodrError(f"{where}: geometry at s={base[0]:g} has length {base[4]:g}")
    return Geometry(*base, kind=shape.tag, params=params)


def _lane(el: ET.Element, where: str, pr: Problems) -> LaneDef | None:
    """One lane, or None where it is unusable (recorded); bad links and records are dropped."""
    try:
        lane_id = attr_int(el, "id", where)
    except XodrError as err:
        pr.add(P.LANES, str(err))
        return None
    where = f"{where} lane {lane_id}"
    link = el.find("link")
    ids: dict[str, list[int]] = {"successor": [], "predecessor": []}
    for key, out in ids.items():
        for x in link.findall(key) if link is not None else []:
            try:
                out.append(attr_int(x, "id", where))
            except XodrError as err:
                pr.add(P.LINKS, str(err))
    lane = LaneDef(
        lane_id,
        el.get("type", "none"),
        _polys(el, "width", where, pr),
        _polys(el, "border", where, pr),
        [i for i in ids["successor"] if i != 0],
        [i for i in ids["predecessor"] if i != 0],
        _speed(el.find("speed"), where, pr),
    )
    if lane_id != 0 and not lane.widths and not lane.borders:
        pr.add(P.LANES, f"{where}: no <width> (or <border>): its width is unknown")
        return None
    return lane


def _sections(el: ET.Element, length: float, where: str, pr: Problems) -> list[LaneSectionDef]:
    """The road's lane sections in s order; unusable ones (bad s, beyond the road's end) dropped."""
    sections = []
    for sec in el.findall("lanes/laneSection"):
        try:
            s = attr_num(sec, "s", where)
        except XodrError as err:
            pr.add(P.SECTIONS, f"{err}: section dropped")
            continue
        if not -ZERO_M <= s <= length + ZERO_M:
            pr.add(P.SECTIONS, f"{where}: section at s={s:g} lies outside the road (0..{length:g})")
            continue
        lanes: dict[int, LaneDef] = {}
        for side in ("left", "center", "right"):
            for lane_el in sec.findall(f"{side}/lane"):
                lane = _lane(lane_el, where, pr)
                if lane is None:
                    continue
                if lane.id in lanes:
                    pr.add(P.DUPLICATES, f"{where} section at s={s:g}: lane {lane.id} appears twice")
                    continue
                lanes[lane.id] = lane
        sections.append(LaneSectionDef(max(s, 0.0), lanes))
    sections.sort(key=lambda sec: sec.s)
    ends = [sec.s for sec in sections[1:]] + [length] * bool(sections)
    for k, (sec, end) in enumerate(zip(sections, ends, strict=True)):
        if end - sec.s < NEAR_ZERO_M:
            pr.add(P.SHORT, f"{where} section {k} ({max(end - sec.s, 0.0):.2g} m)")
    return sections


def _geometries(el: ET.Element, where: str, pr: Problems) -> list[Geometry]:
    """The plan view in s order, zero-length elements dropped; XodrError if an element is unusable."""
    out = []
    for g in el.findall("planView/geometry"):
        geo = _geometry(g, where)
        if geo.length < ZERO_M:
            pr.add(P.GEOMETRY, f"{where}: geometry at s={geo.s:g} ({geo.length:.2g} m)")
            continue
        out.append(geo)
    if not out:
        raise XodrError(f"{where}: no <planView> geometry")
    return sorted(out, key=lambda g: g.s)


def _road(el: ET.Element, pr: Problems) -> RoadDef | None:
    """One road, or None where it is unusable (recorded with the reason)."""
    rid = el.get("id")
    if rid is None:
        pr.add(P.ROADS, f"a <road> (name {el.get('name')!r}) has no id")
        return None
    where = f"road {rid}"
    rule = el.get("rule", "RHT")
    if rule == "LHT":
        pr.add(P.ROADS, f"{where}: rule='LHT': only right-hand traffic (RHT) is supported")
        return None
    if rule != "RHT":
        pr.add(P.VALUES, f"{where}: rule={rule!r} is not RHT/LHT: RHT assumed")
    try:
        geometry = _geometries(el, where, pr)
    except XodrError as err:
        pr.add(P.ROADS, str(err))
        return None
    end = max(g.s + g.length for g in geometry)
    try:  # the file's length where it fits the plan view (its last element may be too long)
        length = attr_num(el, "length", where)
        if not geometry[-1].s - LENGTH_SLACK_M <= length <= end + max(LENGTH_SLACK_M, 0.01 * end):
            raise XodrError(f"{where}: length={length:g} but its geometry ends at s={end:g}")
    except XodrError as err:
        pr.add(P.VALUES, f"{err}: the geometry's end used")
        length = end
    sections = _sections(el, length, where, pr)
    if not sections:
        pr.add(P.ROADS, f"{where}: no usable <laneSection>")
        return None
    road_type = el.find("type")
    junction = el.get("junction", "-1")
    return RoadDef(
        rid,
        length,
        None if junction == "-1" else junction,
        geometry,
        _polys(el.find("elevationProfile"), "elevation", where, pr),
        _polys(el.find("lanes"), "laneOffset", where, pr),
        sections,
        _link(el.find("link/predecessor"), where, pr),
        _link(el.find("link/successor"), where, pr),
        _speed(road_type.find("speed") if road_type is not None else None, where, pr),
    )


def _connection(c: ET.Element, jid: str, roads: dict[str, RoadDef], pr: Problems) -> Connection | None:
    """One junction connection, or None where it names a missing road or a bad contact point."""
    where = f"junction {jid} connection {c.get('id', '?')}"
    inc, con, contact = c.get("incomingRoad"), c.get("connectingRoad"), c.get("contactPoint")
    for ident in (inc, con):
        if ident not in roads:
            pr.add(P.CONNECTIONS, f"{where}: road {ident} does not exist")
            return None
    if contact not in ("start", "end"):
        pr.add(P.CONNECTIONS, f"{where}: contactPoint {contact!r} is not start/end")
        return None
    links = []
    for ll in c.findall("laneLink"):
        try:
            links.append((attr_int(ll, "from", where), attr_int(ll, "to", where)))
        except XodrError as err:
            pr.add(P.LINKS, str(err))
    return Connection(str(inc), str(con), contact, tuple(links))


def _root(path: Path) -> ET.Element:
    """The `<OpenDRIVE>` element of the file; one-line XodrError if it cannot be read or is not one."""
    try:
        if path.suffix == ".gz":
            root = ET.fromstring(gzip.decompress(path.read_bytes()))
        else:
            root = ET.parse(path).getroot()
    except OSError as err:
        raise XodrError(f"{path}: cannot read ({err.strerror or err})") from None
    except (ET.ParseError, EOFError) as err:
        raise XodrError(f"{path}: not an OpenDRIVE file: not well-formed XML ({err})") from None
    if root.tag != "OpenDRIVE":
        raise XodrError(f"{path}: not an OpenDRIVE file (root element <{root.tag}>, not <OpenDRIVE>)")
    return root


def read_xodr(path: Path | str) -> XodrMap:
    """Parse an OpenDRIVE file (.xodr, or gzipped .xodr.gz) and repair it; the map's `problems` say what
    was repaired. Raises a one-line :class:`XodrError` only where no usable road remains."""
    path = Path(path)
    root = _root(path)
    pr = Problems()
    roads: dict[str, RoadDef] = {}
    for el in root.findall("road"):
        road = _road(el, pr)
        if road is not None and road.id in roads:
            pr.add(P.DUPLICATES, f"road {road.id}: a second <road> with this id dropped")
        elif road is not None:
            roads[road.id] = road
    if not roads:
        raise XodrError(f"{path}: no usable <road> elements{pr.summary()}")
    out = XodrMap(path, roads, problems=pr)
    for j in root.findall("junction"):
        jid = j.get("id")
        if jid is None or jid in out.junctions:
            what = "has no id" if jid is None else "appears twice: the second dropped"
            pr.add(P.DUPLICATES if jid else P.CONNECTIONS, f"junction {jid or '?'} {what}")
            continue
        conns = [_connection(c, jid, roads, pr) for c in j.findall("connection")]
        out.junctions[jid] = [c for c in conns if c is not None]
    out.signals = read_signals(root, pr)
    check_vocabulary(root, pr)
    repair_links(out)
    return out
