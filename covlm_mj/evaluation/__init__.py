"""Evaluation: fixed eval routes, deterministic episodes, bootstrap statistics and result files."""
