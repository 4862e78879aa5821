"""Seeded critical-object events in a registry users can extend (see `base` for how an env calls them)."""

from covlm_mj.sim.scenarios import events, red_light, routes  # noqa: F401  (registers the built-in scenarios)
from covlm_mj.sim.scenarios.base import (
    EXTRA_SLOTS,
    PARKED_PREFIX,
    SCENARIOS,
    CriticalObject,
    Scenario,
    available_scenarios,
    load_presets,
    make_scenario,
    register_scenario,
    scenario_extension,
)

__all__ = [
    "EXTRA_SLOTS",
    "PARKED_PREFIX",
    "SCENARIOS",
    "CriticalObject",
    "Scenario",
    "available_scenarios",
    "load_presets",
    "make_scenario",
    "register_scenario",
    "scenario_extension",
]
