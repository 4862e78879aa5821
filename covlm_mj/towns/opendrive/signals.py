"""OpenDRIVE traffic lights as the town file's ``signal_controllers`` and ``signals``.

In CARLA's maps a light head is a ``<signal dynamic="yes" type="1000001">`` on an incoming road; top-level
``<controller>`` elements group signals (``<control signalId>``); a ``<junction>`` lists its controllers
with a ``sequence`` (the order in which they get green); the connecting roads inside the junction carry
``<signalReference id>`` elements whose ``<validity>`` names the connecting lanes the signal controls.
The import makes:

- one controller per junction with at least one imported light (its id: the junction's, as the town's
  ``lane_roads[].junction``; CARLA's timings, the schema's defaults);
- one light per type-1000001 signal that guards at least one lane of the town: its phase is the junction
  sequence of its controller, renumbered 0..k-1 over the sequences that kept a light; its lanes are the
  referenced connecting lanes, keyed by the lane section where traffic enters them (a lane too short
  for the lane graph hands over to its successors). A signal without references (on a road outside a
  junction; on a junction road it is skipped) guards the junction connectors that its lanes lead into:
  its ``<validity>`` lanes where not 0..0, else the lanes of the traffic it stands right of (t < 0:
  negative ids, travelling along s; t > 0: positive ids; t = 0: its ``orientation``, ``+`` = negative
  ids). The side, not the orientation: CARLA's maps write the orientation the other way round from
  OpenDRIVE's (its ``+`` lights guard the positive lanes), and the side matches the references of 56 of
  CARLA Town01's and Town02's 60 lights (the orientation: none);
- ``at`` = the signal's (s, t) off its road's reference line; ``heading_deg`` = the direction its face
  points: the road's heading at s (+180 for ``-``) + hOffset, turned by 180 where that would point along
  the traffic it guards (OpenDRIVE makes hOffset relative to the orientation; CARLA's maps write the
  yaw of the light's back, road heading + hOffset: taken as written, half of CARLA's lights would face
  away from their traffic).

Other signals (stop and yield signs, speed signs) are skipped and counted, as are lights without a
controller or a lane; a signal in several controllers is kept in the one that lists it most often.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from covlm_mj.towns.opendrive import problems as P
from covlm_mj.towns.opendrive.lanes import LaneMap
from covlm_mj.towns.opendrive.model import (
    SignalData,
    SignalDef,
    SignalRefDef,
    XodrError,
    XodrMap,
    attr_int,
    attr_num,
)
from covlm_mj.towns.opendrive.planview import reference_line
from covlm_mj.towns.opendrive.problems import Problems
from covlm_mj.towns.schema import SignalControllerSpec

LIGHT_TYPE = "1000001"
SIGN_NAMES = {"205": "yield sign", "206": "stop sign", "274": "speed sign", "1000011": "turn light"}


@dataclass
class SignalReport:
    """What the signal import made and what it skipped (reason -> signal ids)."""

    lights: int = 0
    controllers: int = 0
    lanes: int = 0
    skipped: dict[str, list[str]] = field(default_factory=dict)

    def lines(self) -> list[str]:
        """One line of counts and one of skipped signals (none where the map has no signals)."""
        if not self.lights and not self.skipped:
            return []
        out = [
            f"traffic lights: {self.lights} lights in {self.controllers} signalised junctions guard "
            f"{self.lanes} lanes"
        ]
        if self.skipped:
            n = sum(len(v) for v in self.skipped.values())
            parts = [
                f"{len(ids)} {why} ({', '.join(ids[:6])}{', ...' if len(ids) > 6 else ''})"
                for why, ids in self.skipped.items()
            ]
            out.append(f"{n} signals skipped: " + "; ".join(parts))
        return out


def _validity(el: ET.Element, where: str) -> tuple[tuple[int, int], ...]:
    """The (fromLane, toLane) ranges of `el`'s `<validity>` children."""
    return tuple(
        (attr_int(v, "fromLane", where), attr_int(v, "toLane", where)) for v in el.findall("validity")
    )


