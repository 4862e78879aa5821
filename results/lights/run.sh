#!/usr/bin/env bash
# Issue #37 item 8: the main rows with traffic lights on (the default since 50d3d07: CARLA's lights in
# Town02, lights by rule in Town03), COVLM-RL / RL / M-RL, seeds 0-2, the main rows' budget and protocol
# (50k steps, fast preset, 50 eval routes per town), and the expert on the same routes; the code pinned
# in a worktree (runs/lights/code, COMMIT) so that later commits do not change running jobs.
set -u
cd "$(dirname "$0")/../.."
ROOT=$PWD
COMMIT=${COMMIT:-b7fec13}
CODE=$ROOT/runs/lights/code
export MUJOCO_GL=egl
mkdir -p runs/lights
[ -d "$CODE" ] || git worktree add -q --detach "$CODE" "$COMMIT"
run_in() { (cd "$CODE" && PYTHONPATH=$CODE /usr/bin/time -f "%e s wall" "$ROOT/.venv/bin/python" "$@"); }
[ -f results/lights/flow_and_expert.json ] || run_in benchmarks/traffic_lights.py --episodes 50 \
  --out "$ROOT/results/lights/flow_and_expert.json" > runs/lights/bench.log 2>&1
[ -f runs/lights/expert/metrics.json ] || run_in -m cli.main eval --model expert --town carla_town02 \
  --town carla_town03 --episodes 50 --workers 2 --out "$ROOT/runs/lights/expert" > runs/lights/expert.log 2>&1
run_in -m cli.main sweep --methods covlm,rl,mrl --seeds 0-2 --timesteps 50000 \
  --episodes 50 --train-town carla_town02 --towns carla_town02,carla_town03 --preset fast \
  --set env.traffic.lights=auto --cpus-per-job 2 --parallel 1 --out "$ROOT/runs/lights/main" >> runs/lights/main.log 2>&1
# A variant: COVLM-RL trained with a red light ending the episode (a failure: the reward's penalty), at
# 7921604 (the evaluation protocol then never ends an evaluation episode on a red light)
RED_COMMIT=${RED_COMMIT:-7921604}
[ -d runs/lights/code-redstop ] || git worktree add -q --detach runs/lights/code-redstop "$RED_COMMIT"
CODE=$ROOT/runs/lights/code-redstop run_in -m cli.main sweep --methods covlm --seeds 0-2 --timesteps 50000 \
  --episodes 50 --train-town carla_town02 --towns carla_town02,carla_town03 --preset fast \
  --set env.traffic.lights=auto --set env.terminate_on_red_light=true --cpus-per-job 2 --parallel 1 \
  --out "$ROOT/runs/lights/red-stop" >> runs/lights/red-stop.log 2>&1
