#!/usr/bin/env bash
# Issue #17's headline experiment: COVLM-RL against RL and M-RL on CARLA's Town02 (seen, training) and
# Town03 (unseen), with ablations and the held-out towns. Every stage is a `covlm sweep` (finished jobs are
# skipped, checkpoints resume) or an eval that is skipped once its metrics.json exists: run the script
# again to continue after a stop, on this machine or a fresh clone: each finished job's small files are
# copied into results/headline/data (and the main rows' policies exported into results/headline/models) by
# collect.sh, and restored from there. Training code is pinned in a git worktree (runs/exp17/code, COMMIT);
# the extra evaluations use a second one (runs/exp17/eval-code, EVAL_COMMIT).
#   main:      rl, mrl, covlm (seg reasoner), seeds 0-2, 50k steps, fast preset (lambda 1.0, chosen on the
#              validation routes, results/README.md §4.9), deterministic eval on 50 v2 routes per town;
#              main-extra: seeds 3-4 of rl and covlm, whose intervals overlapped after three seeds
#   ablations: covlm with lambda 0 | no route hint | learned VLM (hf: run D, then run H) | no plan
#              embedding | N = 5 | N = 20 | text prototypes | action prototypes | reasoner v2 (its corridor
#              follows the next turn and it yields at junctions: stage reasoner2, trained at V2_COMMIT);
#              rl without its image; 3 seeds each
#   select:    main, no-route-hint and reasoner2 on the seen town's validation routes: the default
#   evals-*:   expert and the main rows on seen and unseen again (collision classes and sides), on the
#              held-out towns (20 per town), in dense traffic (20 per town) and in each critical-object
#              scenario on the unseen town (20 each)
#   clips, report: a few recorded episodes, then `covlm report` of all the above into results/report/
# STAGES picks and orders them (default ORDER: the issue's priority: the main rows with seeds 3-4, the two
# ablations that tell VLM reasoning from M-RL's prior, N = 5 (guidance twice as often: does it cut the
# collisions that limit COVLM-RL's seen-town SR?), RL without its image, reasoner v2 and the choice of
# the default, then the main rows' seen/unseen re-evaluation with
# collision sides, the learned VLM, the other conditions and ablations).
set -u
cd "$(dirname "$0")/../.."
ROOT=$PWD
export MUJOCO_GL=egl
OUT=$ROOT/runs/exp17            # working files (not in git; a new machine starts without them)
DATA=$ROOT/results/headline/data     # what is kept: collect.sh copies the small files here after each
MODELS_DIR=$ROOT/results/headline/models  # stage, and exports the main rows' policies here
# The pinned code: training at 06026d0 (every training stage so far), evaluations at 178e80b (collision
# classes, sides and impact speeds, videos, provenance). A worktree left at another commit is moved.
COMMIT=${COMMIT:-06026d051eb8d09738519690f0fda96ae0d452c5}
EVAL_COMMIT=${EVAL_COMMIT:-178e80b90d09e401c67ea1469a4a9d13a14ac604}
# Stage reasoner2 trains at 2e0791c with reasoner v2 on: its corridor follows the next turn, it yields at
# junctions; what else changed since COMMIT is evaluation records, the report and the hf backend
V2_COMMIT=${V2_COMMIT:-2e0791c}
pin() {  # WORKTREE COMMIT
  [ -d "$1" ] || git worktree add -q --detach "$1" "$2"
  [ "$(git -C "$1" rev-parse HEAD)" = "$(git rev-parse "$2")" ] || git -C "$1" checkout -q --detach "$2"
}
mkdir -p "$OUT"
pin "$OUT/code" "$COMMIT"
pin "$OUT/eval-code" "$EVAL_COMMIT"
pin "$OUT/code-v2" "$V2_COMMIT"
run_in() { local wt=$1; shift; (cd "$wt" && PYTHONPATH=$wt /usr/bin/time -f "%e s wall" "$ROOT/.venv/bin/python" -m cli.main "$@"); }
collect() { bash "$ROOT/results/headline/collect.sh"; }
# One job at a time: the fast preset's 4 subprocess envs fill both cores.
SWEEP=(--timesteps 50000 --episodes 50 --train-town carla_town02 --towns carla_town02,carla_town03
       --cpus-per-job 2 --parallel 1)
