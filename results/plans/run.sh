#!/usr/bin/env bash
# Issue #38 item 4: do plans that carry distance (reasoner v3) let the paper's blind COVLM-RL pass a stopped
# car, and is it the words (the plan embedding) that do it? COVLM-RL, the paper's observation (no image),
# a critical-object scenario in every training episode (`env.scenario=random_default`, as the 2026-12-21
# test that found the blind policy creeps), lights on (the default), the main rows' budget (50k steps,
# fast preset, Town02), 3 seeds each:
#   v3        guidance.reasoner=v3
#   v3-noemb  the same, guidance.plan_embedding=false (the policy sees the meta-action's one-hot only)
#   v1        guidance.reasoner=v1 (the plans of the main rows)
# each evaluated on the 50 eval routes of both towns (the sweep) and on the unseen town's 20
# `stopped_vehicle` routes. Resumable: a rerun skips finished jobs and evaluations. Code pinned in a
# worktree (runs/plans/code at COMMIT).
# Part 2 (code pinned at COMMIT2 in runs/plans/code2, which adds reasoner v4 and scenario weights): the
# stopped car was passed by none of v3's 60 episodes, and MiniLM maps v3's distances to nearly one vector.
#   v4-stop        guidance.reasoner=v4 (details in words MiniLM tells apart), env.scenario=random_stopped
#                  (a stopped car in half the training episodes, else a pedestrian or an oncoming turn)
#   v4-stop-noemb  the same, guidance.plan_embedding=false
# Part 4 (code at COMMIT4 in runs/plans/code4: the stop-aware consistency, guidance.stop_reference):
#   v4-stopcons       reasoner v4 + stop_reference, the default training (no scenario): the default candidate
#   v4-stopcons-mix   the same with env.scenario=random_stopped
#   v4-stopcons-mix-paper  the same with the paper's reward (env.reward.min_speed_kmh=0: standing costs
#                     nothing; the fast preset's 15 km/h pays v / 15 below it)
# each evaluated like the others; the lights sweep's COVLM-RL (results/lights/main: v1, the default
# training) joins part 3 as the baseline of the default rule (its policies from runs/lights/main).
# Part 3: v1, v3 and v4-stop on the seen town's 50 validation routes (the rule for the default reasoner,
# results/plans/README.md, written before these evaluations).
# Part 5 (code at COMMIT5 in runs/plans/code5: guidance.brake_reference, a stop plan's stated distance asks
# for the pedal that stops in time):
#   v4-brake-mix        v4-stopcons-mix + guidance.brake_reference=true
#   v4-brake-mix-noemb  the same, guidance.plan_embedding=false (the embedding ablation)
# each evaluated like the others, and with v4-stopcons-mix on the seen town's validation routes with a
# stopped car (`--split validation --scenario stopped_vehicle`, 20 per seed: part 5's preset rule).
# Part 6 (code at COMMIT6 in runs/plans/code6: env.reward.hazard_speed, standing behind a hazard pays):
#   v4-hazard-mix       v4-stopcons-mix + env.reward.hazard_speed=true
# Part 7 (code at COMMIT7 in runs/plans/code7): is it the budget?
#   v4-stopcons-mix-150k  v4-stopcons-mix at 150k steps (3x)
# Part 8 (code at COMMIT7): a consistency loss that binds the brake
#   v4-brake-mix-l5  v4-brake-mix with consistency.coef=5 (the fast preset: 1)
# Part 9 (code at COMMIT9 in runs/plans/code9: reasoner v5, guidance.turn_move_off): plans that do not hold
#   v5-brake-mix-l5  v4-brake-mix-l5 with guidance.reasoner=v5 and guidance.turn_move_off=true
#   v5-brake-mix-l5-noemb  the same, guidance.plan_embedding=false (rule (b): the embedding ablation)
# Part 10 (code at COMMIT9): the default candidate, part 9's recipe without the stopped-car mix
#   v5-brake-l5  guidance.reasoner=v5 + stop, brake and move-off references, consistency.coef=5
# VARIANTS, VALIDATION and VALSTOPPED (space-separated arm names) run a subset; SEEDS (default 0-2) trains
# those seeds only (part 9: seed 0 first, for its futility rule).
set -u
cd "$(dirname "$0")/../.."
ROOT=$PWD
COMMIT=${COMMIT:-b2abafd}
COMMIT2=${COMMIT2:-a95f06c}
COMMIT4=${COMMIT4:-9857f9b}
COMMIT5=${COMMIT5:-6d77337}
COMMIT6=${COMMIT6:-db2d1f6}
COMMIT7=${COMMIT7:-024c1a9}
COMMIT9=${COMMIT9:-16200bd}
CODE=$ROOT/runs/plans/code
export MUJOCO_GL=egl
mkdir -p runs/plans
[ -d "$CODE" ] || git worktree add -q --detach "$CODE" "$COMMIT"
[ -d "$ROOT/runs/plans/code2" ] || git worktree add -q --detach "$ROOT/runs/plans/code2" "$COMMIT2"
[ -d "$ROOT/runs/plans/code4" ] || git worktree add -q --detach "$ROOT/runs/plans/code4" "$COMMIT4"
[ -d "$ROOT/runs/plans/code5" ] || git worktree add -q --detach "$ROOT/runs/plans/code5" "$COMMIT5"
[ -d "$ROOT/runs/plans/code6" ] || git worktree add -q --detach "$ROOT/runs/plans/code6" "$COMMIT6"
[ -d "$ROOT/runs/plans/code7" ] || git worktree add -q --detach "$ROOT/runs/plans/code7" "$COMMIT7"
[ -d "$ROOT/runs/plans/code9" ] || git worktree add -q --detach "$ROOT/runs/plans/code9" "$COMMIT9"
evaluate() {  # VARIANT SEED OUT_ROOT LOG ARGS...: `covlm eval` of the arm's policy, skipped when done
  local run=$ROOT/runs/plans/$1/runs/covlm-seed$2 out=$ROOT/runs/plans/$3/$1/covlm-seed$2 log=$4
  [ "$1" = lights-main ] && run=$ROOT/runs/lights/main/runs/covlm-seed$2
  shift 4
  [ -f "$run/model.zip" ] && [ ! -f "$out/metrics.json" ] && run_in -m cli.main eval --model "$run" "$@" \
    --workers 2 --out "$out" >> "runs/plans/$log" 2>&1
}
run_in() { (cd "$CODE" && PYTHONPATH=$CODE COVLM_TOWNS_PATH=$CODE/assets/towns \
  /usr/bin/time -f "%e s wall" "$ROOT/.venv/bin/python" "$@"); }
