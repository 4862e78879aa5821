"""Can the learned VLM's image path read the critical object at all? A vision-only test (issue #16).

Builds the tiny model's own vision tower + pixel shuffle + projector (`learned.model.build_tiny`, the
shipped sizes, 12 class-fraction channels) on the model's own input (`panorama.class_pixel_values`: 13
tiles of 64 x 64), puts a linear head on the flattened projected image tokens (52 x 128, the same read as
`learned.aux_target`) and trains tower + head alone on the oracle's critical class (none / vehicle /
pedestrian / obstacle) and view (none + six cameras), cross-entropy summed. Accuracy on val and test
against the majority class. Controls on the same cached input: `cnn` (a plain 3-layer CNN per tile,
same head), `gbt` (gradient-boosted trees on the probe's geometry, read off the 64-px tiles: per view
and class pixels, lowest row, its column) to tell "the input lacks it" from "the ViT does not learn it".
`--lr-tower` sets the tower's learning rate apart from the head's (default: the same).

    MUJOCO_GL=egl nice -n 19 python results/vlm/diag_vision.py cache --data /tmp/vlmdata/e240 \
        --cache /tmp/vlmdiag/cache --n-train 4000
    MUJOCO_GL=egl nice -n 19 python results/vlm/diag_vision.py run --cache /tmp/vlmdiag/cache \
        --model vit|cnn|gbt --lr 2e-3 --epochs 3 --max-minutes 8 [--lr-tower 2e-2] [--out FILE.jsonl]

One torch thread throughout. The cache holds the class fractions x 24 as uint8 (exact: the tiles hold
multiples of 1/48 of CLASS_SCALE = 2), one .npy per split, and the labels.

Results on e240 (2026-12-18; train sample 4,000 of 9,997, val 1,280, test 1,218; critical-class
majority 0.589 val / 0.650 test, view 0.509 / 0.559; label prior cross-entropy 1.98 = 0.79 + 1.19;
batch 32, cosine schedule, at most 8 min, one thread on shared cores):

| model | lr head / tower | steps | class val / test | view val / test | token spread |
|---|---|---|---|---|---|
| gbt (64-px tile geometry) | - | - | 0.863 / 0.855 | 0.666 / 0.700 | - |
| cnn | 2e-3 / 2e-3 | 254 | 0.807 / 0.792 | 0.756 / 0.784 | - |
| vit (the tiny tower) | 2e-3 / 2e-3 | 266 | 0.833 / 0.792 | 0.734 / 0.755 | 0.79 |
| vit | 2e-3 / 2e-2 | 289 | 0.743 / 0.721 | 0.717 / 0.757 | 0.77 |
| vit (run E's rates) | 2e-2 / 2e-2 | 375 | 0.589 / 0.650 | 0.509 / 0.559 | 0.009 |

The input carries the class and the tower learns it alone at 2e-3; at 2e-2 for head and tower (run E's
auxiliary heads and `--vision-lr-scale 10`) it collapses to the majority (loss stays at the prior).
"""

from __future__ import annotations

import argparse
import json
import math
import random
import time
from pathlib import Path

import numpy as np
import torch

from covlm_mj.semantics import SemanticClass
from covlm_mj.vlm.panorama import class_pixel_values
from covlm_mj.vlm_learning.aux_target import CLASSES, VIEWS, aux_targets
from covlm_mj.vlm_learning.dataset import read_records, read_views
from covlm_mj.vlm_learning.model import TinyConfig, build_tiny

QUANT = 24.0  # pixel value x QUANT is an integer in 0..48
SPLITS = ("train", "val", "test")


def cache(data: Path, out: Path, n_train: int, seed: int = 0) -> None:
    """Class-fraction pixel values (uint8, x QUANT) and (class, view) labels of train (sampled), val, test."""
    out.mkdir(parents=True, exist_ok=True)
    for split in SPLITS:
        records = read_records(data, (split,))
        if split == "train" and n_train < len(records):
            records = random.Random(seed).sample(records, n_train)
        t0 = time.time()
        x = np.lib.format.open_memmap(out / f"{split}.npy", "w+", np.uint8, (len(records), 13, 12, 64, 64))
        for i, r in enumerate(records):
            x[i] = np.rint(class_pixel_values(read_views(data / r["views"]), 64, 12) * QUANT)
        x.flush()
        y = np.array([aux_targets(r["label"]) for r in records], np.int64)
        np.save(out / f"{split}_y.npy", y)
        print(f"{split}: {len(records)} moments cached in {time.time() - t0:.0f} s")


