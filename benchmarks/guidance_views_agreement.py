"""Guidance-view size: the `seg` reasoner's agreement with the oracle on datasets of the same episodes
recorded at several view sizes, paired against the first one, and its `min_pixels` sensitivity.

    MUJOCO_GL=egl taskset -c 1 python benchmarks/guidance_views_agreement.py \
        --data 256=/tmp/gv/data256 192=/tmp/gv/data192 128=/tmp/gv/data128 \
        [--min-pixels 1 2 3 5 8] [--out results/guidance_views/agreement.json]

Each dataset is a `covlm vlm dataset` folder made with the same options but `--view-width`; their
moments must be the same (ids, contexts and oracle labels: the expert driver and the oracle do not look
at the views), which is checked. For every size, the seg backend answers every moment (the same
`run_backend` and `per_sample` as `covlm vlm evaluate`, so its numbers are those of the CLI on one
split), then per group of splits (val, test, val+test, unseen, all seen = train+val+test):
meta-action and critical-class agreement with 95 % episode-bootstrap intervals, SLOW recall (with its
interval over episodes), SLOW precision (right SLOW answers / SLOW answers), and the paired difference
to the first size with its own interval (the same resampled episodes for both sizes). `--min-pixels`
reruns the seg backend with other component-size thresholds (the default is 3 px at every size) to see
whether the threshold should scale with area.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from covlm_mj.bench.suite import write_json
from covlm_mj.evaluation.stats import grouped_bootstrap_ci
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.seg import SegBackend, detect
from covlm_mj.vlm.reasoning import assess, narrate
from covlm_mj.vlm_learning.dataset import load_samples
from covlm_mj.vlm_learning.evaluate import per_sample, run_backend

GROUPS = {"val": ("val",), "test": ("test",), "val+test": ("val", "test"), "unseen": ("unseen",),
          "all_seen": ("train", "val", "test")}  # fmt: skip


class SegMinPixels(SegBackend):
    """The seg backend with another connected-component size threshold (px)."""

    def __init__(self, min_pixels: int):
        super().__init__()
        self.min_pixels = min_pixels

    def reason(self, query: Query) -> tuple[tuple[str, str, str], str | None]:
        rig = self._rig(query.rig, query.views)
        v_ego = max(query.context.speed_kmh / 3.6, 0.0)
        dets = self._track(query.stream, query.time_s, detect(query.views, rig, self.min_pixels), v_ego)
        a = assess(dets, query.context, self.cfg)
        return narrate(a, query.context), a.critical.kind.name.lower() if a.critical is not None else None


def paired(a: np.ndarray, b: np.ndarray, groups: list[str], n: int = 2000, seed: int = 0) -> list[float]:
    """[mean(b) - mean(a), lo, hi]: the difference of two per-moment outcomes on the same moments, its
    95 % interval resampling whole episodes (both sizes on the same draws)."""
    names = sorted(set(groups))
    index = {g: k for k, g in enumerate(names)}
    g = np.array([index[x] for x in groups])
    counts = np.bincount(g, minlength=len(names)).astype(float)
    da, db = np.bincount(g, a, len(names)), np.bincount(g, b, len(names))
    draws = np.random.default_rng(seed).integers(0, len(names), (n, len(names)))
    c = counts[draws].sum(1)
    reps = (db[draws].sum(1) - da[draws].sum(1)) / np.maximum(c, 1)
    lo, hi = np.percentile(reps, [2.5, 97.5])
    return [float(b.mean() - a.mean()), float(lo), float(hi)]


def slow_recall(truth: list[str], answer: list[str], groups: list[str]) -> list[float]:
    """SLOW recall (right SLOW answers / oracle SLOW moments) with its episode-bootstrap interval."""
    is_slow = np.array([t == "SLOW" for t in truth])
    right = np.array(
        [float(a == "SLOW") if t == "SLOW" else np.nan for t, a in zip(truth, answer, strict=True)]
    )
    if not is_slow.any():
        return [math.nan] * 3
    return grouped_bootstrap_ci(right, groups)


def outcomes(samples, backend) -> tuple[dict[str, np.ndarray], list[str]]:
    dialogues, _ = run_backend(backend, samples, 16)
    return per_sample(samples, dialogues), [d.meta_action.name for d in dialogues]


def r3(v: list[float]) -> list[float]:
    return [round(x, 4) for x in v]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", nargs="+", required=True, help="SIZE=FOLDER, the reference size first")
    parser.add_argument("--min-pixels", type=int, nargs="*", default=[1, 2, 3, 5, 8])
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    data = dict(item.split("=", 1) for item in args.data)
    sizes = list(data)

    samples = {s: load_samples(folder) for s, folder in data.items()}
    ref = samples[sizes[0]]
    for s in sizes[1:]:  # the same moments: ids, contexts and oracle labels
        other = samples[s]
        if len(other) != len(ref):
            raise SystemExit(f"{data[s]} has {len(other)} moments, {data[sizes[0]]} {len(ref)}")
        for x, y in zip(ref, other, strict=True):
            if (x.id, x.context, x.label, x.split) != (y.id, y.context, y.label, y.split):
                raise SystemExit(f"moment {x.id} differs between {data[sizes[0]]} and {data[s]}")
    view_shapes = {s: list(samples[s][0].views.shape) for s in sizes}

    runs: dict[tuple[str, int], tuple[dict[str, np.ndarray], list[str]]] = {}
    for s in sizes:
        for mp in sorted({3, *args.min_pixels}):
            backend = SegBackend() if mp == 3 else SegMinPixels(mp)
            runs[s, mp] = outcomes(samples[s], backend)

    truth = [x.label["meta_action"] for x in ref]
    splits = np.array([x.split for x in ref])
    episodes = [x.episode for x in ref]
    result: dict = {"datasets": data, "view_shapes": view_shapes, "moments": len(ref),
                    "groups": {}, "min_pixels": {}}  # fmt: skip
    for name, group in GROUPS.items():
        keep = np.flatnonzero(np.isin(splits, group))
        if len(keep) == 0:
            continue
        gr = [episodes[i] for i in keep]
        tr = [truth[i] for i in keep]
        entry = {"moments": len(keep), "episodes": len(set(gr)),
                 "oracle_slow_moments": int(sum(t == "SLOW" for t in tr)), "sizes": {}}  # fmt: skip
        base_out, base_ans = runs[sizes[0], 3]
        for s in sizes:
            out, ans = runs[s, 3]
            row = {}
            for key in ("meta_action", "critical_class"):
                row[key] = r3(grouped_bootstrap_ci(out[key][keep], gr))
                row[key + "_minus_ref"] = r3(paired(base_out[key][keep], out[key][keep], gr))
            row["slow_recall"] = r3(slow_recall(tr, [ans[i] for i in keep], gr))
            slow_ref = np.array([float(base_ans[i] == "SLOW") for i in keep if truth[i] == "SLOW"])
            slow_s = np.array([float(ans[i] == "SLOW") for i in keep if truth[i] == "SLOW"])
            gs = [episodes[i] for i in keep if truth[i] == "SLOW"]
            row["slow_recall_minus_ref"] = r3(paired(slow_ref, slow_s, gs)) if gs else None
            said_slow = [i for i in keep if ans[i] == "SLOW"]
            row["slow_precision"] = (round(float(np.mean([truth[i] == "SLOW" for i in said_slow])), 4)
                                     if said_slow else None)  # fmt: skip
            row["same_meta_action_as_ref"] = round(float(np.mean([ans[i] == base_ans[i] for i in keep])), 4)
            entry["sizes"][s] = row
        result["groups"][name] = entry
    for s in sizes:  # min_pixels sensitivity: point estimates per group
        result["min_pixels"][s] = {}
        for mp in sorted({3, *args.min_pixels}):
            out, ans = runs[s, mp]
            cell = {}
            for name, group in GROUPS.items():
                keep = np.flatnonzero(np.isin(splits, group))
                slow = [i for i in keep if truth[i] == "SLOW"]
                cell[name] = {
                    "meta_action": round(float(out["meta_action"][keep].mean()), 4),
                    "critical_class": round(float(out["critical_class"][keep].mean()), 4),
                    "slow_recall": round(float(np.mean([ans[i] == "SLOW" for i in slow])), 4)
                    if slow
                    else None,
                }
            result["min_pixels"][s][str(mp)] = cell
    print(json.dumps(result, indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_json(result, args.out)


if __name__ == "__main__":
    main()
