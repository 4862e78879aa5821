"""The action-noise schedule: the std cap falls log-linearly and training ends at the final std."""

from __future__ import annotations

import math

import pytest
import torch as th

from covlm_mj.training.callbacks import ActionNoiseSchedule
from covlm_mj.training.config import resolve_config
from covlm_mj.training.train import noise_schedule


def test_cap_is_log_linear_from_start_to_end():
    sched = ActionNoiseSchedule(0.3, 0.05)
    assert math.exp(sched.cap(1.0)) == pytest.approx(0.3)
    assert math.exp(sched.cap(0.0)) == pytest.approx(0.05)
    assert math.exp(sched.cap(0.5)) == pytest.approx(math.sqrt(0.3 * 0.05))
    assert sched.cap(-0.1) == sched.cap(0.0)  # SB3's progress can undershoot 0 on the last rollout


def test_decay_can_start_late():
    sched = ActionNoiseSchedule(0.3, 0.05, decay_from=0.6)
    assert math.exp(sched.cap(1.0)) == pytest.approx(0.3)
    assert math.exp(sched.cap(0.4)) == pytest.approx(0.3)  # 60 % done: not decayed yet
    assert math.exp(sched.cap(0.2)) == pytest.approx(math.sqrt(0.3 * 0.05))  # halfway through the decay
    assert math.exp(sched.cap(0.0)) == pytest.approx(0.05)


def test_bad_std_is_refused():
    with pytest.raises(ValueError, match="0.0"):
        ActionNoiseSchedule(0.3, 0.0)
    with pytest.raises(ValueError, match="decay_from must be in"):
        ActionNoiseSchedule(0.3, 0.05, decay_from=1.0)


class _Policy:
    def __init__(self, log_std: list[float]):
        self.log_std = th.nn.Parameter(th.tensor(log_std))


class _Model:
    def __init__(self, log_std: list[float], remaining: float):
        self.policy = _Policy(log_std)
        self._current_progress_remaining = remaining
        self.logger = type("Logger", (), {"record": lambda *a, **k: None})()


def test_rollout_start_caps_but_never_raises_the_std():
    sched = ActionNoiseSchedule(0.3, 0.05)
    model = _Model([math.log(0.3), math.log(0.01)], remaining=0.0)
    sched.init_callback(model)  # type: ignore[arg-type]
    sched.on_rollout_start()
    std = th.exp(model.policy.log_std).tolist()
    assert std[0] == pytest.approx(0.05)
    assert std[1] == pytest.approx(0.01)  # already below the cap: PPO's own choice is kept


def test_the_schedule_is_opt_in():
    """Presets learn the std freely; `ppo.log_std_end` (and `ppo.log_std_decay_from`) switch the cap on."""
    assert noise_schedule(resolve_config("covlm", "fast")) == []
    assert noise_schedule(resolve_config("covlm", "paper")) == []
    sets = ["ppo.log_std_end=-3.0", "ppo.log_std_decay_from=0.6"]
    (sched,) = noise_schedule(resolve_config("covlm", "fast", sets=sets))
    assert math.exp(sched.log_start) == pytest.approx(math.exp(-1.2))
    assert math.exp(sched.log_end) == pytest.approx(0.05, rel=1e-2) and sched.decay_from == 0.6
