"""Evaluate a trained run: deterministic episodes on seeds disjoint from training, the paper's metrics."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from rich.progress import track

from covlm_mj.agents.callbacks import atomic_write
from covlm_mj.agents.train import load_run
from covlm_mj.agents.video import base_env
from covlm_mj.env.metrics import METRIC_COLUMNS, EpisodeSummary, aggregate
from covlm_mj.sim.traffic_config import TrafficConfig
from covlm_mj.vlm.guidance import find_guidance

EVAL_SEED_OFFSET = 1_000_000  # evaluation episodes never reuse a training seed


def evaluate(
    model: Path | str,
    town: str,
    episodes: int,
    seed: int = 0,
    density: str | None = None,
    progress: bool = False,
    dialogue_log: Path | None = None,
) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """Per-episode summaries and the aggregate table of `episodes` deterministic episodes (for covlm,
    every VLM decision is appended to `dialogue_log` when given)."""
    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    overrides = {"traffic": TrafficConfig(density=density)} if density else None
    cfg, policy, venv = load_run(model, town=town, env_overrides=overrides, dialogue_log=dialogue_log)
    env = base_env(venv)
    seeds = range(EVAL_SEED_OFFSET + seed, EVAL_SEED_OFFSET + seed + episodes)
    summaries = []
    for s in track(seeds, description="episodes") if progress else seeds:
        venv.seed(s)
        obs = venv.reset()
        while True:
            action, _ = policy.predict(obs, deterministic=True)
            obs, _, dones, infos = venv.step(action)
            if dones[0]:
                summaries.append({"seed": s, "town": env.town.name, **infos[0]["summary"]})
                break
    metrics = aggregate(
        [EpisodeSummary(**{k: v for k, v in e.items() if k not in ("seed", "town")}) for e in summaries]
    )
    guidance = _guidance_stats(venv)
    if guidance:
        metrics.update(guidance)
    venv.close()
    metrics["method"] = cfg.method
    return summaries, metrics


def _guidance_stats(venv) -> dict[str, float]:
    guidance = find_guidance(venv)
    if guidance is None:
        return {}
    s = guidance.stats()
    return {"vlm_fallback_rate": s["fallback_rate"], "vlm_queries": s["queries"]}


def write_results(out_dir: Path, summaries: list[dict[str, Any]], metrics: dict[str, Any]) -> list[Path]:
    """episodes.csv, metrics.json and metrics.md in `out_dir`, each written atomically."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "episodes.csv", out_dir / "metrics.json", out_dir / "metrics.md"]

    def write_csv(tmp: str) -> None:
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(summaries[0]))
            writer.writeheader()
            writer.writerows(summaries)

    atomic_write(paths[0], write_csv)
    atomic_write(paths[1], lambda p: Path(p).write_text(json.dumps(metrics, indent=2)))
    header = "| method | " + " | ".join(METRIC_COLUMNS) + " |"
    row = f"| {metrics['method']} | " + " | ".join(f"{metrics[c]:.2f}" for c in METRIC_COLUMNS) + " |"
    table = "\n".join([header, "|" + "---|" * (len(METRIC_COLUMNS) + 1), row]) + "\n"
    atomic_write(paths[2], lambda p: Path(p).write_text(table))
    return paths