finished() {  # NAME: the stage's sweep finished with every job done (its copy in results/ says so)
  local f=$DATA/$1/sweep.json
  [ -f "$f" ] && grep -q '"finished"' "$f" && ! grep -qE '"status": "(failed|interrupted|pending)"' "$f"
}
sweep() {  # NAME ARGS...: a `covlm sweep` into runs/exp17/NAME (by the code in $CODE, default the
  # training pin), its finished jobs restored from results/
  local name=$1; shift
  if finished "$name"; then echo "$name: finished (results/headline/data/$name)"; return 0; fi
  mkdir -p "$OUT/$name" && { [ ! -d "$DATA/$name" ] || cp -rn "$DATA/$name/." "$OUT/$name/"; }
  run_in "${CODE:-$OUT/code}" sweep "${SWEEP[@]}" "$@" --out "$OUT/$name"
  local rc=$?; collect; return $rc
}
ablation() {  # NAME SET...: a 3-seed covlm sweep with these config values
  local name=$1; shift
  sweep "$name" --methods covlm --seeds 0-2 "$@"
}
evaluate() {  # OUT_DIR ARGS...: one `covlm eval`, skipped when done (here or in results/)
  local dir=$1; shift
  [ -f "$dir/metrics.json" ] || [ -f "$DATA/${dir#"$OUT"/}/metrics.json" ] && return 0
  run_in "${CODE:-$OUT/eval-code}" eval "$@" --workers 2 --out "$dir"
  local rc=$?; collect; return $rc
}
variants_eval() {  # STAGE "VARIANTS" ARGS...: `covlm eval ARGS` of seeds 0-2 of each COVLM-RL variant
  # (main, no-route-hint, reasoner2) into runs/exp17/STAGE/VARIANT/covlm-seedS, each by the code it trained with
  local stage=$1 v s model code; shift
  for v in $1; do
    for s in 0 1 2; do
      model=$ROOT/results/headline/variant-models/$v/covlm-seed$s code=$OUT/eval-code
      [ "$v" = main ] && model=$MODELS_DIR/covlm-seed$s
      [ "$v" = reasoner2 ] && code=$OUT/code-v2
      CODE=$code evaluate "$OUT/$stage/$v/covlm-seed$s" --model "$model" "${@:2}" || return $?
    done
  done
}
MODELS() {  # the expert and every main-row policy exported so far
  echo expert
  for d in "$MODELS_DIR"/{rl,mrl,covlm}-seed{0,1,2,3,4}; do
    if [ -f "$d/model.zip" ]; then echo "$d"; fi
  done
}
# Recorded episodes for the report, one of each way an episode ends (picked from stage main's
# episodes.csv): RUN TOWN EPISODES VIDEO_EPISODES. Videos are not kept in git (the report copies them), so
# these small evaluations rerun on a machine that lacks them.
CLIPS=("covlm-seed0 carla_town02 5 0,4" "rl-seed1 carla_town02 6 0,5" "mrl-seed0 carla_town02 6 2,5"
       "expert carla_town03 1 0")
ABLATIONS="lambda-0:lambda0 no-route-hint:no-route-hint n5:N5 reasoner2:reasoner-v2 no-image-rl:no-image learned:learned-VLM learned2:learned-VLM-runH learned3:learned-VLM-runP learned4:learned-VLM-runR learned5:learned-VLM-runAA1 no-embedding:no-embedding
  n20:N20 text:text-prototypes action:action-prototypes scenario-mix:scenario-mix seg-image-mix:seg-image-mix"  # stage:report label
