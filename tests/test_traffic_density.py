"""Traffic matched by network size: the per-lane-km densities, scaled to each town's road lanes."""

from __future__ import annotations

import numpy as np
import pytest

from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.sim.traffic.config import DENSITY_NAMES, PER_LANE_KM, REFERENCE_LANE_KM, TrafficConfig, lane_km
from covlm_mj.towns.registry import ALIASES, load_town


def test_the_reference_is_the_seen_towns_road_lanes_and_matched_is_its_regular_traffic():
    seen = load_town(ALIASES["seen"]).network
    assert lane_km(seen) == pytest.approx(REFERENCE_LANE_KM, abs=1e-3)
    assert (
        TrafficConfig(density="matched").counts_in(seen)
        == TrafficConfig(density="regular").counts
        == (20, 20)
    )
    assert TrafficConfig(density="matched_dense").counts_in(seen) == (40, 40)
    assert set(PER_LANE_KM) <= set(DENSITY_NAMES)


def test_matched_scales_with_the_town_and_explicit_counts_still_win():
    unseen = load_town(ALIASES["unseen"]).network
    km = lane_km(unseen)
    assert km > 4 * REFERENCE_LANE_KM  # Town03's network is over four times Town02's
    n = round(20 * km / REFERENCE_LANE_KM)
    assert TrafficConfig(density="matched").counts_in(unseen) == (n, n)
    assert TrafficConfig(density="regular").counts_in(unseen) == (20, 20)  # the count presets stay absolute
    assert TrafficConfig(density="matched", n_vehicles=5).counts_in(unseen) == (5, n)
    with pytest.raises(ValueError, match="scales with the town"):
        TrafficConfig(density="matched").counts  # noqa: B018
    with pytest.raises(ValueError, match="matched"):
        TrafficConfig(density="crowded")  # the error lists the per-lane-km densities too


def test_an_env_in_matched_traffic_spawns_the_towns_share():
    town = load_town(ALIASES["unseen"])
    nv, npd = TrafficConfig(density="matched").counts_in(town.network)
    env = DrivingEnv(EnvConfig(town=ALIASES["unseen"], traffic=TrafficConfig(density="matched")))
    env.reset(seed=0)
    users = env.road_users
    assert int(np.count_nonzero(users.vehicles.active)) == nv
    assert int(np.count_nonzero(users.pedestrians.active)) == npd
    env.step(np.zeros(2, np.float32))
    env.close()
