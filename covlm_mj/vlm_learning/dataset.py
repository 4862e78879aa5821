"""Oracle-labelled CO-CoT datasets: drive episodes, record every guidance moment, read them back.

Layout of a dataset folder::

    manifest.json                 how it was made (config, command, system prompt, view size, splits)
    README.md                     the data card: counts per split, meta-action, critical class, scenario
    episodes/<episode>/NNNN.png   one moment's six class-id views stacked vertically (6H x W, uint8, lossless)
    episodes/<episode>/moments.jsonl   one record per moment: context, the six messages, the labels
    episodes/<episode>/done.json  written last: the episode is complete (a rerun skips it)

Splits are by seed: in the seen town seed % 10 < 8 is `train`, 8 is `val`, 9 is `test`; every episode of the
unseen town is `unseen`; every episode of a `train_towns` town is `train` (more varied training data that
leaves the seen town's val/test and the unseen split as they are). Drivers come from
`covlm_mj.env.drivers.registry` (default `expert`, the privileged traffic-aware driver); `mix` drives every
`mix_every`-th episode with pure pursuit (blind to traffic: closer calls, harder brakes) and the rest with
the expert. Labels come from privileged state through the oracle's rules (`privileged_detections` ->
`assess` -> `narrate`, plus v3's plan details), with the critical object's camera view (nearest view yaw
to its bearing) added to the Identification answer.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from covlm_mj.atomic import atomic_write
from covlm_mj.env.drivers.registry import bind, driver_name, make_driver
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.sensors.cameras import CAMERA_NAMES, CAMERA_YAWS_DEG
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.towns.signals import SIGNAL_MODES, STATE_NAMES
from covlm_mj.vlm.backends.oracle import privileged_detections
from covlm_mj.vlm.plan_details import answers as reasoner_answers
from covlm_mj.vlm.prompts import DrivingContext, Prompts
from covlm_mj.vlm.reasoning import KIND_NAMES, ReasonerConfig, assess, reasoner_rules

SPLITS = ("train", "val", "test", "unseen")
MIXED_LIGHTS = "mix"
MANIFEST = "manifest.json"
#: What `--scenario all` cycles through, episode by episode (None: plain traffic).
ALL_SCENARIOS: tuple[str | None, ...] = (
    None, "cut_in", "pedestrian_stepping_out", "stopped_vehicle", "oncoming_turn", "construction",
)  # fmt: skip


@dataclass(frozen=True)
class DatasetConfig:
    """What `record_dataset` drives: towns, episodes, traffic, scenarios, query rate, driver, view size."""

    town: str = "seen"
    episodes: int = 20
    unseen_town: str | None = "unseen"
    unseen_episodes: int | None = None  # None: a fifth of `episodes` (at least one)
    train_towns: tuple[str, ...] = ()  # more towns whose every episode is training data
    train_town_episodes: int | None = None  # episodes in each of them (None: a fifth of `episodes`)
    density: str | None = None
    scenario: str | None = "all"  # a scenario name, "all" (cycle ALL_SCENARIOS) or None
    every: int = 10
    seed: int = 0
    policy: str = "expert"  # a driver of covlm_mj.env.drivers.registry, or "mix"
    mix_every: int = 4  # "mix": episodes k % mix_every == mix_every - 1 are driven by pure pursuit
    view_width: int = 256
    view_height: int = 128
    max_steps: int = 1000
    reasoner: str = "v1"  # the oracle's rules for the labels: v1-v5 (`vlm.reasoning.reasoner_rules`)
    # traffic lights (TrafficConfig.lights: auto, town, rule, off; None: the default), or "mix": a town's
    # even episodes with lights (auto), its odd ones without (off), for a VLM that reads both worlds
    lights: str | None = None
    command: str = ""

    def driver_of(self, k: int) -> str:
        """The registered driver of the k-th episode of a town (ValueError for an unknown policy)."""
        if self.policy == "mix":
            return "pure_pursuit" if k % self.mix_every == self.mix_every - 1 else "expert"
        return driver_name(self.policy)

    def episode_plan(self) -> list[dict[str, Any]]:
        """(id, town, seed, scenario, split, driver) of every episode, in recording order: the seen town,
        the unseen town, then the training-only towns."""
        fifth = max(1, self.episodes // 5)
        n_unseen = self.unseen_episodes if self.unseen_episodes is not None else fifth
        n_extra = self.train_town_episodes if self.train_town_episodes is not None else fifth
        towns = [(self.town, self.episodes, None)]
        towns += [(self.unseen_town, n_unseen, "unseen")] if self.unseen_town else []
        towns += [(town, n_extra, "train") for town in self.train_towns]
        plan = []
        for town, count, split in towns:
            for k in range(count):
                seed = self.seed + k
                scenario = ALL_SCENARIOS[k % len(ALL_SCENARIOS)] if self.scenario == "all" else self.scenario
                name = f"{Path(str(town)).stem}-{scenario or 'traffic'}-s{seed}"
                plan.append({"id": name, "town": town, "seed": seed, "scenario": scenario,
                             "split": split or split_of(seed), "driver": self.driver_of(k)})  # fmt: skip
                if self.lights == MIXED_LIGHTS:
                    plan[-1]["lights"] = "auto" if k % 2 == 0 else "off"
        return plan

    def lights_of(self, episode: dict[str, Any]) -> str | None:
        """The traffic-light mode an episode of the plan is recorded with."""
        return episode.get("lights", None if self.lights == MIXED_LIGHTS else self.lights)


def check_towns(cfg: DatasetConfig) -> None:
    """Resolve every town (an unknown one fails here); a training-only town may be neither the seen nor
    the unseen town (its moments would leak into their splits) nor listed twice."""
    from covlm_mj.towns.registry import resolve_town

    held = {resolve_town(t): role for t, role in ((cfg.town, "seen"), (cfg.unseen_town, "unseen")) if t}
    extra = [resolve_town(t) for t in cfg.train_towns]
    for town, path in zip(cfg.train_towns, extra, strict=True):
        if path in held:
            raise ValueError(f"--train-town {town!r} is the {held[path]} town; name another town")
        if extra.count(path) > 1:
            raise ValueError(f"--train-town {town!r} is given twice")


def split_of(seed: int) -> str:
    """The seen-town split of a seed: 80 % train, 10 % val, 10 % test."""
    r = seed % 10
    return "train" if r < 8 else "val" if r == 8 else "test"


def view_of(x: float, y: float) -> str:
    """The camera view (rig name) whose yaw is nearest to the bearing of an ego-frame point."""
    bearing = math.degrees(math.atan2(y, x))
    diffs = [abs((bearing - yaw + 180.0) % 360.0 - 180.0) for yaw in CAMERA_YAWS_DEG]
    return CAMERA_NAMES[int(np.argmin(diffs))]


def oracle_moment(
    inputs: dict[str, Any], prompts: Prompts, cfg: ReasonerConfig | None = None
) -> tuple[list[dict[str, str]], dict[str, Any]]:
    """The oracle's six messages (user/assistant x 3) and the labels of one `vlm_inputs(privileged=True)`."""
    cfg = cfg or ReasonerConfig()
    context = DrivingContext(**inputs["context"])
    dets = privileged_detections(inputs["privileged"], context.speed_kmh / 3.6)
    a = assess(dets, context, cfg)
    label: dict[str, Any] = {"meta_action": a.meta_action.name, "critical_class": None, "critical_view": None,
                             "critical_distance_m": None, "critical_xy": None, "ttc_s": None}  # fmt: skip
    if a.critical is not None:
        view = view_of(a.critical.x, a.critical.y)
        a = dataclasses.replace(a, critical=dataclasses.replace(a.critical, view=view))
        label.update(
            critical_class=KIND_NAMES.get(a.critical.kind, "object"), critical_view=view,
            critical_distance_m=round(a.critical.distance, 3),
            critical_xy=[round(a.critical.x, 3), round(a.critical.y, 3)],
            ttc_s=round(a.ttc, 3) if math.isfinite(a.ttc) else None,
        )  # fmt: skip
    answers = reasoner_answers(a, context, cfg)
    messages = []
    for question, answer in zip(prompts.turns(context), answers, strict=True):
        messages += [{"role": "user", "content": question}, {"role": "assistant", "content": answer}]
    return messages, label


