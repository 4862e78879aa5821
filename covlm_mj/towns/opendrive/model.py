"""The parsed OpenDRIVE map as plain dataclasses (what :mod:`.xodr` reads and the converter uses), and
the readers of numeric attributes that every part of the reader shares."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from covlm_mj.towns.opendrive.problems import Problems
from covlm_mj.towns.schema import TownFileError


class XodrError(TownFileError):
    """An OpenDRIVE file that cannot be converted; the message is one line naming the file and problem."""


def attr_num(el: ET.Element, key: str, where: str, default: float | None = None) -> float:
    """The finite number in attribute `key` of `el` (`default` if absent); XodrError if not one."""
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


def attr_int(el: ET.Element, key: str, where: str) -> int:
    """The whole number in attribute `key`; XodrError if absent or not whole."""
    value = attr_num(el, key, where)
    if value != int(value):
        raise XodrError(f"{where}: <{el.tag}> {key}={el.get(key)!r} is not a whole number")
    return int(value)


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
    """A junction connection: lanes of `incoming` continue on `connecting` at its `contact` end;
    `incoming_end` is the end of `incoming` that touches the junction (set by the link repair)."""

    incoming: str
    connecting: str
    contact: str
    lane_links: tuple[tuple[int, int], ...]
    incoming_end: str | None = None


@dataclass(frozen=True)
class SignalDef:
    """A `<signal>` on road `road` at (s, t); `validity` lists its (fromLane, toLane) ranges."""

    id: str
    road: str
    s: float
    t: float
    orientation: str  # "+", "-" or anything else ("none")
    type: str
    h_offset: float
    validity: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class SignalRefDef:
    """A `<signalReference>` on road `road` at s: signal `id` also controls the `validity` lanes there."""

    id: str
    road: str
    s: float
    orientation: str
    validity: tuple[tuple[int, int], ...]


@dataclass
class SignalData:
    """Signals, their references, controllers (id -> signal ids, one per `<control>`) and, per junction,
    its controllers with their sequence numbers."""

    signals: dict[str, SignalDef] = field(default_factory=dict)
    refs: list[SignalRefDef] = field(default_factory=list)
    controllers: dict[str, list[str]] = field(default_factory=dict)
    junction_controllers: dict[str, list[tuple[str, int]]] = field(default_factory=dict)


@dataclass
class XodrMap:
    """A parsed OpenDRIVE file and what was repaired on the way (`problems`)."""

    path: Path
    roads: dict[str, RoadDef]
    junctions: dict[str, list[Connection]] = field(default_factory=dict)
    signals: SignalData = field(default_factory=SignalData)
    problems: Problems = field(default_factory=Problems)
