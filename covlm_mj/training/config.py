"""Training configuration: dataclasses for the run, env, PPO, consistency loss and VLM guidance.

A config is resolved in layers, each a nested mapping: the dataclass defaults, a preset file from
`configs/` (`paper`, `fast`, `seg-image-mix`, `stop-mix`, or a path), the method's recipe (`rl`, `mrl`,
`covlm`), the preset's own section for that method (`methods: {covlm: ...}`), then overrides (ablation
switches and `--set key.path=value`). A preset may start from another (`extends: fast`). The fully
resolved config is saved with every run.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import dacite
import yaml

from covlm_mj.env.driving_env import EnvConfig
from covlm_mj.resources import configs_dir
from covlm_mj.vlm.config import GuidanceConfig

CONFIGS_DIR = configs_dir()
METHODS = ("rl", "mrl", "covlm")

#: What each method changes: RL sees the front segmentation camera; M-RL adds the map-topology
#: maneuver prior; COVLM-RL sees no image but the VLM's meta-action and plan embedding, every N steps.
RECIPES: dict[str, dict[str, Any]] = {
    "rl": {
        "env": {"seg_camera": "front", "maneuver_prior": False},
        "guidance": None,
        "consistency": {"coef": 0.0},
    },
    "mrl": {
        "env": {"seg_camera": "front", "maneuver_prior": True},
        "guidance": None,
        "consistency": {"coef": 0.0},
    },
    "covlm": {"env": {"seg_camera": None, "maneuver_prior": False}, "guidance": {}},
}


class ConfigError(ValueError):
    """A config file or override that does not fit the dataclasses; names the key and the value."""


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyper-parameters (defaults = the paper's table; lr decays linearly from start to end)."""

    learning_rate: float = 1e-4
    learning_rate_end: float = 1e-6
    gamma: float = 0.98
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.05
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    n_epochs: int = 10
    n_steps: int = 1024
    batch_size: int = 64
    net_arch: tuple[int, ...] = (500, 300)
    features_dim: int = 256
    log_std_init: float = 0.0
    log_std_end: float | None = None  # cap the action std down to exp(this) by the end (None = free)
    log_std_decay_from: float = 0.0  # ... starting when this fraction of the run is done
    normalize_observations: bool = True  # VecNormalize on the vector keys (not on images)

    def __post_init__(self) -> None:
        _finite(self)
        _at_least(self, 1, "n_steps", "batch_size", "n_epochs", "features_dim")
        _at_least(self, 0.0, "learning_rate", "learning_rate_end", "ent_coef", "vf_coef", "max_grad_norm")
        for name in ("gamma", "gae_lambda"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"ppo.{name} must be in [0, 1], got {getattr(self, name)}")
        if self.clip_range <= 0:
            raise ValueError(f"ppo.clip_range must be > 0, got {self.clip_range}")
        if not self.net_arch or min(self.net_arch) < 1:
            arch = list(self.net_arch)
            raise ValueError(f"ppo.net_arch must be a non-empty list of sizes >= 1, got {arch}")


SECTIONS = {"PPOConfig": "ppo", "RunConfig": "run", "ConsistencyConfig": "consistency"}


def _at_least(cfg: Any, low: float, *names: str) -> None:
    """Reject fields below `low`, naming the key (`ppo.n_steps must be >= 1, got 0`)."""
    section = SECTIONS.get(type(cfg).__name__, type(cfg).__name__)
    for name in names:
        if getattr(cfg, name) < low:
            raise ValueError(f"{section}.{name} must be >= {low}, got {getattr(cfg, name)}")


def _finite(cfg: Any) -> None:
    """Reject nan and +-inf in any number field (`nan < 0` is False: range checks let nan through)."""
    section = SECTIONS.get(type(cfg).__name__, type(cfg).__name__)
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"{section}.{f.name} must be a finite number, got {value}")


@dataclass(frozen=True)
class ConsistencyConfig:
    """The consistency loss: lambda (0 = plain PPO), prototype mode and softmax temperature."""

    coef: float = 0.1
    prototypes: str = "relative"  # relative (state-relative regions), action or text (the paper's softmax)
    temperature: float = 0.5

    def __post_init__(self) -> None:
        if not math.isfinite(self.coef) or self.coef < 0:
            raise ValueError(f"consistency.coef (--lambda) must be a finite number >= 0, got {self.coef}")
        _finite(self)
        if self.temperature <= 0:
            raise ValueError(f"consistency.temperature must be > 0, got {self.temperature}")


