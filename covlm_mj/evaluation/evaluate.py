"""Evaluate trained runs: deterministic episodes on the fixed eval routes, the paper's metrics with CIs.

Episode k drives route k mod n of the town's eval-routes file (`covlm_mj.evaluation.routes`, n = 50 for
the shipped towns) with seed `entry.seed + seed + (k // n) * n`: the first n episodes are the file's routes
with their own seeds, later ones cycle through the routes again with new seeds (for the shipped files,
whose entry seeds are 10**6 + k, episode k always gets seed 10**6 + seed + k). Traffic is the entry's density
(null: the run's own) unless `density` overrides it; the scenario is the entry's (null: none, whatever the run
trained with) unless `scenario` overrides it; episodes are grouped by (density, scenario), one env per
group. The shipped files keep every scenario null.
With `workers` > 1 the episodes run in that many processes (forkserver): see `eval_runner`; the result
files and tables are `eval_results`.
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from covlm_mj.atomic import atomic_write
from covlm_mj.env.metrics import EpisodeSummary, aggregate
from covlm_mj.evaluation.heldout import expand_towns, with_pooled
from covlm_mj.evaluation.leaderboard import leaderboard_metrics
from covlm_mj.evaluation.leaderboard_routes import file_towns, is_leaderboard_file, leaderboard_towns
from covlm_mj.evaluation.results import Result
from covlm_mj.evaluation.routes import EvalRouteSet, check_split, routes_town
from covlm_mj.evaluation.runner import (
    SUMMARY_FIELDS,
    RoutesArg,
    check_overrides,
    model_config,
    plan_tasks,
    run_tasks,
    scripted_driver,
    town_routes,
)
from covlm_mj.evaluation.stats import episode_intervals
from covlm_mj.towns.registry import load_town
from covlm_mj.training.rundir import is_checkpoint, training_commits
from covlm_mj.training.train import load_model, run_config
from covlm_mj.vlm.shipped import vlm_identity

DEFAULT_EPISODES = 10  # without --episodes: 10, or every route of a leaderboard route file


def evaluate(
    model: Path | str,
    town: str,
    episodes: int | None = DEFAULT_EPISODES,
    seed: int = 0,
    density: str | None = None,
    progress: bool = False,
    dialogue_log: Path | None = None,
    routes: RoutesArg = None,
    workers: int = 1,
    deterministic: bool = True,
    split: str = "test",
    scenario: str | None = None,
    videos: Mapping[int, Path] | None = None,
) -> Result:
    """Per-episode rows and the metrics (with 95% bootstrap CIs) of `episodes` deterministic episodes on
    the town's eval routes (for covlm, every VLM decision is written to `dialogue_log` when given, in
    episode order whatever the number of workers). `episodes` None: 10, or one per route of a leaderboard
    route file."""
    if episodes is not None and episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    driver = scripted_driver(model)
    if driver is None:
        run_dir, cfg, model_path = run_config(model)
        load_model(model_path, cfg)  # a corrupt model fails here, not in every worker
    else:
        cfg = model_config(model)
        run_dir, model_path = Path(driver), Path(driver)
    route_set = town_routes(town, routes, split)
    if episodes is None:
        episodes = len(route_set) if route_set.leaderboard is not None else DEFAULT_EPISODES
    videos = videos or {}
    tasks = plan_tasks(route_set, episodes, seed, density, scenario)
    tasks = [
        dataclasses.replace(t, video=str(videos[t.episode])) if t.episode in videos else t for t in tasks
    ]
    log_dir = Path(tempfile.mkdtemp(prefix="covlm-eval-")) if dialogue_log is not None else None
    label = f"{run_dir.name} on {town}" if progress else None
    rows = []
    try:
        texts = []
        for row, text in run_tasks(model, town, tasks, workers, log_dir, label, deterministic):
            if row["episode"] in videos:
                row["video"] = f"videos/{videos[row['episode']].name}"
            rows.append(row)
            texts.append(text)
        if dialogue_log is not None and any(texts):
            atomic_write(Path(dialogue_log), lambda p: Path(p).write_text("".join(texts), encoding="utf-8"))
    finally:
        if log_dir is not None:
            shutil.rmtree(log_dir, ignore_errors=True)
    metrics: dict[str, Any] = {
        "method": driver or cfg.method,
        "run": run_dir.name,
        "run_dir": str(run_dir if driver else run_dir.resolve()),  # absolute: the same run from any cwd
        "model": str(model_path),
        "model_is_checkpoint": driver is None and is_checkpoint(model_path),  # interrupted: no model.zip
        "deterministic": deterministic,
        "town": route_set.town,
        "routes": route_set.source,
        "split": split,
        "scenario": scenario,  # None: each route's own (the shipped files have none)
        "vlm": vlm_identity(cfg.guidance) if cfg.method == "covlm" else None,  # which VLM, by weights
        **aggregate([EpisodeSummary(**{k: r[k] for k in SUMMARY_FIELDS}) for r in rows]),
    }
    if "vlm_queries" in rows[0]:
        queries = sum(r["vlm_queries"] for r in rows)
        metrics["vlm_queries"] = queries
        metrics["vlm_fallback_rate"] = sum(r["vlm_fallbacks"] for r in rows) / queries if queries else 0.0
        steps = sum(r["steps"] for r in rows)
        agreed = sum(r["meta_action_agreement"] * r["steps"] for r in rows)
        metrics["meta_action_agreement"] = agreed / steps if steps else 0.0
    metrics["stuck_causes"] = _counts(r.get("stuck_cause") for r in rows)
    metrics["collision_classes"] = _counts(r.get("collision_with") for r in rows)
    metrics["collision_sides"] = _counts(r.get("collision_side") for r in rows)
    metrics["ci"] = {c: [lo, hi] for c, (_, lo, hi) in episode_intervals(rows).items()}
    metrics["leaderboard"] = leaderboard_metrics(rows)  # CARLA's DS, RC, IS and infractions per km
    return rows, metrics


def _counts(labels: Iterable[str | None]) -> dict[str, int]:
    """How often each label occurs, None left out (episodes that did not end that way)."""
    out: dict[str, int] = {}
    for label in labels:
        if label:
            out[label] = out.get(label, 0) + 1
    return out


def evaluate_many(
    models: Sequence[Path | str],
    towns: Sequence[str],
    episodes: int | None = DEFAULT_EPISODES,
    seed: int = 0,
    density: str | None = None,
    routes: RoutesArg = None,
    workers: int = 1,
    out: Path | None = None,
    progress: bool = False,
    deterministic: bool = True,
    split: str = "test",
    scenario: str | None = None,
    videos: Sequence[int] = (),
) -> list[Result]:
    """Every model on every town; with `out`, VLM decisions go to out/dialogues.jsonl (one evaluation)
    or out/dialogues-<run>-<town>.jsonl. A run name given twice gets its model file's stem appended. No
    towns: the towns of the leaderboard route files in `routes`, else `unseen`."""
    if not towns:
        towns = file_towns(routes) or ["unseen"]
    asked, towns = towns, expand_towns(towns)  # `heldout`: its towns, then a pooled row (heldout.py)
    if not models or not towns:
        raise ValueError("give at least one --model and one --town")
    if episodes is not None and episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    check_split(split)
    check_overrides(density, scenario)
    late = [k for k in videos if not 0 <= k < (episodes or 10**9)]  # None: as many as the file's routes
    if late:
        numbers = f"0 to {episodes - 1}" if episodes is not None else "from 0"
        raise ValueError(f"--video-episodes {late[0]}: episodes are numbered {numbers}")
    if videos and out is None:
        raise ValueError("--video-episodes needs --out (the videos go to OUT/videos/)")
    checked = [  # every run is readable before the first episode
        run_config(m) if scripted_driver(m) is None else (Path(str(m)), None, Path(str(m))) for m in models
    ]
    if routes is not None and not isinstance(routes, (str, Path, EvalRouteSet)):
        evaluated = {load_town(t).name for t in towns}
        for path in routes:
            if is_leaderboard_file(path):
                missing = [t for t in leaderboard_towns(path) if t not in evaluated]
                if missing:
                    raise ValueError(
                        f"{path}: leaderboard routes of {', '.join(missing)}, which is not evaluated here "
                        f"(add --town {missing[0]}, or leave --town out to evaluate the file's towns)"
                    )
            elif routes_town(path) not in evaluated:
                raise ValueError(
                    f"{path}: eval routes of town {routes_town(path)!r}, which is not evaluated here"
                )
    names = [run_dir.name for run_dir, _, _ in checked]
    results, single, used = [], len(models) * len(towns) == 1, set()
    for k, model in enumerate(models):
        name = names[k] if names.count(names[k]) == 1 else f"{names[k]}-{checked[k][2].stem}"
        name = name if name not in used else f"{name}-{k}"
        used.add(name)
        for town in towns:
            log, clips = None, {}
            if out is not None:
                log = out / ("dialogues.jsonl" if single else f"dialogues-{name}-{Path(town).stem}.jsonl")
                clips = {e: out / "videos" / f"{name}-{Path(town).stem}-ep{e:03d}.mp4" for e in videos}
            rows, metrics = evaluate(
                model,
                town,
                episodes,
                seed,
                density,
                progress,
                log,
                routes,
                workers,
                deterministic,
                split,
                scenario,
                clips,
            )
            metrics["run"] = name if deterministic else f"{name} (sampled)"
            metrics["trained_at_commits"] = training_commits(checked[k][0])
            results.append((rows, metrics))
    return with_pooled(results, asked)
