"""Driving policies that record datasets, by name: a small registry so new drivers plug in with one line.

A driver is any object with `reset(env)` (called after every `env.reset`) and `act(env, obs) -> action`
(`[throttle, steer]` in [-1, 1]); it may read the env (privileged drivers do). Register a factory::

    from covlm_mj.vlm.learned.policies import register_policy
    register_policy("my_driver", lambda: MyDriver())

The privileged expert (`covlm_mj.env.drivers.expert`, name "expert") is looked up lazily: the first use of
"expert" imports that module and takes its `make_expert()` function, or else its `ExpertAgent` /
`ExpertDriver` class, called without arguments. Drivers without `reset` or with `act(obs)` only are wrapped.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent


class Driver(Protocol):
    """What `record_dataset` drives with."""

    def reset(self, env: Any) -> None:
        """Start of an episode (after `env.reset`)."""

    def act(self, env: Any, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The action for the current observation."""


class ObservationDriver:
    """Adapts an agent whose `act(obs)` reads only the observation (and may have no `reset`)."""

    def __init__(self, agent: Any):
        self.agent = agent
        self._takes_env = len(inspect.signature(agent.act).parameters) >= 2

    def reset(self, env: Any) -> None:
        """Forward to the agent's `reset(env)` or `reset()` if it has one."""
        reset = getattr(self.agent, "reset", None)
        if reset is not None:
            reset(env) if inspect.signature(reset).parameters else reset()

    def act(self, env: Any, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The agent's action (with the env when its `act` takes two arguments)."""
        return self.agent.act(env, obs) if self._takes_env else self.agent.act(obs)


def _expert() -> Driver:
    try:
        module = importlib.import_module("covlm_mj.env.drivers.expert")
    except ModuleNotFoundError as err:
        raise ValueError("policy 'expert' needs covlm_mj.env.drivers.expert, which is not installed") from err
    for name in ("make_expert", "ExpertAgent", "ExpertDriver"):
        factory = getattr(module, name, None)
        if factory is not None:
            return ObservationDriver(factory())
    raise ValueError("covlm_mj.env.drivers.expert has no make_expert, ExpertAgent or ExpertDriver")


POLICIES: dict[str, Callable[[], Driver]] = {
    "pure_pursuit": lambda: ObservationDriver(PurePursuitAgent()),
    "expert": _expert,
}


def register_policy(name: str, factory: Callable[[], Any]) -> None:
    """Make `factory()` (a Driver, or an agent with `act(obs)`) available as `--policy name`."""
    POLICIES[name] = lambda: _as_driver(factory())


def _as_driver(agent: Any) -> Driver:
    return agent if isinstance(agent, ObservationDriver) else ObservationDriver(agent)


def make_policy(name: str) -> Driver:
    """The registered driver called `name`; unknown names raise ValueError listing the known ones."""
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; choose one of {', '.join(sorted(POLICIES))}")
    return _as_driver(POLICIES[name]())
