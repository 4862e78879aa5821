"""K driving worlds in one process, stepped together: Gymnasium's `VectorEnv` for `gym.make_vec`.

A world is a :class:`~covlm_mj.env.driving_env.DrivingEnv`, and a batch step is the single env's own step
cut in two around the physics: every world's first half (action checks, scenario, traffic, control) runs
on the calling thread, its physics goes to one :class:`~covlm_mj.sim.batch.PhysicsBatch` as soon as it is
ready, and the second half (state, tracking, reward, termination, observation) runs as each world's
physics returns. So there is one hot path: `DrivingEnv.step` is the same two halves with the physics in
between, and world k of a batch gives the episode of a single env seeded alike, bit for bit.

    envs = gym.make_vec("covlm/carla_town02-v0", num_envs=16)   # vectorization_mode="vector_entry_point"
    obs, infos = envs.reset(seed=0)                              # worlds seeded 0, 1, ..., 15
    obs, rewards, terminations, truncations, infos = envs.step(actions)   # actions (16, 2)

Autoreset follows Gymnasium 1.x's next-step mode: the step after a world's episode ends resets that world
(reward 0, not terminated, the reset's info) and ignores its action. A batch may mix towns
(`towns=["seen", "unseen"]`: world k drives towns[k % len(towns)]).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.sim.batch import PhysicsBatch

StepResult = tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]


class DrivingWorlds:
    """The worlds of a batch and their shared physics: the one step that both vector APIs call."""

    def __init__(self, envs: Sequence[DrivingEnv], physics_threads: int | None = None):
        if not envs:
            raise ValueError("a batch needs at least one world")
        self.envs = list(envs)
        renderers: dict[str, dict] = {}  # one set of GL renderers per town, not per world
        for env in self.envs:
            env.share_renderers(renderers)
        threads = 1 if len(self.envs) == 1 else physics_threads
        self.physics = PhysicsBatch(threads)
        self.physics.plan(len(self.envs))

    def __len__(self) -> int:
        return len(self.envs)

    def step(self, actions: np.ndarray, active: Sequence[int] | None = None) -> dict[int, StepResult]:
        """Step the worlds in `active` (all by default) with their rows of `actions`; {world: result}."""
        index = range(len(self.envs)) if active is None else active
        envs = self.envs
        # every action checked before any world moves: a bad one leaves the batch as it was
        checked = [envs[k].check_action(actions[k]) for k in index]
        for k, action in zip(index, checked, strict=True):
            envs[k].begin_step(action, checked=True)
            self.physics.submit(envs[k].world)
        results, order = {}, iter(index)
        for _world in self.physics.wait():
            k = next(order)
            results[k] = envs[k].end_step()
        return results

    def close(self) -> None:
        """Close every world's renderers and the physics threads."""
        for env in self.envs:
            env.close()
        self.physics.close()


def world_configs(
    num_envs: int, config: EnvConfig | None, towns: Sequence[str] | None, overrides: dict[str, Any]
) -> list[EnvConfig]:
    """Each world's config: `config` with `overrides`, world k on towns[k % len(towns)] when given."""
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    base = config or EnvConfig()
    if overrides:
        base = EnvConfig(**{**base.__dict__, **overrides})
    if not towns:
        return [base] * num_envs
    return [EnvConfig(**{**base.__dict__, "town": towns[k % len(towns)]}) for k in range(num_envs)]


