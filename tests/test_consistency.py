"""The consistency loss, the meta-action rollout buffer and ConsistencyPPO against stock PPO."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO

from covlm_mj.rl.consistency import REFERENCE_KEY, ConsistencyHead, relative_agreement, relative_margins
from covlm_mj.rl.extractors import DrivingExtractor
from covlm_mj.rl.ppo import ConsistencyPolicy, ConsistencyPPO
from covlm_mj.vlm.meta_actions import MetaAction, one_hot


class ToyGuidedEnv(gym.Env):
    """A tiny Dict env with a meta-action key: reward for throttle near a target, fixed VLM advice."""

    def __init__(self, advice: MetaAction = MetaAction.SLOW):
        self.observation_space = gym.spaces.Dict(
            {
                "vehicle_measures": gym.spaces.Box(-1, 1, (3,), np.float32),
                "meta_action": gym.spaces.Box(0, 1, (5,), np.float32),
                REFERENCE_KEY: gym.spaces.Box(-np.inf, np.inf, (2,), np.float32),
            }
        )
        self.action_space = gym.spaces.Box(-1, 1, (2,), np.float32)
        self.advice = advice
        self.t = 0

    def _obs(self):
        return {
            "vehicle_measures": self.np_random.uniform(-1, 1, 3).astype(np.float32),
            "meta_action": one_hot(self.advice),
            REFERENCE_KEY: np.array([0.2, 20.0], np.float32),  # route-following: a gentle bend, 20 km/h
        }

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        reward = float(-abs(action[0] - 0.2))
        return self._obs(), reward, False, self.t >= 32, {}


PPO_KW = dict(n_steps=64, batch_size=32, n_epochs=2, seed=3, device="cpu", policy_kwargs={"net_arch": [16]})


def params(model) -> list[np.ndarray]:
    return [p.detach().numpy().copy() for p in model.policy.state_dict().values()]


# --- the loss itself ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("target", "index", "sign"),
    [(MetaAction.SLOW, 0, +1), (MetaAction.FAST, 0, -1), (MetaAction.LEFT, 1, -1), (MetaAction.RIGHT, 1, +1)],
)
def test_action_prototype_gradient_points_to_the_meta_action(target, index, sign):
    """dL/da has the sign that makes gradient descent move the action toward the prototype."""
    head = ConsistencyHead("action")
    a = th.zeros(1, 2, requires_grad=True)
    loss, _ = head.loss(a, th.tensor([int(target)]))
    loss.backward()
    assert np.sign(a.grad[0, index].item()) == sign


def test_idle_pulls_actions_to_zero_and_agreement_is_measured():
    head = ConsistencyHead("action")
    a = th.tensor([[0.8, -0.6]], requires_grad=True)
    loss, agreement = head.loss(a, th.tensor([int(MetaAction.IDLE)]))
    loss.backward()
    assert a.grad[0, 0] > 0 and a.grad[0, 1] < 0  # descent shrinks both toward 0
    assert agreement.item() == 0.0  # argmax is FAST, not IDLE
    _, agree = head.loss(th.tensor([[-1.0, 0.0]]), th.tensor([int(MetaAction.SLOW)]))
    assert agree.item() == 1.0


def test_text_prototypes_learn_to_agree():
    rng = np.random.default_rng(0)
    protos = rng.normal(size=(5, 16)).astype(np.float32)
    head = ConsistencyHead("text", text_prototypes=protos)
    actions = th.tensor(np.array([[-0.9, 0.0], [0.9, 0.0], [0.0, 0.9], [0.0, -0.9]], np.float32))
    targets = th.tensor([0, 1, 2, 3])
    opt = th.optim.Adam(head.parameters(), lr=0.05)
    first, _ = head.loss(actions, targets)
    for _ in range(200):
        opt.zero_grad()
        loss, agreement = head.loss(actions, targets)
        loss.backward()
        opt.step()
    assert loss.item() < first.item() and agreement.item() == 1.0


S, F, L, R, IDLE = (int(m) for m in MetaAction)
# (reference [d_r, speed km/h], action [u, d], the meta-actions it agrees with)
RELATIVE_CASES = [
    ([0.0, 15.0], [-0.5, 0.0], {S}),  # braking on a straight: SLOW only
    ([0.0, 15.0], [0.5, 0.0], {F}),  # accelerating: FAST
    ([0.0, 15.0], [0.0, 0.0], {IDLE}),  # holding the speed on the route: IDLE only
    ([0.0, 15.0], [0.15, 0.0], {F, IDLE}),  # a touch of throttle: accelerating gently is both
    ([0.0, 5.0], [0.05, 0.0], {S, IDLE}),  # crawling and holding: "keep a lower velocity"
    ([0.0, 24.0], [-0.05, 0.0], {F, IDLE}),  # near the target and holding: "keep a higher speed"
    ([0.0, 24.0], [-0.3, 0.0], {S}),
    ([0.6, 15.0], [0.0, 0.6], {L, IDLE}),  # a left turn followed: LEFT agrees, and IDLE
    ([0.6, 15.0], [0.0, 0.2], set()),  # a left turn cut short: less than the route needs, not LEFT
    ([0.6, 15.0], [0.0, 0.05], set()),  # no steering into a left turn: nothing
    ([0.0, 15.0], [0.0, -0.3], {R}),  # a swerve right on a straight
    ([-0.5, 15.0], [0.0, -0.45], {R, IDLE}),
]


@pytest.mark.parametrize(("reference", "action", "agrees"), RELATIVE_CASES)
def test_relative_prototypes_score_known_cases(reference, action, agrees):
    got = {m for m in range(5) if relative_agreement(np.array(action), np.array(reference), m)}
    assert got == agrees
    margins = relative_margins(th.tensor([action]), th.tensor([reference]))[0]
    assert {m for m in range(5) if (margins[m] >= 0).all()} == agrees


@pytest.mark.parametrize(
    ("speed", "action", "agrees_plain", "agrees_stop"),
    [
        (5.0, [0.05, 0.0], True, False),  # crawling at 5 km/h "keeps a lower velocity", but is no stop
        (5.0, [-0.3, 0.0], True, True),  # braking: both
        (0.5, [0.05, 0.0], True, True),  # standing (below 1 km/h) and holding: stopped
        (15.0, [0.05, 0.0], False, False),
    ],
)
def test_a_stop_plan_asks_slow_for_the_brake_until_the_car_stands(speed, action, agrees_plain, agrees_stop):
    """guidance.stop_reference: the reference's third entry (1: the plan says stop) narrows SLOW."""
    for flag, expected in ((0.0, agrees_plain), (1.0, agrees_stop)):
        assert relative_agreement(np.array(action), np.array([0.0, speed, flag]), S) is expected
    assert (
        relative_agreement(np.array(action), np.array([0.0, speed]), S) is agrees_plain
    )  # 2 entries: as before
    head = ConsistencyHead("relative")
    loss, _ = head.loss(th.tensor([[0.05, 0.0]]), th.tensor([S]), th.tensor([[0.0, 5.0, 1.0]]))
    assert loss.item() == pytest.approx(0.15)  # pushed to u <= -0.1


