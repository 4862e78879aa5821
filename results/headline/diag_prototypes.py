"""Why the `text` and `action` prototype ablations leave the route: what the policies do under each
meta-action, next to the route-following steer d_r that the `relative` prototypes are defined around.

For each policy, deterministic episodes on the seen town's validation routes (never the eval routes),
the evaluation protocol's env settings; per step: the meta-action shown, the action [u, d], the
reference [d_r, v]. Printed: steps per meta-action with mean throttle and steer error |d - d_r|, speed,
and for episodes that end off route, the last 20 steps.

    MUJOCO_GL=egl .venv/bin/python results/headline/diag_prototypes.py \
        main=results/headline/models/covlm-seed0 action=/tmp/w/act/<run> --episodes 20
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from covlm_mj.evaluation.protocol import PROTOCOL
from covlm_mj.evaluation.routes import load_eval_routes, routes_path
from covlm_mj.training.train import load_run
from covlm_mj.vlm.guidance import META_ACTION_KEY, REFERENCE_KEY
from covlm_mj.vlm.meta_actions import MetaAction


def episodes(model: str, town: str, n: int) -> list[dict]:
    """Per-step arrays (meta, u, d, d_r, v) and the ending of `n` validation episodes."""
    _, policy, venv = load_run(model, town=town, env_overrides=PROTOCOL.env_overrides())
    routes = load_eval_routes(town, routes_path(town, split="validation")).routes[:n]
    out = []
    for entry in routes:
        venv.set_options({"route": entry.route})
        venv.seed(entry.seed)
        obs = venv.reset()
        rows = []
        while True:
            action, _ = policy.predict(obs, deterministic=True)
            meta = int(np.argmax(obs[META_ACTION_KEY][0]))
            d_r, v = obs[REFERENCE_KEY][0]
            rows.append((meta, *np.clip(action[0], -1, 1), d_r, v))
            obs, _, dones, infos = venv.step(action)
            if dones[0]:
                break
        out.append({"steps": np.array(rows), "end": infos[0]["summary"]["termination_reason"]})
    venv.close()
    return out


def summary(label: str, eps: list[dict]) -> None:
    """Print the per-meta-action table and the off-route endings of one policy."""
    steps = np.concatenate([e["steps"] for e in eps])
    meta, u, d, d_r, v = steps.T
    ends = Counter(e["end"] for e in eps)
    print(f"\n## {label}: {len(eps)} episodes, endings {dict(ends)}, mean speed {v.mean():.1f} km/h")
    print("| meta-action | share of steps | mean u | mean d | mean d_r | mean abs(d - d_r) |")
    print("|---|---|---|---|---|---|")
    for m in MetaAction:
        k = meta == int(m)
        if k.any():
            print(
                f"| {m.name} | {k.mean():.2f} | {u[k].mean():+.2f} | {d[k].mean():+.2f} | "
                f"{d_r[k].mean():+.2f} | {np.abs(d[k] - d_r[k]).mean():.2f} |"
            )
    err = np.abs(d - d_r).mean()
    print(f"| all | 1.00 | {u.mean():+.2f} | {d.mean():+.2f} | {d_r.mean():+.2f} | {err:.2f} |")
    last = [e["steps"][-20:] for e in eps if e["end"] == "off_route"]
    if last:
        tail = np.concatenate(last)
        share = Counter(MetaAction(int(x)).name for x in tail[:, 0])
        print(
            f"off route: last 20 steps of {len(last)} episodes: mean abs(d - d_r) "
            f"{np.abs(tail[:, 2] - tail[:, 3]).mean():.2f}, mean abs(d_r) {np.abs(tail[:, 3]).mean():.2f}, "
            f"meta-actions {dict(share)}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="+", help="LABEL=MODEL_DIR")
    parser.add_argument("--town", default="carla_town02")
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    for spec in args.models:
        label, model = spec.split("=", 1)
        summary(label, episodes(model, args.town, args.episodes))


if __name__ == "__main__":
    main()