def encode_views(views: np.ndarray) -> bytes:
    """Six (H, W) class-id views as one lossless PNG of the (6H, W) stack."""
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(views.reshape(-1, views.shape[-1])))
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()


def read_views(path: Path | str) -> np.ndarray:
    """The (6, H, W) uint8 views of a moment's PNG."""
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValueError(f"cannot read views from {path}")
    return image.reshape(6, -1, image.shape[-1])


def _write_bytes(path: Path, data: bytes) -> None:
    atomic_write(path, lambda tmp: Path(tmp).write_bytes(data))


def write_json(path: Path, data: Any) -> None:
    """JSON through a temporary sibling (atomic)."""
    atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(data, indent=1), encoding="utf-8"))


def record_episode(env: DrivingEnv, driver: Any, episode: dict[str, Any], cfg: DatasetConfig, folder: Path,
                   prompts: Prompts) -> int:  # fmt: skip
    """Drive one episode, write its moments (PNGs, then moments.jsonl, then done.json); their count."""
    if folder.exists():  # an interrupted earlier try: start it again
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    obs, _ = env.reset(seed=episode["seed"])
    bind(driver, env)
    records, step, reason = [], 0, "running"
    while True:
        if step % cfg.every == 0:
            x = env.vlm_inputs(cfg.view_width, cfg.view_height, privileged=True)
            messages, label = oracle_moment(x, prompts, reasoner_rules(cfg.reasoner))
            name = f"{len(records):04d}.png"
            _write_bytes(folder / name, encode_views(x["views"]))
            records.append({
                "id": f"{episode['id']}/{len(records):04d}", "episode": episode["id"],
                "split": episode["split"], "town": str(episode["town"]), "scenario": episode["scenario"],
                "seed": episode["seed"], "driver": episode["driver"],
                "step": step, "time_s": round(x["time_s"], 4), "views": f"episodes/{episode['id']}/{name}",
                "context": x["context"], "messages": messages, "label": label,
                "light": _light_record(x["privileged"].get("light")),
            })  # fmt: skip
        obs, _, terminated, truncated, info = env.step(driver.act(obs))
        step += 1
        reason = info["termination_reason"]
        if terminated or truncated or step >= cfg.max_steps:
            break
    lines = "".join(json.dumps(r) + "\n" for r in records)
    atomic_write(folder / "moments.jsonl", lambda tmp: Path(tmp).write_text(lines, encoding="utf-8"))
    write_json(folder / "done.json", {"moments": len(records), "steps": step, "end": reason})
    return len(records)


