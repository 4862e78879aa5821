"""`covlm bench`: every benchmark in one run, as JSON (machine header, medians with spread) and table rows.

`BenchConfig.quick()` is the ~20-second budget (one town, few steps, one env per training run);
`BenchConfig()` the full one behind results/performance.md.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from covlm_mj.atomic import atomic_write
from covlm_mj.bench import batched as batched_bench
from covlm_mj.bench import env as env_bench
from covlm_mj.bench.peers import peer_rates
from covlm_mj.bench.render import GL_RENDERER, panorama_rates
from covlm_mj.bench.timing import Figure, gl_renderer_string, machine_info, repeat
from covlm_mj.bench.train import training_rate
from covlm_mj.bench.vlm import dialogue_rates
from covlm_mj.towns.registry import resolve_town

SECTIONS = ("physics", "env", "render", "vlm", "train", "memory", "peers", "batched")
METHODS = ("rl", "mrl", "covlm")


@dataclass
class BenchConfig:
    """Budgets of each section; every figure is a median over `repeats`."""

    towns: tuple[str, ...] = ("seen", "unseen")  # the towns `covlm train` and `covlm eval` default to
    sections: tuple[str, ...] = SECTIONS
    repeats: int = 3
    env_steps: int = 1000
    physics_substeps: int = 20000
    render_frames: int = 20
    render_poses: int = 8
    vlm_queries: int = 200
    train_n_steps: int = 1024
    train_n_envs: tuple[int, ...] = (1, 4)  # the fast preset's 4, and 1
    resets: int = 1000
    peer_steps: int = 300
    batched_ks: tuple[int, ...] = (1, 4, 16, 64)  # worlds per process
    batched_world_steps: int = 2000
    batched_pk: tuple[tuple[int, int], ...] = ((1, 8), (2, 4))  # processes x worlds each

    def __post_init__(self) -> None:
        bad = [s for s in self.sections if s not in SECTIONS]
        if bad:
            raise ValueError(f"unknown bench section(s) {', '.join(bad)}; allowed: {', '.join(SECTIONS)}")
        if self.repeats < 1:
            raise ValueError(f"repeats must be >= 1, got {self.repeats}")
        for town in self.towns:
            resolve_town(town)  # an unknown town fails here, in one line, before anything runs

    @classmethod
    def quick(cls, **overrides: Any) -> BenchConfig:
        """About 20 s on a 2-core laptop: one town, small budgets, one env per training run."""
        small = dict(
            towns=("seen",), repeats=2, env_steps=150, physics_substeps=2000, render_frames=6,
            render_poses=2, vlm_queries=20, train_n_steps=64, train_n_envs=(1,), resets=20, peer_steps=20,
            batched_ks=(1, 4), batched_world_steps=120, batched_pk=((2, 2),),
        )  # fmt: skip
        return cls(**{**small, **overrides})


def bench_physics(cfg: BenchConfig) -> dict:
    """mj_step substeps/s of each town's model with regular traffic: the floor of the env figures."""
    out = {}
    for town in cfg.towns:
        env = env_bench.make_env(town, "regular")
        fig = repeat(lambda env=env: env_bench.physics_rate(env, cfg.physics_substeps), cfg.repeats)
        out[town] = {
            "mj_substeps_per_s": fig.to_dict(0),
            "substeps_per_env_step": env.world.substeps,
            "ngeom": int(env.world.model.ngeom),
        }
        env.close()
    return out


def bench_env(cfg: BenchConfig, physics: dict) -> dict:
    """Env steps/s per mode, one core, and the overhead ratio against the physics (+ render) floor."""
    out: dict = {}
    for town in cfg.towns:
        out[town] = {}
        floor = physics.get(town, {}).get("mj_substeps_per_s", {}).get("median")
        for mode in env_bench.ENV_MODES:
            if mode == "covlm":
                fig = Figure.of(
                    [env_bench.guided_rate(town, cfg.env_steps, 100 * r) for r in range(cfg.repeats)]
                )
                out[town][mode] = {"steps_per_s": fig.to_dict()}
                continue
            env = env_bench.make_env(town, mode)
            fig = Figure.of([env_bench.env_rate(env, cfg.env_steps, 100 * r) for r in range(cfg.repeats)])
            row = {"steps_per_s": fig.to_dict()}
            if floor and mode != "empty":  # the floor is measured with regular traffic
                render_s = env_bench.render_seconds(env, mode, max(cfg.render_frames, 5))
                ratio = env_bench.overhead_ratio(fig.median, floor, env.world.substeps, render_s)
                row |= {"render_ms": round(1000 * render_s, 3), "overhead_ratio": round(ratio, 2)}
            out[town][mode] = row
            env.close()
    return out


