#!/usr/bin/env bash
# Copy the small files of results/plans' runs (runs/plans is not in git) into results/plans/data/: per arm
# its sweep.json, per run its config, provenance, guidance, done.json, training episodes and the eval
# routes' metrics and episodes, and the stopped-car (stopped/) and validation evaluations' metrics and
# episodes. Policies and dialogues stay out (MBs each). Run from anywhere; SRC / DST override the folders.
set -eu
cd "$(dirname "$0")/../.."
SRC=${SRC:-runs/plans} DST=${DST:-results/plans/data}
copy() {  # FROM TO FILES...: the files of FROM that exist, into TO
  local from=$1 to=$2 f; shift 2
  for f in "$@"; do
    [ -f "$from/$f" ] && mkdir -p "$(dirname "$to/$f")" && cp "$from/$f" "$to/$f"
  done
  return 0
}
for arm in "$SRC"/v[0-9]*/; do
  arm=$(basename "$arm")
  copy "$SRC/$arm" "$DST/$arm" sweep.json
  for run in "$SRC/$arm"/runs/*/; do
    copy "$run" "$DST/$arm/runs/$(basename "$run")" config.yaml provenance.json guidance.json done.json \
      episodes.csv eval/metrics.json eval/metrics.md eval/episodes.csv
  done
done
for split in stopped validation valstopped; do
  for run in "$SRC/$split"/*/*/; do
    [ -d "$run" ] || continue
    rel=${run#"$SRC/"}
    copy "$run" "$DST/$rel" metrics.json metrics.md episodes.csv
  done
done
echo "collect: $DST holds $(find "$DST" -type f | wc -l) files ($(du -sh "$DST" | cut -f1))"
