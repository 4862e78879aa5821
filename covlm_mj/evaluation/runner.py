"""Evaluation episodes: which episodes to run (route, seed, traffic) and running them, in this process or
in a pool of forkserver workers, each with its own envs (one per density and scenario).

Episode k drives route k mod n of the town's eval-routes file (`covlm_mj.evaluation.routes`, n = 50 for
the shipped towns) with seed `entry.seed + seed + (k // n) * n`: the first n episodes are the file's routes
with their own seeds, later ones cycle through the routes again with new seeds. Traffic is the entry's
density (null: the run's own) unless `density` overrides it. Every episode is reset from its seed and
route, so the results are the same whatever the number of workers.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import signal
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from rich.progress import track

from covlm_mj.env.drivers.registry import DRIVERS, bind, driver_name, make_driver
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.env.metrics import EpisodeSummary
from covlm_mj.env.vec_env import base_env
from covlm_mj.evaluation.leaderboard import episode_scores
from covlm_mj.evaluation.leaderboard_routes import (
    is_leaderboard_file,
    leaderboard_towns,
    load_leaderboard_routes,
)
from covlm_mj.evaluation.protocol import PROTOCOL
from covlm_mj.evaluation.routes import (
    ROUTES_SEED,
    SPLITS,
    EvalRoute,
    EvalRouteSet,
    generate_eval_routes,
    known_scenario,
    load_eval_routes,
    routes_town,
)
from covlm_mj.evaluation.routes import routes_path as shipped_routes
from covlm_mj.rl.consistency import REFERENCE_KEY, action_meta_action, relative_agreement
from covlm_mj.sim.scenarios import available_scenarios
from covlm_mj.sim.traffic.config import DENSITY_NAMES
from covlm_mj.towns.registry import load_town
from covlm_mj.training.config import TrainConfig, resolve_config
from covlm_mj.training.train import load_run, run_config
from covlm_mj.viz.video import EpisodeVideo
from covlm_mj.vlm.guidance import META_ACTION_KEY, find_guidance

VIDEO_VIEW_WIDTH = 128  # camera views in eval videos: small files for reports
EVAL_SEED_OFFSET = ROUTES_SEED  # evaluation episodes never reuse a training seed
SUMMARY_FIELDS = tuple(f.name for f in dataclasses.fields(EpisodeSummary))
STUCK_FIELDS = ("stuck_cause", "stuck_ahead", "stuck_gap_m", "stuck_ahead_still_s", "stuck_at_junction")
COLLISION_FIELDS = ("collision_side", "collision_at_junction", "collision_other_speed_kmh")


def stuck_fields(info: dict[str, Any]) -> dict[str, Any]:
    """An episode row's record of what was ahead when it ended stuck (all None for other endings)."""
    cause = info.get("stuck_cause")
    if cause is None:
        return dict.fromkeys(STUCK_FIELDS)
    values = (cause["label"], cause["ahead"], cause["gap_m"], cause["ahead_still_s"], cause["at_junction"])
    return dict(zip(STUCK_FIELDS, values, strict=True))


def collision_fields(info: dict[str, Any]) -> dict[str, Any]:
    """Where on the ego a collision ending's contact was, whether at a junction, and the other object's
    speed (all None for other endings)."""
    record = info.get("collision") or {}
    return dict(
        zip(
            COLLISION_FIELDS, (record.get(k) for k in ("side", "at_junction", "other_speed_kmh")), strict=True
        )
    )


PROTOCOL_PRESET = "fast"  # scripted drivers are evaluated in the env of this preset (the CLI's default)


def scripted_driver(model: Path | str) -> str | None:
    """The driver's name when `model` names a scripted driver (expert, pure_pursuit) and no such file
    or directory exists; else None (a trained run)."""
    key = str(model).strip().lower().replace("-", "_")
    return driver_name(key) if key in DRIVERS and not Path(model).exists() else None


def model_config(model: Path | str) -> TrainConfig:
    """A trained run's config, or for a scripted driver the protocol preset's env (no cameras)."""
    if scripted_driver(model) is None:
        return run_config(model)[1]
    cfg = resolve_config("rl", PROTOCOL_PRESET)
    env = dataclasses.replace(cfg.env, seg_camera=None, maneuver_prior=False)
    return dataclasses.replace(cfg, env=env)


@dataclass(frozen=True)
class Task:
    """One evaluation episode: its index, route entry, seed and env group."""

    episode: int
    entry: EvalRoute
    seed: int
    density: str | None
    scenario: str | None
    video: str | None = None  # an MP4 path: the episode is also recorded (with its timeline)


