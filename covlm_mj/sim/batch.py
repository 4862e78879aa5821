"""Physics for many worlds at once: each world's `mj_step(nstep=substeps)` on a small pool of threads.

MuJoCo's Python bindings release the GIL inside `mj_step`, so K worlds' physics runs on all cores from one
process while the main thread goes on with the Python side of the other worlds (traffic, reward,
observations). Each world has its own `MjModel` and `MjData` (collision culling writes the model), so the
worlds may be different towns, and a world's result does not depend on which thread stepped it or on
what else is in the batch: the same `mj_step` call on the same inputs, bit for bit.

    batch = PhysicsBatch(threads=2)
    for k, world in enumerate(worlds):
        world.apply_control(*controls[k])
        batch.submit(world)          # starts when a chunk is full: overlaps the next worlds' Python
    batch.wait()                     # yields the worlds in submission order as their physics finishes

`mujoco.rollout` was measured beside this (benchmarks/physics_batch.py): it needs one model size for the
whole batch and copies every state in and out, and it leaves the contacts of only the last world per
thread in its scratch data, which the collision check reads; the thread pool has none of those limits.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor

import mujoco

from covlm_mj.sim.world import World


def default_threads() -> int:
    """Physics threads when none are asked for: the cores this process may use."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return max(os.cpu_count() or 1, 1)


def advance(worlds: list[World]) -> list[World]:
    """One control step of physics for each world, in order (the worker's task; releases the GIL)."""
    for world in worlds:
        mujoco.mj_step(world.model, world.data, nstep=world.substeps)
    return worlds


class PhysicsBatch:
    """Steps the physics of the worlds submitted since the last `wait`, `chunk` worlds per thread task.

    `threads=1` runs everything inline on the calling thread (no pool: the single env's path). With more,
    a chunk is handed to the pool as soon as it is full, so the caller's Python for the next worlds
    overlaps the physics of the earlier ones.
    """

    def __init__(self, threads: int | None = None, chunk: int = 0):
        self.threads = threads or default_threads()
        if self.threads < 1:
            raise ValueError(f"physics threads must be >= 1, got {self.threads}")
        if chunk < 0:
            raise ValueError(f"physics chunk must be >= 0 (0 = automatic), got {chunk}")
        self.chunk = chunk
        self._pool = ThreadPoolExecutor(self.threads, "covlm-physics") if self.threads > 1 else None
        self._open: list[World] = []
        self._pending: list[Future | list[World]] = []
        self._size = 1

    def plan(self, n_worlds: int) -> None:
        """Set the chunk size for a batch of `n_worlds` (automatic: two tasks per thread, so that the
        first finishes while the caller still prepares the last)."""
        if self._pool is None:
            self._size = max(n_worlds, 1)
        else:
            self._size = self.chunk or max(-(-n_worlds // (2 * self.threads)), 1)

    def submit(self, world: World) -> None:
        """Queue `world` (its control already applied) for one control step."""
        self._open.append(world)
        if len(self._open) >= self._size:
            self._flush()

    def wait(self) -> Iterator[World]:
        """The submitted worlds in submission order, each once its physics step has finished."""
        self._flush()
        pending, self._pending = self._pending, []
        for task in pending:
            yield from task.result() if isinstance(task, Future) else task

    def _flush(self) -> None:
        if not self._open:
            return
        worlds, self._open = self._open, []
        if self._pool is None:
            self._pending.append(advance(worlds))
        else:
            self._pending.append(self._pool.submit(advance, worlds))

    def close(self) -> None:
        """Stop the worker threads (idempotent)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
