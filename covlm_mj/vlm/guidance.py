"""VLM guidance for vectorised envs: query the backend every N steps, reuse the decision in between.

`GuidanceVecEnv` wraps any SB3 VecEnv of `DrivingEnv`s. At each step, the envs whose N-step period is
up (or whose episode just restarted) are asked for their VLM inputs (six class images + driving
context) in one round trip, the backend answers all of them in ONE batched call, and every env's
observation gains `meta_action` (one-hot, 5) and `plan_embedding` (d), the terminal observations of
finished episodes included. `info["vlm"]` names the dialogue and whether it was a fallback. When the
backend keeps failing (more than `max_fallback_rate` of the last `fallback_window` queries fell back), it
raises `GuidanceFailure` rather than train or evaluate an unguided policy as if it were guided.
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.vlm.backends.base import Query, VLMBackend
from covlm_mj.vlm.config import GuidanceConfig
from covlm_mj.vlm.dialogue import Dialogue, DialogueLog
from covlm_mj.vlm.embedding import HASHING_NAME, PlanEmbedder
from covlm_mj.vlm.meta_actions import NUM_META_ACTIONS
from covlm_mj.vlm.parser import says_stop, stated_gap
from covlm_mj.vlm.plan_semantics import SemanticFallback
from covlm_mj.vlm.prompts import NO_ROUTE_CONTEXT, Prompts, load_prompts
from covlm_mj.vlm.reasoning import reasoner_rules

META_ACTION_KEY = "meta_action"  # the one-hot of the current meta-action in the observation
# [d_r, speed km/h(, stop(, pedal(, move off)))]: the route-following steer, the speed, with
# guidance.stop_reference whether the plan in force says stop, with guidance.brake_reference the brake
# pedal its stated distance asks for, with guidance.turn_move_off 1 (a turn plan moves a standing car off)
REFERENCE_KEY = "action_reference"
GUIDANCE_KEYS = (META_ACTION_KEY, "plan_embedding", REFERENCE_KEY)
FREE_TEXT_BACKENDS = ("hf", "openai")  # models that write their own plans (seg and oracle use templates)
STOP_SHORT_M = 1.0  # a stop plan's brake (guidance.brake_reference) stops the bumper this far short
MIN_GAP_M = 0.25  # the gap left, at least, in the brake's v^2 / 2 gap: full brake once it is used up


class GuidanceFailure(RuntimeError):
    """The VLM fell back too often to call the run guided; the message names the backend and the cause."""


@dataclass
class Guidance:
    """A configured backend and plan embedder."""

    cfg: GuidanceConfig
    backend: VLMBackend
    embedder: PlanEmbedder | None


def make_backend(cfg: GuidanceConfig, prompts: Prompts | None = None) -> VLMBackend:
    """The backend named in the config (imports heavy dependencies only for the one asked for)."""
    prompts = prompts or (load_prompts(cfg.prompts_file) if cfg.prompts_file else Prompts())
    if cfg.backend == "seg":
        from covlm_mj.vlm.backends.seg import SegBackend

        return SegBackend(prompts, reasoner_rules(cfg.reasoner))
    if cfg.backend == "oracle":
        from covlm_mj.vlm.backends.oracle import OracleBackend

        return OracleBackend(prompts, reasoner_rules(cfg.reasoner))
    if cfg.backend == "hf":
        from covlm_mj.vlm.backends.hf import HFBackend

        return HFBackend(  # no model: the one shipped in the package
            cfg.model, prompts, device=cfg.device, dtype=cfg.dtype, max_new_tokens=cfg.max_new_tokens
        )
    from covlm_mj.vlm.backends.openai_compat import OpenAIBackend

    kwargs = {"model": cfg.model} if cfg.model else {}
    if cfg.base_url:
        kwargs["base_url"] = cfg.base_url
    return OpenAIBackend(
        prompts=prompts, timeout=cfg.timeout_s, connect_timeout=cfg.connect_timeout_s,
        deadline_s=cfg.deadline_s, breaker_failures=cfg.breaker_failures,
        breaker_cooldown_s=cfg.breaker_cooldown_s, max_tokens=cfg.max_new_tokens,
        guided_choice=cfg.guided_choice, **kwargs,
    )  # fmt: skip


def make_guidance(cfg: GuidanceConfig) -> Guidance:
    """Backend + embedder for a guidance config; the embedder loads now, so a missing model fails first."""
    embedder = None
    if cfg.plan_embedding:
        embedder = PlanEmbedder(hashing=cfg.embedding == "hashing")
        embedder.name  # noqa: B018 - loads the weights (EmbedderUnavailable names the fix)
    backend = make_backend(cfg)
    if cfg.backend in FREE_TEXT_BACKENDS and embedder is not None and embedder.name != HASHING_NAME:
        backend.plan_fallback = SemanticFallback(embedder)  # MiniLM reads paraphrases no rule reads
    return Guidance(cfg, backend, embedder)


class GuidanceVecEnv(VecEnvWrapper):
    """Adds the VLM's meta-action and plan embedding to every env's observation, batched across envs."""

    def __init__(
        self, venv: VecEnv, guidance: Guidance, dialogue_log: Path | None = None, sample_every: int = 50
    ):
        self.guidance = guidance
        self.cfg = guidance.cfg
        self.backend = guidance.backend
        self.embedder = guidance.embedder
        space = dict(venv.observation_space.spaces)
        space["meta_action"] = spaces.Box(0.0, 1.0, (NUM_META_ACTIONS,), np.float32)
        dim = self.embedder.dim if self.embedder is not None else 0
        if self.embedder is not None:
            space["plan_embedding"] = spaces.Box(-1.0, 1.0, (dim,), np.float32)
        self._width = 5 if self.cfg.turn_move_off else 2 + self.cfg.stop_reference + self.cfg.brake_reference
        space[REFERENCE_KEY] = spaces.Box(-np.inf, np.inf, (self._width,), np.float32)
        super().__init__(venv, observation_space=spaces.Dict(space))
        self._pursuit = PurePursuitAgent()
        n = venv.num_envs
        self._meta = np.zeros((n, NUM_META_ACTIONS), np.float32)
        self._emb = np.zeros((n, dim), np.float32)
        self._stop = np.zeros(n, np.float32)  # 1: the plan in force says stop (read with stop_reference)
        self._gap = np.full(n, np.inf)  # brake_reference: metres the stop plan leaves, counted down
        self._object_speed = np.zeros(n)  # m/s along the path of the object the stop plan names
        if self.cfg.brake_reference:  # the car's brake and step length: the pedal for a deceleration
            env_cfg = venv.get_attr("cfg", indices=[0])[0]
            self._car, self._dt = env_cfg.world.car, env_cfg.world.physics.control_dt
        self._since = np.zeros(n, np.int64)
        self._dialogues: list[Dialogue | None] = [None] * n
        self._log = DialogueLog(dialogue_log) if dialogue_log is not None else None
        self._sample_every, self._decisions = max(sample_every, 1), 0
        self._privileged = self.backend.name == "oracle"
        self._recent: deque[str | None] = deque(maxlen=self.cfg.fallback_window)  # error or None per query

    # --- VecEnv API ------------------------------------------------------------------------------
    def reset(self):
        obs = self.venv.reset()
        self.backend.reset()
        self._query(np.arange(self.num_envs))
        return self._augment(obs)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._since += 1
        if self.cfg.brake_reference:  # the car's own travel since the plan, towards the object
            speed = np.asarray(obs["vehicle_measures"])[:, 2] / 3.6
            self._gap -= (speed - self._object_speed) * self._dt
        for i in np.flatnonzero(dones):
            self.backend.reset(int(i))
            self._augment_terminal(int(i), infos[i])
        due = np.flatnonzero((self._since >= self.cfg.every_n_steps) | dones)
        if len(due):
            self._query(due)
        for i, info in enumerate(infos):
            d = self._dialogues[i]
            info["vlm"] = {"dialogue_id": d.id, "fallback": d.fallback, "meta_action": d.meta_action.name}
        return self._augment(obs), rewards, dones, infos

    def close(self) -> None:
        if self._log is not None:
            self._log.close()
        self.backend.close()
        super().close()

    def dialogue(self, i: int) -> Dialogue | None:
        """The VLM decision in force for env `i` (None before the first query)."""
        return self._dialogues[i]

    # --- internals -------------------------------------------------------------------------------
    def _query(self, indices: np.ndarray) -> None:
        inputs = self.venv.env_method(
            "vlm_inputs",
            self.cfg.view_width,
            self.cfg.view_height,
            self._privileged,
            indices=indices.tolist(),
        )
        if not self.cfg.route_hint:
            for x in inputs:
                x["context"] = {**x["context"], **NO_ROUTE_CONTEXT}
        queries = [Query.from_inputs(x, int(i)) for i, x in zip(indices, inputs, strict=True)]
        dialogues = self.backend.query(queries)
        if self.embedder is not None:
            self._emb[indices] = self.embedder.embed([d.plan for d in dialogues])
        self._meta[indices] = 0.0
        for i, q, d in zip(indices, queries, dialogues, strict=True):
            self._meta[i, int(d.meta_action)] = 1.0
            self._stop[i] = float(says_stop(d.plan, d.meta_action))
            if self.cfg.brake_reference:
                self._stop_gap(int(i), d.plan, q.context.speed_kmh / 3.6)
            self._dialogues[i] = d
            self._since[i] = 0
            self._decisions += 1
            self._recent.append(d.error if d.fallback else None)
            if self._log is not None and self._decisions % self._sample_every == 1 % self._sample_every:
                self._log.write(d, env=int(i), time_s=float(q.time_s))
        self._check_fallback_rate()

    def _stop_gap(self, i: int, plan: str, speed: float) -> None:
        """Where a stop plan asks env `i` to stand: the distance it states less the car's front and
        STOP_SHORT_M (inf: no stop, or no distance stated), and the object's speed its closing speed gives."""
        gap = stated_gap(plan) if self._stop[i] else None
        if gap is None:
            self._gap[i], self._object_speed[i] = np.inf, 0.0
            return
        distance, closing = gap
        self._gap[i] = distance - self._car.length / 2 - STOP_SHORT_M
        self._object_speed[i] = 0.0 if closing is None else max(speed - closing, 0.0)

    def _brake_pedal(self, speed_kmh: np.ndarray, gap: np.ndarray) -> np.ndarray:
        """The brake pedal that stops the car within `gap` metres from `speed_kmh` (0 where gap is inf)."""
        v = np.asarray(speed_kmh, np.float64) / 3.6
        decel = np.where(np.isfinite(gap), v * v / (2.0 * np.maximum(gap, MIN_GAP_M)), 0.0)
        return self._car.pedal_for_decel(decel)

    def _check_fallback_rate(self) -> None:
        """Raise GuidanceFailure once the last `fallback_window` queries fell back too often."""
        if len(self._recent) < self._recent.maxlen or self.cfg.max_fallback_rate >= 1.0:
            return
        errors = [e for e in self._recent if e is not None]
        if len(errors) / len(self._recent) > self.cfg.max_fallback_rate:
            cause, _ = Counter(errors).most_common(1)[0]
            n = len(self._recent)
            raise GuidanceFailure(
                f"VLM backend {self.backend.name!r} fell back in {len(errors)} of the last {n} "
                f"queries (limit {self.cfg.max_fallback_rate:.0%}, guidance.max_fallback_rate): {cause}"
            )

    def _augment_terminal(self, i: int, info: dict[str, Any]) -> None:
        """Give a finished episode's terminal observation the guidance it ended with (SB3 bootstraps
        from it when the episode was truncated)."""
        terminal = info.get("terminal_observation")
        if terminal is None:
            return
        terminal = dict(terminal)
        terminal["meta_action"] = self._meta[i].copy()
        terminal[REFERENCE_KEY] = self._reference(terminal, self._stop[i : i + 1], self._gap[i : i + 1])
        if self.embedder is not None:
            terminal["plan_embedding"] = self._emb[i].copy()
        info["terminal_observation"] = terminal

    def _reference(
        self, obs: dict[str, np.ndarray], stop: np.ndarray | None = None, gap: np.ndarray | None = None
    ) -> np.ndarray:
        """[d_r, speed km/h(, stop(, pedal(, move off)))] per env (or of one observation, given its `stop`
        and `gap`): the pure-pursuit driver's steer on the route and the current speed, what `relative`
        consistency measures the policy's action against; with stop_reference whether the plan says stop,
        with brake_reference the brake pedal that stops the car where the plan says, with turn_move_off 1
        (an entry that is off is 0, which asks nothing)."""
        wps, measures = np.asarray(obs["waypoints"]), np.asarray(obs["vehicle_measures"])
        if wps.ndim == 2:
            one = {"waypoints": wps[None], "vehicle_measures": measures[None]}
            return self._reference(one, stop, gap)[0]
        out = np.zeros((len(wps), self._width), np.float32)
        for i in range(len(wps)):
            steer = self._pursuit.steer(wps[i], float(measures[i][2]))
            out[i, :2] = min(max(steer, -1.0), 1.0), measures[i][2]
        if self.cfg.stop_reference:
            out[:, 2] = self._stop if stop is None else stop
        if self.cfg.brake_reference:
            out[:, 3] = self._brake_pedal(measures[:, 2], self._gap if gap is None else gap)
        if self.cfg.turn_move_off:
            out[:, 4] = 1.0
        return out

    def _augment(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        obs = dict(obs)
        obs[REFERENCE_KEY] = self._reference(obs)
        obs["meta_action"] = self._meta.copy()
        if self.embedder is not None:
            obs["plan_embedding"] = self._emb.copy()
        return obs

    def describe(self) -> dict[str, Any]:
        """What actually runs: the backend (and its model) and the plan embedder, for the run's record."""
        out: dict[str, Any] = {"backend": self.backend.name, "model": getattr(self.backend, "model_id", None)}
        if self.embedder is not None:
            out["embedder"] = self.embedder.name
            out["embedder_dir"] = str(self.embedder.model_dir) if self.embedder.model_dir else None
            out["embedding_dim"] = self.embedder.dim
            store = self.embedder.store_info()
            out["embedding_store"] = store["path"] if store else None
        else:
            out["embedder"] = None
        return out

    def stats(self) -> dict[str, Any]:
        """Backend counters: queries, fallbacks and unparsed plans, with the fallback rate."""
        s = self.backend.stats
        return {
            "queries": s.queries,
            "fallbacks": s.fallbacks,
            "unparsed": s.unparsed,
            "fallback_rate": s.fallback_rate,
        }


def find_guidance(venv: VecEnv) -> GuidanceVecEnv | None:
    """The GuidanceVecEnv inside a stack of VecEnv wrappers (VecNormalize, ...), or None."""
    inner: Any = venv
    while inner is not None and not isinstance(inner, GuidanceVecEnv):
        inner = getattr(inner, "venv", None)
    return inner
