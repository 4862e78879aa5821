"""Training runs: build the vectorised envs and the PPO model for a method, learn, checkpoint, resume.

A run directory `runs/<method>-<town>-<seed>-<time>/` holds config.yaml (the resolved config),
episodes.csv, tb/ (TensorBoard), checkpoint.zip + vecnormalize.pkl + state.json (atomic, every M steps
and on Ctrl-C), model.zip (final), dialogues.jsonl (sampled VLM decisions), guidance.json (the VLM
backend and plan embedder that actually ran), curves.png (Fig. 4), and .lock while a process trains in
it (`rundir.run_lock`: one trainer per run directory). PPO trains in whole rollouts
(n_steps x n_envs), so a request is rounded up to the next whole rollout (`planned_timesteps`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import signal
from functools import partial
from pathlib import Path
from typing import Any

import torch as th
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.utils import LinearSchedule
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecMonitor, VecNormalize

from covlm_mj.atomic import atomic_write
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.env.process_batch import ProcessBatchVecEnv
from covlm_mj.env.vec_env import BatchedVecEnv
from covlm_mj.rl.extractors import IMAGE_KEYS, DrivingExtractor
from covlm_mj.rl.ppo import ConsistencyPolicy, ConsistencyPPO
from covlm_mj.sim.batch import default_threads
from covlm_mj.towns.registry import resolve_town
from covlm_mj.training.callbacks import (
    CHECKPOINT,
    ActionNoiseSchedule,
    CheckpointEvery,
    EpisodeLogger,
    StopOnSignal,
    TorchThreads,
    TrainingInterrupted,
    save_checkpoint,
)
from covlm_mj.training.config import (
    ConfigError,
    TrainConfig,
    apply_overrides,
    config_changes,
    load_run_config,
)
from covlm_mj.training.rundir import (
    CONFIG,
    GUIDANCE_RECORD,
    MODEL,
    fresh_run_dir,
    load_normalize_stats,
    new_run_dir,
    record_session,
    run_config,
    run_lock,
    steps_done,
)
from covlm_mj.viz.curves import plot_training_curves
from covlm_mj.vlm.config import GuidanceConfig
from covlm_mj.vlm.guidance import (
    GUIDANCE_KEYS,
    GuidanceFailure,
    GuidanceVecEnv,
    find_guidance,
    make_guidance,
)


def rollout_size(cfg: TrainConfig) -> int:
    """Steps PPO collects between updates: n_steps per env times the number of envs."""
    return cfg.ppo.n_steps * cfg.run.n_envs


def planned_timesteps(cfg: TrainConfig, steps: int) -> int:
    """The steps PPO will actually take for a request of `steps`: whole rollouts, rounded up."""
    rollout = rollout_size(cfg)
    return math.ceil(max(steps, 0) / rollout) * rollout


def _make_env(env_cfg: EnvConfig, in_subprocess: bool) -> Monitor:
    if in_subprocess:  # stop signals go to the main process, which saves a checkpoint and closes workers
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        # K processes already fill the cores: llvmpipe render threads per process only contend (+8-10 %
        # rollout steps/s with 4 RL envs on 2 cores). Set before the first GL context of this process.
        os.environ.setdefault("LP_NUM_THREADS", "0")
    return Monitor(DrivingEnv(env_cfg))


def guided_vec_env(
    env_cfg: EnvConfig,
    guidance: GuidanceConfig | None = None,
    n_envs: int = 1,
    dialogue_log: Path | None = None,
    sample_every: int = 50,
    vectorize: str = "subprocess",
    worlds_per_process: int = 0,
    physics_threads: int = 0,
) -> VecEnv:
    """K DrivingEnvs with VLM guidance when a GuidanceConfig is given: the one builder of guided envs, for
    training, evaluation, videos and scripted episodes alike. `vectorize`: "subprocess" (a process per
    world when K > 1) or "batched" (`worlds_per_process` worlds per process, all in this one when 0 or
    K, their physics stepped together)."""
    venv: VecEnv
    if vectorize == "batched":
        DrivingEnv.check_config(env_cfg)  # a bad town or scenario fails here, not in a worker
        per_process = worlds_per_process or n_envs
        processes = n_envs // per_process
        threads = physics_threads or max(default_threads() // processes, 1)
        if processes == 1:
            venv = BatchedVecEnv([DrivingEnv(env_cfg) for _ in range(n_envs)], threads)
        else:
            venv = ProcessBatchVecEnv([env_cfg] * n_envs, processes, threads)
        venv = VecMonitor(venv)
    else:
        if n_envs > 1:
            DrivingEnv.check_config(env_cfg)  # a bad town or scenario fails here, not in a dead subprocess
        thunks = [partial(_make_env, env_cfg, n_envs > 1) for _ in range(n_envs)]
        venv = SubprocVecEnv(thunks, start_method="forkserver") if n_envs > 1 else DummyVecEnv(thunks)
    if guidance is not None:
        venv = GuidanceVecEnv(venv, make_guidance(guidance), dialogue_log, sample_every)
    return venv


def make_vec_env(
    cfg: TrainConfig, n_envs: int | None = None, town: str | None = None, dialogue_log: Path | None = None
) -> VecEnv:
    """The method's envs: K copies (subprocesses when K > 1), VLM guidance for covlm, VecNormalize."""
    env_cfg = cfg.env if town is None else dataclasses.replace(cfg.env, town=town)
    n, every = n_envs or cfg.run.n_envs, cfg.run.dialogue_sample_every
    run = cfg.run
    venv = guided_vec_env(
        env_cfg,
        cfg.guidance,
        n,
        dialogue_log,
        every,
        run.vectorize,
        run.worlds_per_process,
        run.physics_threads,
    )
    if cfg.ppo.normalize_observations:
        keys = [k for k in venv.observation_space.spaces if k not in IMAGE_KEYS and k not in GUIDANCE_KEYS]
        venv = VecNormalize(venv, norm_obs=True, norm_reward=False, norm_obs_keys=keys)
    return venv


