"""Training presets shipped with covlm_mj; installed as covlm_mj.configs."""
