"""The Gymnasium driving environment, its observations, reward and metrics."""

from covlm_mj.env.registration import register_envs

register_envs()
