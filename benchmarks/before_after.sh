#!/usr/bin/env bash
# Env and training steps/s of an older commit against the checkout, alternated in one run (this machine's
# speed drifts by up to 2x within minutes: compare only within a run). The older code runs from a git
# worktree in /tmp with this checkout's .venv.
#   MUJOCO_GL=egl bash benchmarks/before_after.sh ad0a019 [ROUNDS]
# Prints per round and code: camera-free env steps/s (seen town, regular traffic), covlm-mode env steps/s
# (one env, seg guidance), and training steps/s, collect steps/s and update seconds per method (the fast
# preset's 4 envs, one 1024-step rollout and its update, twice).
set -euo pipefail
cd "$(dirname "$0")/.."
BEFORE=$1 ROUNDS=${2:-2}
WT=/tmp/covlm-before-$BEFORE
[ -d "$WT" ] || git worktree add -q --detach "$WT" "$BEFORE"
export MUJOCO_GL=${MUJOCO_GL:-egl}
PROBE=$(mktemp --suffix=.py)  # a file, not stdin: forkserver workers re-import the main module
trap 'rm -f "$PROBE"' EXIT
cat > "$PROBE" <<'PY'
import sys

if __name__ == "__main__":
    from covlm_mj.bench.env import env_rate, guided_rate, make_env
    from covlm_mj.bench.train import training_rate

    code, r = sys.argv[1], int(sys.argv[2])
    env = make_env("seen", "regular")
    env_rate(env, 300, 0)
    print(code, "env", round(env_rate(env, 3000, 100 * r)), "covlm env", round(guided_rate("seen", 1000, 100 * r)))
    for method in ("covlm", "rl", "mrl"):
        t = training_rate(method, 4, 256, repeats=2)
        print(code, method, t["train_steps_per_s"]["median"], "collect", t["collect_steps_per_s"], "update", t["update_s"])
PY
ROOT=$PWD
for r in $(seq "$ROUNDS"); do
  for code in "$WT" "$ROOT"; do
    (cd "$code" && PYTHONPATH=$code "$ROOT/.venv/bin/python" "$PROBE" "$code" "$r" 2>/dev/null)
  done
done
