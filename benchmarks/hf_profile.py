"""Where the learned VLM's time goes: cProfile of the hf backend answering 32 queries (batch 16, one torch
thread) from seeded pure-pursuit episodes, grouped into vision features, the three turns' prefill and
decode, and the constrained choice. `python benchmarks/hf_profile.py [MODEL] [TOWN]`
(default results/vlm/model on the seen town)."""

from __future__ import annotations

import cProfile
import pstats
import sys
import time

import torch

from covlm_mj.bench.vlm import collect
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.vlm.backends.hf import HFBackend

PARTS = {  # (file fragment, function) -> part of the dialogue
    ("hf.py", "_images"): "vision features (13 tiles per dialogue)",
    ("utils.py", "_prefill"): "prefill of the three turns",
    ("hf.py", "ask"): "three turns (prefill + decode)",
    ("hf.py", "choose"): "constrained choice of the meta-action",
}


def main(model: str = "results/vlm/model", town: str = "seen") -> None:
    torch.set_num_threads(1)
    env = DrivingEnv(town=town)
    queries = collect(env, 32, 700)
    env.close()
    backend = HFBackend(model=model, batch_size=16)
    backend.query(queries[:16])  # warm-up
    start = time.process_time()
    profile = cProfile.Profile()
    profile.runcall(backend.query, queries)
    total = time.process_time() - start
    print(f"{len(queries) / total:.1f} dialogues per CPU second (batch 16, 1 thread; profiler on)")
    stats = pstats.Stats(profile).stats
    whole = max(cumulative for (_, _, name), (_, _, _, cumulative, _) in stats.items() if name == "query")
    print(f"profiled query: {whole:.2f} s")
    for (path, _, name), (_, _, _, cumulative, _) in stats.items():
        for (fragment, function), part in PARTS.items():
            if name == function and path.endswith(fragment):
                print(f"{part}: {cumulative:.2f} s ({100 * cumulative / whole:.0f} %)")


if __name__ == "__main__":
    main(*sys.argv[1:])
