#!/usr/bin/env bash
# The experiment of results/README.md: rl, mrl and covlm x seeds 0-2 on the seen town, fast preset,
# 50k environment steps each, two trainings at a time on this 2-core machine. All runs use the code of
# one commit (COMMIT, default the one recorded in runs/experiment/COMMIT), checked out in a git worktree,
# so that later edits of the working tree cannot leak into a running experiment. Run dirs:
# runs/experiment/<method>-seed<k>/; a run with a model.zip is finished and is not rerun.
set -u
cd "$(dirname "$0")/../.."
ROOT=$PWD
export MUJOCO_GL=egl STEPS=${STEPS:-50000}
mkdir -p runs/experiment
COMMIT=${COMMIT:-$(cat runs/experiment/COMMIT 2>/dev/null || git rev-parse HEAD)}
echo "$COMMIT" > runs/experiment/COMMIT
WT=$ROOT/runs/experiment/code
[ -d "$WT" ] || git worktree add -q --detach "$WT" "$COMMIT"
export WT ROOT
one() {  # method seed
  local dir=$ROOT/runs/experiment/$1-seed$2
  [ -f "$dir/model.zip" ] && return 0
  (cd "$WT" && PYTHONPATH=$WT /usr/bin/time -f "%e s wall, %M kB max RSS" "$ROOT/.venv/bin/python" -m cli.main \
    train --method "$1" --seed "$2" --town seen --timesteps "$STEPS" --preset fast --run-dir "$dir") \
    > "$ROOT/runs/experiment/$1-seed$2.log" 2>&1
}
export -f one
# the slow image-based methods first, so the pairs stay balanced
JOBS=${JOBS:-"rl 0,mrl 0,rl 1,mrl 1,rl 2,mrl 2,covlm 0,covlm 1,covlm 2"}
tr ',' '\n' <<< "$JOBS" | xargs -P 2 -L 1 bash -c 'one $0 $1'