def build_model(cfg: TrainConfig, venv: VecEnv, tensorboard_log: str | None = None) -> PPO:
    """PPO for rl / mrl, ConsistencyPPO (the paper's loss) for covlm; paper architecture either way."""
    p = cfg.ppo
    policy_kwargs: dict[str, Any] = {
        "features_extractor_class": DrivingExtractor,
        "features_extractor_kwargs": {"features_dim": p.features_dim},
        "net_arch": {"pi": list(p.net_arch), "vf": list(p.net_arch)},
        "activation_fn": th.nn.ReLU,
        "log_std_init": p.log_std_init,
    }
    common = {
        "learning_rate": LinearSchedule(p.learning_rate, p.learning_rate_end, 1.0),
        "n_steps": p.n_steps,
        "batch_size": p.batch_size,
        "n_epochs": p.n_epochs,
        "gamma": p.gamma,
        "gae_lambda": p.gae_lambda,
        "clip_range": p.clip_range,
        "ent_coef": p.ent_coef,
        "vf_coef": p.vf_coef,
        "max_grad_norm": p.max_grad_norm,
        "seed": cfg.run.seed,
        "device": cfg.run.device,
        "tensorboard_log": tensorboard_log,
        "verbose": 0,
    }
    if cfg.method != "covlm":
        return PPO("MultiInputPolicy", venv, policy_kwargs=policy_kwargs, **common)
    c = cfg.consistency
    policy_kwargs.update(prototype_mode=c.prototypes, consistency_temperature=c.temperature)
    if c.prototypes == "text":
        policy_kwargs["text_prototypes"] = venv_embedder(venv).prototypes()
    return ConsistencyPPO(
        ConsistencyPolicy, venv, consistency_coef=c.coef, policy_kwargs=policy_kwargs, **common
    )


def venv_embedder(venv: VecEnv):
    """The plan embedder of the guidance wrapper inside `venv` (for the text prototypes)."""
    guidance = find_guidance(venv)
    if guidance is None or guidance.embedder is None:
        raise ConfigError("text prototypes need VLM guidance with plan embeddings (method covlm)")
    return guidance.embedder


def _write_config(cfg: TrainConfig, run_dir: Path) -> None:
    text = yaml.safe_dump(cfg.to_dict(), sort_keys=False)
    atomic_write(run_dir / CONFIG, lambda p: Path(p).write_text(text))


