"""What a report is made of, read from result folders: evaluations (`metrics.json` + `episodes.csv` of
`covlm eval --out` or `covlm sweep`), training runs (run directories: `config.yaml` + training
`episodes.csv`), and recorded episodes (`videos/*.mp4` with their `.timeline.json`).

A source is `DIR` or `LABEL=DIR`; a label names the variant (e.g. `lambda0=runs/sweep-lambda0`) and is put
before the method in every table and figure, so that ablations of one method stay apart."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from covlm_mj.experiments.sweep import SWEEP, load_results
from covlm_mj.viz.eval_plots import METHOD_NAMES
from covlm_mj.viz.video import timeline_path


def model_origin(run_dir: str) -> str:
    """The run a model was trained in: an exported copy (`covlm export`) names its source in export.json,
    so that evaluations of the copy and of the original count as one model."""
    path = Path(run_dir).resolve()
    try:
        return str(Path(json.loads((path / "export.json").read_text())["source"]).resolve())
    except (OSError, ValueError, KeyError, TypeError):
        return str(path)


@dataclass
class Evaluation:
    """One (model, town) evaluation: its metrics, its episode rows, and the row label of its variant."""

    metrics: dict[str, Any]
    rows: list[dict[str, Any]]
    label: str  # method name, prefixed by the source's label
    evaluated_at: str | None = None  # the commit of the code that evaluated it, where recorded

    @property
    def trained_at(self) -> list[str | None]:
        """The commits that trained the model: the run's provenance, else its sweep's commit."""
        if self.metrics.get("trained_at_commits"):
            return list(self.metrics["trained_at_commits"])
        run_dir = self.metrics.get("run_dir")
        return [sweep_commit(Path(run_dir))] if run_dir else []

    @property
    def condition(self) -> str:
        """The town as tables show it: with the scenario and any traffic but regular, when every episode
        had them (`carla_town03 · cut_in`, `carla_town02 · dense`), so such evaluations never pool with
        the plain ones."""
        parts = [self.metrics["town"]]
        for column, plain in (("scenario", ""), ("density", "regular")):
            values = {str(r.get(column) or "") for r in self.rows}
            if len(values) == 1 and (value := values.pop()) not in (plain, "None"):
                parts.append(value)
        return " · ".join(parts)

    @property
    def key(self) -> tuple[Any, ...]:
        """One model under one condition and variant: a sweep's and its job's metrics.json repeat an
        evaluation, and a model evaluated twice is still one seed, not two."""
        m = self.metrics
        where = model_origin(m["run_dir"]) if m.get("run_dir") else m.get("run")
        deterministic = m.get("deterministic", True)  # a sampled evaluation is a variant of its own
        return (self.label, where, self.condition, deterministic)


@dataclass
class TrainingRun:
    """A run directory with training episodes (for the training curves)."""

    name: str
    label: str
    episodes_csv: Path


@dataclass
class Clip:
    """A recorded evaluation episode: the MP4, its timeline and the episode's row."""

    video: Path
    timeline: dict[str, Any]
    label: str
    row: dict[str, Any]
    run: str = ""  # the evaluated run's name (episode rows leave it out)


@dataclass
class ReportInputs:
    """Everything found in the sources, in source order."""

    sources: list[tuple[str | None, Path]]
    evaluations: list[Evaluation] = field(default_factory=list)
    runs: list[TrainingRun] = field(default_factory=list)
    clips: list[Clip] = field(default_factory=list)


def parse_source(spec: str) -> tuple[str | None, Path]:
    """`LABEL=DIR` or `DIR` -> (label or None, folder); a ValueError names a folder that does not exist."""
    label, sep, folder = spec.partition("=")
    label, path = (label.strip(), Path(folder)) if sep and label.strip() else (None, Path(spec))
    if not path.is_dir():
        raise ValueError(
            f"{path}: no such result folder (give covlm eval --out or covlm sweep --out folders)"
        )
    return label, path