VECTORIZE_MODES = ("subprocess", "batched")  # run.vectorize: one world per process, or K per process


@dataclass(frozen=True)
class RunConfig:
    """What to train, where, for how long, and how often to write checkpoints and dialogues."""

    timesteps: int = 200_000
    seed: int = 0
    n_envs: int = 1
    out_dir: str = "runs"
    checkpoint_every: int = 50_000
    checkpoint_minutes: float = 10.0  # also checkpoint after this much wall time (0 = by steps only)
    dialogue_sample_every: int = 50  # keep one dialogue in this many in the run's JSONL
    device: str = "cpu"
    rollout_threads: int = 1  # torch threads while collecting: more mostly contend with the simulator
    update_threads: int = 0  # torch threads in the PPO update (0 = all cores)
    # "batched": worlds_per_process worlds per process, their physics stepped together (the default: faster
    # for every method on 2 cores, results/performance.md); "subprocess": one world per process (SB3's)
    vectorize: str = "batched"
    worlds_per_process: int = 0  # batched: K worlds in each of n_envs / K processes (0: all in this one)
    physics_threads: int = 0  # batched: threads for each process's physics (0: the cores / processes)

    def __post_init__(self) -> None:
        positive = ("timesteps", "n_envs", "checkpoint_every", "dialogue_sample_every", "rollout_threads")
        _finite(self)
        _at_least(self, 1, *positive)
        _at_least(self, 0, "checkpoint_minutes", "update_threads", "worlds_per_process", "physics_threads")
        if self.vectorize not in VECTORIZE_MODES:
            allowed = ", ".join(VECTORIZE_MODES)
            raise ValueError(f"run.vectorize must be one of {allowed}, got {self.vectorize!r}")
        k = self.worlds_per_process
        if k and self.n_envs % k:
            raise ValueError(
                f"run.n_envs ({self.n_envs}) must be a multiple of run.worlds_per_process ({k}): "
                "every process holds the same number of worlds"
            )


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on."""

    method: str = "covlm"
    preset: str = "paper"
    run: RunConfig = field(default_factory=RunConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    consistency: ConsistencyConfig = field(default_factory=ConsistencyConfig)
    guidance: GuidanceConfig | None = field(default_factory=GuidanceConfig)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (YAML/JSON friendly)."""
        return _plain(dataclasses.asdict(self))


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def deep_merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """`top` over `base`, recursively for nested mappings; None in `top` replaces a whole section."""
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def parse_set(items: list[str]) -> dict[str, Any]:
    """`["ppo.n_steps=512", "env.town=unseen"]` -> nested dict; values are parsed as YAML scalars."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set expects key.path=value, got {item!r}")
        node = out
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"--set {item!r}: {part!r} is set to a value and also used as a section")
        try:
            node[leaf] = yaml.safe_load(raw)
        except yaml.YAMLError as err:
            problem = getattr(err, "problem", None) or type(err).__name__
            raise ConfigError(f"--set {item!r}: the value is not valid YAML ({problem})") from None
    return out


def preset_path(preset: str) -> Path:
    """The YAML file of a named preset (configs/<name>.yaml) or a path to one."""
    named = CONFIGS_DIR / f"{preset}.yaml"
    if named.is_file():
        return named
    path = Path(preset)
    if path.is_file():
        return path
    names = sorted(p.stem for p in CONFIGS_DIR.glob("*.yaml"))
    raise ConfigError(f"unknown preset {preset!r}; choose one of {', '.join(names)} or pass a YAML file")


def _yaml_word(value: Any) -> Any:
    """A text field given YAML 1.1's `off` / `on` (which YAML reads as booleans: `--set
    env.traffic.lights=off`) gets the word back; any other value is left to the type check."""
    return {False: "off", True: "on"}[value] if isinstance(value, bool) else value


def build_config(data: dict[str, Any], source: str = "config") -> TrainConfig:
    """Nested mapping -> TrainConfig, rejecting unknown keys and wrong types with the key path."""
    try:
        cfg = dacite.Config(strict=True, cast=[tuple], type_hooks={str: _yaml_word})
        return dacite.from_dict(TrainConfig, data, config=cfg)
    except dacite.UnexpectedDataError as err:
        raise ConfigError(f"{source}: unknown key(s) {sorted(err.keys)}") from None
    except (dacite.DaciteError, TypeError, ValueError) as err:
        raise ConfigError(f"{source}: {err}") from None


def _read_yaml(path: Path, what: str) -> Any:
    """A YAML file's content; an unreadable or malformed file is one ConfigError naming it."""
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ConfigError(f"{path}: cannot read {what} ({err.strerror})") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: {what} is not UTF-8 text (byte {err.start})") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or type(err).__name__
        raise ConfigError(f"{path}: not valid YAML ({problem}{where}; a {what} file)") from None


DEFAULT_PRESET = "fast"  # the CLI's and the evaluation protocol's (covlm_mj.evaluation.protocol)
PRESET_KEYS = ("extends", "methods")  # a preset's keys that are not config sections


def read_preset(preset: str, seen: tuple[Path, ...] = ()) -> tuple[dict[str, Any], dict[str, Any]]:
    """(config layer, per-method layers) of a preset, merged over the preset it `extends` (if any)."""
    path = preset_path(preset).resolve()
    if path in seen:
        raise ConfigError(f"{path}: presets extend each other in a loop")
    data = _read_yaml(path, "preset") or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a preset must be a mapping")
    methods = data.get("methods") or {}
    if not isinstance(methods, dict) or not set(methods) <= set(METHODS):
        raise ConfigError(f"{path}: 'methods' must map method names ({', '.join(METHODS)}) to sections")
    parent = data.get("extends")
    if parent is not None and (path.parent / str(parent)).is_file():  # a file beside this one
        parent = str(path.parent / str(parent))
    layer, by_method = ({}, {}) if parent is None else read_preset(str(parent), (*seen, path))
    layer = deep_merge(layer, {k: v for k, v in data.items() if k not in PRESET_KEYS})
    return layer, {m: deep_merge(by_method.get(m, {}), methods.get(m) or {}) for m in METHODS}


def resolve_config(
    method: str,
    preset: str = DEFAULT_PRESET,
    overrides: dict[str, Any] | None = None,
    sets: list[str] | None = None,
) -> TrainConfig:
    """Defaults <- preset <- method recipe <- the preset's section for the method <- overrides <- `--set`."""
    if method not in METHODS:
        raise ConfigError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    preset_data, by_method = read_preset(preset)
    data = TrainConfig(method=method, preset=preset).to_dict()
    layers = (preset_data, RECIPES[method], by_method[method], overrides or {}, parse_set(sets or []))
    for layer in layers:
        data = deep_merge(data, layer)
    data["method"], data["preset"] = method, preset
    return build_config(data, source=f"{method} with preset {preset}")


#: Config keys added after runs were saved, with the value those runs ran with: a saved config that lacks
#: one gets it, not today's default (a run trained before the traffic lights keeps driving without them).
LEGACY_DEFAULTS: dict[tuple[str, ...], Any] = {("env", "traffic", "lights"): "off"}


def with_legacy_defaults(data: dict[str, Any]) -> dict[str, Any]:
    """`data` with each LEGACY_DEFAULTS key it lacks (under a section it has) set to its legacy value."""
    for path, value in LEGACY_DEFAULTS.items():
        node = data
        for key in path[:-1]:
            node = node.get(key) if isinstance(node, dict) else None
        if isinstance(node, dict) and path[-1] not in node:
            node[path[-1]] = value
    return data


def load_run_config(path: Path | str) -> TrainConfig:
    """The resolved config saved in a run directory (config.yaml); keys it predates get the values it ran
    with (LEGACY_DEFAULTS)."""
    path = Path(path)
    data = _read_yaml(path, "run config")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a run config (a mapping is expected, got {type(data).__name__})")
    return build_config(with_legacy_defaults(data), source=str(path))


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mapping -> {"ppo.n_steps": 1024, ...}."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            out.update(flatten(value, f"{path}."))
        else:
            out[path] = value
    return out


def config_changes(old: TrainConfig, new: TrainConfig, ignore: tuple[str, ...] = ()) -> list[str]:
    """The keys where `new` differs from `old`, as "key: old -> new" (keys in `ignore` left out)."""
    a, b = flatten(old.to_dict()), flatten(new.to_dict())
    keys = [k for k in dict.fromkeys([*a, *b]) if k not in ignore and a.get(k) != b.get(k)]
    return [f"{k}: {a.get(k)!r} -> {b.get(k)!r}" for k in keys]


def apply_overrides(
    cfg: TrainConfig, overrides: dict[str, Any] | None = None, sets: list[str] | None = None
) -> TrainConfig:
    """A saved config with option overrides and `--set` items on top (what `--resume --override` runs)."""
    data = cfg.to_dict()
    for layer in (overrides or {}, parse_set(sets or [])):
        data = deep_merge(data, layer)
    return build_config(data, source="the resumed run's config with overrides")