def train(cfg: TrainConfig, run_dir: Path | None = None, progress: bool = True) -> Path:
    """Train from scratch into a new run directory; returns it. If set-up fails, no directory is left."""
    th.set_num_threads(cfg.run.rollout_threads)
    with contextlib.ExitStack() as session:  # holds the run directory's lock until training ends
        with fresh_run_dir(Path(run_dir) if run_dir is not None else new_run_dir(cfg), session) as path:
            _write_config(cfg, path)
            record_session(path)
            venv = make_vec_env(cfg, dialogue_log=path / "dialogues.jsonl")
            try:
                record_guidance(venv, path)
                model = build_model(cfg, venv, tensorboard_log=str(path / "tb"))
            except BaseException:
                venv.close()
                raise
        return _learn(model, cfg, path, cfg.run.timesteps, progress, reset=True)


def record_guidance(venv: VecEnv, run_dir: Path) -> None:
    """Write what the guidance really runs (backend, model, embedder) to the run's guidance.json."""
    guidance = find_guidance(venv)
    if guidance is not None:
        record = json.dumps(guidance.describe(), indent=2)
        atomic_write(run_dir / GUIDANCE_RECORD, lambda p: Path(p).write_text(record))


def resume_config(
    run_dir: Path | str,
    timesteps: int | None = None,
    overrides: dict[str, Any] | None = None,
    sets: list[str] | None = None,
    override: bool = False,
) -> tuple[TrainConfig, list[str]]:
    """The config a resumed run continues with, and what changed: `timesteps` sets a new total (longer
    or shorter); other changes alter the run's identity and are refused unless `override`."""
    cfg = load_run_config(Path(run_dir) / CONFIG)
    new = apply_overrides(cfg, overrides, sets)
    if new.env.town != cfg.env.town and resolve_town(new.env.town) == resolve_town(cfg.env.town):
        new = dataclasses.replace(new, env=dataclasses.replace(new.env, town=cfg.env.town))  # an alias
    if timesteps is not None:
        new = dataclasses.replace(new, run=dataclasses.replace(new.run, timesteps=timesteps))
    identity = config_changes(cfg, new, ignore=("run.timesteps",))
    if identity and not override:
        raise ConfigError(
            f"{run_dir} is a {cfg.method} run; resuming it with {'; '.join(identity)} would change what "
            "it is: start a new run, or pass --override to apply the change"
        )
    return new, config_changes(cfg, new)


def resume(
    run_dir: Path | str,
    progress: bool = True,
    timesteps: int | None = None,
    overrides: dict[str, Any] | None = None,
    sets: list[str] | None = None,
    override: bool = False,
) -> Path:
    """Continue a run from its last checkpoint up to its total timesteps (a new total if given). A total
    already reached stops at once and writes the final model from the checkpoint. Holds the run's lock
    (`run_lock`) throughout: a run that another process trains is refused, naming that process."""
    run_dir = Path(run_dir)
    with run_lock(run_dir):
        return _resume(run_dir, progress, timesteps, overrides, sets, override)


def _resume(
    run_dir: Path,
    progress: bool,
    timesteps: int | None,
    overrides: dict[str, Any] | None,
    sets: list[str] | None,
    override: bool,
) -> Path:
    cfg, changes = resume_config(run_dir, timesteps, overrides, sets, override)
    ckpt = run_dir / CHECKPOINT
    if not ckpt.is_file():
        raise ConfigError(f"{run_dir}: no {CHECKPOINT} to resume from")
    done = steps_done(run_dir)
    th.set_num_threads(cfg.run.rollout_threads)
    venv = make_vec_env(cfg, dialogue_log=run_dir / "dialogues.jsonl")
    try:
        if isinstance(venv, VecNormalize):
            venv = load_normalize_stats(run_dir, venv.venv)
        model = load_model(ckpt, cfg, venv)
    except BaseException:
        venv.close()
        raise
    if changes:
        _write_config(cfg, run_dir)
    record_session(run_dir)
    record_guidance(venv, run_dir)
    model.tensorboard_log = str(run_dir / "tb")
    return _learn(model, cfg, run_dir, max(cfg.run.timesteps - done, 0), progress, reset=False)


