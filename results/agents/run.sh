#!/usr/bin/env bash
# Issue #14's learning runs (results/README.md §4.6-4.8), all from the code of one commit checked out in a
# git worktree (COMMIT, default the one in runs/agents/COMMIT), so later edits cannot leak in. Every stage
# is a `covlm sweep` or skips finished work: run the script again to continue after a stop.
#   stage main:    COVLM-RL and RL, fast preset, seeds 0-2, 50k steps, deterministic eval on 20 v2 routes
#                  per town (town02 and town03: the seen and unseen aliases until 2026-12-18)
#   stage sampled: the same COVLM-RL runs evaluated with a sampled policy (--stochastic)
#   stage encoder: RL with the old one-hot encoder and one env (env.seg_cell=1, run.n_envs=1,
#                  ppo.n_steps=1024), seed 0, for the learning curves at equal steps
#   stage lambda:  COVLM-RL lambda 0, 0.5, 1.0 (0.1 is stage main), and the no-route-hint ablation at
#                  lambda 1.0, seeds 0-2
set -u
cd "$(dirname "$0")/../.."
ROOT=$PWD
export MUJOCO_GL=egl
OUT=$ROOT/runs/agents
mkdir -p "$OUT"
COMMIT=${COMMIT:-$(cat "$OUT/COMMIT" 2>/dev/null || git rev-parse HEAD)}
echo "$COMMIT" > "$OUT/COMMIT"
WT=$OUT/code
[ -d "$WT" ] || git worktree add -q --detach "$WT" "$COMMIT"
covlm() { (cd "$WT" && PYTHONPATH=$WT /usr/bin/time -f "%e s wall" "$ROOT/.venv/bin/python" -m cli.main "$@"); }
# One job at a time: each trains with the fast preset's 4 subprocess envs, which fill both cores (two jobs
# at once ran 120 steps/s in all against 164 for one alone).
SWEEP=(--timesteps 50000 --episodes 20 --train-town town02 --towns town02,town03 --cpus-per-job 2 --parallel 1)
for stage in ${STAGES:-main sampled encoder lambda}; do
  case $stage in
    main) covlm sweep --methods covlm,rl --seeds 0-2 "${SWEEP[@]}" --out "$OUT/main" || exit $? ;;
    sampled)
      for k in 0 1 2; do
        d=$OUT/main/runs/covlm-seed$k
        [ -f "$d/eval-sampled/metrics.json" ] || covlm eval --model "$d" --town town02 --town town03 \
          --episodes 20 --stochastic --workers 2 --out "$d/eval-sampled" || exit $?
      done ;;
    encoder)
      d=$OUT/rl-onehot-seed0
      [ -f "$d/model.zip" ] || covlm train --method rl --seed 0 --timesteps 50000 --run-dir "$d" \
        --set env.seg_cell=1 --set run.n_envs=1 --set ppo.n_steps=1024 || exit $? ;;
    lambda)
      for lam in 0 0.5 1.0; do
        covlm sweep --methods covlm --seeds 0-2 "${SWEEP[@]}" --set consistency.coef=$lam --out "$OUT/lambda-$lam" || exit $?
      done
      covlm sweep --methods covlm --seeds 0-2 "${SWEEP[@]}" --set consistency.coef=1.0 --set guidance.route_hint=false \
        --out "$OUT/no-route-hint-1.0" ;;
  esac
done
