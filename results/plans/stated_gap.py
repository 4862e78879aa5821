"""The distance a stop plan states against the exact one (results/plans/README.md, part 5).

Drives `stopped_vehicle` episodes on Town02 with the privileged expert (random routes, never the eval
routes) and, every 5 steps with a vehicle in the ego's lane within 30 m, prints the seg backend's
distance to it (what the reasoner's plan says) beside the exact distance from the ego's centre to the
nearest point of its footprint. Run: `MUJOCO_GL=egl python results/plans/stated_gap.py [SEEDS...]`.
"""

from __future__ import annotations

import sys

from covlm_mj.env.drivers.expert import ExpertDriver
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.semantics import SemanticClass
from covlm_mj.sensors.cameras import CameraRig
from covlm_mj.vlm.backends.oracle import privileged_detections
from covlm_mj.vlm.backends.seg import detect
from covlm_mj.vlm.reasoning import Detection


def nearest_ahead(detections: list[Detection]) -> float | None:
    """The distance of the nearest vehicle in the ego's lane ahead, if any."""
    ahead = [d.distance for d in detections if d.kind == SemanticClass.VEHICLE and d.x > 0 and abs(d.y) < 2]
    return min(ahead, default=None)


def main(seeds: list[int]) -> None:
    env = DrivingEnv(EnvConfig(town="carla_town02", scenario="stopped_vehicle"))
    print("seed step speed_kmh exact_m seg_m")
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        driver = ExpertDriver(env)
        for step in range(1500):
            obs, _, terminated, truncated, _ = env.step(driver(obs))
            if step % 5 == 0:
                inputs = env.vlm_inputs(privileged=True)
                seg = nearest_ahead(detect(inputs["views"], CameraRig(inputs["rig"])))
                exact = nearest_ahead(privileged_detections(inputs["privileged"]))
                if seg is not None and exact is not None and exact < 30:
                    print(f"{seed} {step} {env.speed_kmh:.1f} {exact:.2f} {seg:.2f}")
            if terminated or truncated:
                break
    env.close()


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [500, 501, 502])
