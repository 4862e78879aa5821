"""The `covlm` command line: it parses arguments and calls the library, nothing more."""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import typer

from covlm_mj.cli.bench_cmd import bench
from covlm_mj.cli.cache_cmd import cache_app
from covlm_mj.cli.common import (
    DEBUG_ENV,
    DENSITY_HELP,
    PRESET_HELP,
    WIDE_OPTION,
    at_least,
    console,
    debugging,
    error_line,
    fail,
    print_drive_tables,
    print_eval_tables,
    print_notes,
    print_training_plan,
    usage_error,
)
from covlm_mj.cli.doctor_cmd import doctor
from covlm_mj.cli.report_cmd import report
from covlm_mj.cli.sweep_cmd import sweep
from covlm_mj.cli.towns_cmd import towns_app
from covlm_mj.cli.vlm_cmd import vlm_app

app = typer.Typer(help="COVLM-RL on a MuJoCo driving testbed.", no_args_is_help=True, add_completion=False)
app.add_typer(towns_app, name="towns")
app.add_typer(vlm_app, name="vlm")
app.add_typer(cache_app, name="cache")


@app.callback()
def _main(
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks (also: COVLM_DEBUG=1)."),
) -> None:
    """COVLM-RL on a MuJoCo driving testbed."""
    import os

    if debug:
        os.environ[DEBUG_ENV] = "1"
    gl = os.environ.get("MUJOCO_GL")
    if gl is not None and gl.strip().lower() not in ("egl", "osmesa", "glfw"):
        hint = "use MUJOCO_GL=egl (Debian libegl1) or MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa (libosmesa6)"
        fail(ValueError(f"MUJOCO_GL={gl!r} is not an off-screen GL backend: {hint}"))


@app.command()
def drive(
    town: str = typer.Option("seen", help="Town name, alias (seen/unseen) or path to a town file."),
    episodes: int = typer.Option(5, callback=at_least(1), help="Number of episodes."),
    seed: int = typer.Option(0, help="Seed of the first episode (episode k uses seed + k)."),
    density: str = typer.Option("empty", help=DENSITY_HELP),
    policy: str = typer.Option(
        "pure_pursuit",
        help="expert (privileged: keeps gaps, yields at junctions) or pure_pursuit (blind to traffic).",
    ),
    out: Path | None = typer.Option(None, help="Write the per-episode summaries and the aggregate as JSON."),
    wide: bool = WIDE_OPTION,
) -> None:
    """Drive random routes with a scripted driver and print the paper's metrics, then CARLA's leaderboard
    metrics (DS = RC-LB x IS, infractions per km driven)."""
    from covlm_mj.evaluation.episodes import drive_episodes

    try:
        summaries, metrics = drive_episodes(town, episodes, seed, policy, density=density)
    except ValueError as err:
        fail(err)
    print_drive_tables(policy, town, summaries, metrics, wide)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"episodes": summaries, "metrics": metrics}, indent=2))
        console.print(f"wrote {out}")


def _train_overrides(options: dict, given: set[str]) -> dict:
    """The config overrides of `covlm train`'s options; only those in `given` (all for a new run)."""
    o = {k: v for k, v in options.items() if k in given}
    out: dict = {"env": {}, "run": {}}
    for key, section, field in (
        ("town", "env", "town"), ("seed", "run", "seed"), ("n_envs", "run", "n_envs"),
        ("timesteps", "run", "timesteps"), ("checkpoint_every", "run", "checkpoint_every"),
        ("out_dir", "run", "out_dir"),
    ):  # fmt: skip
        if o.get(key) is not None:
            out[section][field] = o[key]
    if o.get("method") is not None:
        out["method"] = o["method"]
    if o.get("density") is not None:
        out["env"]["traffic"] = {"density": o["density"]}
    if o.get("with_seg_image"):
        out["env"]["seg_camera"] = "front"
    guidance = {
        k: o[n]
        for n, k in (("backend", "backend"), ("vlm_model", "model"), ("every", "every_n_steps"))
        if o.get(n) is not None
    }
    if o.get("no_plan_embedding"):
        guidance["plan_embedding"] = False
    if guidance:
        out["guidance"] = guidance
    if o.get("lam") is not None or o.get("no_consistency"):
        out["consistency"] = {"coef": 0.0 if o.get("no_consistency") else o["lam"]}
    return {k: v for k, v in out.items() if v != {}}


