"""The VLM step: dialogues/s of the `seg` and `oracle` reasoners, their agreement, and in scenarios how
often `seg` names the right object class and says SLOW before the conflict.

    python benchmarks/vlm.py [--queries 300] [--town town03] [--scenario-runs 10]

Queries come from seeded episodes of the scripted driver with regular traffic (one query every 10
steps, views 256 x 128). Agreement = same meta-action; the confusion counts are printed too.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import numpy as np

from covlm_mj.bench.vlm import VIEW, answer, collect
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.oracle import OracleBackend
from covlm_mj.vlm.backends.seg import SegBackend
from covlm_mj.vlm.prompts import DrivingContext


def scenario_check(town: str, scenario: str, runs: int) -> dict[str, float]:
    """Per run: did `seg` name the scenario's object class and say SLOW while it was critical?"""
    env = DrivingEnv(town=town, scenario=scenario)
    named = slowed = active = 0
    for r in range(runs):
        seg, agent = SegBackend(), PurePursuitAgent()
        obs, info = env.reset(seed=5000 + r)
        hit_name = hit_slow = False
        for step in range(600):
            critical = [c for c in info["critical_objects"] if c.role not in ("parked",)]
            if step % 5 == 0 and critical:
                x = env.vlm_inputs(*VIEW)
                d = seg.query(
                    [Query(x["views"], DrivingContext(**x["context"]), 0, x["time_s"], rig=x["rig"])]
                )[0]
                hit_name |= d.critical_object == critical[0].kind
                hit_slow |= d.meta_action.name == "SLOW"
            obs, _, terminated, truncated, info = env.step(agent.act(obs))
            if terminated or truncated:
                break
        if env.scenario.active:
            active += 1
            named += hit_name
            slowed += hit_slow
    return {"scenario": scenario, "runs_active": active, "named_class": named, "said_slow": slowed}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=300)
    parser.add_argument("--town", default="town03")
    parser.add_argument("--scenario-runs", type=int, default=10)
    args = parser.parse_args()
    env = DrivingEnv(town=args.town)
    queries = collect(env, args.queries, seed=700)
    seg_rate, seg = answer(SegBackend(), queries)
    oracle_rate, oracle = answer(OracleBackend(), queries)
    pairs = Counter((a.meta_action.name, b.meta_action.name) for a, b in zip(seg, oracle, strict=True))
    agree = sum(v for (a, b), v in pairs.items() if a == b) / len(queries)
    same_object = np.mean([a.critical_object == b.critical_object for a, b in zip(seg, oracle, strict=True)])
    print(
        json.dumps(
            {"seg_dialogues_per_s": round(seg_rate, 1), "oracle_dialogues_per_s": round(oracle_rate, 1)}
        )
    )
    summary = {"queries": len(queries), "meta_action_agreement": round(agree, 3)}
    summary["critical_class_agreement"] = round(float(same_object), 3)
    print(json.dumps(summary))
    print(json.dumps({"seg_vs_oracle": {f"{a}/{b}": v for (a, b), v in sorted(pairs.items())}}))
    for town, scenario in (
        ("town03", "cut_in"),
        ("town02", "pedestrian_stepping_out"),
        ("town02", "stopped_vehicle"),
    ):
        print(json.dumps(scenario_check(town, scenario, args.scenario_runs)))


if __name__ == "__main__":
    main()
