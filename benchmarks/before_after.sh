#!/usr/bin/env bash
# Env and training steps/s of an older commit against the checkout, alternated in one run (this machine's
# speed drifts by up to 2x within minutes: compare only within a run). The older code runs from a git
# worktree in /tmp with its own towns and this checkout's .venv.
#   MUJOCO_GL=egl bash benchmarks/before_after.sh ad0a019 [ROUNDS] [--env-only]
# Prints per round and code: the mj_step floor (substeps/s), camera-free world-steps/s (seen town, regular
# traffic, pure pursuit whose own time is not counted) of the single env and of K = 16 worlds in one
# process (SB3's VecEnv interface, physics on the default threads) with its overhead over the floor,
# covlm-mode env steps/s (one env, seg guidance), and unless --env-only training steps/s, collect steps/s
# and update seconds per method (the fast preset's 4 envs, one 1024-step rollout and its update, twice).
set -euo pipefail
cd "$(dirname "$0")/.."
BEFORE=$1 ROUNDS=${2:-2} ENV_ONLY=${3:-}
WT=/tmp/covlm-before-$BEFORE
[ -d "$WT" ] || git worktree add -q --detach "$WT" "$BEFORE"
export MUJOCO_GL=${MUJOCO_GL:-egl}
PROBE=$(mktemp --suffix=.py)  # a file, not stdin: forkserver workers re-import the main module
trap 'rm -f "$PROBE"' EXIT
cat > "$PROBE" <<'PY'
import sys

if __name__ == "__main__":
    from covlm_mj.bench.env import env_rate, guided_rate, make_env, overhead_ratio, physics_rate, vec_rate

    code, r, env_only = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "--env-only"
    env = make_env("seen", "regular")
    env_rate(env, 300, 0)
    floor = physics_rate(env, 20000)
    single = env_rate(env, 3000, 100 * r)
    try:
        from covlm_mj.bench.batched import batched

        k16 = vec_rate(batched("seen", 16), 200, 100 * r)
        batch = f" K=16 {k16:.0f} overhead {overhead_ratio(k16, floor, env.world.substeps, 0.0):.2f}"
    except ImportError:  # code from before the batched simulator
        batch = ""
    print(code, f"floor {floor:.0f} env {single:.0f}{batch}", "covlm env", round(guided_rate("seen", 1000, 100 * r)))
    if env_only:
        sys.exit(0)
    from covlm_mj.bench.train import training_rate

    for method in ("covlm", "rl", "mrl"):
        t = training_rate(method, 4, 256, repeats=2)
        print(code, method, t["train_steps_per_s"]["median"], "collect", t["collect_steps_per_s"], "update", t["update_s"])
PY
ROOT=$PWD
for r in $(seq "$ROUNDS"); do
  for code in "$WT" "$ROOT"; do
    (cd "$code" && PYTHONPATH=$code COVLM_TOWNS_PATH=$code/assets/towns \
      "$ROOT/.venv/bin/python" "$PROBE" "$code" "$r" "${ENV_ONLY:-all}" 2>/dev/null)
  done
done
