"""Where a result came from: the code's commit, the key package versions, the command line and the
machine. Runs, evaluations and sweeps record it beside their numbers, so that each one can be traced to
the code that made it and rerun."""

from __future__ import annotations

import os
import platform
import shlex
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = ("covlm-mj", "mujoco", "gymnasium", "torch", "stable-baselines3", "transformers")


def git_commit() -> dict[str, Any]:
    """The code's commit (`git rev-parse HEAD`) and whether tracked files differ from it; None outside a
    checkout of this repo (an installed wheel, even one in a venv inside some other git work tree)."""
    root = Path(__file__).resolve().parents[1]

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    top = git("rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != root:
        return {"commit": None, "dirty": None}
    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


def package_versions() -> dict[str, str | None]:
    """The installed version of each package in PACKAGES (None where it is not installed)."""
    versions: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


SIMD_LEVELS = ("avx512f", "avx2", "avx", "sse4_2")  # the widest one decides which math kernels run


def cpu_model() -> dict[str, str | None]:
    """The processor's name and its widest SIMD extension (from /proc/cpuinfo on Linux): BLAS libraries
    pick their kernels by it, so the same training can round differently on another machine."""
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        return {"cpu": platform.processor() or None, "simd": None}
    fields = dict(
        (key.strip(), value.strip())
        for key, _, value in (line.partition(":") for line in info.splitlines())
        if key.strip() in ("model name", "flags")
    )
    flags = set(fields.get("flags", "").split())
    return {"cpu": fields.get("model name"), "simd": next((f for f in SIMD_LEVELS if f in flags), None)}


def provenance() -> dict[str, Any]:
    """Commit, dirty flag, command line, package versions, Python, host, cores and processor, and the
    local time."""
    return {
        **git_commit(),
        "command": shlex.join(sys.argv),
        "packages": package_versions(),
        "python": platform.python_version(),
        "host": platform.node(),
        "cpus": os.cpu_count(),
        **cpu_model(),
        "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