# What a recorded moment depends on: a rerun into the same folder must keep them (more episodes may come)
MOMENT_FIELDS = ("town", "unseen_town", "density", "scenario", "every", "seed", "policy", "mix_every",
                 "view_width", "view_height", "max_steps", "reasoner", "lights")  # fmt: skip
LEGACY_MOMENT_DEFAULTS = {"reasoner": "v1", "lights": None}  # what recordings made before these keys used


def manifest_reasoner(manifest: dict[str, Any]) -> str:
    """The reasoner whose rules labelled a dataset (v1 for recordings made before the key existed)."""
    return str(manifest.get("config", {}).get("reasoner", LEGACY_MOMENT_DEFAULTS["reasoner"]))


def _light_record(light: dict[str, Any] | None) -> dict[str, Any] | None:
    """The route's next traffic light at a moment (its state name and the distance to its stop line)."""
    if light is None:
        return None
    return {"state": STATE_NAMES[light["state"]], "distance_m": round(float(light["distance_m"]), 3)}


def _check_resumable(cfg: DatasetConfig, manifest: Path) -> None:
    """A ValueError when `manifest` (an earlier recording) was made with other moment settings."""
    if not manifest.is_file():
        return
    before = json.loads(manifest.read_text()).get("config", {})
    now = dataclasses.asdict(cfg)
    for key in MOMENT_FIELDS:
        was = before.get(key, LEGACY_MOMENT_DEFAULTS.get(key, now[key]))
        if was != now[key]:
            raise ValueError(
                f"{manifest.parent} was recorded with {key}={was!r}; this run asks {key}={now[key]!r}: "
                "record into another --out"
            )


