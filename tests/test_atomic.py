"""Atomic writes: a failed write keeps the old file and leaves no temporary; the new file gets the
usual mode."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from covlm_mj.atomic import atomic_write


def test_a_failed_write_keeps_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "metrics.json"
    target.write_text("old")

    def fail(tmp: str) -> None:
        Path(tmp).write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(target, fail)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]


def test_the_written_file_is_readable_like_one_open_made(tmp_path: Path) -> None:
    atomic_write(tmp_path / "index.html", lambda tmp: Path(tmp).write_text("<html>"))
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "index.html").read_text() == "<html>"
    assert (tmp_path / "index.html").stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0o600
