"""covlm-mj: a MuJoCo driving testbed for COVLM-RL (VLM-guided reinforcement learning for driving)."""

__version__ = "0.1.0"
