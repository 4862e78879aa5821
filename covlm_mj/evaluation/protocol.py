"""The evaluation protocol, written once: every `covlm eval` episode (trained runs and scripted drivers)
runs under it, whatever the run was trained with. `results/README.md` ("Evaluation protocol") gives the
evidence behind each choice; in short, against the public code behind the paper's numbers (VLM-RL's
CARLA env):

- stuck: an episode ends after `stuck_time_s` = 45 s below 1 km/h (VLM-RL: 90 s; here before: 10 s).
  The expert waits at junctions up to 27.6 s in dense traffic (11.3 s in regular): 10 s ended episodes
  that were yielding correctly; 45 s is 1.5x the longest wait seen and half of VLM-RL's.
- off route: more than `max_distance_m` (4 m) from the route still ends an evaluation episode (VLM-RL
  stops it only in training). A car 4 m off its route is out of its lane (on the oncoming side, the kerb
  or another road); our routes are lane-exact and there is no re-planning, so the rest of such an episode
  would measure nothing the metrics can read.
- too fast: no episode ends for speed (VLM-RL stops training episodes above the maximum speed); the
  reward's speed factor already turns negative above 28.8 km/h.
- action smoothing: none (`EnvConfig.action_smoothing` = 0; VLM-RL blends 0.75 of the previous control).
  The policy's own action is applied, so deterministic and stochastic policies are compared on what they
  output; smoothing remains a config option for users reproducing VLM-RL.
- red lights: counted (the leaderboard's infraction), never the end of an evaluation episode, also for a
  run trained with `terminate_on_red_light` (as CARLA's leaderboard scores a red light and drives on).
- the policy is deterministic (the Gaussian's mean), and the routes are the versioned v2 eval routes.
- defaults: the CLI, `resolve_config` and the registered Gymnasium envs all use the `fast` preset's env
  (reward min speed 15 km/h, where standing still earns nothing; the paper's 0 km/h is `--preset paper`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class EvalProtocol:
    """The env settings every evaluation episode gets, on top of the evaluated run's own config."""

    stuck_time_s: float = 45.0
    action_smoothing: float = 0.0
    deterministic: bool = True
    terminate_on_red_light: bool = False

    def env_overrides(self) -> dict[str, Any]:
        """The EnvConfig fields the protocol fixes."""
        return {
            "stuck_time_s": self.stuck_time_s,
            "action_smoothing": self.action_smoothing,
            "terminate_on_red_light": self.terminate_on_red_light,
        }


PROTOCOL = EvalProtocol()
