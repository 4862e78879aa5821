"""K worlds' physics per control step, three ways, in one process and one run: a loop of `mj_step`, the
thread pool of `covlm_mj.sim.batch.PhysicsBatch`, and `mujoco.rollout` (state copied in and out, plus the
`mj_forward` that the contact check would need afterwards).

    MUJOCO_GL=egl python benchmarks/physics_batch.py --town seen --worlds 16 --threads 2 --repeats 5

Prints microseconds per world-step (median over repeats) for each way.
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np
from mujoco import rollout

from covlm_mj.bench.env import make_env
from covlm_mj.sim.batch import PhysicsBatch


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--town", default="seen")
    ap.add_argument("--worlds", type=int, default=16)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    envs = [make_env(args.town, "regular") for _ in range(args.worlds)]
    worlds = [e.world for e in envs]
    for k, (env, world) in enumerate(zip(envs, worlds, strict=True)):
        env.reset(seed=k)
        world.apply_control(0.3, 0.0)
    batch = PhysicsBatch(args.threads)
    batch.plan(len(worlds))
    roller = rollout.Rollout(nthread=args.threads)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    nstate = mujoco.mj_stateSize(worlds[0].model, spec)
    states = np.zeros((len(worlds), nstate))
    scratch = [mujoco.MjData(worlds[0].model) for _ in range(args.threads)]
    models = [w.model for w in worlds]
    ctrl = np.stack([np.tile(w.data.ctrl, (w.substeps, 1)) for w in worlds])

    def loop() -> None:
        for w in worlds:
            mujoco.mj_step(w.model, w.data, nstep=w.substeps)

    def pool() -> None:
        for w in worlds:
            batch.submit(w)
        for _ in batch.wait():
            pass

    def rolled() -> None:
        for k, w in enumerate(worlds):
            mujoco.mj_getState(w.model, w.data, states[k], spec)
        out, _ = roller.rollout(models, scratch, states, ctrl)
        for k, w in enumerate(worlds):
            mujoco.mj_setState(w.model, w.data, out[k, -1], spec)
            mujoco.mj_forward(w.model, w.data)

    ways = {"loop": loop, f"thread pool ({args.threads})": pool, f"rollout ({args.threads})": rolled}
    times: dict[str, list[float]] = {name: [] for name in ways}
    for _ in range(args.repeats):
        for name, fn in ways.items():  # alternated: the machine's drift hits every way alike
            t0 = time.perf_counter()
            for _ in range(args.steps):
                fn()
            times[name].append((time.perf_counter() - t0) / (args.steps * len(worlds)) * 1e6)
    print(f"{args.town}, {args.worlds} worlds, {worlds[0].substeps} substeps per control step")
    for name, ts in times.items():
        print(f"  {name:<18} {statistics.median(ts):7.1f} us per world-step  [{min(ts):.1f}-{max(ts):.1f}]")
    batch.close()
    roller.close()


if __name__ == "__main__":
    main()
