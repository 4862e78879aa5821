#!/usr/bin/env bash
# Copies the headline experiment's small result files from runs/exp17 (not in git) into
# results/headline/data/, in the same layout: each sweep's sweep.json, metrics.json / .md and episodes.csv,
# each job's training episodes.csv and eval/ tables, and each extra evaluation's tables. Dialogue logs
# (MBs per evaluation) and models stay out (the models ship in results/headline/models/, exported).
set -eu
cd "$(dirname "$0")/../.."
SRC=runs/exp17
DST=results/headline/data
cd "$SRC"
find . -path ./code -prune -o -path ./eval-code -prune -o -type f \
  \( -name sweep.json -o -name metrics.json -o -name metrics.md -o -name episodes.csv -o -name done.json \
     -o -name config.yaml -o -name '*.timeline.json' \) -print |
  while read -r f; do mkdir -p "../../$DST/$(dirname "$f")" && cp "$f" "../../$DST/$f"; done
cd ../..
echo "copied to $DST: $(find "$DST" -type f | wc -l) files, $(du -sh "$DST" | cut -f1)"
