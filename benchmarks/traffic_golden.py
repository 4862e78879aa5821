"""Golden traces of the NPC vehicle traffic, to check that a rewrite of the traffic step is bit-identical.

    python benchmarks/traffic_golden.py [--out /tmp/traffic_golden_before.npz] [--steps 600] [--seeds 0 1]
    python benchmarks/traffic_golden.py --check /tmp/traffic_golden_before.npz

For every town x density x scenario (none and a few critical-object scenarios) x seed, a camera-free
DrivingEnv is driven by the scripted pure-pursuit agent for `--steps` steps (a new seeded episode whenever
one ends and every `--episode` steps). Each step records the NPC vehicle arrays of the whole pool (xy,
heading, speed, lane, s, committed, active, and a few more) and the ego observation. Without --check the
traces are written to --out; with --check they are recomputed and compared with np.array_equal (NaN equal
to NaN), and the first mismatch (case, array, step, slot) is printed. Exit status 1 on any mismatch.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.sim.traffic_config import TrafficConfig

TOWNS = ("carla_town02", "carla_town03", "town02")  # seen, unseen, procedural
DENSITIES = ("regular", "dense")
SCENARIOS = (None, "cut_in", "stopped_vehicle", "pedestrian_stepping_out", "oncoming_turn", "construction")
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


def trace(town: str, density: str, scenario: str | None, seed: int, steps: int, episode: int) -> dict:
    """The per-step arrays of one case (each stacked over steps)."""
    env = DrivingEnv(town=town, traffic=TrafficConfig(density=density), scenario=scenario)
    agent = PurePursuitAgent()
    k = 0
    obs, _ = env.reset(seed=seed * 1000 + k)
    rows: dict[str, list] = {}
    t = 0
    for step in range(steps):
        obs, reward, terminated, truncated, _ = env.step(agent.act(obs))
        st = env.road_users.vehicles.state
        for f in FIELDS:
            rows.setdefault(f, []).append(np.array(getattr(st, f)))
        for key, v in obs.items():
            rows.setdefault(f"obs_{key}", []).append(np.array(v))
        rows.setdefault("reward", []).append(np.array(reward))
        rows.setdefault("done", []).append(np.array([terminated, truncated]))
        t += 1
        if terminated or truncated or (t >= episode and step + 1 < steps):
            k, t = k + 1, 0
            obs, _ = env.reset(seed=seed * 1000 + k)
            for key, v in obs.items():  # the reset's observation belongs to the trace too
                rows.setdefault(f"reset_obs_{key}", []).append(np.array(v))
            st = env.road_users.vehicles.state
            rows.setdefault("reset_xy", []).append(np.array(st.xy))
    env.close()
    return {f: np.stack(v) for f, v in rows.items()}


def case_name(town: str, density: str, scenario: str | None, seed: int) -> str:
    return f"{town}|{density}|{scenario or 'none'}|{seed}"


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
    args = parser.parse_args()
    golden = np.load(args.check) if args.check else None
    if golden is not None:  # the cases of the golden file, whatever the command line says
        meta = golden["__meta__"].tolist()
        args.steps, args.episode = int(meta[0]), int(meta[1])
        cases = sorted({k.rsplit("/", 1)[0] for k in golden.files if k != "__meta__"})
        cases = [(t, d, None if s == "none" else s, int(seed)) for t, d, s, seed in (c.split("|") for c in cases)]
    else:
        cases = [
            (t, d, s, seed) for t in args.towns for d in args.densities for s in SCENARIOS for seed in args.seeds
        ]
    out: dict[str, np.ndarray] = {"__meta__": np.array([args.steps, args.episode])}
    bad = 0
    t0 = time.perf_counter()
    for town, density, scenario, seed in cases:
        name = case_name(town, density, scenario, seed)
        tr = trace(town, density, scenario, seed, args.steps, args.episode)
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