def record_dataset(cfg: DatasetConfig, out: Path | str, progress: bool = True) -> dict[str, Any]:
    """Record every planned episode not yet done into `out`; write the manifest and the data card."""
    from tqdm import tqdm

    from covlm_mj.sim.scenarios.base import make_scenario

    out = Path(out)
    prompts = Prompts()
    reasoner_rules(cfg.reasoner)  # an unknown reasoner fails here
    if cfg.lights not in (None, MIXED_LIGHTS, *SIGNAL_MODES):
        allowed = ", ".join((*SIGNAL_MODES, MIXED_LIGHTS))
        raise ValueError(f"unknown traffic-light mode {cfg.lights!r}; allowed: {allowed}")
    _check_resumable(cfg, out / "manifest.json")
    plan = cfg.episode_plan()  # an unknown policy fails here, before anything is written
    drivers = {name: make_driver(name) for name in {e["driver"] for e in plan}}
    check_towns(cfg)
    for scenario in {e["scenario"] for e in plan} - {None}:
        make_scenario(scenario)
    manifest = {"config": dataclasses.asdict(cfg), "system": prompts.system, "splits": list(SPLITS),
                "view_size": [cfg.view_width, cfg.view_height], "episodes": plan}  # fmt: skip
    write_json(out / "manifest.json", manifest)
    envs: dict[tuple, DrivingEnv] = {}
    todo = [e for e in plan if not (out / "episodes" / e["id"] / "done.json").is_file()]
    bar = tqdm(todo, desc="episodes", disable=not progress, unit="ep")
    try:
        for episode in bar:
            lights = cfg.lights_of(episode)
            key = (episode["town"], episode["scenario"], lights)
            if key not in envs:
                overrides: dict[str, Any] = {"town": episode["town"], "scenario": episode["scenario"]}
                traffic = {k: v for k, v in (("density", cfg.density), ("lights", lights)) if v is not None}
                if traffic:
                    overrides["traffic"] = TrafficConfig(**traffic)
                envs[key] = DrivingEnv(EnvConfig(), **overrides)
            folder = out / "episodes" / episode["id"]
            n = record_episode(envs[key], drivers[episode["driver"]], episode, cfg, folder, prompts)
            bar.set_postfix(moments=n)
    finally:
        for env in envs.values():
            env.close()
    card = write_card(out)
    return {"episodes": len(plan), "recorded": len(todo), **card}


@dataclass
class Sample:
    """One recorded moment, read back: views, context, the six messages and the oracle labels."""

    id: str
    episode: str
    split: str
    scenario: str | None
    time_s: float
    views: np.ndarray
    context: DrivingContext
    messages: list[dict[str, str]]
    label: dict[str, Any]
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def answers(self) -> list[str]:
        """The three assistant answers."""
        return [m["content"] for m in self.messages if m["role"] == "assistant"]


def read_manifest(root: Path | str) -> dict[str, Any]:
    """A dataset folder's manifest.json; a folder without one (or no folder) says what is missing and which
    command makes a dataset, before anything is read or written."""
    root = Path(root)
    make = f"make one with covlm vlm dataset --out {root} (options: covlm vlm dataset --help)"
    if not root.exists():
        raise ValueError(f"{root}: no such dataset folder; {make}")
    if not root.is_dir():
        raise ValueError(f"{root}: a file, not a dataset folder (the folder covlm vlm dataset --out wrote)")
    path = root / MANIFEST
    if not path.is_file():
        raise ValueError(f"{root}: not a dataset folder (no {MANIFEST}, which every dataset has); {make}")
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise ValueError(f"{path}: not a readable dataset manifest ({type(err).__name__}: {err})") from None
    if not isinstance(manifest, dict) or not isinstance(manifest.get("system"), str):
        raise ValueError(f"{path}: not a dataset manifest (no system prompt); {make}")
    return manifest


def read_records(root: Path | str, splits: tuple[str, ...] | None = None) -> list[dict[str, Any]]:
    """Every complete episode's records (in episode, then moment order), of the given splits."""
    root = Path(root)
    out = []
    for folder in sorted((root / "episodes").iterdir()) if (root / "episodes").is_dir() else []:
        if not (folder / "done.json").is_file():
            continue
        with (folder / "moments.jsonl").open(encoding="utf-8") as f:
            out += [r for r in map(json.loads, f) if splits is None or r["split"] in splits]
    return out


