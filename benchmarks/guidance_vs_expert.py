"""How good is the guidance? The expert drives the eval routes; every N steps the `seg` reasoner (with and
without the route hint, and reasoner v2: its corridor through turns, with and without yielding at
junctions) and the `oracle` (v1 and v2) are asked, and each
meta-action is checked against what the expert actually does at that moment, with the `relative`
agreement that the consistency loss trains: relative_agreement(expert action, route-following reference,
meta-action). If the plans often disagree with a driver that completes every route, binding the policy
to them hurts. Also: SLOW recall (of the moments whose expert action agrees with SLOW, the share the
reasoner called SLOW) and agreement near turns (a LEFT / RIGHT within 15 m or under way).

    MUJOCO_GL=egl python benchmarks/guidance_vs_expert.py --town town02 --routes 10 --out results/guidance
    MUJOCO_GL=egl python benchmarks/guidance_vs_expert.py --town seen --split validation --routes 20
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

from covlm_mj.env.drivers.expert import ExpertDriver
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.evaluation.routes import load_eval_routes, routes_path
from covlm_mj.rl.consistency import relative_agreement
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.towns.registry import load_town
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.oracle import OracleBackend
from covlm_mj.vlm.backends.seg import SegBackend
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.prompts import NO_ROUTE_CONTEXT
from covlm_mj.vlm.reasoning import REASONER_V2, ReasonerConfig

# seg / oracle: the default reasoner (v1: a straight corridor, no yielding at junctions); _v2: reasoner v2
REASONERS = ("seg", "seg_v2", "seg_v2_no_yield", "seg_no_route_hint", "oracle", "oracle_v2")
NEAR_TURN_M = 15.0


def measure(town: str, routes: int, every: int, density: str, split: str = "test") -> dict:
    """Per reasoner: queries, agreement with the expert (overall, near turns), SLOW recall, and the
    meta-action counts."""
    env = DrivingEnv(town=town, traffic=TrafficConfig(density=density))
    path = routes_path(load_town(town).name, split=split) if split != "test" else None
    route_set = load_eval_routes(load_town(town), path)
    backends = {
        "seg": SegBackend(),
        "seg_v2": SegBackend(cfg=REASONER_V2),
        "seg_v2_no_yield": SegBackend(cfg=ReasonerConfig(follow_turns=True)),
        "seg_no_route_hint": SegBackend(),
        "oracle": OracleBackend(),
        "oracle_v2": OracleBackend(cfg=REASONER_V2),
    }
    pursuit, expert = PurePursuitAgent(), ExpertDriver()
    agree, turn_agree, slow_hit = Counter(), Counter(), Counter()
    turn_queries = slow_moments = 0
    slow_why, slow_hit_why = Counter(), {name: Counter() for name in REASONERS}  # by the expert's reason
    said = {name: Counter() for name in REASONERS}
    agree_by = {name: Counter() for name in REASONERS}
    queries = 0
    start = time.perf_counter()
    for entry in route_set.routes[:routes]:
        obs, _ = env.reset(seed=entry.seed, options={"route": entry.route})
        expert.reset(env)
        for b in backends.values():
            b.reset()
        step = 0
        while True:
            action = expert.act(obs)
            if step % every == 0:
                queries += 1
                inputs = env.vlm_inputs(256, 128, privileged=True)
                reference = [pursuit.act(obs)[1], env.speed_kmh]
                ctx = inputs["context"]
                near_turn = ctx["next_option"] in ("LEFT", "RIGHT") and ctx["distance_m"] < NEAR_TURN_M
                expert_slows = relative_agreement(action, reference, int(MetaAction.SLOW))
                turn_queries += near_turn
                slow_moments += expert_slows
                slow_why[expert.reason] += expert_slows
                for name, backend in backends.items():
                    x = inputs
                    if name == "seg_no_route_hint":
                        x = {**inputs, "context": {**ctx, **NO_ROUTE_CONTEXT}}
                    meta = int(backend.query([Query.from_inputs(x)])[0].meta_action)
                    ok = relative_agreement(action, reference, meta)
                    agree[name] += ok
                    turn_agree[name] += ok and near_turn
                    slow_hit[name] += expert_slows and meta == MetaAction.SLOW
                    slow_hit_why[name][expert.reason] += expert_slows and meta == MetaAction.SLOW
                    said[name][MetaAction(meta).name] += 1
                    agree_by[name][MetaAction(meta).name] += ok
            obs, _, terminated, truncated, _ = env.step(action)
            step += 1
            if terminated or truncated:
                break
    env.close()
    out = {"town": town, "split": split, "density": density, "routes": routes, "every_n_steps": every}
    out |= {"queries": queries, "near_turn_queries": turn_queries, "expert_slow_moments": slow_moments}
    out["expert_slow_reasons"] = dict(slow_why)  # what limited the expert's speed at those moments
    out["seconds"] = round(time.perf_counter() - start, 1)
    for name in REASONERS:
        per = {m: round(agree_by[name][m] / n, 3) for m, n in said[name].items()}
        out[name] = {
            "agreement": round(agree[name] / queries, 3),
            "agreement_near_turns": round(turn_agree[name] / max(turn_queries, 1), 3),
            "slow_recall": round(slow_hit[name] / max(slow_moments, 1), 3),
            "slow_recall_by_reason": {
                k: round(slow_hit_why[name][k] / n, 3) for k, n in slow_why.items() if n
            },
            "said": dict(said[name]),
            "agreement_by": per,
        }
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--town", action="append", default=None)
    p.add_argument("--routes", type=int, default=10)
    p.add_argument("--every", type=int, default=10)
    p.add_argument("--density", default="regular")
    p.add_argument("--split", default="test", choices=["test", "validation"])
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    towns = args.town or ["town02", "town03"]
    results = [measure(t, args.routes, args.every, args.density, args.split) for t in towns]
    text = json.dumps(results, indent=2)
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "guidance_vs_expert.json").write_text(text + "\n")


if __name__ == "__main__":
    main()
