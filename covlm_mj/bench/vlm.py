"""Dialogues/s of the embedded reasoners on queries from seeded scripted episodes (regular traffic)."""

from __future__ import annotations

import time

from covlm_mj.bench.timing import Figure
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.oracle import OracleBackend
from covlm_mj.vlm.backends.seg import SegBackend
from covlm_mj.vlm.prompts import DrivingContext

VIEW = (256, 128)  # the views GuidanceConfig renders for the reasoner
BACKENDS = {"seg": SegBackend, "oracle": OracleBackend}


def collect(env: DrivingEnv, n: int, seed: int, every: int = 10) -> list[Query]:
    """`n` queries along seeded scripted episodes (one every `every` steps; streams = episode index)."""
    agent, queries, episode = PurePursuitAgent(), [], 0
    obs, _ = env.reset(seed=seed)
    step = 0
    while len(queries) < n:
        if step % every == 0:
            x = env.vlm_inputs(*VIEW, privileged=True)
            ctx = DrivingContext(**x["context"])
            queries.append(Query(x["views"], ctx, episode, x["time_s"], x["privileged"], x["rig"]))
        obs, _, terminated, truncated, _ = env.step(agent.act(obs))
        step += 1
        if terminated or truncated:
            episode += 1
            obs, _ = env.reset(seed=seed + episode)
            step = 0
    return queries


def answer(backend, queries: list[Query]) -> tuple[float, list]:
    """Dialogues/s answering the queries one at a time (as the guidance wrapper does per env)."""
    t0 = time.perf_counter()
    out = [backend.query([q])[0] for q in queries]
    return len(queries) / (time.perf_counter() - t0), out


def dialogue_rates(town: str, queries: int, repeats: int, seed: int = 700) -> dict:
    """Dialogues/s of each embedded backend (a fresh backend per repeat: trackers start empty)."""
    env = DrivingEnv(town=town)
    batch = collect(env, queries, seed)
    env.close()
    out = {"queries": queries}
    for name, cls in BACKENDS.items():
        out[name] = Figure.of([answer(cls(), batch)[0] for _ in range(repeats)]).to_dict()
    return out