def _given(ctx: typer.Context) -> set[str]:
    """The options the user typed (or set through the environment), not left at their defaults."""
    defaults = ("DEFAULT", "DEFAULT_MAP")  # by name: typer may ship its own click and enum
    return {
        name for name in ctx.params if getattr(ctx.get_parameter_source(name), "name", "") not in defaults
    }


@app.command()
def train(
    ctx: typer.Context,
    method: str = typer.Option("covlm", help="rl, mrl or covlm."),
    town: str = typer.Option("seen", help="Training town: name, alias or path."),
    timesteps: int | None = typer.Option(
        None,
        callback=at_least(1),
        help="Environment steps (default: the preset's); with --resume, the run's new total.",
    ),
    seed: int = typer.Option(0, help="Seed of everything in the run."),
    n_envs: int | None = typer.Option(
        None,
        callback=at_least(1),
        help="Parallel envs, subprocesses when > 1 (default: the preset's; fast: 4).",
    ),
    preset: str = typer.Option("fast", help=PRESET_HELP),
    backend: str | None = typer.Option(None, help="VLM backend for covlm: seg, oracle, hf, openai."),
    vlm_model: str | None = typer.Option(
        None, "--model", help="The VLM of --backend hf or openai: a folder (results/vlm/model) or a Hub id."
    ),
    lam: float | None = typer.Option(None, "--lambda", help="Consistency loss weight (0 = plain PPO)."),
    every: int | None = typer.Option(None, help="Query the VLM every N steps."),
    density: str | None = typer.Option(None, help=DENSITY_HELP),
    no_consistency: bool = typer.Option(False, help="Ablation: lambda = 0."),
    no_plan_embedding: bool = typer.Option(False, help="Ablation: no plan embedding in the observation."),
    with_seg_image: bool = typer.Option(False, help="Ablation: covlm also sees the front segmentation view."),
    checkpoint_every: int | None = typer.Option(
        None, callback=at_least(1), help="Checkpoint period in steps."
    ),
    out_dir: str | None = typer.Option(None, help="Parent folder of the run directory (default runs/)."),
    run_dir: Path | None = typer.Option(None, help="Exact run directory (instead of a new one in out-dir)."),
    set_: list[str] = typer.Option([], "--set", help="Any config value, e.g. --set ppo.n_steps=512."),
    resume: Path | None = typer.Option(None, help="Continue this run directory from its last checkpoint."),
    override: bool = typer.Option(
        False, help="With --resume: apply options that change the run's config (otherwise refused)."
    ),
) -> None:
    """Train a policy (PPO; COVLM-RL adds VLM guidance and the consistency loss). SIGINT (Ctrl-C) and
    SIGTERM save a checkpoint and exit with 130 and 143."""
    from covlm_mj.training import train as training
    from covlm_mj.training.config import resolve_config
    from covlm_mj.training.rundir import run_lock
    from covlm_mj.vlm.guidance import GuidanceFailure

    options = dict(ctx.params)
    given = _given(ctx)
    try:
        if resume is not None:
            misplaced = sorted(given & {"preset", "run_dir", "out_dir"})
            if misplaced:
                raise ValueError(f"--{misplaced[0].replace('_', '-')} applies to new runs, not to --resume")
            overrides = _train_overrides({**options, "timesteps": None}, given)
            cfg, changes = training.resume_config(resume, timesteps, overrides, set_, override)
            with run_lock(resume):  # a run another process trains is refused before "resuming" is said
                done = training.steps_done(resume)
                console.print(f"resuming {resume} at step {done:,} of {cfg.run.timesteps:,}")
                for change in changes:
                    console.print(f"changed: {change}")
                run_dir = training.resume(resume, True, timesteps, overrides, set_, override)
        else:
            if override:
                raise ValueError("--override applies with --resume only")
            all_options = given | {"town", "seed"}  # a new run: these CLI defaults count; n_envs: preset's
            cfg = resolve_config(method, preset, _train_overrides(options, all_options), set_)
            planned = training.planned_timesteps(cfg, cfg.run.timesteps)
            print_training_plan(cfg, planned, training.rollout_size(cfg), seed)
            run_dir = training.train(cfg, run_dir=run_dir)
    except KeyboardInterrupt as err:
        console.print(f"[yellow]{err}[/yellow]")
        raise typer.Exit(getattr(err, "exit_code", 130)) from None
    except (ValueError, GuidanceFailure) as err:
        fail(err)
    console.print(f"run directory: {run_dir}")


