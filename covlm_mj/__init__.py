"""covlm-mj: a MuJoCo driving testbed for COVLM-RL (VLM-guided reinforcement learning for driving).

Importing the package registers the Gymnasium ids `covlm/carla_town02-v0` (seen), `covlm/carla_town03-v0`
(unseen), `covlm/town02-v0` and `covlm/town03-v0`.
"""

__version__ = "0.1.0"

from covlm_mj.env.registration import register_envs as _register_envs  # noqa: E402

_register_envs()
