"""Repairs of a parsed OpenDRIVE map: broken links are dropped, junction connections get the end of their
incoming road, and elements or attributes outside OpenDRIVE (1.4-1.7) are reported once each.

Every repair is recorded in the map's :class:`~.problems.Problems` with the road and lane it concerns:
links to roads, junctions or lanes that do not exist are dropped (the rest of the map keeps its links);
a connection whose incoming road does not link to the junction takes that road's end from the
connecting road's own link where it has one, and is dropped where it has none; a road end whose lanes
link on but that names no road is linked to the one road end that touches it.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from covlm_mj.towns.opendrive import problems as P
from covlm_mj.towns.opendrive.model import Connection, LaneSectionDef, Link, RoadDef, XodrError, XodrMap
from covlm_mj.towns.opendrive.planview import reference_line
from covlm_mj.towns.opendrive.problems import Problems

TOUCH_M = 0.05  # road ends this close touch (an unlinked end with lane links is linked to such a road)
_LINK = {"elementType", "elementId", "contactPoint", "elementS", "elementDir", "id"}
_POLY = {"s", "sOffset", "a", "b", "c", "d"}
#: element -> (known attributes, known children); elements not listed are not checked (nor below them)
VOCABULARY: dict[str, tuple[set[str], set[str]]] = {
    "OpenDRIVE": (set(), {"header", "road", "controller", "junction", "junctionGroup", "station"}),
    "road": (
        {"name", "length", "id", "junction", "rule"},
        {"link", "type", "planView", "elevationProfile", "lateralProfile", "lanes", "objects", "signals"}
        | {"surface", "railroad"},
    ),
    "link": (set(), {"predecessor", "successor", "neighbor"}),
    "predecessor": (_LINK, set()),
    "successor": (_LINK, set()),
    "type": ({"s", "type", "country"}, {"speed"}),
    "speed": ({"max", "unit", "sOffset"}, set()),
    "planView": (set(), {"geometry"}),
    "geometry": ({"s", "x", "y", "hdg", "length"}, {"line", "arc", "spiral", "poly3", "paramPoly3"}),
    "elevationProfile": (set(), {"elevation"}),
    "elevation": (_POLY, set()),
    "lanes": (set(), {"laneOffset", "laneSection"}),
    "laneOffset": (_POLY, set()),
    "laneSection": ({"s", "singleSide"}, {"left", "center", "right"}),
    "left": (set(), {"lane"}),
    "center": (set(), {"lane"}),
    "right": (set(), {"lane"}),
    "lane": (
        {"id", "type", "level", "advisory", "direction", "dynamicLaneDirection", "dynamicLaneType"},
        {"link", "width", "border", "roadMark", "material", "visibility", "speed", "access", "height"}
        | {"rule"},
    ),
    "width": (_POLY, set()),
    "border": (_POLY, set()),
    "junction": (
        {"id", "name", "type", "mainRoad", "orientation", "sStart", "sEnd"},
        {"connection", "priority", "controller", "surface"},
    ),
    "connection": (
        {"id", "incomingRoad", "connectingRoad", "contactPoint", "connectionMaster", "type"},
        {"laneLink", "predecessor", "successor"},
    ),
    "laneLink": ({"from", "to", "overlapZone"}, set()),
    "signals": (set(), {"signal", "signalReference"}),
    "signal": (
        {"id", "name", "s", "t", "orientation", "dynamic", "country", "countryRevision", "type", "subtype"}
        | {"value", "unit", "text", "hOffset", "zOffset", "pitch", "roll", "height", "width", "length"},
        {"validity", "dependency", "reference", "positionRoad", "positionInertial"},
    ),
    "signalReference": ({"id", "s", "t", "orientation"}, {"validity"}),
    "validity": ({"fromLane", "toLane"}, set()),
    "controller": ({"id", "name", "sequence", "type"}, {"control"}),
    "control": ({"signalId", "type"}, set()),
}
ALWAYS = {"userData", "include", "dataQuality"}  # anywhere, never checked


def check_vocabulary(root: ET.Element, pr: Problems) -> None:
    """Record (once per element name and place) children and attributes outside OpenDRIVE's vocabulary
    in the parts the importer reads; they are ignored."""
    stack: list[tuple[ET.Element, str]] = [(root, "")]
    while stack:
        el, road = stack.pop()
        known = VOCABULARY.get(el.tag)
        if known is None:
            continue
        attrs, children = known
        road = el.get("id", "?") if el.tag == "road" else road
        where = f" (first in road {road})" if road else ""
        for key in el.attrib:
            if attrs and key not in attrs:
                pr.add(P.UNKNOWN, f"attribute {key!r} of <{el.tag}>{where}", key=f"{el.tag}@{key}")
        for child in el:
            if not isinstance(child.tag, str) or child.tag in ALWAYS:
                continue  # comments, processing instructions, user data
            if child.tag not in children:
                pr.add(P.UNKNOWN, f"<{child.tag}> in <{el.tag}>{where}", key=f"{el.tag}/{child.tag}")
            else:
                stack.append((child, road))


def _neighbour(m: XodrMap, road: RoadDef, k: int, step: int) -> tuple[str, LaneSectionDef] | None:
    """The lane section that lane links of section `k` point to (None: a junction, or nothing)."""
    if 0 <= k + step < len(road.sections):
        return road.id, road.sections[k + step]
    link = road.successor if step > 0 else road.predecessor
    if link is None or link.element_type != "road":
        return None
    other = m.roads[link.element_id]
    return other.id, other.sections[0 if link.contact == "start" else -1]


def _road_links(m: XodrMap) -> None:
    """Drop road links to roads or junctions that do not exist; report junction ids that do not."""
    pr = m.problems
    for road in m.roads.values():
        if road.junction is not None and road.junction not in m.junctions:
            pr.add(P.LINKS, f"road {road.id}: its junction {road.junction} does not exist (kept a connector)")
        for name in ("predecessor", "successor"):
            link = getattr(road, name)
            if link is None:
                continue
            known = m.roads if link.element_type == "road" else m.junctions
            if link.element_id not in known:
                what = f"{link.element_type} {link.element_id}"
                pr.add(P.LINKS, f"road {road.id}: {name} {what} does not exist")
                setattr(road, name, None)


def _end_points(m: XodrMap) -> tuple[list[tuple[str, str]], np.ndarray]:
    """Every road end (road id, 'start' | 'end') and its reference-line point (N, 2)."""
    ends, points = [], []
    for road in m.roads.values():
        with np.errstate(all="ignore"):
            try:
                xy, _ = reference_line(road.geometry, np.array([0.0, road.length]), f"road {road.id}")
            except XodrError:
                continue
        ends += [(road.id, "start"), (road.id, "end")]
        points += [xy[0], xy[1]]
    return ends, np.asarray(points).reshape(-1, 2)


def _infer_road_links(m: XodrMap) -> None:
    """A road end whose lanes link on but that has no road link gets linked to the one other road end
    that touches it (within TOUCH_M; a junction road prefers a road outside the junction)."""
    todo = [
        (road, name)
        for road in m.roads.values()
        for name, k in (("predecessor", 0), ("successor", -1))
        if getattr(road, name) is None
        and any(getattr(ln, name + "s") for ln in road.sections[k].lanes.values())
    ]
    if not todo:
        return
    ends, points = _end_points(m)
    index = {e: i for i, e in enumerate(ends)}
    for road, name in todo:
        mine = index.get((road.id, "start" if name == "predecessor" else "end"))
        if mine is None:
            continue
        near = np.flatnonzero(np.linalg.norm(points - points[mine], axis=1) < TOUCH_M)
        found = [ends[i] for i in near if ends[i][0] != road.id]
        if road.junction is not None and any(m.roads[r].junction is None for r, _ in found):
            found = [(r, e) for r, e in found if m.roads[r].junction is None]
        if len(found) == 1:
            setattr(road, name, Link("road", found[0][0], found[0][1]))
            m.problems.add(P.RESTORED, f"road {road.id} {name}: road {found[0][0]} ({found[0][1]})")


def _lane_links(m: XodrMap) -> None:
    """Drop lane links to lanes that do not exist in the section they point to."""
    for road in m.roads.values():
        for k, sec in enumerate(road.sections):
            for lane in sec.lanes.values():
                for name, step in (("successors", 1), ("predecessors", -1)):
                    target = _neighbour(m, road, k, step)
                    ids = getattr(lane, name)
                    last = k + step < 0 or k + step >= len(road.sections)
                    if target is None and ids and last and getattr(road, name[:-1]) is None:
                        m.problems.add(
                            P.LINKS,
                            f"road {road.id} lane {lane.id} (section {k}): {name[:-1]} lanes {ids} but the "
                            f"road has no {name[:-1]}",
                        )
                        setattr(lane, name, [])
                    if target is None:
                        continue
                    other, sec2 = target
                    for i in [i for i in ids if i not in sec2.lanes]:
                        m.problems.add(
                            P.LINKS,
                            f"road {road.id} lane {lane.id} (section {k}): {name[:-1]} lane {i} does not "
                            f"exist in road {other}",
                        )
                    setattr(lane, name, [i for i in ids if i in sec2.lanes])


def _incoming_end(m: XodrMap, jid: str, c: Connection) -> str | None:
    """The end of the incoming road at junction `jid`: from its own link, else from the connecting
    road's link to it; None where neither says."""
    inc, con = m.roads[c.incoming], m.roads[c.connecting]
    if inc.successor is not None and inc.successor.element_id == jid:
        return "end"
    if inc.predecessor is not None and inc.predecessor.element_id == jid:
        return "start"
    link = con.predecessor if c.contact == "start" else con.successor
    if link is not None and link.element_type == "road" and link.element_id == inc.id:
        m.problems.add(
            P.RESTORED,
            f"junction {jid}: incoming road {inc.id} does not link to it: at its {link.contact} (road "
            f"{con.id}'s link)",
        )
        return link.contact
    return None


