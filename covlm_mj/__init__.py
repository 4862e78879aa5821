"""covlm-mj: a MuJoCo driving testbed for COVLM-RL (VLM-guided reinforcement learning for driving).

Importing the package registers the Gymnasium ids `covlm/carla_town02-v0` (seen), `covlm/carla_town03-v0`
(unseen), `covlm/town02-v0` and `covlm/town03-v0`.
"""

import os

__version__ = "0.1.0"

# OpenMP threads that sleep when idle instead of spinning (unless the user chose): on a busy 2-core machine
# (a second training job, evaluation workers, the envs' own processes) spinning threads made one PPO update
# 30x slower (14.4 s against 0.47 s per 1024 steps); on an idle machine it costs nothing measurable
# (results/README.md §4.7). Set before torch loads libgomp, which reads it once.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from covlm_mj.env.registration import register_envs as _register_envs  # noqa: E402

_register_envs()
