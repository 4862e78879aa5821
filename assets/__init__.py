"""The data shipped with covlm_mj (towns, eval routes, scenarios); installed as covlm_mj.assets."""
