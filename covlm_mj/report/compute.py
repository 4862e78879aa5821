"""The compute behind a report: each sweep's jobs, their wall time and the CPU-hours they were given.

Read from the `sweep.json` files at or below the report's sources (`covlm sweep` records every job's
train and eval seconds and the CPUs it held). CPU-hours = wall hours x `--cpus-per-job`: what the jobs
were allotted, an upper bound on what they used.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from covlm_mj.experiments.sweep import SWEEP
from covlm_mj.report.collect import shown_path

CAPTION = "Compute: the sweeps' jobs (CPU-hours = wall hours x the CPUs each job held)"
FINISHED = ("done", "skipped")  # skipped: finished by an earlier run of the sweep, its times recorded then
HEADER = ["sweep", "jobs finished", "train (h)", "eval (h)", "CPUs per job", "CPU-hours", "engine", "dates"]


def sweep_records(folders: Sequence[Path]) -> list[tuple[Path, dict[str, Any]]]:
    """(folder, sweep.json contents) of every sweep at or below `folders`, once each, unreadable ones
    skipped."""
    seen: dict[Path, dict[str, Any]] = {}
    for folder in folders:
        for path in sorted(Path(folder).rglob(SWEEP)):
            try:
                record = json.loads(path.read_text())
            except (OSError, json.JSONDecodeError):
                continue
            if isinstance(record, dict) and isinstance(record.get("jobs"), list):
                seen.setdefault(path.parent.resolve(), record)
    return list(seen.items())


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.2f}"


def compute_rows(folders: Sequence[Path]) -> tuple[list[str], list[list[str]]]:
    """The compute table: one row per sweep (jobs done, train and eval hours, CPUs per job, CPU-hours,
    engine, first and last date) and a total row when there are several."""
    rows, totals = [], [0, 0.0, 0.0, 0.0]
    for folder, record in sweep_records(folders):
        done = [j for j in record["jobs"] if j.get("status") in FINISHED]
        train = sum(float(j.get("train_s") or 0.0) for j in done)
        evaluate = sum(float(j.get("eval_s") or 0.0) for j in done)
        cpus = int((record.get("config") or {}).get("cpus_per_job") or 1)
        cpu_h = (train + evaluate) * cpus
        dates = " - ".join(
            d[:10] for d in dict.fromkeys(record.get(k) or "" for k in ("started", "finished")) if d
        )
        rows.append(
            [shown_path(folder), f"{len(done)} of {len(record['jobs'])}", _hours(train), _hours(evaluate),
             str(cpus), _hours(cpu_h), str(record.get("engine", "")), dates]
        )  # fmt: skip
        for i, value in enumerate((len(done), train, evaluate, cpu_h)):
            totals[i] += value
    if len(rows) > 1:
        jobs, train, evaluate, cpu_h = totals
        rows.append(["total", str(jobs), _hours(train), _hours(evaluate), "", _hours(cpu_h), "", ""])
    return HEADER, rows
