"""Training episodes of a run, in windows of 5k steps: `python results/agents/windows.py RUN/episodes.csv`.

Per window: episodes that ended in it, mean route completion, success rate, mean speed (km/h) and how they
ended. The tables of results/README.md §4.6 are this script's output. With `--span 20000 40000 CSV...` it
prints instead, per file, the success rate of the episodes that ended in [20000, 40000) steps (§4.9).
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


def span(start: int, end: int, paths: list[str]) -> None:
    for path in paths:
        rows = [r for r in csv.DictReader(open(path)) if start <= int(r["timesteps"]) < end]
        rate = sum(float(r["success"]) for r in rows) / len(rows) if rows else float("nan")
        print(f"{path}: {len(rows)} episodes in {start}-{end} steps, success {rate:.2f}")


if __name__ == "__main__":
    if sys.argv[1] == "--span":
        span(int(sys.argv[2]), int(sys.argv[3]), sys.argv[4:])
    else:
        main(sys.argv[1])