ORDER="main main-extra lambda-0 no-route-hint n5 no-image-rl reasoner2 select select-more evals-main learned evals-heldout evals-conditions v2-stopped no-embedding n20 text action learned2 scenario-mix seg-image-mix select-image select-mix mix-conditions seg-image-mix-l3 learned3 learned4 learned5 clips report"
for stage in ${STAGES:-$ORDER}; do
  case $stage in
    main) sweep main --methods covlm,rl,mrl --seeds 0-2 || exit $? ;;
    # the issue's "5 seeds where the intervals still overlap": RL's seeds 0.60 / 0.00 / 0.78 on the seen town
    main-extra) sweep main-extra --methods covlm,rl --seeds 3-4 || exit $? ;;
    lambda-0) ablation lambda-0 --set consistency.coef=0 || exit $? ;;
    no-route-hint) ablation no-route-hint --set guidance.route_hint=false || exit $? ;;
    # the learned VLM shipped on 2026-12-18 (run D, kept as results/vlm/model-runD), by the pinned training code
    learned) ablation learned --set guidance.backend=hf --set "guidance.model=$ROOT/results/vlm/model-runD" || exit $? ;;
    # learned2 (2026-12-21): the model shipped then (run H: it reads the critical object off the image, 0.85
    # class accuracy on test against run D's majority-class 0.65), same code and budget. It ran with
    # results/vlm/model, which held run H until 2026-12-22 (since: run P); run H is kept as model-runH
    learned2) ablation learned2 --set guidance.backend=hf --set "guidance.model=$ROOT/results/vlm/model-runH" || exit $? ;;
    # learned3 (planned 2026-12-22): run P in the loop (shipped since 2026-12-22; `model-runP` holds the same
    # files as `model` under a name that stays): VLM data from six generated towns besides Town02, critical
    # class 0.83 on the unseen town against run H's 0.75, the meta-action unchanged; same code and budget
    learned3) ablation learned3 --set guidance.backend=hf --set "guidance.model=$ROOT/results/vlm/model-runP" || exit $? ;;
    # learned4 (planned 2026-12-22, fourth sitting): run R in the loop (shipped 2026-12-22 to -23; `model-runR`
    # keeps it): VLM data from twelve generated towns, SLOW said right for 37 of the
    # validation town's 125 SLOW moments against run P's 23 (its gap in the loop: collisions); same code and budget
    learned4) ablation learned4 --set guidance.backend=hf --set "guidance.model=$ROOT/results/vlm/model-runR" || exit $? ;;
    # learned5 (planned 2026-12-23, second sitting; ran in the third): run AA1 in the loop (`model-runAA1`):
    # Z's 24-town data for 2.6 epochs, unseen class 0.864, SLOW 30 of 125 on the validation town against
    # R's 37. Decided before it ran: AA1 replaces R as `model` if its 3-seed mean success is at least R's
    # on both towns (learned4: 0.61 seen, 0.92 unseen); same code and budget. It did (0.63 / 0.95): shipped
    learned5) ablation learned5 --set guidance.backend=hf --set "guidance.model=$ROOT/results/vlm/model-runAA1" || exit $? ;;
    no-embedding) ablation no-embedding --set guidance.plan_embedding=false || exit $? ;;
    n5) ablation n5 --set guidance.every_n_steps=5 || exit $? ;;
    # reasoner v2 (71 of 72 of COVLM-RL's Town02 collisions were on its front, at junctions; the plan
    # said RIGHT or IDLE for the car in the turn, and SLOW at 0.16 of the moments the expert yields)
    reasoner2) CODE=$OUT/code-v2 ablation reasoner2 --set guidance.reasoner=v2 || exit $? ;;
    # RL without its segmentation image (waypoints and measurements only, as COVLM-RL without guidance):
    # are RL's junction stand-stills the image's doing? (COVLM-RL sees no image and never stops there)
    no-image-rl) sweep no-image-rl --methods rl --seeds 0-2 --set env.seg_camera=null || exit $? ;;
    n20) ablation n20 --set guidance.every_n_steps=20 || exit $? ;;
    text) ablation text --set consistency.prototypes=text || exit $? ;;
    action) ablation action --set consistency.prototypes=action || exit $? ;;
    # scenario-mix (2026-12-21, issue #14): no policy passed a stopped car (evals-conditions, v2-stopped),
    # and none had met one in training. The main recipe with a critical-object scenario drawn per training
    # episode (the `random_default` preset: every registered scenario possible in Town02) on top of the
    # usual traffic; then the five scenario evaluations of evals-conditions on the unseen town.
    scenario-mix) ablation scenario-mix --set env.scenario=random_default || exit $? ;;
    mix-conditions) for s in stopped_vehicle cut_in pedestrian_stepping_out oncoming_turn construction; do
        variants_eval "mix-conditions/$s" "scenario-mix seg-image-mix" --town carla_town03 \
          --scenario $s --episodes 20 || exit $?
      done ;;
    # seg-image-mix (planned 2026-12-21): its seed 0 passed 15 of 20 stopped cars and scored 0.78 / 0.96
    # (results/README.md §5.3b), the scenario mix with the front segmentation view in COVLM-RL's input
    # (beyond the paper's observation); 3 seeds, then chosen or not on the validation routes (select-image)
    seg-image-mix) ablation seg-image-mix --set env.scenario=random_default --set env.seg_camera=front || exit $? ;;
    # seg-image-mix-l3 (2026-12-22, a one-seed probe): the recipe follows the plan little (agreement 0.39-0.43
    # unseen; item 5 of issue #14 asks 0.7 at the chosen lambda): lambda 3 instead of the preset's 1. Judged
    # on validation routes only (by hand, into data/select-l3/); more seeds need a new stage name
    seg-image-mix-l3) sweep seg-image-mix-l3 --methods covlm --seeds 0 --set env.scenario=random_default \
      --set env.seg_camera=front --set consistency.coef=3 || exit $? ;;
    select-image) variants_eval select-image "seg-image-mix" --town carla_town02 --split validation --episodes 50 \
      || exit $? ;;
    # select-mix (2026-12-22): the scenario mix alone (the paper's observation) on the same validation routes
    select-mix) variants_eval select-mix "scenario-mix" --town carla_town02 --split validation --episodes 50 \
      || exit $? ;;
    # Which COVLM-RL should be the default, chosen on the seen town's 50 validation routes (never the eval
    # routes): main, no route hint, reasoner v2, seeds 0-2 each, each by its own training code's reasoner.
    # Rule, fixed before any of these numbers: the highest mean SR; within 0.02 of it, the highest
    # meta-action agreement. (2026-12-18: main 0.73, no route hint 0.69, reasoner v2 0.71: main stays.)
    select) variants_eval select "main no-route-hint reasoner2" --town carla_town02 --split validation \
      --episodes 50 || exit $? ;;
    # select-more (added 2026-12-18, sixth sitting): main and v2 were within their intervals on select's
    # 50 routes, so the same rule on 100 more validation routes of the same generator (routes 50-149,
    # results/headline/select-routes/), 300 episodes per candidate over both stages; still never eval routes.
    select-more) variants_eval select-more "main reasoner2" --town carla_town02 --episodes 100 \
      --routes "$ROOT/results/headline/select-routes/carla_town02-validation-50-149.yaml" || exit $? ;;
    # v2-stopped (sixth sitting): no policy of evals-conditions passed the stopped car; do v2's "stop" plans?
    v2-stopped) variants_eval v2-stopped reasoner2 --town carla_town03 --scenario stopped_vehicle \
      --episodes 20 || exit $? ;;
    # seen and unseen again with the eval code (the sweep's own eval predates collision classes and
    # sides; deterministic, so the same episodes)
    evals-main) for m in $(MODELS); do
        evaluate "$OUT/evals/$(basename "$m")/main" --model "$m" --town carla_town02 --town carla_town03 \
          --episodes 50 || exit $?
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
    clips) for c in "${CLIPS[@]}"; do
        read -r run town n videos <<< "$c"
        model=$MODELS_DIR/$run; [ "$run" = expert ] && model=expert
        dir=$OUT/clips/$run-$town
        [ -f "$dir/metrics.json" ] || run_in "$OUT/eval-code" eval --model "$model" --town "$town" --episodes "$n" \
          --video-episodes "$videos" --workers 1 --out "$dir" || exit $?
      done ;;
    # the HTML report of everything finished so far (results/report/, its tables also in tables.md), by
    # the checkout's own code: it reads the numbers, it makes none
    report) sources=()
      for d in main main-extra evals; do [ -d "$DATA/$d" ] && sources+=("$DATA/$d"); done
      for a in $ABLATIONS; do [ -d "$DATA/${a%%:*}" ] && sources+=("${a#*:}=$DATA/${a%%:*}"); done
      [ -d "$OUT/clips" ] && sources+=("$OUT/clips")
      run_in "$ROOT" report "${sources[@]}" "$MODELS_DIR" --out "$ROOT/results/report" --videos 6 \
        --title "covlm-mj: COVLM-RL, RL and M-RL on CARLA's Town02 (seen) and Town03 (unseen)" || exit $? ;;
    *) echo "unknown stage $stage"; exit 2 ;;
  esac
done
