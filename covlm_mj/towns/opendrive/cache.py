"""Convert an OpenDRIVE file on first use and keep the town file, keyed by the file's content.

The converted town lives in ``$COVLM_CACHE_DIR/towns/<sha256>.json`` (default ``~/.cache/covlm_mj``):
JSON, because it loads in milliseconds where a large YAML town takes seconds. The key covers the file's
bytes and :data:`CONVERTER_VERSION`, so an edited map or a changed converter converts again. The town is
named ``<file stem>_xodr``, so a converted ``Town03.xodr`` is never mistaken for the shipped ``town03``.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from covlm_mj.atomic import atomic_write
from covlm_mj.towns.opendrive.convert import convert_xodr

CONVERTER_VERSION = "3"  # 3: traffic lights, repaired links


def cache_dir() -> Path:
    """Where converted towns are kept: ``$COVLM_CACHE_DIR/towns`` or ``~/.cache/covlm_mj/towns``."""
    root = os.environ.get("COVLM_CACHE_DIR") or Path.home() / ".cache" / "covlm_mj"
    return Path(root).expanduser() / "towns"


def cached_town_file(xodr: Path | str) -> Path:
    """The converted town file of `xodr`, converting (and caching) it first if needed."""
    xodr = Path(xodr)
    try:
        data = xodr.read_bytes()
    except OSError as err:
        raise ValueError(f"{xodr}: cannot read ({err.strerror or err})") from None
    digest = hashlib.sha256(CONVERTER_VERSION.encode() + b"\0" + data).hexdigest()
    out = cache_dir() / f"{digest}.json"
    if not out.is_file():
        # "<stem>_xodr": never a shipped town's name (Town03.xodr must not pick up town03's eval routes)
        town, _ = convert_xodr(xodr, name=f"{xodr.stem.lower()}_xodr")
        text = json.dumps(town, separators=(",", ":"))
        atomic_write(out, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"), suffix=".json")
    return out
