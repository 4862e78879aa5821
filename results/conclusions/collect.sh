#!/usr/bin/env bash
# Keeps the conclusions experiment's results in git: copies the small files of runs/conclusions (not in
# git) into results/conclusions/data/, in the same layout: each sweep's sweep.json, metrics and
# episodes.csv, each job's done.json, config.yaml, provenance.json, training episodes.csv and eval tables,
# each extra evaluation's tables. Policies, checkpoints, dialogue logs and videos stay out (~3 MB a policy,
# 75 policies). run.sh calls it after every stage; running it again copies what changed.
set -eu
cd "$(dirname "$0")/../.."
SRC=${SRC:-runs/conclusions}
DST=${DST:-results/conclusions/data}
[ -d "$SRC" ] || exit 0
SRC=$(cd "$SRC" && pwd) && mkdir -p "$DST" && DST=$(cd "$DST" && pwd)
(cd "$SRC" && find . -path ./code -prune -o -type f \
  \( -name sweep.json -o -name metrics.json -o -name metrics.md -o -name episodes.csv -o -name done.json \
     -o -name config.yaml -o -name provenance.json -o -name rliable.json -o -name 'seeds*.log' \
     -o -name 'long.log' \) -print) |
  while read -r f; do
    mkdir -p "$DST/$(dirname "$f")" && cmp -s "$SRC/$f" "$DST/$f" || cp "$SRC/$f" "$DST/$f"
  done
echo "collect: $DST holds $(find "$DST" -type f | wc -l) files ($(du -sh "$DST" | cut -f1))"
