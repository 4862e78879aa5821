"""Which SLOW moments a reasoner misses: the oracle's SLOW moments of one split, grouped by the critical
object's motion (the oracle's Prediction answer: stationary, moving along, towards, crossing) and by its
distance, with how many each model answers SLOW.

    python results/vlm/slow_recall.py DATA_DIR --split unseen --model results/vlm/model --model seg
"""

from __future__ import annotations

import argparse
import re
from collections import Counter

from covlm_mj.vlm.learned.dataset import load_samples
from covlm_mj.vlm.learned.evaluate import EvalConfig, make_eval_backend, run_backend

MOTIONS = (("stationary", "stationary"), ("same direction", "moving along"), ("towards", "towards"),
           ("crossing", "crossing"))  # fmt: skip
DISTANCES = ((10.0, "< 10 m"), (20.0, "10-20 m"), (float("inf"), ">= 20 m"))


def motion_of(prediction: str) -> str:
    """The oracle's motion phrase, one of MOTIONS' names ("none" where no object is named)."""
    return next((name for phrase, name in MOTIONS if phrase in prediction), "none")


def distance_of(metres: float | None) -> str:
    if metres is None:
        return "none"
    return next(name for limit, name in DISTANCES if metres < limit)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data")
    ap.add_argument("--split", default="unseen")
    ap.add_argument("--model", action="append", required=True, help="a model folder, or seg (repeat)")
    args = ap.parse_args()
    samples = load_samples(args.data, args.split)
    slow = [i for i, s in enumerate(samples) if s.label["meta_action"] == "SLOW"]
    groups = {i: (("motion", motion_of(samples[i].answers[1])),
                  ("distance", distance_of(samples[i].label["critical_distance_m"])))
              for i in slow}  # fmt: skip
    total = Counter(key for keys in groups.values() for key in keys)
    cfg = EvalConfig()
    hits: dict[str, Counter] = {}
    for model in args.model:
        dialogues, _ = run_backend(make_eval_backend(model, cfg), samples, cfg.batch_size)
        said = [i for i in slow if dialogues[i].meta_action.name == "SLOW"]
        hits[model] = Counter(key for i in said for key in groups[i])
    print(f"{args.data} {args.split}: {len(slow)} SLOW moments of {len(samples)}")
    print("| by | group | SLOW moments | " + " | ".join(re.sub(r".*/", "", m) for m in args.model) + " |")
    print("|---|---|---|" + "---|" * len(args.model))
    for key in sorted(total):
        counts = " | ".join(str(hits[m][key]) for m in args.model)
        print(f"| {key[0]} | {key[1]} | {total[key]} | {counts} |")


if __name__ == "__main__":
    main()
