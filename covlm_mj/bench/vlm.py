"""Dialogues/s of the embedded reasoners on queries from seeded scripted episodes (regular traffic), and
plan embeddings/s of the default reasoner's plans: computed by MiniLM, and read from the store on disk."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from covlm_mj.bench.timing import Figure
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.oracle import OracleBackend
from covlm_mj.vlm.backends.seg import SegBackend
from covlm_mj.vlm.embedding import PlanEmbedder
from covlm_mj.vlm.prompts import DrivingContext
from covlm_mj.vlm.reasoning import reasoner_rules

VIEW = (256, 128)  # the views GuidanceConfig renders for the reasoner
BACKENDS = {"seg": SegBackend, "oracle": OracleBackend}
REASONER = "v4"  # the fast and paper presets' reasoner: its plans are what training embeds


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
    out: dict = {"queries": queries}
    for name, cls in BACKENDS.items():
        out[name] = Figure.of([answer(cls(), batch)[0] for _ in range(repeats)]).to_dict()
    _, dialogues = answer(SegBackend(cfg=reasoner_rules(REASONER)), batch)
    out["embedding"] = embedding_rates([d.plan for d in dialogues], repeats)
    return out


def embedding_rates(plans: list[str], repeats: int) -> dict:
    """Plans/s embedded one query at a time with no LRU in memory: by MiniLM, and from a store on disk that
    holds them all (what a sweep's later seeds find); `distinct` plans of `plans` in all."""
    computed, stored = [], []
    with tempfile.TemporaryDirectory(prefix="covlm-bench-store-") as folder:
        filler = PlanEmbedder(store=Path(folder))
        filler.embed(list(dict.fromkeys(plans)))  # an earlier seed's run left them all
        filler.store.close()  # type: ignore[union-attr]
        for _ in range(repeats):
            for store, rates in ((False, computed), (Path(folder), stored)):
                embedder = PlanEmbedder(cache_size=0, store=store)
                embedder.embed(["load the model"])
                t0 = time.perf_counter()
                for plan in plans:
                    embedder.embed([plan])
                rates.append(len(plans) / (time.perf_counter() - t0))
                if embedder.store is not None:
                    embedder.store.close()
    return {
        "reasoner": REASONER,
        "plans": len(plans),
        "distinct": len(set(plans)),
        "computed": Figure.of(computed).to_dict(),
        "stored": Figure.of(stored).to_dict(),
    }
