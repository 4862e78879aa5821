#!/usr/bin/env bash
# Evaluates the nine runs of train.sh on the seen and unseen towns (the first EPISODES fixed eval routes of
# assets/eval_routes/, deterministic policies, seeds disjoint from training) with the same pinned code,
# and writes the tables, Fig. 5 bars and per-episode logs into results/experiment/eval/.
set -u
cd "$(dirname "$0")/../.."
ROOT=$PWD
export MUJOCO_GL=egl LP_NUM_THREADS=0
WT=$ROOT/runs/experiment/code
EPISODES=${EPISODES:-50}
models=()
for m in rl mrl covlm; do for s in 0 1 2; do models+=(--model "$ROOT/runs/experiment/$m-seed$s"); done; done
cd "$WT" && PYTHONPATH=$WT /usr/bin/time -f "%e s wall" "$ROOT/.venv/bin/python" -m cli.main eval "${models[@]}" \
  --town seen --town unseen --episodes "$EPISODES" --workers "${WORKERS:-2}" --out "$ROOT/results/experiment/eval"
