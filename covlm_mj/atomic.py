"""Atomic file writes: results, checkpoints and configs go through a temporary sibling and os.replace,
so an interrupted write never leaves half a file."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any


def _file_mode() -> int:
    """The mode open() would give a new file (0o666 less the umask); mkstemp's own 0o600 would make
    results unreadable to other users and to a web server."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_FILE_MODE = _file_mode()


def atomic_write(path: Path, write: Any, suffix: str = "") -> None:
    """Write a file through a temporary sibling and os.replace, so a crash never leaves half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
