"""Evaluate trained runs: deterministic episodes on the fixed eval routes, the paper's metrics with CIs.

Episode k drives route k mod n of the town's eval-routes file (`covlm_mj.agents.eval_routes`, n = 50 for
the shipped towns) with seed `entry.seed + seed + (k // n) * n`: the first n episodes are the file's routes
with their own seeds, later ones cycle through the routes again with new seeds (for the shipped files,
whose entry seeds are 10**6 + k, episode k always gets seed 10**6 + seed + k). Traffic is the entry's density
(null: the run's own) unless `density` overrides it; an entry's scenario, if any, builds its own env: episodes
are grouped by (density, scenario), one env per group. The shipped files keep every scenario null.
With `workers` > 1 the episodes run in that many processes (forkserver), each with its own envs; every
episode is reset from its seed and route, so the results are the same as with one worker.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import multiprocessing
import os
import shutil
import signal
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from rich.progress import track

from covlm_mj.agents.callbacks import atomic_write
from covlm_mj.agents.consistency import action_meta_action
from covlm_mj.agents.eval_plots import plot_metrics, town_label
from covlm_mj.agents.eval_routes import (
    ROUTES_SEED,
    EvalRoute,
    EvalRouteSet,
    generate_eval_routes,
    load_eval_routes,
    routes_town,
)
from covlm_mj.agents.eval_routes import routes_path as shipped_routes
from covlm_mj.agents.rundir import is_checkpoint
from covlm_mj.agents.stats import bootstrap_settings, episode_intervals, format_interval, seed_intervals
from covlm_mj.agents.train import load_model, load_run, run_config
from covlm_mj.agents.video import base_env
from covlm_mj.env.metrics import METRIC_COLUMNS, EpisodeSummary, aggregate
from covlm_mj.sim.traffic_config import DENSITIES
from covlm_mj.towns.registry import load_town
from covlm_mj.vlm.guidance import META_ACTION_KEY, find_guidance

EVAL_SEED_OFFSET = ROUTES_SEED  # evaluation episodes never reuse a training seed
SUMMARY_FIELDS = tuple(f.name for f in dataclasses.fields(EpisodeSummary))

Result = tuple[list[dict[str, Any]], dict[str, Any]]  # per-episode rows, metrics of one (model, town)
#: Outcome columns beside the paper's table: (header, metrics key); the VLM ones exist for covlm only.
OUTCOME_COLUMNS = (
    ("collisions", "rate_collision"),
    ("off-route", "rate_off_route"),
    ("stuck", "rate_stuck"),
    ("timeouts", "rate_timeout"),
    ("VLM fallbacks", "vlm_fallback_rate"),
    ("agreement", "meta_action_agreement"),
)


@dataclass(frozen=True)
class Task:
    """One evaluation episode: its index, route entry, seed and env group."""

    episode: int
    entry: EvalRoute
    seed: int
    density: str | None
    scenario: str | None


def plan_tasks(routes: EvalRouteSet, episodes: int, seed: int = 0, density: str | None = None) -> list[Task]:
    """The episodes to run: route k mod n with seed entry.seed + seed + (k // n) * n."""
    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if density is not None and density not in DENSITIES:
        raise ValueError(f"unknown traffic density {density!r}; valid densities: {', '.join(DENSITIES)}")
    n = len(routes)
    out = []
    for k in range(episodes):
        entry = routes.routes[k % n]
        out.append(Task(k, entry, entry.seed + seed + (k // n) * n, density or entry.density, entry.scenario))
    return out


RoutesArg = Path | str | EvalRouteSet | Sequence[Path | str] | None


def town_routes(town: str, routes: RoutesArg = None) -> EvalRouteSet:
    """The route set for `town`: a given set or file, the given file whose `town` is this town, its
    shipped file, or (a town without one) routes generated the way the shipped ones were."""
    if isinstance(routes, EvalRouteSet):
        return routes
    loaded = load_town(town)
    if isinstance(routes, (str, Path)):
        return load_eval_routes(loaded, routes)
    for path in routes or ():
        if routes_town(path) == loaded.name:
            return load_eval_routes(loaded, path)
    if shipped_routes(loaded.name).is_file():
        return load_eval_routes(loaded)
    return generate_eval_routes(loaded)


class EpisodeRunner:
    """Runs evaluation episodes of one trained run; one env per (density, scenario), built on first use."""

    def __init__(self, model: Path | str, town: str, log_dir: Path | None = None):
        """Nothing is built until the first episode."""
        self.model, self.town, self.log_dir = model, town, log_dir
        self.cfg = run_config(model)[1]
        self.envs: dict[tuple[str | None, str | None], tuple[Any, Any, Path | None]] = {}

    def _env(self, key: tuple[str | None, str | None]) -> tuple[Any, Any, Path | None]:
        if key not in self.envs:
            density, scenario = key
            traffic = self.cfg.env.traffic
            if density is not None:
                traffic = dataclasses.replace(traffic, density=density)
            log = None
            if self.log_dir is not None:
                log = self.log_dir / f"{os.getpid()}-{len(self.envs)}.jsonl"
            overrides = {"traffic": traffic, "scenario": scenario}
            _, policy, venv = load_run(self.model, town=self.town, env_overrides=overrides, dialogue_log=log)
            self.envs[key] = (policy, venv, log)
        return self.envs[key]

    def episode(self, task: Task) -> tuple[dict[str, Any], str]:
        """One deterministic episode: its row and the dialogue log lines it wrote."""
        policy, venv, log = self._env((task.density, task.scenario))
        offset = log.stat().st_size if log is not None and log.exists() else 0
        guidance = find_guidance(venv)
        before = guidance.stats() if guidance is not None else None
        venv.set_options({"route": task.entry.route})
        venv.seed(task.seed)
        obs = venv.reset()
        steps = agreed = 0
        while True:
            action, _ = policy.predict(obs, deterministic=True)
            if guidance is not None:  # does the action point to the meta-action the policy was shown?
                agreed += action_meta_action(action[0]) == int(np.argmax(obs[META_ACTION_KEY][0]))
            steps += 1
            obs, _, dones, infos = venv.step(action)
            if dones[0]:
                break
        env = base_env(venv)
        row: dict[str, Any] = {
            "episode": task.episode,
            "route": task.entry.index,
            "seed": task.seed,
            "town": env.town.name,
            "density": env.cfg.traffic.density,
            "scenario": env.cfg.scenario,
            **{k: infos[0]["summary"][k] for k in SUMMARY_FIELDS},
        }
        if guidance is not None:
            after = guidance.stats()
            row["vlm_queries"] = after["queries"] - before["queries"]
            row["vlm_fallbacks"] = after["fallbacks"] - before["fallbacks"]
            row["meta_action_agreement"] = agreed / steps
        text = ""
        if log is not None and log.exists():
            with log.open(encoding="utf-8") as f:
                f.seek(offset)
                text = f.read()
        return row, text

    def close(self) -> None:
        """Close every env."""
        for _, venv, _ in self.envs.values():
            venv.close()
        self.envs.clear()


_RUNNER: EpisodeRunner | None = None


def _init_worker(model: str, town: str, log_dir: str | None) -> None:
    """Worker process: Ctrl-C is the parent's to handle; the run's rollout torch threads; its own runner."""
    global _RUNNER
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _RUNNER = EpisodeRunner(model, town, Path(log_dir) if log_dir else None)
    th.set_num_threads(_RUNNER.cfg.run.rollout_threads)


def _run_task(task: Task) -> tuple[dict[str, Any], str]:
    assert _RUNNER is not None
    return _RUNNER.episode(task)


def run_tasks(
    model: Path | str, town: str, tasks: Sequence[Task], workers: int, log_dir: Path | None, label: str | None
) -> Iterable[tuple[dict[str, Any], str]]:
    """The tasks' results in task order, in this process (workers = 1) or in a forkserver pool."""
    show = (lambda it: track(it, total=len(tasks), description=label)) if label else (lambda it: it)
    if workers <= 1:
        runner = EpisodeRunner(model, town, log_dir)
        threads = th.get_num_threads()
        th.set_num_threads(runner.cfg.run.rollout_threads)  # more threads only contend with the simulator
        try:
            yield from show(runner.episode(t) for t in tasks)
        finally:
            runner.close()
            th.set_num_threads(threads)
        return
    ctx = multiprocessing.get_context("forkserver")
    args = (str(model), town, str(log_dir) if log_dir else None)
    with ctx.Pool(min(workers, len(tasks)), initializer=_init_worker, initargs=args) as pool:
        yield from show(pool.imap(_run_task, tasks))


def evaluate(
    model: Path | str,
    town: str,
    episodes: int = 10,
    seed: int = 0,
    density: str | None = None,
    progress: bool = False,
    dialogue_log: Path | None = None,
    routes: RoutesArg = None,
    workers: int = 1,
) -> Result:
    """Per-episode rows and the metrics (with 95% bootstrap CIs) of `episodes` deterministic episodes on
    the town's eval routes (for covlm, every VLM decision is written to `dialogue_log` when given, in
    episode order whatever the number of workers)."""
    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    run_dir, cfg, model_path = run_config(model)
    load_model(model_path, cfg)  # a corrupt model fails here, not in every worker
    route_set = town_routes(town, routes)
    tasks = plan_tasks(route_set, episodes, seed, density)
    log_dir = Path(tempfile.mkdtemp(prefix="covlm-eval-")) if dialogue_log is not None else None
    label = f"{run_dir.name} on {town}" if progress else None
    rows = []
    try:
        texts = []
        for row, text in run_tasks(model, town, tasks, workers, log_dir, label):
            rows.append(row)
            texts.append(text)
        if dialogue_log is not None and any(texts):
            atomic_write(Path(dialogue_log), lambda p: Path(p).write_text("".join(texts), encoding="utf-8"))
    finally:
        if log_dir is not None:
            shutil.rmtree(log_dir, ignore_errors=True)
    metrics: dict[str, Any] = {
        "method": cfg.method,
        "run": run_dir.name,
        "run_dir": str(run_dir),
        "model": str(model_path),
        "model_is_checkpoint": is_checkpoint(model_path),  # an interrupted run: no final model.zip
        "town": route_set.town,
        "routes": route_set.source,
        **aggregate([EpisodeSummary(**{k: r[k] for k in SUMMARY_FIELDS}) for r in rows]),
    }
    if "vlm_queries" in rows[0]:
        queries = sum(r["vlm_queries"] for r in rows)
        metrics["vlm_queries"] = queries
        metrics["vlm_fallback_rate"] = sum(r["vlm_fallbacks"] for r in rows) / queries if queries else 0.0
        steps = sum(r["steps"] for r in rows)
        agreed = sum(r["meta_action_agreement"] * r["steps"] for r in rows)
        metrics["meta_action_agreement"] = agreed / steps if steps else 0.0
    metrics["ci"] = {c: [lo, hi] for c, (_, lo, hi) in episode_intervals(rows).items()}
    return rows, metrics


def evaluate_many(
    models: Sequence[Path | str],
    towns: Sequence[str],
    episodes: int = 10,
    seed: int = 0,
    density: str | None = None,
    routes: RoutesArg = None,
    workers: int = 1,
    out: Path | None = None,
    progress: bool = False,
) -> list[Result]:
    """Every model on every town; with `out`, VLM decisions go to out/dialogues.jsonl (one evaluation)
    or out/dialogues-<run>-<town>.jsonl. A run name given twice gets its model file's stem appended."""
    if not models or not towns:
        raise ValueError("give at least one --model and one --town")
    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    checked = [run_config(m) for m in models]  # every run is readable before the first episode
    if routes is not None and not isinstance(routes, (str, Path, EvalRouteSet)):
        evaluated = {load_town(t).name for t in towns}
        for path in routes:
            if routes_town(path) not in evaluated:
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
            log = None
            if out is not None:
                log = out / ("dialogues.jsonl" if single else f"dialogues-{name}-{Path(town).stem}.jsonl")
            rows, metrics = evaluate(model, town, episodes, seed, density, progress, log, routes, workers)
            metrics["run"] = name
            results.append((rows, metrics))
    return results


def method_groups(results: Sequence[Result]) -> list[dict[str, Any]]:
    """One entry per (method, town): the runs' mean metrics, CIs over seeds then episodes."""
    groups: dict[tuple[str, str], list[Result]] = {}
    for rows, m in results:
        groups.setdefault((m["method"], m["town"]), []).append((rows, m))
    out = []
    for (method, town), members in groups.items():
        intervals = seed_intervals([rows for rows, _ in members])
        entry: dict[str, Any] = {
            "method": method,
            "town": town,
            "runs": [m["run"] for _, m in members],
            "seeds": len(members),
            "episodes": sum(len(rows) for rows, _ in members),
        }
        entry.update({c: v[0] for c, v in intervals.items()})
        entry["ci"] = {c: [v[1], v[2]] for c, v in intervals.items()}
        out.append(entry)
    return out


def outcome_cells(metrics: dict[str, Any]) -> list[str]:
    """Episode-outcome rates (0 when no episode ended so) and, for covlm, the VLM fallback rate and how
    often the policy's action agreed with the meta-action (`-` for methods without guidance)."""
    vlm = "vlm_queries" in metrics
    return [
        f"{metrics.get(key, 0.0):.2f}" if vlm or not key.startswith(("vlm", "meta")) else "-"
        for _, key in OUTCOME_COLUMNS
    ]


def cell(metrics: dict[str, Any], column: str) -> str:
    """`mean [lo, hi]` of one metric."""
    return format_interval((metrics[column], *metrics["ci"][column]))


def _markdown(results: Sequence[Result], groups: Sequence[dict[str, Any]]) -> str:
    head = "| method | run | town | " + " | ".join(METRIC_COLUMNS) + " |"
    rule = "|" + "---|" * (len(METRIC_COLUMNS) + 3)
    lines = [head, rule]
    for _, m in results:
        cells = " | ".join(cell(m, c) for c in METRIC_COLUMNS)
        lines.append(f"| {m['method']} | {m['run']} | {town_label(m['town'])} | {cells} |")
    if any(g["seeds"] > 1 for g in groups):
        lines += [
            "",
            "By method (95% CI over training seeds, then episodes):",
            "",
            head.replace("run", "seeds"),
        ]
        lines.append(rule)
        for g in groups:
            cells = " | ".join(cell(g, c) for c in METRIC_COLUMNS)
            lines.append(f"| {g['method']} | {g['seeds']} | {town_label(g['town'])} | {cells} |")
    lines += ["", "Outcomes (fraction of episodes; agreement: fraction of steps):", ""]
    lines.append("| method | run | town | " + " | ".join(h for h, _ in OUTCOME_COLUMNS) + " |")
    lines.append("|" + "---|" * (len(OUTCOME_COLUMNS) + 3))
    for _, m in results:
        lines.append(
            f"| {m['method']} | {m['run']} | {town_label(m['town'])} | {' | '.join(outcome_cells(m))} |"
        )
    note = "Cells: mean [95% percentile-bootstrap CI over episodes]."
    return "\n".join([*lines, "", note]) + "\n"


def write_results(out_dir: Path, results: Sequence[Result]) -> list[Path]:
    """episodes.csv (all episodes of all evaluations), metrics.json, metrics.md and metrics.png, atomically.

    metrics.json holds `evaluations` (one per model and town), `methods` (per method and town, pooled over
    runs) and `bootstrap`; with a single evaluation its metrics are also at the top level."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / n for n in ("episodes.csv", "metrics.json", "metrics.md", "metrics.png")]
    table = [{"run": m["run"], "method": m["method"], **r} for rows, m in results for r in rows]
    fields = list(dict.fromkeys(k for r in table for k in r))

    def write_csv(tmp: str) -> None:
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields, restval="")
            writer.writeheader()
            writer.writerows(table)

    groups = method_groups(results)
    data: dict[str, Any] = {}
    if len(results) == 1:
        data.update(results[0][1])
    data.update(
        {"bootstrap": bootstrap_settings(), "evaluations": [m for _, m in results], "methods": groups}
    )
    atomic_write(paths[0], write_csv)
    atomic_write(paths[1], lambda p: Path(p).write_text(json.dumps(data, indent=2)))
    atomic_write(paths[2], lambda p: Path(p).write_text(_markdown(results, groups)))
    atomic_write(paths[3], lambda p: plot_metrics(groups, Path(p)), suffix=".png")
    return paths