class BatchedDrivingEnv(VectorEnv):
    """`num_envs` DrivingEnv worlds in this process with batched physics (Gymnasium VectorEnv, next-step
    autoreset). Keywords other than those named are EnvConfig fields, as for `DrivingEnv`."""

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        config: EnvConfig | None = None,
        *,
        towns: Sequence[str] | None = None,
        physics_threads: int | None = None,
        render_mode: str | None = None,
        render_width: int = 256,
        **overrides: Any,
    ):
        configs = world_configs(num_envs, config, towns, overrides)
        envs = [DrivingEnv(c, render_mode=render_mode, render_width=render_width) for c in configs]
        self.worlds = DrivingWorlds(envs, physics_threads)
        self.envs = self.worlds.envs
        self.num_envs = num_envs
        self.render_mode = render_mode
        first = envs[0]
        for k, env in enumerate(envs):
            if env.observation_space != first.observation_space:
                raise ValueError(
                    f"world {k} ({env.cfg.town}) has another observation space than world 0 "
                    f"({first.cfg.town}): every world of a batch must observe alike"
                )
        self.metadata = {**self.metadata, "render_fps": first.metadata["render_fps"]}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._obs = create_empty_array(self.single_observation_space, num_envs)
        self._single_obs: list[dict[str, np.ndarray] | None] = [None] * num_envs
        self._rewards = np.zeros(num_envs, np.float64)
        self._terminations = np.zeros(num_envs, np.bool_)
        self._truncations = np.zeros(num_envs, np.bool_)
        self._autoreset = np.zeros(num_envs, np.bool_)

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset the worlds (those of `options["reset_mask"]` only, if given); an int seed s seeds world k
        with s + k, as Gymnasium's vector envs do."""
        seeds = _seeds(seed, self.num_envs)
        options = dict(options or {})
        mask = _reset_mask(options.pop("reset_mask", None), self.num_envs)
        infos: list[tuple[int, dict[str, Any]]] = []
        for k in np.flatnonzero(mask).tolist():
            obs, info = self.envs[k].reset(seed=seeds[k], options=options or None)
            self._single_obs[k] = obs
            infos.append((k, info))
            self._rewards[k], self._terminations[k], self._truncations[k] = 0.0, False, False
        self._autoreset[mask] = False
        return self._batched_obs(), merge_infos(infos, self.num_envs)

    def step(self, actions):
        """One control step of every world (a world whose episode ended last step is reset instead)."""
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs, 2):
            raise ValueError(
                f"actions must have shape ({self.num_envs}, 2) = [throttle, steer] per world, "
                f"got shape {actions.shape}"
            )
        infos: dict[int, dict[str, Any]] = {}
        for k in np.flatnonzero(self._autoreset).tolist():
            self._single_obs[k], infos[k] = self.envs[k].reset()
            self._rewards[k], self._terminations[k], self._truncations[k] = 0.0, False, False
        stepping = np.flatnonzero(~self._autoreset).tolist()
        for k, (obs, reward, terminated, truncated, info) in self.worlds.step(actions, stepping).items():
            self._single_obs[k], infos[k] = obs, info
            self._rewards[k], self._terminations[k], self._truncations[k] = reward, terminated, truncated
        self._autoreset = self._terminations | self._truncations
        rewards, terms, truncs = self._rewards.copy(), self._terminations.copy(), self._truncations.copy()
        merged = merge_infos(sorted(infos.items()), self.num_envs)
        return self._batched_obs(), rewards, terms, truncs, merged

    def render(self) -> tuple[np.ndarray | None, ...]:
        """Each world's composite frame (see `DrivingEnv.render`)."""
        return tuple(env.render() for env in self.envs)

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call method `name` of every world (or read attribute `name`)."""
        out = []
        for env in self.envs:
            attr = getattr(env, name)
            out.append(attr(*args, **kwargs) if callable(attr) else attr)
        return tuple(out)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Attribute `name` of every world."""
        return tuple(getattr(env, name) for env in self.envs)

    def set_attr(self, name: str, values: Any) -> None:
        """Set attribute `name` of every world (a list or tuple: one value per world)."""
        if not isinstance(values, list | tuple):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr needs {self.num_envs} values, got {len(values)}")
        for env, value in zip(self.envs, values, strict=True):
            setattr(env, name, value)

    def close_extras(self, **kwargs: Any) -> None:
        self.worlds.close()

    def _batched_obs(self) -> dict[str, np.ndarray]:
        self._obs = concatenate(self.single_observation_space, self._single_obs, self._obs)
        return {key: value.copy() for key, value in self._obs.items()}


def merge_infos(items: Sequence[tuple[int, dict[str, Any]]], n: int) -> dict[str, Any]:
    """The worlds' infos as Gymnasium's vector info (a key's values in one array, `_key` its mask): what
    `VectorEnv._add_info` builds one world at a time, built a key at a time (~10x fewer numpy calls)."""
    by_key: dict[str, list[tuple[int, Any]]] = {}
    for k, info in items:
        for key, value in info.items():
            by_key.setdefault(key, []).append((k, value))
    out: dict[str, Any] = {}
    for key, values in by_key.items():
        first = values[0][1]
        if isinstance(first, dict):
            array: Any = merge_infos([(k, v) for k, v in values if isinstance(v, dict)], n)
        else:
            if type(first) in (int, float, bool) or isinstance(first, np.number):
                array = np.zeros(n, dtype=type(first))
            elif isinstance(first, np.ndarray):
                array = np.zeros((n, *first.shape), dtype=first.dtype)
            else:
                array = np.full(n, None, dtype=object)
            if array.dtype == object:
                for k, value in values:
                    array[k] = value
            else:
                array[[k for k, _ in values]] = [value for _, value in values]
        mask = np.zeros(n, dtype=np.bool_)
        mask[[k for k, _ in values]] = True
        out[key], out[f"_{key}"] = array, mask
    return out


def _seeds(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """Gymnasium's vector seeding: None for all, s + k for an int s, or one per world."""
    if seed is None:
        return [None] * n
    if isinstance(seed, int | np.integer):
        return [int(seed) + k for k in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"reset got {len(seeds)} seeds for {n} worlds")
    return seeds


def _reset_mask(mask: Any, n: int) -> np.ndarray:
    """The worlds to reset: all, or Gymnasium's `options["reset_mask"]` (a bool array of shape (n,))."""
    if mask is None:
        return np.ones(n, np.bool_)
    if not isinstance(mask, np.ndarray) or mask.shape != (n,) or mask.dtype != np.bool_:
        raise ValueError(f"options['reset_mask'] must be a numpy bool array of shape ({n},), got {mask!r}")
    return mask
