"""`covlm sweep`: train and evaluate methods x seeds as parallel jobs (Ray or local processes)."""

from __future__ import annotations

from pathlib import Path

import typer

from covlm_mj.cli.common import PRESET_HELP, WIDE_OPTION, console, fail, print_eval_tables


def sweep(
    methods: list[str] = typer.Option(
        ["rl,mrl,covlm"], "--methods", help="Methods to train: repeat or comma list (rl, mrl, covlm)."
    ),
    seeds: str = typer.Option("0", help="Training seeds: 0,1,2, a range 0-2, or both (0-2,5)."),
    towns: list[str] = typer.Option(
        ["seen,unseen"], "--towns", help="Evaluation towns: repeat or comma list (names, aliases, paths)."
    ),
    train_town: str = typer.Option("seen", help="Training town: name, alias or path."),
    timesteps: int | None = typer.Option(None, help="Environment steps per run (default: the preset's)."),
    preset: str = typer.Option("fast", help=PRESET_HELP),
    episodes: int = typer.Option(10, help="Evaluation episodes per run and town."),
    set_: list[str] = typer.Option([], "--set", help="Any config value for every run, e.g. ppo.n_steps=512."),
    routes: list[Path] = typer.Option(
        [], help="An eval-routes file used instead of its town's shipped one; repeatable."
    ),
    out: Path = typer.Option(
        Path("runs/sweep"), help="Sweep folder; run the same command again to continue a stopped sweep."
    ),
    engine: str = typer.Option("auto", help="auto (ray if installed, else local), ray or local."),
    address: str | None = typer.Option(
        None, help="Join this Ray cluster (e.g. auto or ray://host:10001) instead of a local Ray."
    ),
    cpus_per_job: int | None = typer.Option(
        None,
        help="CPUs per job, and its PPO update and physics threads (default: the processes its training "
        "runs: 1, or run.n_envs / run.worlds_per_process; run.n_envs with run.vectorize=subprocess).",
    ),
    parallel: int | None = typer.Option(
        None, help="Jobs at once on this machine (default: cores // cpus-per-job)."
    ),
    workers: int | None = typer.Option(None, help="Evaluation processes per job (default: cpus-per-job)."),
    wide: bool = WIDE_OPTION,
) -> None:
    """Train every method x seed and evaluate each run, as parallel jobs; then the `eval` tables of all
    finished runs (runs of one method pool their seeds). Failed jobs are retried once; finished ones are
    skipped when the sweep is run again. On Ray each job runs in a scratch folder on its node
    ($COVLM_SCRATCH, else the node's temp dir) and its run directory comes back to OUT at every
    checkpoint and at the end: a cluster needs no shared file system."""
    from covlm_mj.experiments.sweep import SweepConfig, parse_seeds, run_sweep, split_list

    try:
        cfg = SweepConfig(
            methods=split_list(methods),
            seeds=parse_seeds(seeds),
            out=out,
            train_town=train_town,
            towns=split_list(towns),
            timesteps=timesteps,
            preset=preset,
            episodes=episodes,
            sets=tuple(set_),
            routes=tuple(str(r) for r in routes),
            workers=workers,
            engine=engine,
            address=address,
            cpus_per_job=cpus_per_job,
            parallel=parallel,
        )
        report = run_sweep(cfg, log=lambda line: console.print(line, highlight=False))
    except KeyboardInterrupt as err:  # Ctrl-C: 130, SIGTERM: 143 (TrainingInterrupted)
        console.print(f"[yellow]interrupted; run the same command again to continue ({out})[/yellow]")
        raise typer.Exit(getattr(err, "exit_code", 130)) from None
    except ValueError as err:
        fail(err)
    if report.results:
        print_eval_tables(report.results, episodes, wide, report.stats)
    else:
        console.print("[yellow]no finished jobs: no tables written[/yellow]")
    for path in report.paths:
        console.print(f"wrote {path}")
    if report.failed:
        for rec in report.failed:
            console.print(f"[red]failed:[/red] {rec.name}: {rec.error} (see {rec.run_dir}/error.log)")
        raise typer.Exit(1)
