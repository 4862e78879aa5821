"""Scripted drivers by name, for `covlm drive --policy`, `covlm eval --model` and dataset recording.

A driver has `act(obs) -> [throttle, steer]` and, if it reads more than the observation, `reset(env)`,
which binds it to the env after each `env.reset`. Add one with `DRIVERS["name"] = MyDriver`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from covlm_mj.env.drivers.expert import ExpertDriver
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent

DRIVERS: dict[str, Callable[[], Any]] = {
    "expert": ExpertDriver,  # privileged: traffic-aware (IDM, junction rule, prediction)
    "pure_pursuit": PurePursuitAgent,  # the observation only; blind to traffic
}


def driver_name(name: str) -> str:
    """The registered name for `name` ('pure-pursuit' and 'pure_pursuit' are one); ValueError if none."""
    key = name.strip().lower().replace("-", "_")
    if key not in DRIVERS:
        raise ValueError(f"unknown driver {name!r}; choose one of {', '.join(sorted(DRIVERS))}")
    return key


def make_driver(name: str) -> Any:
    """A new driver called `name`."""
    return DRIVERS[driver_name(name)]()


def bind(driver: Any, env: Any) -> None:
    """Call after every `env.reset`: a driver that reads the env gets it."""
    reset = getattr(driver, "reset", None)
    if reset is not None:
        reset(env)