def read_signals(root: ET.Element, pr: Problems) -> SignalData:
    """Signals, signal references, controllers and junction controllers of the file; a broken or
    duplicate one is dropped (recorded)."""
    data = SignalData()
    for road in root.findall("road"):
        rid = str(road.get("id"))
        for el in road.findall("signals/signal"):
            sid, where = el.get("id"), f"road {rid} signal {el.get('id', '?')}"
            try:
                if sid is None:
                    raise XodrError(f"road {rid}: a <signal> has no id")
                sig = SignalDef(
                    sid, rid, attr_num(el, "s", where), attr_num(el, "t", where, 0.0),
                    el.get("orientation", "none"), el.get("type", "-1"), attr_num(el, "hOffset", where, 0.0),
                    _validity(el, where),
                )  # fmt: skip
            except XodrError as err:
                pr.add(P.SIGNALS, f"{err}: signal dropped")
                continue
            if sid in data.signals:
                pr.add(P.DUPLICATES, f"signal {sid}: a second <signal> with this id (road {rid}) dropped")
                continue
            data.signals[sid] = sig
        for el in road.findall("signals/signalReference"):
            where = f"road {rid} signalReference {el.get('id', '?')}"
            try:
                ref_id = el.get("id")
                if ref_id is None:
                    raise XodrError(f"road {rid}: a <signalReference> has no id")
                s, orientation = attr_num(el, "s", where), el.get("orientation", "none")
                data.refs.append(SignalRefDef(ref_id, rid, s, orientation, _validity(el, where)))
            except XodrError as err:
                pr.add(P.SIGNALS, f"{err}: reference dropped")
    for el in root.findall("controller"):
        cid = el.get("id")
        if cid is None or cid in data.controllers:
            pr.add(P.DUPLICATES if cid else P.SIGNALS, f"controller {cid or '?'}: no id, or a second one")
            continue
        data.controllers[cid] = [str(c.get("signalId")) for c in el.findall("control") if c.get("signalId")]
    for j in root.findall("junction"):
        items = []
        for el in j.findall("controller"):
            try:
                items.append((str(el.get("id")), attr_int(el, "sequence", f"junction {j.get('id')}")))
            except XodrError as err:
                pr.add(P.SIGNALS, f"{err}: sequence 0 assumed")
                items.append((str(el.get("id")), 0))
        if items and j.get("id") is not None:
            data.junction_controllers.setdefault(str(j.get("id")), items)
    return data


def _lane_ids(lanes: dict, validity: tuple[tuple[int, int], ...], orientation: str) -> list[int]:
    """The lane ids a validity names (not 0..0), else the ones the orientation travels on."""
    ids = [i for a, b in validity for i in range(min(a, b), max(a, b) + 1) if i != 0]
    if ids:
        return ids
    sign = {"+": -1, "-": 1}.get(orientation)
    return [] if sign is None else sorted((i for i in lanes if i * sign > 0), key=abs)


class _Guards:
    """Lane keys of the town that a signal guards, from references or by the fallback."""

    def __init__(self, m: XodrMap, lm: LaneMap):
        """Index the map's roads and the lane map's strips and full lane graph."""
        self.m, self.lm = m, lm

    def _section(self, road_id: str, s: float) -> int:
        """Index of the lane section of `road_id` that contains s."""
        starts = [sec.s for sec in self.m.roads[road_id].sections]
        return max(int(np.searchsorted(starts, s + 1e-6, side="right")) - 1, 0)

    def _entry(self, road_id: str, k: int, lane: int) -> str:
        """The key of `lane` (section k) in the section where traffic enters it (along its links)."""
        secs = self.m.roads[road_id].sections
        step = -1 if lane < 0 else 1
        for _ in range(len(secs)):
            ids = secs[k].lanes[lane].predecessors if lane < 0 else secs[k].lanes[lane].successors
            if not 0 <= k + step < len(secs) or not ids or ids[0] not in secs[k + step].lanes:
                break
            k, lane = k + step, ids[0]
        return f"{road_id}.{k}:{lane}"

    def town_lanes(self, key: str) -> list[str]:
        """`key` if it is a lane of the town, else (a contracted short lane) the lanes it hands over to."""
        out, todo, seen = [], [key], {key}
        while todo:
            k = todo.pop()
            st = self.lm.strips.get(k)
            if st is not None and st.kind == "driving":
                out.append(k)
            elif k in self.lm.short and k in self.lm.graph:
                for nxt in self.lm.graph.successors(k):
                    if nxt not in seen:
                        seen.add(nxt)
                        todo.append(nxt)
        return sorted(out)

    def on_road(self, road_id: str, s: float, validity: tuple, orientation: str) -> list[str]:
        """Town lanes a signal (or reference) at s on `road_id` guards: its lanes' entries on a junction
        road, the connectors its lanes lead into on any other road."""
        road = self.m.roads.get(road_id)
        if road is None:
            return []
        k = self._section(road_id, s)
        out: list[str] = []
        for lane in _lane_ids(road.sections[k].lanes, validity, orientation):
            if lane not in road.sections[k].lanes:
                continue
            if road.junction is not None:
                out += self.town_lanes(self._entry(road_id, k, lane))
                continue
            k_end = len(road.sections) - 1 if lane < 0 else 0
            for key in self.town_lanes(f"{road_id}.{k_end}:{lane}"):
                out += [n for n in self.lm.strips[key].successors if self.lm.strips[n].junction is not None]
        return out


def _travel(sig: SignalDef) -> str:
    """The orientation of the traffic a light without references guards: from the side it stands on
    (right-hand traffic: right of its traffic, t < 0 for traffic along s), else as its orientation says."""
    return "+" if sig.t < 0 else "-" if sig.t > 0 else sig.orientation