@pytest.mark.parametrize(
    ("speed", "action", "agrees"),
    [
        (15.0, [-0.3, 0.0], False),  # a brake, but too soft to stop where the plan says
        (15.0, [-0.6, 0.0], True),  # the pedal asked for, or more
        (0.5, [0.05, 0.0], True),  # standing: stopped
    ],
)
def test_a_stop_plans_pedal_asks_slow_for_a_brake_that_stops_in_time(speed, action, agrees):
    """guidance.brake_reference: the reference's fourth entry (the pedal that stops the car where the
    plan says) narrows a stop plan's SLOW to u <= -pedal; a pedal of 0 leaves it as the stop flag does."""
    assert relative_agreement(np.array(action), np.array([0.0, speed, 1.0, 0.5]), S) is agrees
    assert relative_agreement(np.array(action), np.array([0.0, speed, 1.0, 0.0]), S) is relative_agreement(
        np.array(action), np.array([0.0, speed, 1.0]), S
    )
    head = ConsistencyHead("relative")
    loss, _ = head.loss(th.tensor([[-0.3, 0.0]]), th.tensor([S]), th.tensor([[0.0, 15.0, 1.0, 0.5]]))
    assert loss.item() == pytest.approx(0.2)  # pushed from -0.3 to u <= -0.5


