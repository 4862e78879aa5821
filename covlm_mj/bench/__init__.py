"""The benchmark suite behind `covlm bench` and `benchmarks/`: physics, env, render, VLM, training, peers.

Each figure is the median of several repeats with its min/max spread. The package sits above `agents`
(it times training) and below `cli`.
"""
