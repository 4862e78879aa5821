"""The learned VLM's vision tower on one torch thread with its input in the two memory layouts: CPU time of
`get_image_features` per dialogue (13 class-fraction tiles) for contiguous (N, C, H, W) pixel values and
for the channels-last tensor `pixel_tensor` builds, alternated in one process (median of rounds over 32
queries from seeded pure-pursuit episodes), the same with its backward at a training batch of 16, and the
largest difference of their features.

    MUJOCO_GL=egl python benchmarks/patch_layout.py [--model results/vlm/model] [--rounds 7]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import torch

from covlm_mj.bench.vlm import collect
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.vlm.backends.checkpoint import pixel_tensor
from covlm_mj.vlm.backends.hf import HFBackend


def median(rounds: list[float]) -> float:
    """The median of the rounds after the first (a warm-up)."""
    return round(statistics.median(rounds[1:]), 2)


def cpu_ms_per_dialogue(
    backend: HFBackend, pixels: torch.Tensor, dialogues: int
) -> tuple[float, torch.Tensor]:
    start = time.process_time()
    with torch.inference_mode():
        feats = backend.model.get_image_features(pixel_values=pixels, return_dict=True).pooler_output
    return 1000 * (time.process_time() - start) / dialogues, feats


def training_cpu_ms_per_dialogue(backend: HFBackend, pixels: torch.Tensor, dialogues: int) -> float:
    """The vision tower's forward and backward, as in a `covlm vlm train` step (its gradients dropped)."""
    start = time.process_time()
    with torch.enable_grad():
        backend.model.get_image_features(pixel_values=pixels, return_dict=True).pooler_output.sum().backward()
    backend.model.zero_grad(set_to_none=True)
    return 1000 * (time.process_time() - start) / dialogues


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="results/vlm/model")
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = DrivingEnv(town="seen")
    queries = collect(env, 32, 700)
    env.close()
    backend = HFBackend(model=args.model, batch_size=16)
    pvs = [backend.pixel_values(q) for q in queries]
    layouts = {
        "contiguous_nchw": torch.from_numpy(np.concatenate([np.ascontiguousarray(p) for p in pvs])),
        "channels_last": pixel_tensor(pvs),
    }
    times: dict[str, list[float]] = {name: [] for name in layouts}
    train: dict[str, list[float]] = {name: [] for name in layouts}
    feats = {}
    batch = slice(0, 16 * 13)  # one training batch: 16 dialogues of 13 tiles
    for _ in range(args.rounds + 1):  # the first round warms up
        for name, pixels in layouts.items():
            ms, feats[name] = cpu_ms_per_dialogue(backend, pixels, len(queries))
            times[name].append(ms)
            train[name].append(training_cpu_ms_per_dialogue(backend, pixels[batch], 16))
    print(json.dumps({
        **{f"{name}_cpu_ms_per_dialogue": median(t) for name, t in times.items()},
        **{f"{name}_train_cpu_ms_per_dialogue": median(t) for name, t in train.items()},
        "is_channels_last": layouts["channels_last"].is_contiguous(memory_format=torch.channels_last),
        "max_feature_difference": float((feats["channels_last"] - feats["contiguous_nchw"]).abs().max()),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