def load_samples(root: Path | str, split: str | tuple[str, ...] | None = None) -> list[Sample]:
    """The samples of one split (or several, or all), with their views decoded."""
    root = Path(root)
    splits = (split,) if isinstance(split, str) else split
    if splits is not None and not set(splits) <= set(SPLITS):
        raise ValueError(f"unknown split {split!r}; choose from {', '.join(SPLITS)}")
    return [
        Sample(
            r["id"],
            r["episode"],
            r["split"],
            r["scenario"],
            r["time_s"],
            read_views(root / r["views"]),
            DrivingContext(**r["context"]),
            r["messages"],
            r["label"],
        )  # fmt: skip
        for r in read_records(root, splits)
    ]


def _table(title: str, counts: dict[str, Counter]) -> list[str]:
    keys = sorted({k for c in counts.values() for k in c}, key=str)
    lines = [f"### {title}", "", "| split | " + " | ".join(map(str, keys)) + " | total |",
             "|---|" + "---|" * (len(keys) + 1)]  # fmt: skip
    for split, c in counts.items():
        lines.append(f"| {split} | " + " | ".join(str(c.get(k, 0)) for k in keys) + f" | {sum(c.values())} |")
    return [*lines, ""]


def write_card(root: Path | str) -> dict[str, Any]:
    """Write README.md (the data card) from what is on disk; returns the counts."""
    root = Path(root)
    manifest = json.loads((root / "manifest.json").read_text(encoding="utf-8"))
    records = read_records(root)
    cfg = manifest["config"]
    by: dict[str, dict[str, Counter]] = {
        k: {} for k in ("meta-action", "critical class", "scenario", "driver")
    }
    episodes: dict[str, set] = {}
    for r in records:
        s = r["split"]
        episodes.setdefault(s, set()).add(r["episode"])
        by["meta-action"].setdefault(s, Counter())[r["label"]["meta_action"]] += 1
        by["critical class"].setdefault(s, Counter())[r["label"]["critical_class"] or "none"] += 1
        by["scenario"].setdefault(s, Counter())[r["scenario"] or "traffic"] += 1
        by["driver"].setdefault(s, Counter())[r.get("driver") or cfg["policy"]] += 1
    sizes = ", ".join(
        f"{s} {sum(by['meta-action'][s].values())} ({len(e)} episodes)" for s, e in episodes.items()
    )
    lines = [
        "# CO-CoT dataset (oracle-labelled)", "",
        f"{len(records)} moments from {sum(len(v) for v in episodes.values())} episodes: "
        + sizes + ".", "",
        "Made by:", "", "```", cfg.get("command") or "(library call)", "```", "",
        f"Towns: seen `{cfg['town']}`, unseen `{cfg['unseen_town']}` (its own split `unseen`)"
        + "".join(f", `{t}` (training only)" for t in cfg.get("train_towns") or ())
        + "; driver "
        f"`{cfg.get('policy')}`" + (f" (pure pursuit every {cfg.get('mix_every')}th episode, else expert)"
                                    if cfg.get("policy") == "mix" else "") + ";"
        f" traffic `{cfg['density'] or 'default'}`; scenarios `{cfg['scenario']}`; "
        f"a moment every {cfg['every']} control steps; views {cfg['view_width']} x {cfg['view_height']}; "
        f"episodes capped at {cfg['max_steps']} steps; seeds from {cfg['seed']}. Seen-town splits by seed: "
        "seed % 10 < 8 train, 8 val, 9 test.", "",
        "Labels: the `oracle` rules on privileged simulator state (exact positions and velocities): the "
        "critical object (class, camera view nearest its bearing, distance), its predicted behaviour and "
        "time to conflict, the plan and the meta-action. Views: `NNNN.png`, the six class-id images "
        "(ids of covlm_mj.semantics) stacked vertically in rig order.", "",
    ]  # fmt: skip
    for title, counts in by.items():
        lines += _table(f"per {title}", counts)
    text = "\n".join(lines)
    atomic_write(root / "README.md", lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    return {"moments": len(records), "per_split": {s: sum(c.values()) for s, c in by["meta-action"].items()}}
