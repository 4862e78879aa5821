"""Where a reasoner misses, on one split: (1) the oracle's SLOW moments grouped by the critical object's
motion (its Prediction answer: stationary, moving along, towards, crossing), by distance and by class
and pixels in view, with how many each model answers SLOW; (2) critical-class accuracy grouped by the
oracle's class and distance, and by how many pixels of that class the oracle's view shows (0: the
object cannot be seen there).

    python results/vlm/misses.py DATA_DIR --split unseen --model results/vlm/model --model seg
"""

from __future__ import annotations

import argparse
import re
from collections import Counter

import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.sensors.cameras import CAMERA_NAMES
from covlm_mj.vlm_learning.dataset import Sample, load_samples, manifest_reasoner, read_manifest
from covlm_mj.vlm_learning.evaluate import (
    EvalConfig,
    make_eval_backend,
    oracle_class,
    per_sample,
    run_backend,
)

MOTIONS = (("stationary", "stationary"), ("same direction", "moving along"), ("towards", "towards"),
           ("crossing", "crossing"))  # fmt: skip
DISTANCES = ((10.0, "< 10 m"), (20.0, "10-20 m"), (float("inf"), ">= 20 m"))
PIXELS = ((1, "0 px"), (21, "1-20 px"), (10**9, "> 20 px"))
CLASS_IDS = {"vehicle": SemanticClass.VEHICLE, "pedestrian": SemanticClass.PEDESTRIAN,
             "red traffic light": SemanticClass.LIGHT_RED, "yellow traffic light": SemanticClass.LIGHT_YELLOW,
             "green traffic light": SemanticClass.LIGHT_GREEN}  # fmt: skip


def motion_of(prediction: str) -> str:
    """The oracle's motion phrase, one of MOTIONS' names ("none" where no object is named)."""
    return next((name for phrase, name in MOTIONS if phrase in prediction), "none")


def distance_of(metres: float | None) -> str:
    if metres is None:
        return "none"
    return next(name for limit, name in DISTANCES if metres < limit)


def pixels_of(sample: Sample) -> str:
    """How many pixels of the critical object's class its view shows, binned by PIXELS ("none": no object)."""
    cls, view = oracle_class(sample), sample.label["critical_view"]
    if cls not in CLASS_IDS or view not in CAMERA_NAMES:
        return "none"
    count = int((sample.views[CAMERA_NAMES.index(view)] == CLASS_IDS[cls]).sum())
    return next(name for limit, name in PIXELS if count < limit)


def hits(groups: dict[int, tuple], right: np.ndarray) -> Counter:
    """Per group key, how many of the grouped moments a model gets right."""
    return Counter(key for i, keys in groups.items() if right[i] for key in keys)


def print_table(title: str, groups: dict[int, tuple], hits: dict[str, Counter]) -> None:
    """One markdown table: each group's moments and, per model, how many it gets right."""
    total = Counter(key for keys in groups.values() for key in keys)
    print(f"\n{title}\n| by | group | moments | " + " | ".join(re.sub(r".*/", "", m) for m in hits) + " |")
    print("|---|---|---|" + "---|" * len(hits))
    for key in sorted(total):
        counts = " | ".join(str(h[key]) for h in hits.values())
        print(f"| {key[0]} | {key[1]} | {total[key]} | {counts} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data")
    ap.add_argument("--split", default="unseen")
    ap.add_argument("--model", action="append", required=True, help="a model folder, or seg (repeat)")
    args = ap.parse_args()
    samples = load_samples(args.data, args.split)
    distance = [distance_of(s.label["critical_distance_m"]) for s in samples]
    slow = {i: (("motion", motion_of(s.answers[1])), ("distance", distance[i]),
                ("class, pixels in view", f"{oracle_class(s)}, {pixels_of(s)}"))
            for i, s in enumerate(samples) if s.label["meta_action"] == "SLOW"}  # fmt: skip
    by_class = {i: (("class", oracle_class(s)), ("class, distance", f"{oracle_class(s)}, {distance[i]}"),
                    ("class, distance, pixels in view", f"{oracle_class(s)}, {distance[i]}, {pixels_of(s)}"))
                for i, s in enumerate(samples)}  # fmt: skip
    cfg = EvalConfig()
    reasoner = manifest_reasoner(read_manifest(args.data))  # seg: the rules that labelled the data
    slow_hits: dict[str, Counter] = {}
    class_hits: dict[str, Counter] = {}
    for model in args.model:
        dialogues, _ = run_backend(make_eval_backend(model, cfg, reasoner), samples, cfg.batch_size)
        right = per_sample(samples, dialogues)  # 1.0 where the answer matches the oracle's, as in the report
        slow_hits[model] = hits(slow, right["meta_action"])
        class_hits[model] = hits(by_class, right["critical_class"])
    print(f"{args.data} {args.split}: {len(slow)} SLOW moments of {len(samples)}")
    print_table("The oracle's SLOW moments; answered SLOW:", slow, slow_hits)
    print_table("All moments, by the oracle's critical class; class answered right:", by_class, class_hits)


if __name__ == "__main__":
    main()
