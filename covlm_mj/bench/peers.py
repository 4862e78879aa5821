"""Peers side by side: highway-env's steps/s and simulated seconds per wall-clock second, when installed.

highway-env (`pip install covlm-mj[bench]`) steps its policy at `policy_frequency` Hz (1 Hz in these
envs), ours at 10 Hz, so the fair comparison is simulated seconds per wall second. Both are camera-free
(highway-env's default kinematics observation; our env without cameras, regular traffic).
"""

from __future__ import annotations

import importlib.util
import time
import warnings

from covlm_mj.bench.timing import Figure

PEER_ENVS = ("intersection-v0", "highway-fast-v0")

#: published figures, not measured here (see README "Peers")
PUBLISHED = {
    "MetaDrive": "'up to +1000 FPS on a standard PC' (metadriverse/metadrive README), no cameras",
    "CARLA": "best 24-25 FPS with an RGB camera, off-screen server (CARLA 0.10.0 release note, "
    "carla-simulator/carla#8481); GPU machine",
}


def available() -> bool:
    return importlib.util.find_spec("highway_env") is not None


def peer_rate(env_id: str, steps: int, seed: int) -> tuple[float, float]:
    """(steps/s, policy period in s) of a highway-env env under seeded random actions."""
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers the envs)

    with warnings.catch_warnings():  # intersection-v0 warns that v1 exists; the issue names v0
        warnings.simplefilter("ignore", DeprecationWarning)
        env = gym.make(env_id)
    period = 1.0 / float(env.unwrapped.config["policy_frequency"])
    env.action_space.seed(seed)
    env.reset(seed=seed)
    elapsed = 0.0
    for _ in range(steps):
        action = env.action_space.sample()
        t0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        elapsed += time.perf_counter() - t0
        if terminated or truncated:
            seed += 1
            env.reset(seed=seed)
    env.close()
    return steps / elapsed, period


def peer_rates(steps: int, repeats: int, ours_sim_s_per_s: float) -> dict:
    """Each peer env's steps/s, simulated s per wall s, and our ratio to it (ours / theirs, sim s)."""
    if not available():
        return {"skipped": "highway-env not installed (pip install covlm-mj[bench])", "published": PUBLISHED}
    out: dict = {"published": PUBLISHED}
    for env_id in PEER_ENVS:
        runs = [peer_rate(env_id, steps, 100 * r) for r in range(repeats)]
        period = runs[0][1]
        rate = Figure.of([r for r, _ in runs])
        sim = rate.median * period
        out[env_id] = {
            "steps_per_s": rate.to_dict(),
            "policy_hz": round(1.0 / period, 3),
            "sim_s_per_wall_s": round(sim, 1),
            "ours_over_peer_sim_s": round(ours_sim_s_per_s / sim, 2),
        }
    return out