def _connections(m: XodrMap) -> None:
    """Give each connection its incoming end; drop lane links to missing lanes and unplaceable connections."""
    pr = m.problems
    for jid, conns in m.junctions.items():
        kept = []
        for c in conns:
            end = _incoming_end(m, jid, c)
            if end is None:
                pr.add(P.CONNECTIONS, f"junction {jid}: incoming road {c.incoming} is not linked to it")
                continue
            inc, con = m.roads[c.incoming], m.roads[c.connecting]
            sec_inc = inc.sections[-1 if end == "end" else 0]
            sec_con = con.sections[0 if c.contact == "start" else -1]
            links = []
            for a, b in c.lane_links:
                if a in sec_inc.lanes and b in sec_con.lanes:
                    links.append((a, b))
                    continue
                bad, road_id = (a, inc.id) if a not in sec_inc.lanes else (b, con.id)
                pr.add(P.LINKS, f"junction {jid}: lane link to road {road_id} lane {bad}: no such lane")
            kept.append(Connection(c.incoming, c.connecting, c.contact, tuple(links), end))
        m.junctions[jid] = kept


def repair_links(m: XodrMap) -> None:
    """Repair `m` in place: road links, lane links and junction connections (see the module docstring)."""
    _road_links(m)
    _infer_road_links(m)
    _lane_links(m)
    _connections(m)
