"""Medians with spread, the machine header and memory readings shared by every benchmark."""

from __future__ import annotations

import os
import platform
import resource
import statistics
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Figure:
    """A benchmark figure: the median of `repeats` measurements and their [min, max] spread."""

    median: float
    spread: tuple[float, float]
    repeats: int

    @classmethod
    def of(cls, samples: list[float]) -> Figure:
        if not samples:
            raise ValueError("a benchmark figure needs at least one sample")
        return cls(statistics.median(samples), (min(samples), max(samples)), len(samples))

    def to_dict(self, digits: int = 1) -> dict:
        lo, hi = self.spread
        return {"median": round(self.median, digits), "spread": [round(lo, digits), round(hi, digits)]}


def repeat(measure: Callable[[], float], repeats: int) -> Figure:
    """Runs `measure` (returning a rate or a time) `repeats` times."""
    return Figure.of([float(measure()) for _ in range(max(repeats, 1))])


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            return next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        return platform.processor() or platform.machine()


def gl_renderer_string() -> str:
    """The OpenGL renderer of the current context (llvmpipe, a GPU ...), or why it is unknown."""
    try:
        from OpenGL import GL

        value = GL.glGetString(GL.GL_RENDERER)
        return value.decode() if value else "unknown (no current context)"
    except Exception as err:  # informational only
        return f"unknown ({type(err).__name__})"


def machine_info() -> dict:
    """CPU, cores, library versions, GL backend and load: the header every result carries."""
    import mujoco
    import numpy as np
    import torch

    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "torch": torch.__version__,
        "numpy": np.__version__,
        "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
        "LP_NUM_THREADS": os.environ.get("LP_NUM_THREADS"),
        "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY"),
        "load_avg": [round(x, 2) for x in os.getloadavg()],
    }


def rss_mb() -> float:
    """Resident memory of this process now, MB."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far, MB (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