common=(--methods covlm --seeds "${SEEDS:-0-2}" --episodes 50 --train-town carla_town02
  --towns carla_town02,carla_town03 --preset fast
  --cpus-per-job 2 --parallel 1)
brake=(--set guidance.reasoner=v4 --set guidance.stop_reference=true --set guidance.brake_reference=true
  --set env.scenario=random_stopped)
code_of() {  # ARM: the worktree its policies trained in
  case $1 in
    v4-stop|v4-stop-noemb) echo "$ROOT/runs/plans/code2" ;;
    v5-*) echo "$ROOT/runs/plans/code9" ;;
    *-150k*|*-l5*) echo "$ROOT/runs/plans/code7" ;;
    v4-stopcons*) echo "$ROOT/runs/plans/code4" ;;
    v4-brake*) echo "$ROOT/runs/plans/code5" ;;
    v4-hazard*) echo "$ROOT/runs/plans/code6" ;;
    *) echo "$ROOT/runs/plans/code" ;;
  esac
}
for variant in ${VARIANTS:-v3 v3-noemb v1 v4-stop v4-stopcons v4-stopcons-mix v4-stopcons-mix-paper v4-brake-mix \
    v4-brake-mix-noemb v4-hazard-mix v4-stopcons-mix-150k v4-brake-mix-l5 v5-brake-mix-l5 v5-brake-l5 \
    v5-brake-mix-l5-noemb}; do
  CODE=$(code_of "$variant") steps=50000
  case $variant in
    v3) sets=(--set env.scenario=random_default --set guidance.reasoner=v3) ;;
    v3-noemb) sets=(--set env.scenario=random_default --set guidance.reasoner=v3
      --set guidance.plan_embedding=false) ;;
    v1) sets=(--set env.scenario=random_default --set guidance.reasoner=v1) ;;
    v4-stop) sets=(--set guidance.reasoner=v4 --set env.scenario=random_stopped) ;;
    v4-stopcons) sets=(--set guidance.reasoner=v4 --set guidance.stop_reference=true) ;;
    v4-stopcons-mix)
      sets=(--set guidance.reasoner=v4 --set guidance.stop_reference=true --set env.scenario=random_stopped) ;;
    v4-stopcons-mix-paper)
      sets=(--set guidance.reasoner=v4 --set guidance.stop_reference=true --set env.scenario=random_stopped
        --set env.reward.min_speed_kmh=0) ;;
    v4-stop-noemb)
      sets=(--set guidance.reasoner=v4 --set env.scenario=random_stopped --set guidance.plan_embedding=false) ;;
    v4-brake-mix) sets=("${brake[@]}") ;;
    v4-brake-mix-noemb) sets=("${brake[@]}" --set guidance.plan_embedding=false) ;;
    v4-hazard-mix)
      sets=(--set guidance.reasoner=v4 --set guidance.stop_reference=true --set env.scenario=random_stopped
        --set env.reward.hazard_speed=true) ;;
    v4-brake-mix-l5) sets=("${brake[@]}" --set consistency.coef=5) ;;
    v5-brake-mix-l5) sets=("${brake[@]}" --set consistency.coef=5 --set guidance.reasoner=v5
      --set guidance.turn_move_off=true) ;;
    v5-brake-l5) sets=(--set guidance.reasoner=v5 --set guidance.stop_reference=true
      --set guidance.brake_reference=true --set guidance.turn_move_off=true --set consistency.coef=5) ;;
    v5-brake-mix-l5-noemb) sets=("${brake[@]}" --set consistency.coef=5 --set guidance.reasoner=v5
      --set guidance.turn_move_off=true --set guidance.plan_embedding=false) ;;
    v4-stopcons-mix-150k) steps=150000
      sets=(--set guidance.reasoner=v4 --set guidance.stop_reference=true --set env.scenario=random_stopped) ;;
  esac
  run_in -m cli.main sweep "${common[@]}" --timesteps "$steps" "${sets[@]}" --out "$ROOT/runs/plans/$variant" \
    >> "runs/plans/$variant.log" 2>&1
  for seed in 0 1 2; do
    evaluate "$variant" "$seed" stopped stopped.log --town carla_town03 --scenario stopped_vehicle --episodes 20
  done
