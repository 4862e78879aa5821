#!/usr/bin/env bash
# Learning curves of the three methods on the seen town, fast preset, seed 0, 100k steps each.
set -u
cd "$(dirname "$0")/../.."
export MUJOCO_GL=egl
run() { /usr/bin/time -v .venv/bin/covlm train --method $1 --town seen --timesteps 100000 --seed 0 --preset fast \
          --out-dir runs/curves > runs/curves/$1.log 2> runs/curves/$1.time; }
run covlm
run rl & run mrl & wait
