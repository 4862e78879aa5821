"""The lambda sweep's table: `python results/agents/lambda_table.py LABEL=DIR ...`, each DIR a sweep (or
write_results) folder of COVLM-RL runs, or a folder of such folders (one `covlm eval --out` per seed, as
`validation/`); one row per label and town: SR and RC with their 95 % CIs over seeds then episodes,
collisions, and the agreement with the meta-action per seed. results/README.md §4.9 is its output.
"""

import sys
from pathlib import Path

import numpy as np

from covlm_mj.evaluation.results import method_groups
from covlm_mj.experiments.sweep import load_results


def main(args: list[str]) -> None:
    print("| setting | town | seeds | SR | RC | collisions | agreement (per seed) | agreement (mean) |")
    print("|---|---|---|---|---|---|---|---|")
    for arg in args:
        label, _, folder = arg.partition("=")
        top = Path(folder)
        per_seed = sorted(p.parent for p in top.glob("*/metrics.json"))
        dirs = [top] if (top / "metrics.json").is_file() else per_seed
        results = [r for d in dirs for r in load_results(d) if r[1]["method"] == "covlm"]
        for group in method_groups(results):
            members = [m for _, m in results if m["town"] == group["town"]]
            agree = [m["meta_action_agreement"] for m in members]
            collided = np.mean([m["collision_rate"] for m in members])
            sr, rc = ([group[c], *group["ci"][c]] for c in ("SR", "RC"))
            print(
                f"| {label} | {group['town']} | {group['seeds']} | {sr[0]:.2f} [{sr[1]:.2f}, {sr[2]:.2f}] "
                f"| {rc[0]:.2f} [{rc[1]:.2f}, {rc[2]:.2f}] | {collided:.2f} "
                f"| {' / '.join(f'{a:.2f}' for a in agree)} | {np.mean(agree):.2f} |"
            )


if __name__ == "__main__":
    main(sys.argv[1:])
