#!/usr/bin/env bash
# The experiment of results/README.md: rl, mrl and covlm x seeds 0-2 on the seen town, fast preset,
# 50k environment steps each, two trainings at a time on this 2-core machine. Run dirs: runs/experiment/.
set -u
cd "$(dirname "$0")/../.."
export MUJOCO_GL=egl
STEPS=${STEPS:-50000}
mkdir -p runs/experiment
git rev-parse HEAD > runs/experiment/COMMIT
one() {  # method seed
  local dir=runs/experiment/$1-seed$2
  [ -f "$dir/model.zip" ] && return 0  # finished before: not rerun
  /usr/bin/time -f "%e s wall, %M kB max RSS" .venv/bin/covlm train --method "$1" --seed "$2" --town seen \
    --timesteps "$STEPS" --preset fast --run-dir "$dir" > "runs/experiment/$1-seed$2.log" 2>&1
}
export -f one; export STEPS
# the slow image-based methods first, so the pairs stay balanced
printf '%s\n' "rl 0" "mrl 0" "rl 1" "mrl 1" "rl 2" "mrl 2" "covlm 0" "covlm 1" "covlm 2" \
  | xargs -P 2 -L 1 bash -c 'one $0 $1'
