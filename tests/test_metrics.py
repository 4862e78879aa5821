"""Unit tests for the paper's evaluation metrics (covlm_mj.env.metrics)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from covlm_mj.env.metrics import METRIC_COLUMNS, EpisodeRecorder, EpisodeSummary, StepRecord, aggregate


def _episode(
    steps: list[tuple[float, float, float, float]],
    *,
    route_length_m: float = 100.0,
    route_completion: float = 1.0,
    success: bool = True,
    reason: str = "success",
    collided: bool = False,
) -> EpisodeSummary:
    rec = EpisodeRecorder()
    for s in steps:
        rec.record(*s)
    return rec.summary(route_length_m, route_completion, success, reason, collided)


def test_metric_columns() -> None:
    assert METRIC_COLUMNS == ("SR", "TD", "AD", "RC", "SM", "SS", "CDM", "CDS", "RM", "RS")


def test_summary_hand_values() -> None:
    # speed [10, 20, 30]: mean 20, population std sqrt(200/3)
    # |cd| [0.5, 0.5, 1.5] (one recorded negative): mean 2.5/3, std sqrt(2/9)
    # reward [1, 0, -1]: mean 0, std sqrt(2/3), total 0; distance 1 + 2 + 3 = 6
    s = _episode(
        [(10.0, 0.5, 1.0, 1.0), (20.0, -0.5, 0.0, 2.0), (30.0, 1.5, -1.0, 3.0)],
        route_length_m=12.0,
        route_completion=0.5,
        success=False,
        reason="off_road",
        collided=False,
    )
    assert s.steps == 3
    assert s.distance_m == pytest.approx(6.0)
    assert s.route_length_m == 12.0
    assert s.route_completion == 0.5
    assert s.success is False
    assert s.termination_reason == "off_road"
    assert s.collided is False
    assert s.speed_mean == pytest.approx(20.0)
    assert s.speed_std == pytest.approx(math.sqrt(200.0 / 3.0))
    assert s.cd_mean == pytest.approx(2.5 / 3.0)
    assert s.cd_std == pytest.approx(math.sqrt(2.0 / 9.0))
    assert s.reward_mean == pytest.approx(0.0)
    assert s.reward_std == pytest.approx(math.sqrt(2.0 / 3.0))
    assert s.reward_total == pytest.approx(0.0)


def test_std_is_population_std() -> None:
    s = _episode([(1.0, 0.0, 0.0, 0.0), (3.0, 0.0, 0.0, 0.0)])
    assert s.speed_std == pytest.approx(1.0)  # ddof=0; sample std would be sqrt(2)


def test_zero_step_episode_has_zero_stats() -> None:
    s = EpisodeRecorder().summary(50.0, 0.0, False, "timeout", False)
    assert s.steps == 0
    for name in ("distance_m", "speed_mean", "speed_std", "cd_mean", "cd_std"):
        assert getattr(s, name) == 0.0
    assert (s.reward_mean, s.reward_std, s.reward_total) == (0.0, 0.0, 0.0)
    agg = aggregate([s])
    assert all(math.isfinite(v) for v in agg.values())


def test_single_step_episode_std_zero() -> None:
    s = _episode([(12.0, 0.3, 0.7, 0.5)])
    assert (s.speed_mean, s.speed_std) == (12.0, 0.0)
    assert (s.cd_mean, s.cd_std) == (0.3, 0.0)
    assert s.reward_total == 0.7


def test_reset_and_records() -> None:
    rec = EpisodeRecorder()
    rec.record(5.0, -0.2, 1.0, 0.1)
    rec.record_step(StepRecord(6.0, 0.4, 0.5, 0.2))
    assert len(rec) == 2
    assert list(rec.records()) == [StepRecord(5.0, 0.2, 1.0, 0.1), StepRecord(6.0, 0.4, 0.5, 0.2)]
    assert rec.distance_m == pytest.approx(0.3)
    rec.reset()
    assert len(rec) == 0
    assert rec.summary(1.0, 0.0, False, "timeout", False).steps == 0


def test_to_dict() -> None:
    s = _episode([(10.0, 0.1, 1.0, 1.0)])
    d = s.to_dict()
    assert d["steps"] == 1
    assert d["termination_reason"] == "success"
    assert set(d) == {
        "steps",
        "distance_m",
        "route_length_m",
        "route_completion",
        "success",
        "termination_reason",
        "collided",
        "speed_mean",
        "speed_std",
        "cd_mean",
        "cd_std",
        "reward_mean",
        "reward_std",
        "reward_total",
        "red_lights",
        "offroad_m",
    }


@pytest.mark.parametrize(
    ("args", "word"),
    [
        ((-1.0, 0.5, False, "x", False), "route_length_m"),
        ((math.nan, 0.5, False, "x", False), "route_length_m"),
        ((10.0, 1.5, False, "x", False), "route_completion"),
        ((10.0, -0.1, False, "x", False), "route_completion"),
        ((10.0, math.nan, False, "x", False), "route_completion"),
        ((10.0, 0.5, False, "", False), "termination_reason"),
    ],
)
def test_summary_validation(args: tuple, word: str) -> None:
    with pytest.raises(ValueError, match=word):
        EpisodeRecorder().summary(*args)


def test_aggregate_hand_values() -> None:
    a = _episode(
        [(20.0, 0.0, 1.0, 10.0), (30.0, 1.0, 0.0, 20.0)],  # speed 25±5, cd 0.5±0.5, r 0.5±0.5, 30 m
        route_completion=1.0,
        success=True,
        reason="success",
    )
    b = _episode(
        [(10.0, 0.2, 0.2, 5.0)],  # speed 10±0, cd 0.2±0, r 0.2±0, 5 m
        route_completion=0.25,
        success=False,
        reason="collision",
        collided=True,
    )
    c = _episode(
        [(0.0, 0.4, -10.0, 0.0), (0.0, 0.4, -10.0, 1.0)],  # speed 0±0, cd 0.4±0, r -10±0, 1 m
        route_completion=0.5,
        success=False,
        reason="timeout",
    )
    agg = aggregate([a, b, c])
    assert agg["episodes"] == 3
    assert agg["SR"] == pytest.approx(1.0 / 3.0)
    assert agg["TD"] == pytest.approx(36.0)
    assert agg["AD"] == pytest.approx(12.0)
    assert agg["RC"] == pytest.approx(1.75 / 3.0)
    assert agg["SM"] == pytest.approx(35.0 / 3.0)  # mean of per-episode means, not of all steps (13.0)
    assert agg["SS"] == pytest.approx(5.0 / 3.0)
    assert agg["CDM"] == pytest.approx(1.1 / 3.0)
    assert agg["CDS"] == pytest.approx(0.5 / 3.0)
    assert agg["RM"] == pytest.approx(-9.3 / 3.0)
    assert agg["RS"] == pytest.approx(0.5 / 3.0)
    assert agg["collision_rate"] == pytest.approx(1.0 / 3.0)
    assert agg["rate_success"] == pytest.approx(1.0 / 3.0)
    assert agg["rate_collision"] == pytest.approx(1.0 / 3.0)
    assert agg["rate_timeout"] == pytest.approx(1.0 / 3.0)
    assert set(METRIC_COLUMNS) <= set(agg)


def test_sr_counts_only_success_flag() -> None:
    # reason text does not make an episode successful; only the success flag does
    eps = [
        _episode([(10.0, 0.0, 1.0, 1.0)], success=True, reason="success"),
        _episode([(10.0, 0.0, 1.0, 1.0)], success=False, reason="success"),
        _episode([(10.0, 0.0, 1.0, 1.0)], success=False, reason="off_road"),
        _episode([(10.0, 0.0, 1.0, 1.0)], success=False, reason="off_road"),
    ]
    agg = aggregate(eps)
    assert agg["SR"] == 0.25
    assert agg["rate_success"] == 0.5
    assert agg["rate_off_road"] == 0.5
    assert sum(v for k, v in agg.items() if k.startswith("rate_")) == pytest.approx(1.0)


def test_paper_ad_is_td_over_episodes() -> None:
    # the paper's seen-town RL row: TD 1447.04 over 10 episodes -> AD 144.70
    eps = [_episode([(20.0, 0.5, 1.0, 144.704)]) for _ in range(10)]
    agg = aggregate(eps)
    assert agg["TD"] == pytest.approx(1447.04)
    assert agg["AD"] == pytest.approx(144.704)


def test_aggregate_empty_raises() -> None:
    with pytest.raises(ValueError, match="at least one"):
        aggregate([])


_finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
_step = st.tuples(
    st.floats(0.0, 1e3),  # speed km/h
    _finite,  # deviation (stored absolute)
    _finite,  # reward
    st.floats(0.0, 1e3),  # distance per step
)


@settings(max_examples=60, deadline=None)
@given(
    episodes=st.lists(
        st.tuples(st.lists(_step, max_size=40), st.floats(0.0, 1.0), st.booleans(), st.booleans()),
        min_size=1,
        max_size=5,
    )
)
def test_finite_steps_give_finite_metrics(episodes: list) -> None:
    sums = []
    for steps, rc, success, collided in episodes:
        s = _episode(steps, route_completion=rc, success=success, collided=collided, reason="r")
        for v in s.to_dict().values():
            if isinstance(v, float):
                assert math.isfinite(v)
        assert s.steps == len(steps)
        assert s.speed_std >= 0.0 and s.cd_std >= 0.0 and s.reward_std >= 0.0
        assert s.cd_mean >= 0.0
        if steps:
            arr = np.asarray(steps)
            assert s.speed_mean == pytest.approx(arr[:, 0].mean(), rel=1e-9, abs=1e-9)
        sums.append(s)
    agg = aggregate(sums)
    assert all(math.isfinite(v) for v in agg.values())
    assert 0.0 <= agg["SR"] <= 1.0
    assert 0.0 <= agg["RC"] <= 1.0
    assert agg["AD"] == pytest.approx(agg["TD"] / len(sums))
    assert agg["rate_r"] == 1.0
