"""The hf backend with and without reusing the KV cache across the three turns: dialogues per CPU second
(batch 16, one torch thread, 32 queries from seeded pure-pursuit episodes, 3 interleaved rounds) and
whether the answers are identical. `python benchmarks/hf_turn_cache.py [MODEL] [TOWN]`."""

from __future__ import annotations

import sys
import time

import torch

from covlm_mj.bench.vlm import collect
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.vlm.backends.hf import HFBackend


def main(model: str = "results/vlm/model", town: str = "seen", rounds: int = 3) -> None:
    torch.set_num_threads(1)
    env = DrivingEnv(town=town)
    queries = collect(env, 32, 700)
    env.close()
    backends = {reuse: HFBackend(model=model, batch_size=16, reuse_cache=reuse) for reuse in (True, False)}
    rates: dict[bool, list[float]] = {True: [], False: []}
    answers = {}
    for backend in backends.values():
        backend.query(queries[:16])  # warm-up
    for _ in range(rounds):
        for reuse, backend in backends.items():
            start = time.process_time()
            answers[reuse] = [d.answers() for d in backend.query(queries)]
            rates[reuse].append(len(queries) / (time.process_time() - start))
    print(f"identical answers: {answers[True] == answers[False]}; turns continued from the cache: "
          f"{backends[True].cache_turns}")  # fmt: skip
    for reuse in (True, False):
        label = "cache reused" if reuse else "read afresh"
        print(f"{label}: {' '.join(f'{r:.1f}' for r in rates[reuse])} dialogues per CPU second")


if __name__ == "__main__":
    main(*sys.argv[1:])