def majority(y_train: np.ndarray, y: np.ndarray) -> float:
    """Accuracy of always answering the train split's most frequent label."""
    return float((y == np.bincount(y_train).argmax()).mean())


class VitHead(torch.nn.Module):
    """The tiny InternVL's vision tower, pixel shuffle and projector, then a linear head on the tokens."""

    def __init__(self, seed: int):
        super().__init__()
        from transformers import AutoTokenizer

        tokenizer = AutoTokenizer.from_pretrained(Path(__file__).parent / "model")  # vocabulary only
        vlm = build_tiny(tokenizer, TinyConfig(channels=12), seed).model
        self.vision_tower, self.multi_modal_projector = vlm.vision_tower, vlm.multi_modal_projector
        self._vlm = [vlm]  # not a submodule: the decoder is not trained here
        self.head = torch.nn.Linear(52 * vlm.config.text_config.hidden_size, len(CLASSES) + len(VIEWS))

    def tokens(self, x: torch.Tensor) -> torch.Tensor:
        out = self._vlm[0].get_image_features(x.flatten(0, 1), vision_feature_layer=-1,
                                              vision_feature_select_strategy="default")  # fmt: skip
        return out.pooler_output.reshape(len(x), -1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.tokens(x))


class CnnHead(torch.nn.Module):
    """A plain CNN per tile (64 -> 4 x 4 cells of 32 features, like 16 patches), then the linear head."""

    def __init__(self, seed: int):
        super().__init__()
        torch.manual_seed(seed)
        c = torch.nn.Conv2d
        self.net = torch.nn.Sequential(c(12, 32, 4, 4), torch.nn.ReLU(), c(32, 32, 3, 1, 1), torch.nn.ReLU(),
                                       torch.nn.MaxPool2d(2), c(32, 32, 3, 1, 1), torch.nn.ReLU(),
                                       torch.nn.MaxPool2d(2))  # fmt: skip
        self.head = torch.nn.Linear(13 * 32 * 16, len(CLASSES) + len(VIEWS))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.net(x.flatten(0, 1)).reshape(len(x), -1))


def load(cache_dir: Path, split: str) -> tuple[np.ndarray, np.ndarray]:
    return np.load(cache_dir / f"{split}.npy", mmap_mode="r"), np.load(cache_dir / f"{split}_y.npy")


def as_input(x: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.asarray(x, np.float32) / QUANT)


def predict(model: torch.nn.Module, x: np.ndarray, batch: int = 64) -> np.ndarray:
    model.eval()
    with torch.inference_mode():
        out = [model(as_input(x[i : i + batch])) for i in range(0, len(x), batch)]
    model.train()
    return torch.cat(out).numpy()


def geometry(x: np.ndarray) -> np.ndarray:
    """The probe's features read off the 12 view tiles (2 per view: a 128 x 64 view): per view and class
    vehicle / pedestrian / obstacle, covered area, lowest row with any of it, that row's column."""
    feats = []
    for s in x:
        views = s[:12].reshape(2, 3, 2, 12, 64, 64).transpose(0, 1, 3, 4, 2, 5).reshape(6, 12, 64, 128)
        row = []
        for view in views:
            for cls in (SemanticClass.VEHICLE, SemanticClass.PEDESTRIAN, SemanticClass.STATIC_OBSTACLE):
                m = view[int(cls)]
                ys, xs = np.nonzero(m)
                k = ys.argmax() if len(ys) else None
                row += [m.sum() / QUANT, ys[k] / 64, xs[k] / 128] if k is not None else [0, -1, -1]
        feats.append(row)
    return np.array(feats, np.float32)


