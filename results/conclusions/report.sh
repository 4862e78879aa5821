#!/usr/bin/env bash
# The conclusions experiment's report (results/conclusions/report/), from the small files collect.sh keeps
# in results/conclusions/data: the main rows (every finished block of 5 seeds: seen and unseen towns with
# their regular traffic, the unseen town with matched traffic, the held-out pool) and the 10x-budget
# runs under the label `10x` (their training curves with seed bands are Fig. 4). rliable's statistics
# treat each town as a task and each run's SR there as its score, so the full report's "pooled" row pools
# every town it holds; OUT-heldout/ holds the held-out evaluations alone, whose pooled row is the pool's.
set -eu
cd "$(dirname "$0")/../.."
DATA=${DATA:-results/conclusions/data}
OUT=${OUT:-results/conclusions/report}
sources=() heldout=()
for block in "$DATA"/seeds*/; do
  [ -f "$block/sweep.json" ] || continue
  name=$(basename "$block")
  sources+=("$block")
  for kind in matched heldout; do
    [ -d "$DATA/evals/$name/$kind" ] && sources+=("$DATA/evals/$name/$kind")
  done
  [ -d "$DATA/evals/$name/heldout" ] && heldout+=("$DATA/evals/$name/heldout")
done
if [ -f "$DATA/long/sweep.json" ]; then
  sources+=("10x=$DATA/long")
  for kind in matched heldout; do
    [ -d "$DATA/evals/long/$kind" ] && sources+=("10x=$DATA/evals/long/$kind")
  done
fi
[ ${#sources[@]} -gt 0 ] || { echo "report: no finished block in $DATA" >&2; exit 1; }
export MUJOCO_GL=${MUJOCO_GL:-egl}
.venv/bin/python -m cli.main report "${sources[@]}" --out "$OUT" --title "covlm-mj: conclusions (issue #38)" \
  --videos 0
[ ${#heldout[@]} -eq 0 ] || .venv/bin/python -m cli.main report "${heldout[@]}" --out "$OUT-heldout" \
  --title "covlm-mj: conclusions, the held-out pool (issue #38)" --videos 0
