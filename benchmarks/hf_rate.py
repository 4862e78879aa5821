"""The learned VLM's speed against issue #16's targets: dialogues per CPU second at batch 16 on one torch
thread (median of rounds over 32 queries from seeded pure-pursuit episodes), and the CPU time of one
dialogue at batch 1. CPU time, not wall time, so that other work on the machine counts less.

    MUJOCO_GL=egl python benchmarks/hf_rate.py [--model results/vlm/model] [--town seen] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch

from covlm_mj.bench.vlm import collect
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.vlm.backends.hf import HFBackend


def cpu_seconds(backend: HFBackend, queries: list) -> float:
    start = time.process_time()
    backend.query(queries)
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="results/vlm/model")
    parser.add_argument("--town", default="seen")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = DrivingEnv(town=args.town)
    queries = collect(env, 32, 700)
    env.close()
    batched, single = HFBackend(model=args.model, batch_size=16), HFBackend(model=args.model, batch_size=1)
    batched.query(queries[:16])  # warm-up
    single.query(queries[:1])
    rates = [len(queries) / cpu_seconds(batched, queries) for _ in range(args.rounds)]
    latency = [cpu_seconds(single, queries[k : k + 1]) for k in range(args.rounds)]
    print(json.dumps({
        "dialogues_per_cpu_s_batch16": round(statistics.median(rates), 1),
        "rounds": [round(r, 1) for r in rates],
        "batch1_cpu_ms": round(1000 * statistics.median(latency), 1),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
