"""Golden traces of the NPC vehicle traffic, to check that a rewrite of the traffic step is bit-identical.

    python benchmarks/traffic_golden.py [--out /tmp/traffic_golden_before.npz] [--steps 600] [--seeds 0 1]
                                        [--variants default delta3 interval1 dead_ends] [--reference COMMIT]
    python benchmarks/traffic_golden.py --check /tmp/traffic_golden_before.npz

For every town x density x scenario (none and a few critical-object scenarios) x seed, a camera-free
DrivingEnv is driven by the scripted pure-pursuit agent for `--steps` steps (a new seeded episode whenever
one ends and every `--episode` steps). Each step records the NPC vehicle arrays of the whole pool (xy,
heading, speed, lane, s, committed, active, and a few more), the pedestrians' positions and the ego
observation. Without --check the traces are written to --out; with --check they are recomputed and
compared with np.array_equal (NaN equal to NaN), and the first mismatch (case, array, step, slot) is
printed. Exit status 1 on any mismatch.

Variants beyond the default traffic (each on scenarios none / cut_in, seed 0): `delta3` (IDM delta = 3:
the power the default skips), `interval1` (a plan every control step) and `dead_ends` (a third of the cars
get a path that ends two lanes ahead: the towns have no dead ends). `--reference COMMIT` runs the traffic
step of that commit (covlm_mj/sim/traffic_step.py from git, swapped into covlm_mj.sim.traffic.manager)
instead of the checkout's, to record traces of the old code for cases recorded after it changed.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np

import covlm_mj.sim.traffic.manager as traffic
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.sim.traffic.idm import IDMParams

REPO = Path(__file__).resolve().parents[1]

TOWNS = ("carla_town02", "carla_town03", "town02")  # seen, unseen, procedural
DENSITIES = ("regular", "dense")
SCENARIOS = (None, "cut_in", "stopped_vehicle", "pedestrian_stepping_out", "oncoming_turn", "construction")
VARIANTS = ("default", "delta3", "interval1", "dead_ends")
VARIANT_SCENARIOS, VARIANT_SEEDS = (None, "cut_in"), (0,)
FIELDS = (
    "xy",
    "heading_rad",
    "speed_mps",
    "lane",
    "s_m",
    "committed",
    "active",
    "arrival_time_s",
    "still_since_s",
    "lane_changing",
    "path",
)


#: modules of the traffic code before it became the package covlm_mj.sim.traffic
MOVED = {
    f"covlm_mj.sim.{before} ": f"covlm_mj.sim.traffic.{now} "
    for before, now in (
        ("traffic_state", "state"), ("traffic_config", "config"), ("idm", "idm"), ("lanetable", "lanetable"),
    )
}  # fmt: skip


def reference_step_module(commit: str) -> types.ModuleType:
    """covlm_mj/sim/traffic_step.py as of `commit`, as a module of its own (not in sys.modules)."""
    src = subprocess.run(
        ["git", "show", f"{commit}:covlm_mj/sim/traffic_step.py"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    for before, now in MOVED.items():  # that commit's imports, by today's module names
        src = src.replace(before, now)
    mod = types.ModuleType(f"traffic_step_{commit}")
    exec(compile(src, f"{commit}:covlm_mj/sim/traffic_step.py", "exec"), mod.__dict__)
    return mod


def use_step_module(mod: types.ModuleType) -> None:
    """Makes every TrafficManager step and set poses with `mod`'s step_vehicles / update_poses."""
    traffic.step_vehicles, traffic.update_poses = mod.step_vehicles, mod.update_poses


def traffic_config(density: str, variant: str) -> TrafficConfig:
    if variant == "delta3":
        return TrafficConfig(density=density, idm=IDMParams(delta=3.0))
    if variant == "interval1":
        return TrafficConfig(density=density, update_interval=1)
    return TrafficConfig(density=density)


def add_dead_ends(env: DrivingEnv) -> None:
    """Every third active car's path ends two lanes ahead (its next lane, then the dummy lane)."""
    tm = env.road_users.vehicles
    for i in np.flatnonzero(tm.active)[::3].tolist():
        tm.set_path(i, [int(tm.state.path[i, 1]), tm.lane_table.n])