def _pose(m: XodrMap, sig: SignalDef, traffic: float) -> tuple[list[float] | None, float | None]:
    """World position (OpenDRIVE x, y) and facing (degrees, against the `traffic` heading, rad) of a
    signal; None where its road is gone."""
    road = m.roads.get(sig.road)
    if road is None:
        return None, None
    s = float(np.clip(sig.s, 0.0, road.length))
    with np.errstate(all="ignore"):
        xy, hdg = reference_line(road.geometry, np.array([s]), f"road {road.id}")
    p = xy[0] + sig.t * np.array([-math.sin(hdg[0]), math.cos(hdg[0])])
    heading = hdg[0] + (math.pi if sig.orientation == "-" else 0.0) + sig.h_offset
    heading = math.degrees(heading + (math.pi if math.cos(heading - traffic) > 0 else 0.0))
    if not (np.isfinite(p).all() and math.isfinite(heading)):
        return None, None
    heading = (heading + 180.0) % 360.0 - 180.0
    return [round(float(p[0]), 3), round(float(p[1]), 3)], round(heading, 2)


def _controller_of(data: SignalData, pr: Problems) -> tuple[dict[str, str], dict[str, tuple[str, int]]]:
    """Signal -> its controller (the one listing it most often), controller -> (junction, sequence)."""
    listed: dict[str, Counter] = {}
    for cid, sids in data.controllers.items():
        for sid in sids:
            listed.setdefault(sid, Counter())[cid] += 1
    of_signal = {}
    for sid, counts in listed.items():
        cid = max(counts, key=lambda c: counts[c])  # ties: the first listed
        if len(counts) > 1:
            pr.add(P.SIGNALS, f"signal {sid} is in controllers {', '.join(counts)}: kept in {cid}")
        of_signal[sid] = cid
    junction: dict[str, tuple[str, int]] = {}
    for jid, items in data.junction_controllers.items():
        for cid, seq in items:
            if cid in junction and junction[cid][0] != jid:
                both = f"{junction[cid][0]} and {jid}"
                pr.add(P.SIGNALS, f"controller {cid} is in junctions {both}: the first kept")
            junction.setdefault(cid, (jid, seq))
    return of_signal, junction


def town_signals(m: XodrMap, lm: LaneMap) -> tuple[list[dict], list[dict], SignalReport]:
    """The town's `signal_controllers` and `signals` mappings for `m` and a report (module docstring)."""
    data, report, guards = m.signals, SignalReport(), _Guards(m, lm)
    of_signal, junction = _controller_of(data, m.problems)
    refs: dict[str, list[SignalRefDef]] = {}
    for ref in data.refs:
        if ref.id not in data.signals:
            m.problems.add(P.SIGNALS, f"road {ref.road}: signalReference to a missing signal {ref.id}")
        refs.setdefault(ref.id, []).append(ref)
    lights = []
    for sid, sig in data.signals.items():
        why = None
        if sig.type != LIGHT_TYPE:
            why = f"of type {sig.type}" + (f" ({SIGN_NAMES[sig.type]})" if sig.type in SIGN_NAMES else "")
        elif sid not in of_signal:
            why = "lights in no controller"
        elif of_signal[sid] not in junction:
            why = "lights whose controller is in no junction"
        if why is None:
            found = [guards.on_road(r.road, r.s, r.validity, r.orientation) for r in refs.get(sid, [])]
            road = m.roads.get(sig.road)
            if not refs.get(sid) and road is not None and road.junction is not None:
                why = "lights on a junction road without signalReferences"
            elif not refs.get(sid):
                found = [guards.on_road(sig.road, sig.s, sig.validity, _travel(sig))]
            lanes = list(dict.fromkeys(k for keys in found for k in keys))
            if why is None and not lanes:
                why = "lights whose lanes are not in the lane graph"
        if why is not None:
            report.skipped.setdefault(why, []).append(sid)
            continue
        jid, seq = junction[of_signal[sid]]
        start = lm.strips[lanes[0]].center
        traffic = math.atan2(*(start[1] - start[0])[::-1])
        lights.append((sid, jid, seq, lanes, *_pose(m, sig, traffic)))
    phases: dict[str, list[int]] = {}
    for _, jid, seq, *_ in lights:
        phases.setdefault(jid, [])
        if seq not in phases[jid]:
            phases[jid].append(seq)
    timing = {k: SignalControllerSpec.model_fields[k].default for k in ("green_s", "yellow_s", "all_red_s")}
    controllers = [{"id": jid} | timing for jid in phases]
    signals = []
    for sid, jid, seq, lanes, at, heading in lights:
        entry = {"id": sid, "controller": jid, "phase": sorted(phases[jid]).index(seq), "lanes": lanes}
        if at is not None:
            entry |= {"at": at, "heading_deg": heading}
        signals.append(entry)
    report.lights, report.controllers = len(signals), len(controllers)
    report.lanes = len({k for s in signals for k in s["lanes"]})
    return controllers, signals, report