def load_model(path: Path, cfg: TrainConfig, venv: VecEnv | None = None, device: str = "cpu") -> PPO:
    """Load a saved model of this config's method; a corrupt or mismatched file says which and why."""
    cls = ConsistencyPPO if cfg.method == "covlm" else PPO
    try:
        model = cls.load(str(path), env=venv, device=device)
    except (ValueError, KeyError, RuntimeError, OSError, EOFError) as err:
        raise ConfigError(f"{path}: cannot load a {cfg.method} model ({type(err).__name__}: {err})") from None
    except Exception as err:  # zipfile.BadZipFile, pickle errors
        raise ConfigError(f"{path}: not a readable model file ({type(err).__name__}: {err})") from None
    if isinstance(model.policy, ConsistencyPolicy) != (cfg.method == "covlm"):
        saved = "covlm" if isinstance(model.policy, ConsistencyPolicy) else "rl/mrl"
        raise ConfigError(f"{path}: a {saved} model, but the run config says method {cfg.method!r}")
    return model


def load_run(
    path: Path | str,
    town: str | None = None,
    env_overrides: dict[str, Any] | None = None,
    dialogue_log: Path | None = None,
) -> tuple[TrainConfig, PPO, VecEnv]:
    """A trained run for evaluation: its config, model and a one-env VecEnv (guidance and frozen
    observation statistics included; every VLM decision goes to `dialogue_log` when given). `path` is a
    run directory or a model zip inside one."""
    run_dir, cfg, model_path = run_config(path)
    if env_overrides:
        cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, **env_overrides))
    if dialogue_log is not None:
        cfg = dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, dialogue_sample_every=1))
    venv = make_vec_env(cfg, n_envs=1, town=town, dialogue_log=dialogue_log)
    if isinstance(venv, VecNormalize):
        venv = load_normalize_stats(run_dir, venv.venv)
        venv.training = False
    model = load_model(model_path, cfg, venv)
    return cfg, model, venv


def noise_schedule(cfg: TrainConfig) -> list[ActionNoiseSchedule]:
    """The action-std cap of `ppo.log_std_end`, if set (none otherwise: the std is learned freely)."""
    p = cfg.ppo
    if p.log_std_end is None:
        return []
    return [ActionNoiseSchedule(math.exp(p.log_std_init), math.exp(p.log_std_end), p.log_std_decay_from)]


def _learn(model: PPO, cfg: TrainConfig, run_dir: Path, steps: int, progress: bool, reset: bool) -> Path:
    stop = StopOnSignal()
    callbacks = CallbackList(
        [
            EpisodeLogger(run_dir / "episodes.csv"),
            CheckpointEvery(run_dir, cfg.run.checkpoint_every, cfg.run.checkpoint_minutes),
            TorchThreads(cfg.run.rollout_threads, cfg.run.update_threads),
            *noise_schedule(cfg),
            stop,
        ]
    )
    interrupted = False
    steps = planned_timesteps(cfg, steps)  # whole rollouts: the progress bar's total is what will run
    try:
        with stop.installed():
            if steps > 0:
                model.learn(
                    steps,
                    callback=callbacks,
                    progress_bar=progress,
                    reset_num_timesteps=reset,
                    tb_log_name="ppo",
                )
        interrupted = stop.requested
    except KeyboardInterrupt:  # a second Ctrl-C, or one outside the step loop
        interrupted = True
    except GuidanceFailure:  # keep what was learned, then report the failing VLM
        save_checkpoint(model, run_dir)
        model.get_env().close()
        raise
    save_checkpoint(model, run_dir)
    if not interrupted:
        atomic_write(run_dir / MODEL, model.save, suffix=".zip")
    if (run_dir / "episodes.csv").exists():
        plot_training_curves([(cfg.method, run_dir / "episodes.csv")], run_dir / "curves.png")
    model.get_env().close()
    if interrupted:
        name = stop.signal.name if stop.signal is not None else "SIGINT"
        code = stop.exit_code or 130
        raise TrainingInterrupted(f"interrupted by {name}; checkpoint saved in {run_dir}", code)
    return run_dir
