"""PPO training steps/s of one method, by this checkout's code or another commit's (a worktree), for
before/after figures on one machine: `training_rate(method, n_envs, 1024 // n_envs, repeats=2)`.

    MUJOCO_GL=egl python benchmarks/train_rate.py covlm 4 [--code DIR] [--set env.town=town02 ...]

`--code DIR` puts DIR (e.g. `git worktree add /tmp/wt-f6f8 f6f8e03`) first on the path; its
`training_rate` need not know `sets`. Figures in results/performance.md ("before and after issue #14").
"""

from __future__ import annotations

import argparse
import inspect
import json
import sys


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("method", choices=("rl", "mrl", "covlm"))
    parser.add_argument("n_envs", type=int)
    parser.add_argument("--code", default=None, help="a worktree of another commit to measure")
    parser.add_argument("--set", dest="sets", action="append", default=[], help="key.path=value")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    if args.code:
        sys.path.insert(0, args.code)
    import covlm_mj.bench.train as bench_train

    extra = (
        {"sets": tuple(args.sets)}
        if "sets" in inspect.signature(bench_train.training_rate).parameters
        else {}
    )
    rate = bench_train.training_rate(
        args.method, args.n_envs, 1024 // args.n_envs, repeats=args.repeats, **extra
    )
    print(json.dumps({"code": args.code or ".", "method": args.method, "n_envs": args.n_envs, **rate}))


if __name__ == "__main__":
    main()