@pytest.mark.parametrize(
    ("speed", "action", "agrees_plain", "agrees_move_off"),
    [
        (0.0, [0.0, 0.6], True, False),  # standing with the wheel turned: the turn, but it does not go
        (0.0, [0.3, 0.6], True, True),  # moving off into the turn
        (3.0, [-0.2, 0.6], True, False),  # braking at a crawl: not a move-off
        (10.0, [-0.2, 0.6], True, True),  # turning at 10 km/h: the steer alone, as before
        (0.0, [0.3, 0.05], False, False),  # moving off without steering: no turn either way
    ],
)
def test_a_turn_plan_asks_a_standing_car_to_move_off(speed, action, agrees_plain, agrees_move_off):
    """guidance.turn_move_off: the reference's fifth entry (1) adds u >= m_u below 5 km/h to LEFT; an
    entry of 0 leaves every region as with two entries."""
    reference = [0.6, speed, 0.0, 0.0]
    assert relative_agreement(np.array(action), np.array([*reference, 1.0]), L) is agrees_move_off
    for plain in ([0.6, speed], [*reference, 0.0]):
        assert relative_agreement(np.array(action), np.array(plain), L) is agrees_plain
    mirrored = np.array([action[0], -action[1]])
    assert relative_agreement(mirrored, np.array([-0.6, speed, 0.0, 0.0, 1.0]), R) is agrees_move_off
    head = ConsistencyHead("relative")
    loss, _ = head.loss(th.tensor([[0.0, 0.6]]), th.tensor([L]), th.tensor([[0.6, 0.0, 0.0, 0.0, 1.0]]))
    assert loss.item() == pytest.approx(0.1)  # pushed to u >= 0.1


def test_relative_loss_stops_pushing_once_consistent():
    head = ConsistencyHead("relative")
    reference = th.tensor([[0.0, 15.0], [0.0, 15.0]])
    actions = th.tensor([[-0.5, 0.0], [0.4, 0.0]], requires_grad=True)
    loss, agreement = head.loss(actions, th.tensor([S, S]), reference)
    loss.backward()
    assert agreement.item() == 0.5
    assert loss.item() == pytest.approx(0.5 / 2)  # only the second action: 0.5 above u = -0.1
    np.testing.assert_allclose(actions.grad.numpy(), [[0.0, 0.0], [0.5, 0.0]])  # the first is left alone
    with pytest.raises(ValueError, match="action_reference"):
        head.loss(actions, th.tensor([S, S]))


def test_bad_head_config():
    with pytest.raises(ValueError, match="prototype mode"):
        ConsistencyHead("words")
    with pytest.raises(ValueError, match="text prototypes"):
        ConsistencyHead("text")


# --- PPO ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["relative", "action", "text"])
def test_lambda_zero_is_bit_identical_to_stock_ppo(mode):
    kw = {
        **PPO_KW,
        "policy_kwargs": {**PPO_KW["policy_kwargs"], "features_extractor_class": DrivingExtractor},
    }
    stock = PPO("MultiInputPolicy", ToyGuidedEnv(), **kw).learn(192)
    extra = {"prototype_mode": mode}
    if mode == "text":
        extra["text_prototypes"] = np.eye(5, 8, dtype=np.float32)
    ours = ConsistencyPPO(
        ConsistencyPolicy,
        ToyGuidedEnv(),
        consistency_coef=0.0,
        **{**kw, "policy_kwargs": {**kw["policy_kwargs"], **extra}},
    ).learn(192)
    stock_params = stock.policy.state_dict()
    for name, value in ours.policy.state_dict().items():
        if name.startswith("consistency_head"):
            continue
        assert th.equal(value, stock_params[name]), name


def test_consistency_moves_the_mean_action_toward_the_advice():
    """Same rollouts reward throttle 0.2; advice SLOW with lambda > 0 pulls the mean throttle lower."""

    def mean_throttle(coef: float) -> float:
        kw = {**PPO_KW, "learning_rate": 3e-3}
        model = ConsistencyPPO(ConsistencyPolicy, ToyGuidedEnv(MetaAction.SLOW), consistency_coef=coef, **kw)
        model.learn(640)
        obs = {
            "vehicle_measures": np.zeros((1, 3), np.float32),
            "meta_action": one_hot(0)[None],
            REFERENCE_KEY: np.array([[0.2, 20.0]], np.float32),
        }
        action, _ = model.predict(obs, deterministic=True)
        return float(action[0, 0])

    assert mean_throttle(2.0) < mean_throttle(0.0) - 0.1


def test_buffer_requires_the_meta_action_key():
    env = gym.make("Pendulum-v1")  # Box observations: no meta-action anywhere
    with pytest.raises((KeyError, AssertionError, ValueError)):
        ConsistencyPPO(ConsistencyPolicy, env, **PPO_KW).learn(64)