done
# Part 3: the seen town's validation routes (never its eval routes) for the default reasoner; by code4,
# which reads every arm's config (v1, v3, v4-stop and lights-main were evaluated by code2 at a95f06c, whose
# evaluation is the same)
for variant in ${VALIDATION:-v1 v3 v4-stop v4-stopcons v4-stopcons-mix v4-stopcons-mix-paper lights-main \
    v4-brake-mix v4-brake-mix-noemb v4-hazard-mix v5-brake-l5 v5-brake-mix-l5}; do
  CODE=$ROOT/runs/plans/code4
  [ "${variant#v4-brake}" != "$variant" ] && CODE=$ROOT/runs/plans/code5
  [ "${variant#v4-hazard}" != "$variant" ] && CODE=$ROOT/runs/plans/code6
  [ "${variant#v5-}" != "$variant" ] && CODE=$ROOT/runs/plans/code9
  for seed in 0 1 2; do
    evaluate "$variant" "$seed" validation validation.log --town carla_town02 --split validation --episodes 50
  done
done
# Part 5's preset rule: the seen town's validation routes with a stopped car (never the eval routes)
for variant in ${VALSTOPPED:-v4-stopcons-mix v4-brake-mix v4-brake-mix-noemb}; do
  CODE=$(code_of "$variant")
  for seed in 0 1 2; do
    evaluate "$variant" "$seed" valstopped valstopped.log --town carla_town02 --split validation \
      --scenario stopped_vehicle --episodes 20
  done
done
