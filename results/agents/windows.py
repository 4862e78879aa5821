"""Training episodes of a run, in windows of 5k steps: `python results/agents/windows.py RUN/episodes.csv`.

Per window: episodes that ended in it, mean route completion, success rate, mean speed (km/h) and how they
ended. The tables of results/README.md §4.6 are this script's output.
"""

import collections
import csv
import sys

WINDOW = 5000
METRICS = ("route_completion", "success", "speed_mean")


def main(path: str) -> None:
    rows = list(csv.DictReader(open(path)))
    windows = collections.defaultdict(list)
    for r in rows:
        windows[int(r["timesteps"]) // WINDOW].append(r)
    print("| steps | episodes | RC | success | speed | endings |")
    print("|---|---|---|---|---|---|")
    for k in sorted(windows):
        rs = windows[k]
        n = len(rs)
        rc, success, speed = (sum(float(r[key]) for r in rs) / n for key in METRICS)
        ends = collections.Counter(r["termination_reason"] for r in rs)
        label = f"{k * WINDOW // 1000}-{(k + 1) * WINDOW // 1000}k"
        ends_s = ", ".join(f"{e} {c}" for e, c in ends.most_common())
        print(f"| {label} | {n} | {rc:.2f} | {success:.2f} | {speed:.1f} | {ends_s} |")


if __name__ == "__main__":
    main(sys.argv[1])