@app.command("eval")
def eval_(
    model: list[Path] = typer.Option(
        ...,
        help="A run directory (or a model zip inside one), or a scripted driver (expert, pure_pursuit); "
        "repeat to compare.",
    ),
    town: list[str] = typer.Option(
        [],
        help="Evaluation town: name, alias or path; repeat (seen, unseen). Default: unseen, or the towns "
        "of the --routes leaderboard files.",
    ),
    episodes: int | None = typer.Option(
        None,
        help="Episodes per model and town: the town's first N eval routes (past the file's end they "
        "repeat with new seeds). Default: 10, or every route of a --routes leaderboard file.",
    ),
    seed: int = typer.Option(0, help="Added to every eval route's seed (seeds stay disjoint from training)."),
    density: str | None = typer.Option(
        None, help=f"{DENSITY_HELP[:-1]}, for every episode (default: each eval route's)."
    ),
    routes: list[Path] = typer.Option(
        [],
        help="An eval-routes file used instead of its town's shipped one (assets/eval_routes/), or a CARLA "
        "leaderboard route file (.xml, leaderboard 1.0 or 2.0; its scenarios are not run); repeatable.",
    ),
    scenario: str | None = typer.Option(
        None, help="A critical-object scenario in every episode (name or YAML file; default: each route's)."
    ),
    video_episodes: str = typer.Option(
        "",
        help="Also record these episodes (0,3 or 0-2) as H.264 MP4s with a timeline of actions and VLM "
        "dialogues, in OUT/videos/ (for `covlm report`).",
    ),
    split: str = typer.Option(
        "test",
        help="Route set: test (the eval routes of every table) or validation (other seeds, for choosing "
        "settings without touching the eval routes).",
    ),
    workers: int = typer.Option(1, help="Processes running episodes (same results as one)."),
    out: Path | None = typer.Option(
        None, help="Folder for episodes.csv, metrics.json, metrics.md, metrics.png (and dialogues)."
    ),
    stochastic: bool = typer.Option(
        False, help="Sample the policy's actions (seeded per episode) instead of its mean: not the protocol."
    ),
    wide: bool = WIDE_OPTION,
) -> None:
    """Evaluate trained runs on the fixed eval routes: the paper's table (SR, TD, AD, RC, SM, SS, CDM, CDS,
    RM, RS) as mean [95% bootstrap CI], one row per model and town; runs of one method pool their seeds.
    Then CARLA's leaderboard metrics: driving score DS = RC-LB x infraction penalty IS, and the infractions
    per km driven."""
    from covlm_mj.evaluation.evaluate import evaluate_many
    from covlm_mj.evaluation.leaderboard_routes import LeaderboardRoutesWarning
    from covlm_mj.evaluation.results import write_results
    from covlm_mj.evaluation.rliable_stats import rliable_summary, write_rliable
    from covlm_mj.evaluation.runner import scripted_driver
    from covlm_mj.experiments.sweep import parse_seeds
    from covlm_mj.training.rundir import is_checkpoint, run_config
    from covlm_mj.vlm.guidance import GuidanceFailure

    try:
        for path in model:
            if scripted_driver(path) is not None:
                continue
            _, _, model_file = run_config(path)
            if is_checkpoint(model_file):
                console.print(f"note: {path} has no model.zip (an interrupted run): evaluating {model_file}")
        with warnings.catch_warnings(record=True) as caught:  # the route files' notes, as one line each
            warnings.simplefilter("always", LeaderboardRoutesWarning)
            results = evaluate_many(
                model,
                town,
                episodes,
                seed,
                density,
                routes,
                workers,
                out,
                True,
                not stochastic,
                split,
                scenario,
                parse_seeds(video_episodes, "--video-episodes") if video_episodes else (),
            )
    except KeyboardInterrupt:
        console.print("[yellow]interrupted; no results written[/yellow]")
        raise typer.Exit(130) from None
    except (ValueError, GuidanceFailure) as err:
        fail(err)
    print_notes(caught, LeaderboardRoutesWarning)

    stats = rliable_summary(results, first="covlm")
    print_eval_tables(results, len(results[0][0]), wide, stats)
    if out is not None:
        for path in write_results(out, results) + write_rliable(out, stats):
            console.print(f"wrote {path}")