def shown_path(folder: Path) -> str:
    """A folder as the report names it: relative to the working directory when inside it, so that a
    committed report does not carry the machine's absolute paths."""
    folder = Path(folder).resolve()
    try:
        return str(folder.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(folder)


def variant_label(label: str | None, method: str) -> str:
    """`COVLM-RL`, or `lambda0 COVLM-RL` for a labelled source."""
    name = METHOD_NAMES.get(method, method)
    return f"{label} {name}" if label else name


def _metrics_files(folder: Path) -> list[Path]:
    """Every metrics.json at or below `folder`: a stopped sweep's own file may predate its later jobs',
    and the evaluations they repeat are told apart by `Evaluation.key`."""
    return sorted(folder.rglob("metrics.json"))


def sweep_commit(path: Path) -> str | None:
    """The commit in the sweep.json of the sweep `path` belongs to (its OUT, a job's run directory or a
    job's eval/ folder), or None."""
    for folder in (path, *path.parents[:3]):
        try:
            return json.loads((folder / SWEEP).read_text()).get("commit")
        except (OSError, json.JSONDecodeError, AttributeError):
            continue
    return None


def _evaluations(path: Path, label: str | None) -> list[Evaluation]:
    """The evaluations of one metrics.json, each with its rows of the episodes.csv beside it."""
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a readable metrics.json ({err})") from None
    if not isinstance(data, dict) or "evaluations" not in data:
        return []  # another tool's metrics.json
    commit = (data.get("provenance") or {}).get("commit") or sweep_commit(path.parent)
    if not path.with_name("episodes.csv").is_file():
        pairs = [([], m) for m in data["evaluations"]]
    else:
        pairs = load_results(path.parent)
    return [Evaluation(m, rows, variant_label(label, m["method"]), commit) for rows, m in pairs]


def _clips(folder: Path, evaluations: Sequence[Evaluation]) -> list[Clip]:
    """Recorded episodes under `folder` that an episode row names (`video` column), in row order."""
    clips: dict[Path, Clip] = {}  # one per file: a sweep's and its job's rows name the same video
    for ev in evaluations:
        for row in ev.rows:
            if not row.get("video"):
                continue
            hits = sorted(folder.rglob(Path(row["video"]).name))
            if hits and hits[0] not in clips and timeline_path(hits[0]).is_file():
                timeline = json.loads(timeline_path(hits[0]).read_text())
                clips[hits[0]] = Clip(hits[0], timeline, ev.label, row, str(ev.metrics.get("run", "")))
    return list(clips.values())


TRAINING_FILES = ("train_episodes.csv", "episodes.csv")  # a run's own, or as results/ keeps it


def _is_training(path: Path) -> bool:
    """Whether `path` is a CSV of training episodes (it has a `timesteps` column)."""
    if not path.is_file():
        return False
    with path.open(newline="") as f:
        return "timesteps" in next(csv.reader(f), [])


def _training_runs(folder: Path, label: str | None) -> list[TrainingRun]:
    """Run directories at or below `folder`: a config.yaml with a method beside training episodes."""
    runs = []
    for config in sorted(folder.rglob("config.yaml")):
        episodes = next((p for p in map(config.with_name, TRAINING_FILES) if _is_training(p)), None)
        if episodes is None:
            continue
        try:
            method = (yaml.safe_load(config.read_text()) or {}).get("method")
        except yaml.YAMLError:
            continue
        if isinstance(method, str):
            runs.append(TrainingRun(config.parent.name, variant_label(label, method), episodes))
    return runs


def collect(specs: Sequence[str]) -> ReportInputs:
    """Read every source; a ValueError when a source holds no evaluation and no training run."""
    if not specs:
        raise ValueError("give at least one result folder (DIR or LABEL=DIR)")
    inputs = ReportInputs([parse_source(s) for s in specs])
    kept: dict[tuple[Any, ...], Evaluation] = {}  # per key, the evaluation with the most episodes
    for label, folder in inputs.sources:
        found = [e for path in _metrics_files(folder) for e in _evaluations(path, label)]
        runs = _training_runs(folder, label)
        if not found and not runs:
            raise ValueError(
                f"{folder}: no evaluation (metrics.json) and no training run (config.yaml) in it"
            )
        for e in found:
            if e.key not in kept or len(e.rows) > len(kept[e.key].rows):
                kept[e.key] = e
        known = {(r.label, r.name) for r in inputs.runs}  # a run found twice (a sweep and its export)
        inputs.runs += [r for r in runs if (r.label, r.name) not in known]
        inputs.clips += _clips(folder, found)
    inputs.evaluations = list(kept.values())
    return inputs