def bench_render(cfg: BenchConfig) -> dict:
    return {t: panorama_rates(t, cfg.render_frames, cfg.repeats, cfg.render_poses) for t in cfg.towns}


def bench_vlm(cfg: BenchConfig) -> dict:
    return dialogue_rates(cfg.towns[-1], cfg.vlm_queries, cfg.repeats)


#: The image methods also run with the per-pixel one-hot encoder the fast preset used before `seg_grid`.
ONE_HOT = ("env.seg_cell=1",)


def bench_train(cfg: BenchConfig) -> dict:
    """Training steps/s per method and env count, each a rollout of `train_n_steps` steps in all (split
    over the envs, as the fast preset does) and its update; medians of `repeats` pairs. RL and M-RL are
    also measured with one env and the one-hot encoder (the figures before issue #14)."""
    out: dict = {}
    for method in METHODS:
        by_n = {str(n): _rate(cfg, method, n) for n in cfg.train_n_envs}
        if method != "covlm":
            by_n["1, one-hot encoder"] = _rate(cfg, method, 1, ONE_HOT)
        out[method] = by_n
    return out


def _rate(cfg: BenchConfig, method: str, n_envs: int, sets: tuple[str, ...] = ()) -> dict:
    n_steps = max(cfg.train_n_steps // n_envs, 1)
    return training_rate(method, n_envs, n_steps, repeats=cfg.repeats, sets=sets)


def bench_memory(cfg: BenchConfig) -> dict:
    town = cfg.towns[0]
    return {
        "env_process_peak_mb": env_bench.env_process_peak_mb(town, "all", min(cfg.env_steps, 200)),
        "reset_memory": env_bench.reset_memory(town, cfg.resets),
    }


def bench_peers(cfg: BenchConfig, env: dict) -> dict:
    """highway-env beside our camera-free env with regular traffic (per simulated second)."""
    ours = env.get(cfg.towns[0], {}).get("regular", {}).get("steps_per_s", {}).get("median")
    if ours is None:
        return {"skipped": "needs the env section (camera-free, regular traffic) for the ratio"}
    ours_sim = ours * 0.1  # 10 Hz control
    return {"ours_sim_s_per_wall_s": round(ours_sim, 1), **peer_rates(cfg.peer_steps, cfg.repeats, ours_sim)}


def bench_batched(cfg: BenchConfig, physics: dict) -> dict:
    """The batched simulator against the single env (first town), and training subprocess vs batched."""
    town = cfg.towns[0]
    floor = physics.get(town, {}).get("mj_substeps_per_s", {}).get("median")
    if floor is None:
        floor = repeat(lambda: env_bench.physics_rate(env_bench.make_env(town, "regular"), 2000), 1).median
    envs = batched_bench.batched_rates(
        town, cfg.batched_ks, cfg.batched_world_steps, cfg.repeats, floor, cfg.batched_pk
    )
    n_envs = max(cfg.train_n_envs)
    train = batched_bench.training_rates(METHODS, n_envs, cfg.train_n_steps, cfg.repeats)
    return {"town": town, "floor_substeps_per_s": floor, **envs, "train": {"n_envs": n_envs, **train}}


#: section -> runner(cfg, results so far): env uses the physics floor, peers our env figure
SECTION_RUNNERS = {
    "physics": lambda cfg, _: bench_physics(cfg),
    "env": lambda cfg, r: bench_env(cfg, r.get("physics", {})),
    "render": lambda cfg, _: bench_render(cfg),
    "vlm": lambda cfg, _: bench_vlm(cfg),
    "train": lambda cfg, _: bench_train(cfg),
    "memory": lambda cfg, _: bench_memory(cfg),
    "peers": lambda cfg, r: bench_peers(cfg, r.get("env", {})),
    "batched": lambda cfg, r: bench_batched(cfg, r.get("physics", {})),
}


def run_bench(cfg: BenchConfig, log=print) -> dict:
    """Runs the configured sections in order; `log` gets one line per finished section."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the env figures are one-core figures
    os.environ.setdefault("LP_NUM_THREADS", "0")  # llvmpipe on the calling thread (before any context)
    result: dict[str, Any] = {"machine": machine_info(), "config": dataclasses.asdict(cfg)}
    t_start = time.perf_counter()
    try:
        for section in cfg.sections:
            t0 = time.perf_counter()
            result[section] = SECTION_RUNNERS[section](cfg, result)
            log(f"{section}: {time.perf_counter() - t0:.1f} s")
    finally:
        torch.set_num_threads(threads)
    result["machine"]["gl_renderer"] = GL_RENDERER.get("name") or gl_renderer_string()
    result["wall_s"] = round(time.perf_counter() - t_start, 1)
    return result


def write_json(result: dict, path: Path) -> Path:
    """Writes the result atomically (a crash never leaves half a file)."""
    path = Path(path)
    atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(result, indent=2)))
    return path


def write_markdown(result: dict, path: Path) -> Path:
    """Writes `markdown(result)` atomically."""
    path = Path(path)
    atomic_write(path, lambda tmp: Path(tmp).write_text(markdown(result)))
    return path


def _fig(d: dict, unit: str) -> str:
    lo, hi = d["spread"]
    return f"{d['median']:g} {unit} [{lo:g}-{hi:g}]"


def table_rows(result: dict) -> list[tuple[str, str, str]]:
    """(section, what, figure) rows of a bench result, for a readable table."""
    rows = []
    for town, r in result.get("physics", {}).items():
        rows.append(
            ("physics", f"{town} mj_step (regular traffic)", _fig(r["mj_substeps_per_s"], "substeps/s"))
        )
    for town, modes in result.get("env", {}).items():
        for mode, r in modes.items():
            extra = f", overhead {r['overhead_ratio']}" if "overhead_ratio" in r else ""
            rows.append(("env", f"{town} {mode}", _fig(r["steps_per_s"], "steps/s") + extra))
    for town, r in result.get("render", {}).items():
        for v in r.values():
            if isinstance(v, dict):
                label = f"{town} six views {v['view']}"
                rows.append(("render", label, _fig(v["panoramas_per_s"], "panoramas/s")))
    for name, v in result.get("vlm", {}).items():
        if name == "embedding":
            for how in ("computed", "stored"):
                label = f"plan embedding ({v['reasoner']} plans), {how}"
                rows.append(("vlm", label, _fig(v[how], "plans/s")))
        elif isinstance(v, dict):
            rows.append(("vlm", f"{name} backend", _fig(v, "dialogues/s")))
    for method, by_n in result.get("train", {}).items():
        for n, v in by_n.items():
            rows.append(("train", f"{method}, {n} env(s)", _fig(v["train_steps_per_s"], "steps/s")))
    mem = result.get("memory", {})
    if mem:
        rows.append(("memory", "env process peak (six cameras)", f"{mem['env_process_peak_mb']:g} MB"))
        r = mem["reset_memory"]
        rows.append(
            ("memory", f"RSS over {r['resets']} resets", f"{r['rss_before_mb']} -> {r['rss_after_mb']} MB")
        )
    peers = result.get("peers", {})
    for env_id, v in peers.items():
        if isinstance(v, dict) and "steps_per_s" in v:
            what = f"{_fig(v['steps_per_s'], 'steps/s')}, {v['sim_s_per_wall_s']} sim s/s"
            rows.append(("peers", f"highway-env {env_id}", f"{what}; ours/peer {v['ours_over_peer_sim_s']}x"))
    if "skipped" in peers:
        rows.append(("peers", "highway-env", peers["skipped"]))
    rows += _batched_rows(result.get("batched", {}))
    return rows


def _batched_rows(b: dict) -> list[tuple[str, str, str]]:
    rows = []
    labels = (("x_single", "x single"), ("overhead_ratio", "overhead"))
    for mode in batched_bench.MODES:
        for what, r in b.get(mode, {}).items():
            extra = "".join(f", {label} {r[key]}" for key, label in labels if key in r)
            figure = _fig(r["world_steps_per_s"], "steps/s") + extra
            rows.append(("batched", f"{b['town']} {mode}, {what}", figure))
    for what, r in b.get("processes", {}).items():
        rows.append(("batched", f"{b['town']} regular, {what}", _fig(r["world_steps_per_s"], "steps/s")))
    train = b.get("train", {})
    for method, by_mode in train.items():
        if isinstance(by_mode, dict):
            for mode, v in by_mode.items():
                label = f"train {method}, {train['n_envs']} envs, {mode}"
                rows.append(("batched", label, _fig(v["train_steps_per_s"], "steps/s")))
    return rows


def markdown(result: dict) -> str:
    """The bench result as a Markdown table under a one-line machine header."""
    m = result["machine"]
    lines = [
        f"Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, MuJoCo {m['mujoco']}, "
        f"torch {m['torch']}; GL {m['MUJOCO_GL']} ({m.get('gl_renderer', '?')}); load at start "
        f"{m['load_avg']}. Figures: median [min-max] over {result['config']['repeats']} repeats.",
        "",
        "| section | what | figure |",
        "|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in table_rows(result)]
    return "\n".join(lines) + "\n"