@app.command("plot-curves")
def plot_curves(
    run_dirs: list[Path] = typer.Argument(..., help="Training run directories (each with an episodes.csv)."),
    out: Path = typer.Option(Path("curves.png"), "--out", "-o", help="PNG file to write."),
    window: int = typer.Option(20, callback=at_least(1), help="Moving-average window (episodes)."),
) -> None:
    """Overlay the training curves (episode reward, speed, survived distance; the paper's Fig. 4) of runs."""
    from covlm_mj.viz.curves import plot_training_curves, read_episodes

    runs = []
    for run in run_dirs:
        csv = run / "episodes.csv" if run.is_dir() else run
        if not csv.is_file():
            fail(ValueError(f"{run}: no episodes.csv (not a training run directory)"))
        data = read_episodes(csv)
        if data and not {"timesteps", "reward", "speed_mean", "distance_m"} <= set(data):
            fail(
                ValueError(
                    f"{csv}: not a training episodes.csv (needs timesteps, reward, speed_mean, distance_m)"
                )
            )
        if not data:
            console.print(f"[yellow]{csv}: no episodes yet[/yellow]")
        runs.append((csv.parent.name, csv))
    plot_training_curves(runs, out, window)
    console.print(f"wrote {out}")


@app.command("export")
def export(
    run: Path = typer.Argument(..., help="A finished run directory (or its model.zip)."),
    out: Path = typer.Option(..., "--out", "-o", help="New directory for the evaluation-only copy."),
) -> None:
    """Copy a run for shipping: the policy without the optimiser's state (about a third of the size), its
    config and normalisation statistics; `covlm eval --model OUT` gives the same episodes."""
    from covlm_mj.training.export import export_run

    try:
        record = export_run(run, out)
    except ValueError as err:
        fail(err)
    mb = record["model_bytes"] / 1e6
    console.print(f"wrote {out}: model.zip {mb:.1f} MB (was {record['source_model_bytes'] / 1e6:.1f} MB)")


@app.command("render-episode")
def render_episode(
    town: str = typer.Option("seen", help="Town name, alias or path."),
    seed: int = typer.Option(0, help="Episode seed."),
    out: Path = typer.Option(Path("episode.mp4"), help="MP4 file to write."),
    policy: str = typer.Option(
        "scripted", help="scripted (pure pursuit), random, or a run directory / model zip."
    ),
    density: str = typer.Option("regular", help=DENSITY_HELP),
    scenario: str | None = typer.Option(None, help="A critical-object scenario (name or YAML file)."),
    backend: str | None = typer.Option(
        None, help="Show this VLM backend's dialogue (scripted/random policies)."
    ),
    fps: float = typer.Option(10.0, callback=at_least(1.0), help="Frames per second of the video."),
    view_width: int = typer.Option(
        256, callback=at_least(32), help="Width of each camera view in the video (height = width/2)."
    ),
) -> None:
    """Run one episode and write an MP4: six segmentation views, bird's-eye map, bars, VLM dialogue."""
    from covlm_mj.evaluation.episodes import build_episode_runner
    from covlm_mj.viz.video import check_video_path, record_episode

    try:
        check_video_path(out)
        venv, act = build_episode_runner(policy, town, density, scenario, backend, seed)
        summary = record_episode(venv, act, out, seed, fps=fps, view_width=view_width)
        venv.close()
    except ValueError as err:
        fail(err)
    console.print(
        f"wrote {out}: {summary['frames']} frames, {summary['termination_reason']}, "
        f"route {100 * summary['route_completion']:.0f}%"
    )


app.command("bench")(bench)
app.command("doctor")(doctor)
app.command("sweep")(sweep)
app.command("report")(report)


def main() -> None:
    """The `covlm` console script: the app, with every error as one line on stderr and no traceback
    unless --debug or COVLM_DEBUG=1 asks for one. Exit codes: 2 bad input, 1 an unexpected error, 130
    and 143 stopped by SIGINT and SIGTERM."""
    try:
        code = app(standalone_mode=False)
    except typer.TyperException as err:  # usage errors: bad option values, unknown options
        code = usage_error(err)
    except (KeyboardInterrupt, typer.Abort):
        error_line("interrupted")
        code = 130
    except Exception as err:  # noqa: BLE001 - the last resort: one line, the traceback on request
        if debugging():
            raise
        error_line(f"{type(err).__name__}: {err} (rerun with --debug for the traceback)")
        code = 1
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