def run(args: argparse.Namespace) -> dict:
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    data = {s: load(args.cache, s) for s in SPLITS}
    y_tr = data["train"][1]
    result: dict = {"model": args.model, "n": {s: len(data[s][1]) for s in SPLITS}}
    for s in ("val", "test"):
        y = data[s][1]
        result[f"{s}_majority"] = [majority(y_tr[:, 0], y[:, 0]), majority(y_tr[:, 1], y[:, 1])]
    t0 = time.time()
    if args.model == "gbt":
        from sklearn.ensemble import HistGradientBoostingClassifier

        feats = {s: geometry(data[s][0]) for s in SPLITS}
        for j, name in enumerate(("class", "view")):
            clf = HistGradientBoostingClassifier(max_iter=100, random_state=0).fit(feats["train"], y_tr[:, j])
            for s in ("val", "test"):
                result[f"{s}_{name}"] = float((clf.predict(feats[s]) == data[s][1][:, j]).mean())
        result["seconds"] = round(time.time() - t0, 1)
        return result
    model = VitHead(args.seed) if args.model == "vit" else CnnHead(args.seed)
    head = list(model.head.parameters())
    tower = [p for n, p in model.named_parameters() if not n.startswith("head.")]
    groups = [{"params": head, "lr": args.lr}, {"params": tower, "lr": args.lr_tower or args.lr}]
    opt = torch.optim.AdamW(groups, weight_decay=0.01)
    n, bs = len(y_tr), args.batch_size
    total = args.epochs * math.ceil(n / bs)

    def factor(s: int) -> float:  # train.py's schedule: linear warm-up over 20 steps, cosine decay
        return min(1.0, (s + 1) / 20) * 0.5 * (1 + math.cos(math.pi * min(s / total, 1.0)))

    sched = torch.optim.lr_scheduler.LambdaLR(opt, factor)
    x_tr, step, losses = data["train"][0], 0, []
    rng = np.random.default_rng(args.seed)
    while step < total and time.time() - t0 < args.max_minutes * 60:
        order = rng.permutation(n)
        for start in range(0, n, bs):
            idx = np.sort(order[start : start + bs])
            logits = model(as_input(x_tr[idx]))
            y = torch.from_numpy(y_tr[idx])
            ce = torch.nn.functional.cross_entropy
            loss = ce(logits[:, : len(CLASSES)], y[:, 0]) + ce(logits[:, len(CLASSES) :], y[:, 1])
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            losses.append(loss.item())
            step += 1
            if step % 50 == 0:
                print(
                    f"step {step}/{total} loss {np.mean(losses[-50:]):.3f} {time.time() - t0:.0f}s",
                    flush=True,
                )
            if step >= total or time.time() - t0 > args.max_minutes * 60:
                break
    result.update(steps=step, train_seconds=round(time.time() - t0, 1))
    result.update(loss_first50=float(np.mean(losses[:50])), loss_last50=float(np.mean(losses[-50:])))
    for s in ("val", "test"):
        p = predict(model, data[s][0])
        y = data[s][1]
        result[f"{s}_class"] = float((p[:, : len(CLASSES)].argmax(1) == y[:, 0]).mean())
        result[f"{s}_view"] = float((p[:, len(CLASSES) :].argmax(1) == y[:, 1]).mean())
        result[f"{s}_class_pred_counts"] = np.bincount(p[:, : len(CLASSES)].argmax(1), minlength=4).tolist()
    if args.model == "vit":  # how different the projected tokens are between moments (run A: 3.5 %)
        with torch.inference_mode():
            f = model.tokens(as_input(data["val"][0][:128])).reshape(128, 52, -1)
        spread = (f - f.mean(0)).norm(dim=-1).mean() / f.norm(dim=-1).mean()
        result["val_token_spread"] = float(spread)
    result["seconds"] = round(time.time() - t0, 1)
    if args.save:
        torch.save(model.state_dict(), args.save)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("cache")
    c.add_argument("--data", type=Path, default=Path("/tmp/vlmdata/e240"))
    c.add_argument("--cache", type=Path, default=Path("/tmp/vlmdiag/cache"))
    c.add_argument("--n-train", type=int, default=4000)
    r = sub.add_parser("run")
    r.add_argument("--cache", type=Path, default=Path("/tmp/vlmdiag/cache"))
    r.add_argument("--model", choices=("vit", "cnn", "gbt"), default="vit")
    r.add_argument("--lr", type=float, default=2e-3)
    r.add_argument("--lr-tower", type=float, default=None)
    r.add_argument("--epochs", type=int, default=3)
    r.add_argument("--batch-size", type=int, default=32)
    r.add_argument("--max-minutes", type=float, default=8.0)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--save", type=Path, default=None)
    r.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    if args.cmd == "cache":
        torch.set_num_threads(1)
        cache(args.data, args.cache, args.n_train)
        return
    result = run(args)
    result["args"] = {k: str(v) for k, v in vars(args).items()}
    print(json.dumps(result))
    if args.out:
        with args.out.open("a", encoding="utf-8") as f:
            f.write(json.dumps(result) + "\n")


if __name__ == "__main__":
    main()
