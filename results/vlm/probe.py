"""What can be read off a CO-CoT dataset without a VLM: gradient-boosted trees on (a) geometric image
features at a given view width (per view and class vehicle / pedestrian / obstacle: pixel count, lowest
row, column of that pixel; the cue the `seg` reasoner uses) and (b) the context line only (speed, next
route option, its distance). Trained on the train split, scored on test and unseen against the oracle.

    python results/vlm/probe.py DATA_DIR [--width 128]      (needs scikit-learn, in the test lock)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier

from covlm_mj.semantics import SemanticClass
from covlm_mj.vlm_learning.dataset import read_records, read_views

CLASSES = (SemanticClass.VEHICLE, SemanticClass.PEDESTRIAN, SemanticClass.STATIC_OBSTACLE)
OPTIONS = ["LANEFOLLOW", "LEFT", "RIGHT", "STRAIGHT", "CHANGELANELEFT", "CHANGELANERIGHT"]


def image_features(path: Path, width: int) -> list[float]:
    """Per view and class: pixels, lowest row and its column (fractions of the view), at `width` px."""
    views = read_views(path)
    step = max(1, views.shape[2] // width)
    views = views[:, ::step, ::step]  # nearest-neighbour downsampling, as coarse as the model's input
    out: list[float] = []
    for view in views:
        for cls in CLASSES:
            ys, xs = np.nonzero(view == cls)
            k = ys.argmax() if len(ys) else None
            out += [len(ys), ys[k] / view.shape[0], xs[k] / view.shape[1]] if k is not None else [0, -1, -1]
    return out


def context_features(context: dict) -> list[float]:
    option = context["next_option"]
    return [
        context["speed_kmh"],
        context["distance_m"] or -1.0,
        OPTIONS.index(option) if option in OPTIONS else -1,
    ]


def load(root: Path, split: str, width: int) -> dict[str, np.ndarray]:
    rows = read_records(root, (split,))
    return {
        "image": np.array([image_features(root / r["views"], width) for r in rows], np.float32),
        "context": np.array([context_features(r["context"]) for r in rows], np.float32),
        "critical_class": np.array([r["label"]["critical_class"] or "none" for r in rows]),
        "meta_action": np.array([r["label"]["meta_action"] for r in rows]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data", type=Path)
    parser.add_argument("--width", type=int, default=128, help="view width the image features see")
    args = parser.parse_args()
    splits = {s: load(args.data, s, args.width) for s in ("train", "test", "unseen")}
    probes = [
        ("critical_class", ("image",)),
        ("meta_action", ("image", "context")),
        ("meta_action", ("context",)),
    ]
    print("| target | inputs | view width | test | unseen |\n|---|---|---|---|---|")
    for target, inputs in probes:
        x = {s: np.hstack([d[i] for i in inputs]) for s, d in splits.items()}
        clf = HistGradientBoostingClassifier(max_iter=100, random_state=0).fit(
            x["train"], splits["train"][target]
        )
        cells = []
        for s in ("test", "unseen"):
            y = splits[s][target]
            majority = max((y == c).mean() for c in set(y))
            cells.append(f"{(clf.predict(x[s]) == y).mean():.3f} (majority {majority:.3f})")
        print(f"| {target} | {' + '.join(inputs)} | {args.width} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
