"""What the importer repaired or dropped in a map, one line per kind of problem for the report and the
warnings (real maps come with broken links, tiny sections, duplicate ids: they are repaired, not refused).

Each problem is recorded once under a kind (``"links dropped"``, ``"lanes dropped"``, ...) with the road and
lane it concerns; a problem seen again (same key) only counts up. :meth:`Problems.lines` gives one line per
kind with the first few problems named, so a map with thousands of them still reads in a few lines.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass, field

log = logging.getLogger(__name__)

EXAMPLES = 6  # problems named per report line; the rest are counted

# kinds, in report order
ROADS = "roads dropped"
SECTIONS = "lane sections dropped"
LANES = "lanes dropped"
GEOMETRY = "zero-length geometries dropped"
SHORT = "near-zero lane sections kept as surface only (bypassed in the lane graph)"
LINKS = "broken links dropped"
RESTORED = "missing links restored"
CONNECTIONS = "junction connections dropped"
DUPLICATES = "duplicate ids (the first kept)"
VALUES = "bad values ignored (defaults used)"
UNKNOWN = "unknown elements / attributes ignored"
SIGNALS = "signal problems"
KINDS = (ROADS, SECTIONS, LANES, GEOMETRY, SHORT, LINKS, RESTORED, CONNECTIONS, DUPLICATES, VALUES, UNKNOWN)
KINDS += (SIGNALS,)


class XodrWarning(UserWarning):
    """A problem in an OpenDRIVE file that the importer repaired (or dropped the broken part of)."""


@dataclass
class Problems:
    """Problems by kind: key -> (description, times seen), in the order first seen."""

    by_kind: dict[str, dict[str, list]] = field(default_factory=dict)

    def add(self, kind: str, detail: str, key: str | None = None) -> None:
        """Record `detail` under `kind` once (a repeat of `key`, default the detail, only counts up)."""
        items = self.by_kind.setdefault(kind, {})
        key = detail if key is None else key
        if key in items:
            items[key][1] += 1
        else:
            items[key] = [detail, 1]
            log.debug("%s: %s", kind, detail)

    def count(self, kind: str | None = None) -> int:
        """Distinct problems of `kind` (all kinds: None)."""
        kinds = self.by_kind if kind is None else [kind]
        return sum(len(self.by_kind.get(k, {})) for k in kinds)

    def details(self, kind: str) -> list[str]:
        """Every problem of `kind`, as recorded."""
        return [d for d, _ in self.by_kind.get(kind, {}).values()]

    def lines(self, examples: int = EXAMPLES) -> list[str]:
        """One line per kind: the count and the first `examples` problems (repeats as `xN`)."""
        out = []
        order = [k for k in KINDS if k in self.by_kind] + [k for k in self.by_kind if k not in KINDS]
        for kind in order:
            items = list(self.by_kind[kind].values())
            named = [d if n == 1 else f"{d} (x{n})" for d, n in items[:examples]]
            more = f"; +{len(items) - examples} more" if len(items) > examples else ""
            out.append(f"{kind} ({len(items)}): " + "; ".join(named) + more)
        return out

    def warn(self, source: str) -> None:
        """One :class:`XodrWarning` per kind of problem, prefixed with `source` (the file's name)."""
        for line in self.lines():
            warnings.warn(f"{source}: {line}", XodrWarning, stacklevel=3)

    def summary(self, examples: int = 2) -> str:
        """The problems in a few words, for the one-line error of a map that leaves nothing to drive."""
        lines = self.lines(examples)
        return f" ({'; '.join(lines)})" if lines else ""
