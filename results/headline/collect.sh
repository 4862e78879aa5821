#!/usr/bin/env bash
# Keeps the headline experiment's results in git: copies the small files of runs/exp17 (not in git) into
# results/headline/data/, in the same layout (each sweep's sweep.json, metrics.json / .md and episodes.csv,
# each job's done.json, config.yaml, training episodes.csv and eval/ tables, each extra evaluation's tables
# and video timelines), and exports every finished main-row policy (stages main, main-extra) into
# results/headline/models/ (`covlm export`, ~3 MB each), and those of the variants no-route-hint,
# reasoner2, scenario-mix, seg-image-mix and seg-image-mix-l3 into variant-models/STAGE/. Dialogue logs, checkpoints and videos stay out.
# run.sh calls it after every job; running it again copies what changed.
set -eu
cd "$(dirname "$0")/../.."
ROOT=$PWD
SRC=runs/exp17
DST=results/headline/data
[ -d "$SRC" ] || exit 0
(cd "$SRC" && find . \( -path ./code -o -path ./code-v2 -o -path ./eval-code \) -prune -o -type f \
  \( -name sweep.json -o -name metrics.json -o -name metrics.md -o -name episodes.csv -o -name done.json \
     -o -name config.yaml -o -name '*.timeline.json' -o -name provenance.json \) -print) |
  while read -r f; do
    mkdir -p "$DST/$(dirname "$f")" && cmp -s "$SRC/$f" "$DST/$f" || cp "$SRC/$f" "$DST/$f"
  done
# the main rows as models/RUN; the variants that may become the default as variant-models/STAGE/RUN
# (apart, so that the report, which reads models/, does not take them for main-row runs)
for run in "$SRC"/{main,main-extra,no-route-hint,reasoner2,scenario-mix,seg-image-mix,seg-image-mix-l3}/runs/*; do
  [ -f "$run/done.json" ] && [ -f "$run/model.zip" ] || continue
  stage=$(basename "$(dirname "$(dirname "$run")")")
  case $stage in main|main-extra) dest=results/headline/models/$(basename "$run") ;;
    *) dest=results/headline/variant-models/$stage/$(basename "$run") ;; esac
  code=$SRC/eval-code; [ "$stage" = reasoner2 ] && code=$SRC/code-v2  # the code that knows its config
  [ -f "$dest/model.zip" ] || (cd "$code" && PYTHONPATH=. "$ROOT/.venv/bin/python" -m cli.main export \
    "$ROOT/$run" --out "$ROOT/$dest" >/dev/null) || echo "collect: export of $run failed"
done
echo "collect: $DST holds $(find "$DST" -type f | wc -l) files ($(du -sh "$DST" | cut -f1))"