def trace(
    town: str,
    density: str,
    scenario: str | None,
    seed: int,
    steps: int,
    episode: int,
    variant: str = "default",
) -> dict:
    """The per-step arrays of one case (each stacked over steps)."""
    env = DrivingEnv(town=town, traffic=traffic_config(density, variant), scenario=scenario)
    agent = PurePursuitAgent()
    k = 0
    obs, _ = env.reset(seed=seed * 1000 + k)
    if variant == "dead_ends":
        add_dead_ends(env)
    rows: dict[str, list] = {}
    t = 0
    for step in range(steps):
        obs, reward, terminated, truncated, _ = env.step(agent.act(obs))
        st = env.road_users.vehicles.state
        for f in FIELDS:
            rows.setdefault(f, []).append(np.array(getattr(st, f)))
        for key, v in obs.items():
            rows.setdefault(f"obs_{key}", []).append(np.array(v))
        rows.setdefault("pedestrian_pos", []).append(env.road_users.pedestrians.pos.copy())
        rows.setdefault("reward", []).append(np.array(reward))
        rows.setdefault("done", []).append(np.array([terminated, truncated]))
        t += 1
        if terminated or truncated or (t >= episode and step + 1 < steps):
            k, t = k + 1, 0
            obs, _ = env.reset(seed=seed * 1000 + k)
            if variant == "dead_ends":
                add_dead_ends(env)
            for key, v in obs.items():  # the reset's observation belongs to the trace too
                rows.setdefault(f"reset_obs_{key}", []).append(np.array(v))
            st = env.road_users.vehicles.state
            rows.setdefault("reset_xy", []).append(np.array(st.xy))
    env.close()
    return {f: np.stack(v) for f, v in rows.items()}


def case_name(town: str, density: str, scenario: str | None, seed: int, variant: str) -> str:
    name = f"{town}|{density}|{scenario or 'none'}|{seed}"
    return name if variant == "default" else f"{name}|{variant}"


def parse_case(name: str) -> tuple:
    town, density, scenario, seed, *variant = name.split("|")
    return town, density, None if scenario == "none" else scenario, int(seed), (variant or ["default"])[0]


def first_mismatch(a: np.ndarray, b: np.ndarray) -> str:
    if a.shape != b.shape or a.dtype != b.dtype:
        return f"shape/dtype {a.shape} {a.dtype} vs {b.shape} {b.dtype}"
    eq = (a == b) | (np.isnan(a) & np.isnan(b)) if a.dtype.kind == "f" else a == b
    bad = np.argwhere(~eq)
    idx = tuple(bad[0])
    diff = ""
    if a.dtype.kind == "f":
        diff = f", max |diff| {np.nanmax(np.abs(a - b)):.3g} over {len(bad)} elements"
    return f"first at index {idx} (step {idx[0]}): golden {a[idx]!r} vs now {b[idx]!r}{diff}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="/tmp/traffic_golden_before.npz")
    parser.add_argument("--check", metavar="FILE", help="re-run and compare with these golden traces")
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--episode", type=int, default=200, help="steps before a forced reset")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--towns", nargs="+", default=list(TOWNS))
    parser.add_argument("--densities", nargs="+", default=list(DENSITIES))
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--reference", metavar="COMMIT", help="run the traffic step of this git commit")
    args = parser.parse_args()
    if args.reference:
        use_step_module(reference_step_module(args.reference))
    golden = np.load(args.check) if args.check else None
    if golden is not None:  # the cases of the golden file, whatever the command line says
        meta = golden["__meta__"].tolist()
        args.steps, args.episode = int(meta[0]), int(meta[1])
        cases = [
            parse_case(c) for c in sorted({k.rsplit("/", 1)[0] for k in golden.files if k != "__meta__"})
        ]
    else:
        cases = []
        for v in args.variants:
            scenarios, seeds = (
                (SCENARIOS, args.seeds) if v == "default" else (VARIANT_SCENARIOS, VARIANT_SEEDS)
            )
            cases += [
                (t, d, s, seed, v)
                for t in args.towns
                for d in args.densities
                for s in scenarios
                for seed in seeds
            ]
    out: dict[str, np.ndarray] = {"__meta__": np.array([args.steps, args.episode])}
    bad = 0
    t0 = time.perf_counter()
    for town, density, scenario, seed, variant in cases:
        name = case_name(town, density, scenario, seed, variant)
        tr = trace(town, density, scenario, seed, args.steps, args.episode, variant)
        if golden is None:
            out.update({f"{name}/{f}": v for f, v in tr.items()})
            print(f"{name}: {len(tr)} arrays", flush=True)
            continue
        keys = {k.rsplit("/", 1)[1] for k in golden.files if k.startswith(name + "/")}
        msgs = []
        if keys != set(tr):
            msgs.append(f"arrays differ: {sorted(keys ^ set(tr))}")
        for f in sorted(keys & set(tr)):
            g = golden[f"{name}/{f}"]
            if not np.array_equal(g, tr[f], equal_nan=g.dtype.kind == "f"):
                msgs.append(f"{f}: {first_mismatch(g, tr[f])}")
        print(f"{name}: {'OK' if not msgs else 'MISMATCH'}", flush=True)
        for m in msgs[:4]:
            print(f"    {m}")
        bad += bool(msgs)
    if golden is None:
        np.savez_compressed(args.out, **out)
        print(f"wrote {len(cases)} cases to {args.out} in {time.perf_counter() - t0:.0f} s")
    else:
        print(f"{len(cases) - bad}/{len(cases)} cases bit-identical ({time.perf_counter() - t0:.0f} s)")
        sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
