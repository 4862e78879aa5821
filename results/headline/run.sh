#!/usr/bin/env bash
# Issue #17's headline experiment: COVLM-RL against RL and M-RL on CARLA's Town02 (seen, training) and
# Town03 (unseen), with ablations and the held-out towns. Every stage is a `covlm sweep` (finished jobs are
# skipped, checkpoints resume) or an eval that is skipped once its metrics.json exists: run the script
# again to continue after a stop. Training code is pinned in a git worktree (runs/exp17/code, the commit in
# runs/exp17/COMMIT); the extra evaluations use a second one (runs/exp17/eval-code, EVAL_COMMIT).
#   main:      rl, mrl, covlm (seg reasoner), seeds 0-2, 50k steps, fast preset (lambda 1.0, chosen on the
#              validation routes, results/README.md §4.9), deterministic eval on 50 v2 routes per town;
#              main-extra: seeds 3-4 of rl and covlm, whose intervals overlapped after three seeds
#   ablations: covlm with lambda 0 | no route hint | learned VLM (hf, results/vlm/model) | no plan
#              embedding | N = 5 | N = 20 | text prototypes | action prototypes; 3 seeds each
#   evals-*:   expert and the main rows on seen and unseen again (collision classes, 2 videos each), on
#              the held-out towns (20 per town), in dense traffic (20 per town) and in each critical-object
#              scenario on the unseen town (20 each)
# STAGES picks and orders them (default ORDER: the issue's priority, with the main rows' seen/unseen
# re-evaluation right after them: it gives the collision classes and the report's videos; evals-main runs
# again after main-extra for its new models, the finished evaluations being skipped).
set -u
cd "$(dirname "$0")/../.."
ROOT=$PWD
export MUJOCO_GL=egl
OUT=$ROOT/runs/exp17
mkdir -p "$OUT"
COMMIT=${COMMIT:-$(cat "$OUT/COMMIT" 2>/dev/null || git rev-parse HEAD)}
echo "$COMMIT" > "$OUT/COMMIT"
[ -d "$OUT/code" ] || git worktree add -q --detach "$OUT/code" "$COMMIT"
EVAL_COMMIT=${EVAL_COMMIT:-$(cat "$OUT/EVAL_COMMIT" 2>/dev/null || git rev-parse HEAD)}
echo "$EVAL_COMMIT" > "$OUT/EVAL_COMMIT"
[ -d "$OUT/eval-code" ] || git worktree add -q --detach "$OUT/eval-code" "$EVAL_COMMIT"
run_in() { local wt=$1; shift; (cd "$wt" && PYTHONPATH=$wt /usr/bin/time -f "%e s wall" "$ROOT/.venv/bin/python" -m cli.main "$@"); }
# One job at a time: the fast preset's 4 subprocess envs fill both cores.
SWEEP=(--timesteps 50000 --episodes 50 --train-town carla_town02 --towns carla_town02,carla_town03
       --cpus-per-job 2 --parallel 1)
ablation() {  # NAME SET...: a 3-seed covlm sweep with these config values
  local name=$1; shift
  run_in "$OUT/code" sweep --methods covlm --seeds 0-2 "${SWEEP[@]}" "$@" --out "$OUT/$name"
}
evaluate() {  # OUT_DIR ARGS...: one `covlm eval`, skipped when done
  local dir=$1; shift
  [ -f "$dir/metrics.json" ] || run_in "$OUT/eval-code" eval "$@" --workers 2 --out "$dir"
}
MODELS() {  # the expert and every finished main-row model
  echo expert
  for d in "$OUT"/main/runs/{rl,mrl,covlm}-seed{0,1,2} "$OUT"/main-extra/runs/{rl,covlm}-seed{3,4}; do
    if [ -f "$d/done.json" ]; then echo "$d"; fi
  done
}
ORDER="main evals-main main-extra evals-main lambda-0 no-route-hint learned evals-heldout evals-conditions no-embedding n5 n20 text action"
for stage in ${STAGES:-$ORDER}; do
  case $stage in
    main) run_in "$OUT/code" sweep --methods covlm,rl,mrl --seeds 0-2 "${SWEEP[@]}" --out "$OUT/main" || exit $? ;;
    # the issue's "5 seeds where the intervals still overlap": RL's seeds 0.60 / 0.00 / 0.78 on the seen town
    main-extra) run_in "$OUT/code" sweep --methods covlm,rl --seeds 3-4 "${SWEEP[@]}" --out "$OUT/main-extra" || exit $? ;;
    lambda-0) ablation lambda-0 --set consistency.coef=0 || exit $? ;;
    no-route-hint) ablation no-route-hint --set guidance.route_hint=false || exit $? ;;
    learned) ablation learned --set guidance.backend=hf --set "guidance.model=$OUT/code/results/vlm/model" || exit $? ;;
    no-embedding) ablation no-embedding --set guidance.plan_embedding=false || exit $? ;;
    n5) ablation n5 --set guidance.every_n_steps=5 || exit $? ;;
    n20) ablation n20 --set guidance.every_n_steps=20 || exit $? ;;
    text) ablation text --set consistency.prototypes=text || exit $? ;;
    action) ablation action --set consistency.prototypes=action || exit $? ;;
    # seen and unseen again with the eval code (the sweep's own eval predates collision classes and
    # videos; deterministic, so the same episodes), two episodes recorded for the report
    evals-main) for m in $(MODELS); do
        evaluate "$OUT/evals/$(basename "$m")/main" --model "$m" --town carla_town02 --town carla_town03 \
          --episodes 50 --video-episodes 0,1 || exit $?
      done ;;
    evals-heldout) for m in $(MODELS); do
        evaluate "$OUT/evals/$(basename "$m")/heldout" --model "$m" --town heldout --episodes 20 || exit $?
      done ;;
    evals-conditions) for m in $(MODELS); do
        name=$(basename "$m")
        evaluate "$OUT/evals/$name/dense" --model "$m" --town carla_town02 --town carla_town03 --density dense \
          --episodes 20 || exit $?
        for s in cut_in pedestrian_stepping_out stopped_vehicle oncoming_turn construction; do
          evaluate "$OUT/evals/$name/$s" --model "$m" --town carla_town03 --scenario $s --episodes 20 || exit $?
        done
      done ;;
    *) echo "unknown stage $stage"; exit 2 ;;
  esac
done
