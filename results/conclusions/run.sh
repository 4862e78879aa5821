#!/usr/bin/env bash
# Issue #38's conclusions experiment: COVLM-RL, RL and M-RL with 20 seeds each at the main rows' budget
# (50k steps, fast preset, Town02), and 5 seeds each at 10x that budget; every policy evaluated on the 50
# eval routes of the seen and the unseen town (the sweep), on the unseen town with traffic matched to the
# seen town's per lane-km (`--density matched`; the seen town's matched traffic is its regular one), and
# on the held-out pool (20 routes per town). Stages, in ORDER, each resumable: a `covlm sweep` skips its
# finished jobs and resumes checkpoints, an evaluation is skipped once its metrics.json exists; run the
# script again to go on after a stop. Seeds run in blocks of 5, one seed at a time: its three jobs, then
# their matched-traffic and held-out evaluations, then collect.sh and a commit of data/ (COMMIT_DATA=0:
# none), so that a lost machine (runs/ is not in git) loses at most the seed in progress. A job whose
# files are all in data/ (done.json, eval tables, both extra evaluations) is restored into runs/ from
# there and skipped; its policy is not needed again.
# Code pinned in a git worktree (runs/conclusions/code at COMMIT). Working files: runs/conclusions/ (not in
# git); collect.sh copies the small files (sweep.json, metrics, episodes.csv, configs, done.json) into
# results/conclusions/data/ after each stage. Wall time per job: each sweep.json; per evaluation: the log.
# A smoke test of the pipeline (minutes): OUT=/tmp/c DATA=/tmp/c-data STEPS=1024 LONG_STEPS=1024 EPISODES=2
# HELDOUT_EPISODES=1 STAGES="seeds00-00 long" bash results/conclusions/run.sh  (LONG_SEEDS=0-0)
set -u
cd "$(dirname "$0")/../.."
ROOT=$PWD
COMMIT=${COMMIT:-HEAD}
OUT=${OUT:-$ROOT/runs/conclusions}
DATA=${DATA:-$ROOT/results/conclusions/data}
STEPS=${STEPS:-50000} LONG_STEPS=${LONG_STEPS:-500000} LONG_SEEDS=${LONG_SEEDS:-0-4}
EPISODES=${EPISODES:-50} HELDOUT_EPISODES=${HELDOUT_EPISODES:-20}
CODE=$OUT/code
export MUJOCO_GL=egl
mkdir -p "$OUT"
if [ ! -d "$CODE" ]; then
  git worktree add -q --detach "$CODE" "$(git rev-parse "$COMMIT")" || exit 1
fi
echo "conclusions: code at $(git -C "$CODE" rev-parse --short HEAD)"
run_in() { (cd "$CODE" && PYTHONPATH=$CODE COVLM_TOWNS_PATH=$CODE/assets/towns \
  /usr/bin/time -f "%e s wall" "$ROOT/.venv/bin/python" -m cli.main "$@"); }
collect() { SRC=$OUT DST=$DATA bash "$ROOT/results/conclusions/collect.sh"; }
commit_data() {  # MESSAGE: commit data/ alone (retried: another commit may hold git's index lock)
  [ "${COMMIT_DATA:-1}" = 1 ] || return 0
  local i
  for i in 1 2 3 4 5; do
    git -C "$ROOT" add -A "$DATA" && { git -C "$ROOT" diff --cached --quiet -- "$DATA" ||
      git -C "$ROOT" commit -q -m "results/conclusions: $1 (#38)" -- "$DATA"; } && return 0
    sleep 10
  done
  echo "conclusions: could not commit $DATA ($1)" >&2
}
restore() {  # NAME SEED: copy back from data/ every job of that seed whose results are all there
  local name=$1 seed=$2 job j
  for job in "$DATA/$name"/runs/*-seed"$seed"; do
    j=$(basename "$job")
    [ -f "$job/done.json" ] && [ -f "$DATA/evals/$name/matched/$j/metrics.json" ] &&
      [ -f "$DATA/evals/$name/heldout/$j/metrics.json" ] || continue
    [ -f "$OUT/$name/runs/$j/done.json" ] && continue
    mkdir -p "$OUT/$name/runs" "$OUT/evals/$name/matched" "$OUT/evals/$name/heldout"
    cp -r "$job" "$OUT/$name/runs/$j"
    cp -r "$DATA/evals/$name/matched/$j" "$OUT/evals/$name/matched/$j"
    cp -r "$DATA/evals/$name/heldout/$j" "$OUT/evals/$name/heldout/$j"
    echo "conclusions: $name/$j restored from $DATA (done)"
  done
}
# one job at a time: the fast preset's 4 subprocess envs fill both cores
SWEEP=(--methods covlm,rl,mrl --episodes "$EPISODES" --train-town carla_town02 --towns carla_town02,carla_town03
       --preset fast --cpus-per-job 2 --parallel 1)
sweep() {  # NAME ARGS...: a `covlm sweep` into runs/conclusions/NAME
  local name=$1; shift
  run_in sweep "${SWEEP[@]}" "$@" --out "$OUT/$name" >> "$OUT/$name.log" 2>&1
  local rc=$?; collect; return $rc
}
evaluate() {  # OUT_DIR ARGS...: one `covlm eval`, skipped when done
  local dir=$1; shift
  [ -f "$dir/metrics.json" ] && return 0
  mkdir -p "$(dirname "$dir")"
  run_in eval "$@" --workers 2 --out "$dir" >> "$dir.log" 2>&1
}
evals() {  # NAME SEED: the matched-traffic and held-out evaluations of that seed's finished policies
  local name=$1 run
  for run in "$OUT/$name"/runs/*-seed"$2"; do
    [ -f "$run/done.json" ] || continue
    evaluate "$OUT/evals/$name/matched/$(basename "$run")" --model "$run" --town carla_town03 \
      --density matched --episodes "$EPISODES" || return $?
    evaluate "$OUT/evals/$name/heldout/$(basename "$run")" --model "$run" --town heldout \
      --episodes "$HELDOUT_EPISODES" || return $?
  done
  collect
}
block() {  # NAME STEPS FIRST LAST: seed by seed, then the block's tables (every job skipped)
  local name=$1 steps=$2 first=$3 last=$4 seed
  for ((seed = first; seed <= last; seed++)); do
    restore "$name" "$seed"
    sweep "$name" --timesteps "$steps" --seeds "$seed" || return $?
    evals "$name" "$seed" || return $?
    commit_data "$name seed $seed: trained, evaluated (sweep, matched traffic, held-out pool)"
  done
  sweep "$name" --timesteps "$steps" --seeds "$first-$last" || return $?
  commit_data "$name: the block's tables"
}
ORDER="seeds00-04 seeds05-09 seeds10-14 seeds15-19 long"
for stage in ${STAGES:-$ORDER}; do
  case $stage in
    seeds*) block "$stage" "$STEPS" $((10#${stage:5:2})) $((10#${stage:8:2})) || exit $? ;;
    # 10x the budget: do RL's failed seeds recover, and where does each method plateau?
    long) block long "$LONG_STEPS" "${LONG_SEEDS%-*}" "${LONG_SEEDS#*-}" || exit $? ;;
    *) echo "unknown stage $stage; known: $ORDER" >&2; exit 2 ;;
  esac
done
