#!/usr/bin/env bash
# Camera-free env steps/s (seen town, regular traffic, pure pursuit) and six-view 256 x 128 panorama ms of an
# older commit against a newer one with traffic lights on (auto) and off, alternated in one run (this
# machine's speed drifts: compare only within a run). Each commit runs from a git worktree in /tmp with its
# own towns (COVLM_TOWNS_PATH) and this checkout's .venv.
#   MUJOCO_GL=egl bash benchmarks/lights_before_after.sh ba2867b HEAD [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD BEFORE=$1 AFTER=${2:-HEAD} ROUNDS=${3:-3}
export MUJOCO_GL=${MUJOCO_GL:-egl}
PROBE=$(mktemp --suffix=.py)
trap 'rm -f "$PROBE"' EXIT
cat > "$PROBE" <<'PY'
import dataclasses
import sys
import time

if __name__ == "__main__":
    from covlm_mj.bench.env import env_rate, make_env

    code, r, lights = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    env = make_env("seen", "regular")
    if lights != "default":
        from covlm_mj.env.driving_env import DrivingEnv
        from covlm_mj.sim.traffic.config import TrafficConfig

        env = DrivingEnv(dataclasses.replace(env.cfg, traffic=TrafficConfig(lights=lights)))
    env_rate(env, 300, 0)
    rate = env_rate(env, 3000, 100 * r)
    env.reset(seed=1)
    for _ in range(30):
        env.step([0.3, 0.0])
    env.views(256, 128)
    t0 = time.perf_counter()
    for _ in range(40):
        env.views(256, 128)
    print(code, lights, "env steps/s", round(rate), "panorama ms", round(1000 * (time.perf_counter() - t0) / 40, 2))
PY
worktree() { local wt=/tmp/covlm-ab-$1; [ -d "$wt" ] || git worktree add -q --detach "$wt" "$1"; echo "$wt"; }
run() {  # WORKTREE ROUND LIGHTS
  (cd "$1" && COVLM_TOWNS_PATH=$1/assets/towns PYTHONPATH=$1 "$ROOT/.venv/bin/python" "$PROBE" "$(git -C "$1" rev-parse --short HEAD)" "$2" "$3")
}
OLD=$(worktree "$(git rev-parse --short "$BEFORE")") NEW=$(worktree "$(git rev-parse --short "$AFTER")")
for r in $(seq "$ROUNDS"); do
  run "$OLD" "$r" default
  run "$NEW" "$r" auto
  run "$NEW" "$r" off
done
