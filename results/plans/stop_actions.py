"""Where the blind policy's throttle sits under SLOW plans (results/plans/README.md, part 7's diagnosis).

Drives a trained COVLM-RL run deterministically, as `covlm eval` does, through `stopped_vehicle`
episodes on the seen town's random routes (never the eval routes) and prints, for the steps it is shown
a SLOW plan while moving faster than 3 km/h, the quantiles of its throttle u (< 0 brakes) with and
without the plan's stop flag, and the brake pedal the plan asks for where the run has
`guidance.brake_reference`. The consistency loss's SLOW region is u <= -0.1 (or u <= -pedal), so a
median at -0.1 means the policy gives the least brake the loss accepts.
Run: `MUJOCO_GL=egl python results/plans/stop_actions.py RUN [SEEDS...]` (default seeds 700-702).
"""

from __future__ import annotations

import sys

import numpy as np
from stable_baselines3.common.vec_env import VecNormalize

from covlm_mj.training.train import load_run
from covlm_mj.vlm.guidance import META_ACTION_KEY, REFERENCE_KEY
from covlm_mj.vlm.meta_actions import MetaAction


def drive(run: str, seeds: list[int]) -> np.ndarray:
    """Per step: meta-action, speed km/h, stop flag, brake pedal asked for (0 if none), throttle u."""
    _, policy, venv = load_run(run, town="carla_town02", env_overrides={"scenario": "stopped_vehicle"})
    rows = []
    for seed in seeds:
        venv.seed(seed)
        obs, start = venv.reset(), len(rows)
        while True:
            raw = venv.get_original_obs() if isinstance(venv, VecNormalize) else obs
            action, _ = policy.predict(obs, deterministic=True)
            ref = np.zeros(4)
            ref[: raw[REFERENCE_KEY].shape[1]] = raw[REFERENCE_KEY][0]
            rows.append((np.argmax(raw[META_ACTION_KEY][0]), ref[1], ref[2], ref[3], action[0][0]))
            obs, _, dones, infos = venv.step(action)
            if dones[0]:
                info = infos[0]
                hit = f" with {info['collision_with']}" if info["collision_with"] else ""
                hit += f" at {info['impact_speed_kmh']:.1f} km/h" if "impact_speed_kmh" in info else ""
                print(f"seed {seed}: {info['termination_reason']}{hit} after {len(rows) - start} steps")
                break
    venv.close()
    return np.array(rows, dtype=float)


def main(run: str, seeds: list[int]) -> None:
    steps = drive(run, seeds)
    moving_slow = steps[(steps[:, 0] == int(MetaAction.SLOW)) & (steps[:, 1] > 3.0)]
    print("SLOW plans while moving > 3 km/h   steps  u: q10 median q90   pedal asked: median")
    for name, rows in (("with the stop flag", moving_slow[moving_slow[:, 2] > 0.5]),
                       ("without it", moving_slow[moving_slow[:, 2] <= 0.5])):  # fmt: skip
        if len(rows):
            q10, q50, q90 = np.percentile(rows[:, 4], [10, 50, 90])
            pedal = np.median(rows[:, 3])
            print(f"{name:34s} {len(rows):5d}  {q10:6.3f} {q50:6.3f} {q90:6.3f}   {pedal:.3f}")


if __name__ == "__main__":
    main(sys.argv[1], [int(a) for a in sys.argv[2:]] or [700, 701, 702])
