cd /work/main
for s in 0 1 2; do
  out=/work/main/runs/exp17/v2-stopped/covlm-seed$s
  [ -f $out/metrics.json ] && continue
  (cd runs/exp17/code-v2 && PYTHONPATH=. nice -n 5 /usr/bin/time -f "%e s wall" /work/main/.venv/bin/python -m cli.main eval \
    --model /work/main/results/headline/variant-models/reasoner2/covlm-seed$s --town carla_town03 --scenario stopped_vehicle \
    --episodes 20 --workers 2 --out $out)
done
