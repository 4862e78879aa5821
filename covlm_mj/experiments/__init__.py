"""Experiments: methods x seeds train + eval jobs (sweeps) on Ray or local processes."""
