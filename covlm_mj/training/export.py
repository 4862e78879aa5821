"""A trained run made small enough to ship: the policy without the optimiser's state (Adam's two moment
buffers are two thirds of a model.zip), with the files evaluation needs. The result is an ordinary run
directory that `covlm eval --model` and `load_run` read unchanged and that gives the same actions; it
cannot be resumed (no checkpoint, and a resumed Adam would restart its moments)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from covlm_mj.atomic import atomic_write
from covlm_mj.provenance import provenance
from covlm_mj.training.callbacks import NORMALIZE_STATS
from covlm_mj.training.config import ConfigError
from covlm_mj.training.rundir import (
    CONFIG,
    GUIDANCE_RECORD,
    MODEL,
    PROVENANCE,
    fresh_run_dir,
    is_checkpoint,
    run_config,
)
from covlm_mj.training.train import load_model

KEPT = (
    CONFIG,
    NORMALIZE_STATS,
    GUIDANCE_RECORD,
    PROVENANCE,
    "episodes.csv",
)  # evaluation, provenance, curves
EXPORT_RECORD = "export.json"


def export_run(path: Path | str, out: Path) -> dict[str, Any]:
    """Write the evaluation-only copy of the run at `path` (a run directory or model zip) into `out` (a new
    directory); returns what `export.json` records: source, sizes, what was dropped."""
    run_dir, cfg, model_path = run_config(path)
    if is_checkpoint(model_path):
        raise ConfigError(f"{run_dir}: no {MODEL} (an interrupted run); finish it with --resume first")
    model = load_model(model_path, cfg)
    optimizer = model.policy.optimizer
    model.policy.optimizer = type(optimizer)(model.policy.parameters(), **optimizer.defaults)  # no state
    with fresh_run_dir(out):
        atomic_write(out / MODEL, lambda p: model.save(p), suffix=".zip")
        for name in KEPT:
            if (run_dir / name).is_file():
                shutil.copyfile(run_dir / name, out / name)
        record = {
            "source": str(run_dir.resolve()),  # absolute: the report tells copy from original by it
            "method": cfg.method,
            "model_bytes": (out / MODEL).stat().st_size,
            "source_model_bytes": model_path.stat().st_size,
            "dropped": "optimizer state (evaluation only; not resumable)",
            "exported_by": provenance(),
        }
        atomic_write(out / EXPORT_RECORD, lambda p: Path(p).write_text(json.dumps(record, indent=2)))
    return record