def plan_tasks(
    routes: EvalRouteSet,
    episodes: int,
    seed: int = 0,
    density: str | None = None,
    scenario: str | None = None,
) -> list[Task]:
    """The episodes to run: route k mod n with seed entry.seed + seed + (k // n) * n; `density` and
    `scenario` replace every entry's own."""
    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    check_overrides(density, scenario)
    n = len(routes)
    out = []
    for k in range(episodes):
        entry = routes.routes[k % n]
        out.append(
            Task(
                k,
                entry,
                entry.seed + seed + (k // n) * n,
                density or entry.density,
                scenario or entry.scenario,
            )
        )
    return out


def check_overrides(density: str | None, scenario: str | None) -> None:
    """A ValueError naming a traffic density or scenario that does not exist, and what is allowed."""
    if density is not None and density not in DENSITY_NAMES:
        raise ValueError(f"unknown traffic density {density!r}; valid densities: {', '.join(DENSITY_NAMES)}")
    if scenario is not None and not known_scenario(scenario):
        names = ", ".join(available_scenarios())
        raise ValueError(f"unknown scenario {scenario!r}; valid scenarios: {names}, or a scenario YAML file")


RoutesArg = Path | str | EvalRouteSet | Sequence[Path | str] | None


def town_routes(town: str, routes: RoutesArg = None, split: str = "test") -> EvalRouteSet:
    """The route set for `town`: a given set or file, the given file whose `town` is this town (for a CARLA
    leaderboard `.xml` file: its routes of this town), its shipped file of `split` (test: the eval routes;
    validation: for choosing settings), or (a town without one) routes generated the way the shipped ones
    were, from the split's seeds."""
    if isinstance(routes, EvalRouteSet):
        return routes
    loaded = load_town(town)
    if isinstance(routes, (str, Path)):
        if is_leaderboard_file(routes):
            return load_leaderboard_routes(loaded, routes)
        return load_eval_routes(loaded, routes)
    for path in routes or ():
        if is_leaderboard_file(path):
            if loaded.name in leaderboard_towns(path):
                return load_leaderboard_routes(loaded, path)
        elif routes_town(path) == loaded.name:
            return load_eval_routes(loaded, path)
    shipped = shipped_routes(loaded.name, split=split)
    if shipped.is_file():
        return load_eval_routes(loaded, shipped)
    return generate_eval_routes(loaded, seed=SPLITS[split])


def episode_row(task: Task, env: Any, info: dict[str, Any]) -> dict[str, Any]:
    """The row of a finished episode: task, traffic, the summary, the stuck cause, NPC deadlocks and the
    CARLA leaderboard's infraction penalty and driving score."""
    row = {
        "episode": task.episode,
        "route": task.entry.index,
        "seed": task.seed,
        "town": env.town.name,
        "density": env.cfg.traffic.density,
        "scenario": env.cfg.scenario,
        **{k: info["summary"][k] for k in SUMMARY_FIELDS},
        **stuck_fields(info),
        # the class the ego hit (collision endings; the env's info has "" for none)
        "collision_with": info.get("collision_with") or None,
        # the ego's speed just before the contact: near 0 means it was struck standing, not driving into it
        "collision_speed_kmh": info.get("impact_speed_kmh"),  # only in a collision ending's info
        **collision_fields(info),
        "npc_deadlocks": info.get("npc_deadlocks", 0),
    }
    if task.entry.name is not None:  # a leaderboard route file's route id
        row["route_id"] = task.entry.name
    return {**row, **episode_scores(row)}


class EpisodeRunner:
    """Runs evaluation episodes of one trained run; one env per (density, scenario), built on first use."""

    def __init__(self, model: Path | str, town: str, log_dir: Path | None = None, deterministic: bool = True):
        """Nothing is built until the first episode. `deterministic=False` samples the policy's actions
        (each episode's sampling seeded by its task seed): for comparisons, not the protocol."""
        self.model, self.town, self.log_dir = model, town, log_dir
        self.deterministic = deterministic
        self.driver = scripted_driver(model)
        self.cfg = model_config(model)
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
            overrides = {"traffic": traffic, "scenario": scenario, **PROTOCOL.env_overrides()}
            if self.driver is not None:
                env = DrivingEnv(self.cfg.env, town=self.town, **overrides)
                self.envs[key] = (make_driver(self.driver), env, None)
                return self.envs[key]
            _, policy, venv = load_run(self.model, town=self.town, env_overrides=overrides, dialogue_log=log)
            self.envs[key] = (policy, venv, log)
        return self.envs[key]

    def episode(self, task: Task) -> tuple[dict[str, Any], str]:
        """One episode (deterministic unless the runner samples): its row and its dialogue log lines."""
        if self.driver is not None:
            return self._scripted_episode(task), ""
        policy, venv, log = self._env((task.density, task.scenario))
        offset = log.stat().st_size if log is not None and log.exists() else 0
        guidance = find_guidance(venv)
        before = guidance.stats() if guidance is not None else None
        venv.set_options({"route": task.entry.route})
        venv.seed(task.seed)
        obs = venv.reset()
        video = self._video(task, base_env(venv), guidance.dialogue(0) if guidance is not None else None)
        if not self.deterministic:
            th.manual_seed(task.seed)  # sampled actions: the same episode whatever the worker
        steps = agreed = 0
        while True:
            action, _ = policy.predict(obs, deterministic=self.deterministic)
            if guidance is not None:  # does the action point to the meta-action the policy was shown?
                agreed += self._agrees(action[0], obs)
            steps += 1
            obs, _, dones, infos = venv.step(action)
            if dones[0]:
                break
            if video is not None:
                video.add_frame(infos[0], guidance.dialogue(0) if guidance is not None else None)
        row = episode_row(task, base_env(venv), infos[0])
        if video is not None:
            video.close(infos[0]["summary"])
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

    @staticmethod
    def _video(task: Task, env: DrivingEnv, dialogue: Any) -> EpisodeVideo | None:
        """The task's video with its first frame (the state after reset), or None when not recorded."""
        if task.video is None:
            return None
        video = EpisodeVideo(env, Path(task.video), view_width=VIDEO_VIEW_WIDTH)
        video.add_frame(env.step_info(), dialogue)
        return video

    def _agrees(self, action: np.ndarray, obs: dict[str, np.ndarray]) -> bool:
        """Whether the action agrees with the meta-action the policy was shown, by the run's own
        prototypes' definition (the one its consistency loss trained)."""
        meta = int(np.argmax(obs[META_ACTION_KEY][0]))
        if self.cfg.consistency.prototypes == "relative":
            return relative_agreement(action, obs[REFERENCE_KEY][0], meta)
        return action_meta_action(action) == meta

    def _scripted_episode(self, task: Task) -> dict[str, Any]:
        driver, env, _ = self._env((task.density, task.scenario))
        obs, _ = env.reset(seed=task.seed, options={"route": task.entry.route})
        bind(driver, env)
        video = self._video(task, env, None)
        while True:
            obs, _, terminated, truncated, info = env.step(driver.act(obs))
            if terminated or truncated:
                break
            if video is not None:
                video.add_frame(info)
        if video is not None:
            video.close(info["summary"])
        return episode_row(task, env, info)

    def close(self) -> None:
        """Close every env."""
        for _, venv, _ in self.envs.values():
            venv.close()
        self.envs.clear()


_RUNNER: EpisodeRunner | None = None


def _init_worker(model: str, town: str, log_dir: str | None, deterministic: bool) -> None:
    """Worker process: Ctrl-C is the parent's to handle; the run's rollout torch threads; its own runner."""
    global _RUNNER
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _RUNNER = EpisodeRunner(model, town, Path(log_dir) if log_dir else None, deterministic)
    th.set_num_threads(_RUNNER.cfg.run.rollout_threads)


def _run_task(task: Task) -> tuple[dict[str, Any], str]:
    assert _RUNNER is not None
    return _RUNNER.episode(task)


def run_tasks(
    model: Path | str,
    town: str,
    tasks: Sequence[Task],
    workers: int,
    log_dir: Path | None,
    label: str | None,
    deterministic: bool = PROTOCOL.deterministic,
) -> Iterable[tuple[dict[str, Any], str]]:
    """The tasks' results in task order, in this process (workers = 1) or in a forkserver pool."""
    show = (lambda it: track(it, total=len(tasks), description=label)) if label else (lambda it: it)
    if workers <= 1:
        runner = EpisodeRunner(model, town, log_dir, deterministic)
        threads = th.get_num_threads()
        th.set_num_threads(runner.cfg.run.rollout_threads)  # more threads only contend with the simulator
        try:
            yield from show(runner.episode(t) for t in tasks)
        finally:
            runner.close()
            th.set_num_threads(threads)
        return
    ctx = multiprocessing.get_context("forkserver")
    args = (str(model), town, str(log_dir) if log_dir else None, deterministic)
    with ctx.Pool(min(workers, len(tasks)), initializer=_init_worker, initargs=args) as pool:
        yield from show(pool.imap(_run_task, tasks))
